// SPDX-License-Identifier: Apache-2.0
// The direction search and the single-bead direction hypotheses of the 1D
// calibration (see zhang1d_directions.h).
#include "solver/zhang1d/zhang1d_directions.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "solver/math/constants.h"

namespace plumb {
namespace {

// Golden-section steps that polish the best sample of the direction search
// (0.618^20 of the sample spacing).
constexpr int kGoldenIterations = 20;

// A clear improvement only, so that a converged direction is not replaced by a
// sample.
bool ClearlyBetter(double cost, double best) {
  return cost < (std::isfinite(best) ? best - 1e-9 * (1.0 + best) : best);
}

// The directions cos(psi) e1 + sin(psi) e2 of one instant, with e1 the unit ray
// of its farthest bead and e2 in the plane of that ray and the fixed point.
struct DirectionCircle {
  Eigen::Vector3d e1 = Eigen::Vector3d::Zero();
  Eigen::Vector3d e2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d At(double psi) const { return std::cos(psi) * e1 + std::sin(psi) * e2; }
};

// Index of the moving inlier bead farthest from the fixed point, or -1.
int FarthestBead(const Zhang1dInput& input, const Zhang1dProblem& problem, size_t i,
                 const std::vector<bool>* mask) {
  const StringObservation& o = input.observations[i];
  int far = -1;
  for (int k : problem.moving[i]) {
    if (mask != nullptr && !(*mask)[k]) continue;
    if (far < 0 ||
        input.string.bead_distances_m[o.beads[k]] > input.string.bead_distances_m[o.beads[far]]) {
      far = k;
    }
  }
  return far;
}

// False when the bead's pixel does not unproject.
bool MakeCircle(const CameraIntrinsics& camera, const Eigen::Vector3d& fixed_point,
                const Eigen::Vector2d& far_uv, DirectionCircle* circle) {
  Eigen::Vector2d ray2;
  if (!camera.Unproject(far_uv, &ray2)) return false;
  const Eigen::Vector3d ray = ray2.homogeneous().normalized();
  Eigen::Vector3d normal = fixed_point.cross(ray);
  if (normal.norm() < 1e-12 * fixed_point.norm()) {
    normal = fixed_point.unitOrthogonal();
  }
  normal.normalize();
  circle->e1 = ray;
  circle->e2 = normal.cross(circle->e1);
  return true;
}

// Golden-section search of `cost` between lo and hi; the midpoint of the final
// bracket.
template <typename Cost>
double GoldenSectionMinimum(const Cost& cost, double lo, double hi) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double m1 = hi - g * (hi - lo), m2 = lo + g * (hi - lo);
  double c1 = cost(m1), c2 = cost(m2);
  for (int it = 0; it < kGoldenIterations; ++it) {
    if (c1 < c2) {
      hi = m2;
      m2 = m1;
      c2 = c1;
      m1 = hi - g * (hi - lo);
      c1 = cost(m1);
    } else {
      lo = m1;
      m1 = m2;
      c1 = c2;
      m2 = lo + g * (hi - lo);
      c2 = cost(m2);
    }
  }
  return 0.5 * (lo + hi);
}

enum class InstantSearch { kSkipped, kFailed, kKept, kChanged };

// The search of one instant (see SearchDirections).
InstantSearch SearchInstant(const Zhang1dInput& input, const Zhang1dProblem& problem, size_t i,
                            const std::vector<Eigen::Vector2d>& samples,
                            const DirectionSearchOptions& options, Zhang1dState* state,
                            const std::vector<bool>* mask) {
  const StringObservation& o = input.observations[i];
  const Eigen::Vector3d& a = state->fixed_points_in_cam[problem.hanging_index[i]];
  const int far = FarthestBead(input, problem, i, mask);
  if (far < 0) return InstantSearch::kSkipped;  // Every moving bead is an outlier.
  DirectionCircle circle;
  if (!MakeCircle(state->intrinsics, a, o.uv[far], &circle)) return InstantSearch::kFailed;
  const auto cost = [&](const Eigen::Vector3d& n) {
    return InstantCost(input, i, state->intrinsics, a, n, mask);
  };

  Eigen::Vector3d& current = state->directions_in_cam[i];
  double best = current.squaredNorm() > 0.5 ? cost(current.normalized())
                                            : std::numeric_limits<double>::infinity();
  const double current_cost = best;
  Eigen::Vector3d best_n = current;
  int best_sample = -1;
  for (size_t s = 0; s < samples.size(); ++s) {
    const Eigen::Vector3d n = samples[s].x() * circle.e1 + samples[s].y() * circle.e2;
    const double c = cost(n);
    if (ClearlyBetter(c, best)) {
      best = c;
      best_n = n;
      best_sample = static_cast<int>(s);
    }
  }
  if (best_sample >= 0) {
    // Golden-section polish of the winning sample between its neighbours.
    const double step = 2.0 * kPi / options.samples;
    const double psi = GoldenSectionMinimum([&](double p) { return cost(circle.At(p)); },
                                            best_sample * step - step, best_sample * step + step);
    const Eigen::Vector3d n = circle.At(psi);
    const double c = cost(n);
    if (ClearlyBetter(c, best)) {
      best = c;
      best_n = n;
    }
  }
  if (!std::isfinite(best)) return InstantSearch::kFailed;
  if (best_n == current) return InstantSearch::kKept;
  if (std::isfinite(current_cost) &&
      !(best < current_cost - options.min_relative_improvement * current_cost)) {
    return InstantSearch::kKept;
  }
  current = best_n.normalized();
  return InstantSearch::kChanged;
}

}  // namespace

Status DirectionSearchOptions::Check() const {
  if (samples < 8) return InvalidArgument("direction_search_samples must be >= 8");
  if (!(min_relative_improvement >= 0.0)) {
    return InvalidArgument("min_relative_improvement must be >= 0");
  }
  return Status::Ok();
}

DirectionSearchSummary SearchDirections(const Zhang1dInput& input, const Zhang1dProblem& problem,
                                        const std::vector<bool>& use,
                                        const DirectionSearchOptions& options, Zhang1dState* state,
                                        const std::vector<std::vector<bool>>* inlier) {
  DirectionSearchSummary summary;
  const int n = options.samples;
  std::vector<Eigen::Vector2d> samples(n);
  for (int s = 0; s < n; ++s) {
    samples[s] = Eigen::Vector2d(std::cos(2.0 * kPi * s / n), std::sin(2.0 * kPi * s / n));
  }
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!problem.Takes(use, i)) continue;
    const std::vector<bool>* mask = inlier != nullptr ? &(*inlier)[i] : nullptr;
    switch (SearchInstant(input, problem, i, samples, options, state, mask)) {
      case InstantSearch::kFailed:
        ++summary.num_failed;
        break;
      case InstantSearch::kChanged:
        ++summary.num_changed;
        break;
      case InstantSearch::kSkipped:
      case InstantSearch::kKept:
        break;
    }
  }
  return summary;
}

void RehypothesizeDirections(const Zhang1dInput& input, const Zhang1dProblem& problem,
                             const std::vector<bool>& instants, double threshold_px,
                             const std::vector<std::vector<bool>>& inlier, Zhang1dState* state) {
  const double t2 = threshold_px * threshold_px;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!instants[i]) continue;
    const StringObservation& o = input.observations[i];
    const Eigen::Vector3d& a = state->fixed_points_in_cam[problem.hanging_index[i]];
    auto score = [&](const Eigen::Vector3d& n, int* count) {
      double cost = 0.0;
      *count = 0;
      for (size_t k = 0; k < o.beads.size(); ++k) {
        if (!inlier[i][k]) continue;
        Eigen::Vector2d px;
        const Eigen::Vector3d p = a + input.string.bead_distances_m[o.beads[k]] * n;
        double r2 = t2;
        if (p.z() > 0.0 && state->intrinsics.Project(p, &px)) r2 = (px - o.uv[k]).squaredNorm();
        if (r2 < t2) ++*count;
        cost += std::min(r2, t2);
      }
      return cost;
    };
    Eigen::Vector3d best_n = state->directions_in_cam[i];
    int best_count = 0;
    double best_cost = score(best_n, &best_count);
    for (size_t k = 0; k < o.beads.size(); ++k) {
      const double d = input.string.bead_distances_m[o.beads[k]];
      Eigen::Vector2d xy;
      if (!inlier[i][k] || !(d > 0.0) || !state->intrinsics.Unproject(o.uv[k], &xy)) continue;
      const Eigen::Vector3d ray = xy.homogeneous().normalized();
      // |t ray - a| = d.
      const double b = ray.dot(a);
      const double disc = b * b - a.squaredNorm() + d * d;
      if (!(disc >= 0.0)) continue;
      for (double t : {b - std::sqrt(disc), b + std::sqrt(disc)}) {
        if (!(t > 0.0)) continue;
        const Eigen::Vector3d n = (t * ray - a) / d;
        int count = 0;
        const double cost = score(n, &count);
        if (count > best_count || (count == best_count && cost < best_cost)) {
          best_count = count;
          best_cost = cost;
          best_n = n.normalized();
        }
      }
    }
    state->directions_in_cam[i] = best_n;
  }
}

}  // namespace plumb
