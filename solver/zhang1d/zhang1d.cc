// SPDX-License-Identifier: Apache-2.0
// Closed form, maximum-likelihood refinement, covariance and degeneracy verdict of the
// single-camera 1D calibration (Zhang (2004), §2.5).
#include "solver/zhang1d/zhang1d.h"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/sphere_manifold.h>
#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <set>
#include <sstream>

#include "solver/distortion_selection.h"
#include "solver/logging.h"
#include "solver/math/constants.h"
#include "solver/math/geometry.h"
#include "solver/math/information.h"
#include "solver/math/statistics.h"
#include "solver/zhang1d/bead_reprojection.h"
#include "solver/zhang1d/string_reprojection_cost.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "solver.zhang1d";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Observations need this many usable instants (Zhang's count, 2004, §2.5.4: 6 unknowns of x).
constexpr int kMinInstants = 6;
// Residual threshold floor for outlier rejection (pixels), so noiseless data keep every bead.
constexpr double kMinOutlierThresholdPx = 1e-2;
// Plausible cameras: focal length within these multiples of the image diagonal, aspect ratio
// and skew within these bounds.
constexpr double kMinFocalOfDiagonal = 0.05;
constexpr double kMaxFocalOfDiagonal = 100.0;
constexpr double kMaxAspectRatio = 4.0;
constexpr double kMaxSkewOfFocal = 0.1;
// Fallback starts: focal lengths from kFallbackFocalMin to kFallbackFocalMax image diagonals.
constexpr double kFallbackFocalMin = 0.3;
constexpr double kFallbackFocalMax = 5.0;
// Direction spread (relative singular value) below which the motion is called planar / one
// direction in the verdict's wording.
constexpr double kMinSpread = 0.05;
// Refined noise above the robust collinearity noise by this many standard errors of their
// ratio, and at least by this ratio, carries a warning.
constexpr double kMisfitSigmas = 4.0;
constexpr double kMinMisfitRatio = 1.25;
// Scale of the Cauchy loss of the screening solve, in estimated noise sigmas.
constexpr double kScreeningScaleSigmas = 3.0;
// Relative focal standard deviation above which a success carries a warning.
constexpr double kWarnRelativeFocalStddev = 0.02;
// Golden-section steps that polish the best sample of the direction search (0.618^20 of the
// sample spacing).
constexpr int kGoldenIterations = 20;
// Re-solves after the direction search found better per-instant minima.
constexpr int kMaxDirectionRounds = 3;
// Relative cost decrease of one instant that makes a re-searched direction worth a new solve.
constexpr double kSignificantImprovement = 0.01;

// The per-observation facts every stage needs.
struct Prepared {
  std::vector<HangingId> hangings;       // Ascending.
  std::vector<int> hanging_index;        // Per observation, index into `hangings`.
  std::vector<bool> usable;              // >= 2 moving beads.
  std::vector<std::vector<int>> moving;  // Per observation, positions in beads/uv with d > 0.
  std::vector<int> fixed_bead;           // Per observation, position of the d = 0 bead or -1.
};

Prepared Prepare(const Zhang1dInput& input) {
  Prepared p;
  std::set<int> hangs;
  for (const auto& o : input.observations) hangs.insert(o.hanging.value());
  for (int h : hangs) p.hangings.push_back(HangingId(h));
  const size_t n = input.observations.size();
  p.hanging_index.resize(n);
  p.usable.resize(n);
  p.moving.resize(n);
  p.fixed_bead.assign(n, -1);
  for (size_t i = 0; i < n; ++i) {
    const StringObservation& o = input.observations[i];
    p.hanging_index[i] = static_cast<int>(
        std::lower_bound(p.hangings.begin(), p.hangings.end(), o.hanging) - p.hangings.begin());
    for (size_t k = 0; k < o.beads.size(); ++k) {
      if (input.string.bead_distances_m[o.beads[k]] > 0.0) {
        p.moving[i].push_back(static_cast<int>(k));
      } else {
        p.fixed_bead[i] = static_cast<int>(k);
      }
    }
    p.usable[i] = p.moving[i].size() >= 2;
  }
  return p;
}

bool Used(const std::vector<bool>& use, size_t i) { return use.empty() || use[i]; }

// Tangent basis of the intrinsics block [fx fy cx cy skew] for the options: fixed skew drops
// the skew column, a fixed aspect ratio merges fx and fy into (1, aspect) along one column.
Eigen::MatrixXd IntrinsicsBasis(const Zhang1dOptions& options) {
  std::vector<Eigen::Matrix<double, 5, 1>> cols;
  Eigen::Matrix<double, 5, 1> e;
  if (options.fix_aspect_ratio) {
    e.setZero();
    e[kFx] = 1.0;
    e[kFy] = options.aspect_ratio;
    cols.push_back(e);
  } else {
    for (int i : {kFx, kFy}) {
      e.setZero();
      e[i] = 1.0;
      cols.push_back(e);
    }
  }
  for (int i : {kCx, kCy}) {
    e.setZero();
    e[i] = 1.0;
    cols.push_back(e);
  }
  if (!options.fix_skew) {
    e.setZero();
    e[kSkew] = 1.0;
    cols.push_back(e);
  }
  Eigen::MatrixXd basis(5, cols.size());
  for (size_t c = 0; c < cols.size(); ++c) basis.col(c) = cols[c];
  return basis;
}

Eigen::MatrixXd DistortionBasis(const Zhang1dOptions& options) {
  std::vector<int> free;
  for (int i = 0; i < kNumDistortionParams; ++i) {
    if (options.estimate_distortion[i]) free.push_back(i);
  }
  Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(kNumDistortionParams, free.size());
  for (size_t c = 0; c < free.size(); ++c) basis(free[c], c) = 1.0;
  return basis;
}

bool AnyDistortion(const Zhang1dOptions& options) {
  for (bool b : options.estimate_distortion) {
    if (b) return true;
  }
  return false;
}

// x + B delta for a constant basis B: holds fixed combinations of a parameter block (skew = 0,
// fy = aspect * fx) while the others move.
class LinearSubspaceManifold final : public ceres::Manifold {
 public:
  explicit LinearSubspaceManifold(const Eigen::MatrixXd& basis)
      : basis_(basis), pseudo_inverse_((basis.transpose() * basis).inverse() * basis.transpose()) {}
  int AmbientSize() const override { return static_cast<int>(basis_.rows()); }
  int TangentSize() const override { return static_cast<int>(basis_.cols()); }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    Eigen::Map<Eigen::VectorXd>(x_plus_delta, AmbientSize()) =
        Eigen::Map<const Eigen::VectorXd>(x, AmbientSize()) +
        basis_ * Eigen::Map<const Eigen::VectorXd>(delta, TangentSize());
    return true;
  }
  bool PlusJacobian(const double* x, double* jacobian) const override {
    using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    Eigen::Map<RowMajor>(jacobian, AmbientSize(), TangentSize()) = basis_;
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    Eigen::Map<Eigen::VectorXd>(y_minus_x, TangentSize()) =
        pseudo_inverse_ * (Eigen::Map<const Eigen::VectorXd>(y, AmbientSize()) -
                           Eigen::Map<const Eigen::VectorXd>(x, AmbientSize()));
    return true;
  }
  bool MinusJacobian(const double* x, double* jacobian) const override {
    using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    Eigen::Map<RowMajor>(jacobian, TangentSize(), AmbientSize()) = pseudo_inverse_;
    return true;
  }

 private:
  Eigen::MatrixXd basis_;
  Eigen::MatrixXd pseudo_inverse_;
};

// Per instant, h = A n / z_A scaled by the distance unit: the 1D projective map
// m(d) = (a + d h_12) / (1 + d h_3) through the fixed-point image a (pixels or normalized
// coordinates, as `to_frame` maps them) fitted to every moving bead. Distances are divided by
// `distance_unit`. Returns false when the beads do not determine h.
bool FitDirectionImage(const Zhang1dInput& input, const Prepared& prep, size_t i,
                       const Eigen::Matrix3d& to_frame, const Eigen::Vector2d& a_frame,
                       double distance_unit, Eigen::Vector3d* h) {
  const StringObservation& o = input.observations[i];
  std::vector<double> weight(prep.moving[i].size(), 1.0);
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (size_t j = 0; j < prep.moving[i].size(); ++j) {
      const int k = prep.moving[i][j];
      const double d = input.string.bead_distances_m[o.beads[k]] / distance_unit;
      const Eigen::Vector3d m = to_frame * o.uv[k].homogeneous();
      const double u = m.x() / m.z(), v = m.y() / m.z();
      const Eigen::Vector3d r1(d, 0.0, -d * u), r2(0.0, d, -d * v);
      const double w = weight[j];
      ata += w * (r1 * r1.transpose() + r2 * r2.transpose());
      atb += w * (r1 * (u - a_frame.x()) + r2 * (v - a_frame.y()));
    }
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
    if (ldlt.info() != Eigen::Success) return false;
    *h = ldlt.solve(atb);
    if (!h->allFinite()) return false;
    // The algebraic equations are the reprojection errors times (1 + d h_3) = z_k / z_A:
    // reweight once so that every bead counts as its pixel error.
    bool all_in_front = true;
    for (size_t j = 0; j < prep.moving[i].size(); ++j) {
      const int k = prep.moving[i][j];
      const double d = input.string.bead_distances_m[o.beads[k]] / distance_unit;
      const double depth = 1.0 + d * (*h)[2];
      all_in_front &= depth > 0.0;
      weight[j] = depth > 0.0 ? 1.0 / (depth * depth) : 1.0;
    }
    if (!all_in_front) break;
  }
  return true;
}

Eigen::Matrix<double, 6, 1> ConicRow(const Eigen::Vector3d& h) {
  Eigen::Matrix<double, 6, 1> v;
  v << h[0] * h[0], 2.0 * h[0] * h[1], h[1] * h[1], 2.0 * h[0] * h[2], 2.0 * h[1] * h[2],
      h[2] * h[2];
  return v;
}

// Sum of squared reprojection errors of observation i for a direction n (inf when a bead is not
// in front of the camera).
double InstantCost(const Zhang1dInput& input, size_t i, const CameraIntrinsics& camera,
                   const Eigen::Vector3d& fixed_point, const Eigen::Vector3d& n,
                   const std::vector<bool>* inlier = nullptr) {
  const StringObservation& o = input.observations[i];
  const bool pinhole = !camera.HasDistortion();
  double cost = 0.0;
  for (size_t k = 0; k < o.beads.size(); ++k) {
    if (inlier != nullptr && !(*inlier)[k]) continue;
    const Eigen::Vector3d p = fixed_point + input.string.bead_distances_m[o.beads[k]] * n;
    if (!(p.z() > 0.0)) return std::numeric_limits<double>::infinity();
    Eigen::Vector2d px;
    if (pinhole) {  // The common case, without the distortion polynomial.
      const double x = p.x() / p.z(), y = p.y() / p.z();
      px = Eigen::Vector2d(camera.fx * x + camera.skew * y + camera.cx, camera.fy * y + camera.cy);
    } else if (!camera.Project(p, &px)) {
      return std::numeric_limits<double>::infinity();
    }
    cost += (px - o.uv[k]).squaredNorm();
  }
  return cost;
}

// Step 3: for every used observation the direction that best explains its beads for the given
// camera and fixed points: a search over the circle of directions in the plane through the
// camera centre, the fixed point and the ray of the farthest bead (every such direction puts
// that bead on its ray), compared with the current direction. Returns the number of
// observations for which no direction keeps every bead in front of the camera; `changed`
// (optional) counts the directions replaced by a better one. `inlier` (optional) masks beads.
// A direction is replaced only when the new one lowers its cost by more than
// `min_relative_improvement` of it (0: any improvement).
int SearchDirections(const Zhang1dInput& input, const Prepared& prep, const std::vector<bool>& use,
                     const Zhang1dOptions& options, Zhang1dState* state, int* changed = nullptr,
                     const std::vector<std::vector<bool>>* inlier = nullptr,
                     double min_relative_improvement = 0.0) {
  int failures = 0;
  if (changed != nullptr) *changed = 0;
  const int samples = options.direction_search_samples;
  std::vector<Eigen::Vector2d> circle(samples);
  for (int s = 0; s < samples; ++s) {
    circle[s] =
        Eigen::Vector2d(std::cos(2.0 * kPi * s / samples), std::sin(2.0 * kPi * s / samples));
  }
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!prep.usable[i] || !Used(use, i)) continue;
    const StringObservation& o = input.observations[i];
    const Eigen::Vector3d& a = state->fixed_points_in_cam[prep.hanging_index[i]];
    const std::vector<bool>* mask = inlier != nullptr ? &(*inlier)[i] : nullptr;
    int far = -1;
    for (int k : prep.moving[i]) {
      if (mask != nullptr && !(*mask)[k]) continue;
      if (far < 0 ||
          input.string.bead_distances_m[o.beads[k]] > input.string.bead_distances_m[o.beads[far]]) {
        far = k;
      }
    }
    if (far < 0) continue;  // Every moving bead is an outlier: nothing to fit.
    Eigen::Vector2d ray2;
    if (!state->intrinsics.Unproject(o.uv[far], &ray2)) {
      ++failures;
      continue;
    }
    const Eigen::Vector3d ray = ray2.homogeneous().normalized();
    Eigen::Vector3d normal = a.cross(ray);
    if (normal.norm() < 1e-12 * a.norm()) {
      normal = a.unitOrthogonal();
    }
    normal.normalize();
    const Eigen::Vector3d e1 = ray;
    const Eigen::Vector3d e2 = normal.cross(e1);

    Eigen::Vector3d& current = state->directions_in_cam[i];
    double best = current.squaredNorm() > 0.5
                      ? InstantCost(input, i, state->intrinsics, a, current.normalized(), mask)
                      : std::numeric_limits<double>::infinity();
    const double current_cost = best;
    Eigen::Vector3d best_n = current;
    auto consider = [&](double psi) {
      const Eigen::Vector3d n = std::cos(psi) * e1 + std::sin(psi) * e2;
      const double c = InstantCost(input, i, state->intrinsics, a, n, mask);
      // A clear improvement only, so that a converged direction is not replaced by a sample.
      if (c < (std::isfinite(best) ? best - 1e-9 * (1.0 + best) : best)) {
        best = c;
        best_n = n;
        return true;
      }
      return false;
    };
    int best_sample = -1;
    for (int s = 0; s < samples; ++s) {
      const Eigen::Vector3d n = circle[s].x() * e1 + circle[s].y() * e2;
      const double c = InstantCost(input, i, state->intrinsics, a, n, mask);
      if (c < (std::isfinite(best) ? best - 1e-9 * (1.0 + best) : best)) {
        best = c;
        best_n = n;
        best_sample = s;
      }
    }
    if (best_sample >= 0) {
      // Golden-section polish of the winning sample between its neighbours.
      auto at = [&](double psi) {
        return InstantCost(input, i, state->intrinsics, a, std::cos(psi) * e1 + std::sin(psi) * e2,
                           mask);
      };
      const double step = 2.0 * kPi / samples;
      double lo = best_sample * step - step, hi = best_sample * step + step;
      const double g = 0.5 * (std::sqrt(5.0) - 1.0);
      double m1 = hi - g * (hi - lo), m2 = lo + g * (hi - lo);
      double c1 = at(m1), c2 = at(m2);
      for (int it = 0; it < kGoldenIterations; ++it) {
        if (c1 < c2) {
          hi = m2;
          m2 = m1;
          c2 = c1;
          m1 = hi - g * (hi - lo);
          c1 = at(m1);
        } else {
          lo = m1;
          m1 = m2;
          c1 = c2;
          m2 = lo + g * (hi - lo);
          c2 = at(m2);
        }
      }
      consider(0.5 * (lo + hi));
    }
    if (!std::isfinite(best)) {
      ++failures;
      continue;
    }
    if (best_n == current) continue;
    if (std::isfinite(current_cost) &&
        !(best < current_cost - min_relative_improvement * current_cost)) {
      continue;
    }
    if (changed != nullptr) ++*changed;
    current = best_n.normalized();
  }
  return failures;
}

// Robust score of a solution over the used observations: sum of min(r^2, tau^2) per bead.
double RobustScore(const Zhang1dInput& input, const Prepared& prep, const std::vector<bool>& use,
                   const Zhang1dState& state, double tau2) {
  double score = 0.0;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!prep.usable[i] || !Used(use, i)) continue;
    const StringObservation& o = input.observations[i];
    const Eigen::Vector3d& a = state.fixed_points_in_cam[prep.hanging_index[i]];
    for (size_t k = 0; k < o.beads.size(); ++k) {
      const Eigen::Vector3d p =
          a + input.string.bead_distances_m[o.beads[k]] * state.directions_in_cam[i];
      Eigen::Vector2d px;
      double r2 = tau2;
      if (p.z() > 0.0 && state.intrinsics.Project(p, &px)) r2 = (px - o.uv[k]).squaredNorm();
      score += std::min(r2, tau2);
    }
  }
  return score;
}

// For each marked instant, the direction that puts the most of its inlier beads within
// `threshold_px` (then the smallest truncated cost): the current one, or one through a single
// bead (the two points of its ray at its distance from the fixed point).
void RehypothesizeDirections(const Zhang1dInput& input, const Prepared& prep,
                             const std::vector<bool>& instants, double threshold_px,
                             const std::vector<std::vector<bool>>& inlier, Zhang1dState* state) {
  const double t2 = threshold_px * threshold_px;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!instants[i]) continue;
    const StringObservation& o = input.observations[i];
    const Eigen::Vector3d& a = state->fixed_points_in_cam[prep.hanging_index[i]];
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

struct RefineOutcome {
  bool ok = false;
  Zhang1dState state;
  std::vector<std::vector<bool>> inlier;  // Per observation, per bead.
  int num_outliers = 0;
  int num_observations = 0;
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  double outlier_threshold_px = std::numeric_limits<double>::infinity();
  bool misfit = false;  // More beads beyond the threshold than outliers can explain.
  double misfit_fraction = 0.0;
  std::string message;
};

// Step 4: Levenberg-Marquardt over the free parameters, then outlier rounds.
RefineOutcome Refine(const Zhang1dInput& input, const Prepared& prep, const std::vector<bool>& use,
                     const Zhang1dState& start, const Zhang1dOptions& options) {
  RefineOutcome out;
  out.state = start;
  out.inlier.resize(input.observations.size());
  for (size_t i = 0; i < input.observations.size(); ++i) {
    out.inlier[i].assign(input.observations[i].beads.size(), true);
  }
  if (options.fix_skew) out.state.intrinsics.skew = 0.0;
  if (options.fix_aspect_ratio)
    out.state.intrinsics.fy = options.aspect_ratio * out.state.intrinsics.fx;
  for (int d = 0; d < kNumDistortionParams; ++d) {
    if (!options.estimate_distortion[d]) out.state.intrinsics.dist[d] = 0.0;
  }
  const bool with_distortion = AnyDistortion(options);

  const int num_intrinsic_free = static_cast<int>(IntrinsicsBasis(options).cols());
  const int num_distortion_free = static_cast<int>(DistortionBasis(options).cols());
  int num_used_instants = 0;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (prep.usable[i] && Used(use, i)) ++num_used_instants;
  }
  const int num_parameters = num_intrinsic_free + num_distortion_free +
                             3 * static_cast<int>(prep.hangings.size()) + 2 * num_used_instants;

  int round = 0;
  int direction_rounds = 0;
  // Without a robust loss of the user's, the first outliers found send the problem through one
  // screening solve with a Cauchy loss: a gross outlier pulls its instant's direction and the
  // camera so that its neighbours look wrong and it looks right (masking); the robust solution
  // separates them, and the following solves are plain least squares on the inliers.
  bool screening = false;
  bool screened = false;
  double screening_scale_px = 0.0;
  while (true) {
    std::array<double, kNumIntrinsicParams> intrinsics = out.state.intrinsics.IntrinsicParams();
    std::array<double, kNumDistortionParams> distortion = out.state.intrinsics.dist;
    std::vector<Eigen::Vector3d> fixed_points = out.state.fixed_points_in_cam;
    std::vector<Eigen::Vector3d> directions = out.state.directions_in_cam;

    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.enable_fast_removal = false;
    ceres::Problem problem(problem_options);
    std::unique_ptr<ceres::LossFunction> loss =
        MakeLossFunction(options.loss, options.loss_scale_px);
    if (screening) loss = std::make_unique<ceres::CauchyLoss>(screening_scale_px);
    ceres::SphereManifold<3> sphere;
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();

    // Without distortion and robust loss (a loss must act on each bead alone) every instant is
    // one block with a hand-written Jacobian; otherwise one autodiff block per bead.
    const bool per_instant_blocks = !with_distortion && loss == nullptr;
    int num_residual_blocks = 0;
    for (size_t i = 0; i < input.observations.size(); ++i) {
      if (!prep.usable[i] || !Used(use, i)) continue;
      const StringObservation& o = input.observations[i];
      double* fp = fixed_points[prep.hanging_index[i]].data();
      double* dir = directions[i].data();
      if (per_instant_blocks) {
        // One analytic block for every inlier bead of the instant.
        std::vector<Eigen::Vector2d> px;
        std::vector<double> dist;
        for (size_t k = 0; k < o.beads.size(); ++k) {
          if (!out.inlier[i][k]) continue;
          px.push_back(o.uv[k]);
          dist.push_back(input.string.bead_distances_m[o.beads[k]]);
        }
        if (!px.empty()) {
          problem.AddResidualBlock(new StringReprojectionCost(std::move(px), std::move(dist)),
                                   nullptr, intrinsics.data(), fp, dir);
          ++num_residual_blocks;
        }
      }
      for (size_t k = 0; k < o.beads.size() && !per_instant_blocks; ++k) {
        if (!out.inlier[i][k]) continue;
        ceres::CostFunction* cost = CreateBeadReprojectionCost(
            o.uv[k], input.string.bead_distances_m[o.beads[k]], with_distortion, false);
        if (with_distortion) {
          problem.AddResidualBlock(cost, loss.get(), intrinsics.data(), distortion.data(), fp, dir);
        } else {
          problem.AddResidualBlock(cost, loss.get(), intrinsics.data(), fp, dir);
        }
        ++num_residual_blocks;
      }
      if (problem.HasParameterBlock(dir)) {
        problem.SetManifold(dir, &sphere);
        ordering->AddElementToGroup(dir, 0);
      }
    }
    if (num_residual_blocks == 0) {
      out.message = "no observation to refine";
      return out;
    }
    LinearSubspaceManifold intrinsics_manifold(IntrinsicsBasis(options));
    if (options.fix_skew || options.fix_aspect_ratio) {
      problem.SetManifold(intrinsics.data(), &intrinsics_manifold);
    }
    ordering->AddElementToGroup(intrinsics.data(), 1);
    std::unique_ptr<ceres::SubsetManifold> distortion_manifold;
    if (with_distortion) {
      std::vector<int> constant;
      for (int d = 0; d < kNumDistortionParams; ++d) {
        if (!options.estimate_distortion[d]) constant.push_back(d);
      }
      if (!constant.empty()) {
        distortion_manifold =
            std::make_unique<ceres::SubsetManifold>(kNumDistortionParams, constant);
        problem.SetManifold(distortion.data(), distortion_manifold.get());
      }
      ordering->AddElementToGroup(distortion.data(), 1);
    }
    for (auto& fp : fixed_points) {
      if (problem.HasParameterBlock(fp.data())) ordering->AddElementToGroup(fp.data(), 1);
    }

    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::DENSE_SCHUR;
    solver_options.linear_solver_ordering = ordering;
    solver_options.max_num_iterations = options.max_iterations;
    solver_options.function_tolerance = options.function_tolerance;
    solver_options.gradient_tolerance = options.gradient_tolerance;
    solver_options.parameter_tolerance = options.parameter_tolerance;
    solver_options.num_threads = options.num_threads;
    solver_options.logging_type = ceres::SILENT;
    solver_options.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    PLUMB_LOG(kDebug, kLogCategory) << summary.FullReport();
    if (round == 0 && direction_rounds == 0) out.initial_cost = summary.initial_cost;
    out.iterations += static_cast<int>(summary.iterations.size()) - 1;
    if (!summary.IsSolutionUsable()) {
      out.message = "Ceres: " + summary.message;
      return out;
    }
    out.final_cost = summary.final_cost;
    out.state.intrinsics.SetIntrinsicParams(intrinsics.data());
    out.state.intrinsics.dist = distortion;
    out.state.fixed_points_in_cam = fixed_points;
    for (size_t i = 0; i < directions.size(); ++i) {
      out.state.directions_in_cam[i] = directions[i].normalized();
    }
    out.ok = true;

    // A direction may have converged to the mirror image of the right one (tilted towards
    // instead of away from the camera): search every direction again for the refined camera and
    // solve again when one finds a better minimum.
    int changed = 0;
    if (options.search_directions) {
      SearchDirections(input, prep, use, options, &out.state, &changed, &out.inlier,
                       kSignificantImprovement);
    }
    if (changed > 0 && direction_rounds < kMaxDirectionRounds) {
      ++direction_rounds;
      continue;
    }

    // Outliers: residual norm beyond the threshold, with the noise estimated robustly from the
    // residual components (the median absolute value, scaled to the dof-corrected sigma).
    if (!(options.outlier_threshold_sigmas > 0.0) || out.misfit ||
        (round >= options.max_outlier_rounds && !screening)) {
      break;
    }
    ++round;
    std::vector<double> components;
    std::vector<std::tuple<size_t, size_t, double>> norms;
    for (size_t i = 0; i < input.observations.size(); ++i) {
      if (!prep.usable[i] || !Used(use, i)) continue;
      const StringObservation& o = input.observations[i];
      const Eigen::Vector3d& a = out.state.fixed_points_in_cam[prep.hanging_index[i]];
      for (size_t k = 0; k < o.beads.size(); ++k) {
        if (!out.inlier[i][k]) continue;
        Eigen::Vector2d px;
        const Eigen::Vector3d p =
            a + input.string.bead_distances_m[o.beads[k]] * out.state.directions_in_cam[i];
        const bool ok = out.state.intrinsics.Project(p, &px);
        const Eigen::Vector2d r =
            ok ? Eigen::Vector2d(px - o.uv[k])
               : Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
        components.push_back(std::abs(r.x()));
        components.push_back(std::abs(r.y()));
        norms.emplace_back(i, k, r.norm());
      }
    }
    const size_t m = components.size();
    const double mad = UpperMedian(std::move(components));
    const double dof_ratio = m > static_cast<size_t>(num_parameters)
                                 ? std::sqrt(static_cast<double>(m) / (m - num_parameters))
                                 : 1.0;
    // The MAD of pooled components underestimates sigma (the residuals of different beads have
    // different variances: the fixed-point bead keeps all of its noise, the far beads give part
    // to their direction), so it only screens: sigma is the dof-corrected RMS of the beads
    // within twice the screening threshold.
    const double sigma_mad = kMadToSigma * mad * dof_ratio;
    const double screen = 2.0 * options.outlier_threshold_sigmas * sigma_mad;
    double sum2 = 0.0;
    int kept = 0;
    for (const auto& [i, k, r] : norms) {
      if (r <= screen) {
        sum2 += r * r;
        kept += 2;
      }
    }
    const double sigma =
        kept > num_parameters ? std::sqrt(sum2 / (kept - num_parameters)) : sigma_mad;
    const double threshold =
        std::max(kMinOutlierThresholdPx, options.outlier_threshold_sigmas * sigma);
    out.outlier_threshold_px = threshold;
    if (screening) {
      // The robust solution leaves an instant's direction where its outlier had pulled it
      // (Cauchy is not convex): re-hypothesize those directions from single beads.
      std::vector<bool> touched(input.observations.size(), false);
      for (const auto& [i, k, r] : norms) {
        if (r > threshold) touched[i] = true;
      }
      RehypothesizeDirections(input, prep, touched, threshold, out.inlier, &out.state);
      for (auto& [i, k, r] : norms) {
        if (!touched[i]) continue;
        Eigen::Vector2d px;
        const Eigen::Vector3d p = out.state.fixed_points_in_cam[prep.hanging_index[i]] +
                                  input.string.bead_distances_m[input.observations[i].beads[k]] *
                                      out.state.directions_in_cam[i];
        r = out.state.intrinsics.Project(p, &px) ? (px - input.observations[i].uv[k]).norm()
                                                 : std::numeric_limits<double>::infinity();
      }
    }
    int new_outliers = 0;
    for (const auto& [i, k, r] : norms) new_outliers += r > threshold ? 1 : 0;
    const bool was_screening = screening;
    screening = false;
    if (new_outliers == 0) {
      if (!was_screening) break;
      --round;  // The plain solve after the screening one.
      continue;
    }
    if (options.loss == RobustLoss::kNone && !screened && true) {
      screened = true;
      screening = true;
      screening_scale_px = kScreeningScaleSigmas * sigma;
      --round;  // The screening solve is not an outlier round.
      continue;
    }
    const int total = static_cast<int>(norms.size()) + out.num_outliers;
    if (out.num_outliers + new_outliers > options.max_outlier_fraction * total) {
      // So many large residuals are a misfit of the model, not outliers: put every bead back
      // and solve once more with all of them.
      out.misfit = true;
      out.misfit_fraction = static_cast<double>(out.num_outliers + new_outliers) / total;
      const bool any_removed = out.num_outliers > 0;
      for (auto& flags : out.inlier) flags.assign(flags.size(), true);
      out.num_outliers = 0;
      out.outlier_threshold_px = std::numeric_limits<double>::infinity();
      if (!any_removed && !was_screening) break;
      round = options.max_outlier_rounds;  // The next solve is the last.
      continue;
    }
    for (const auto& [i, k, r] : norms) {
      if (r > threshold) out.inlier[i][k] = false;
    }
    PLUMB_LOG(kInfo, kLogCategory)
        << "outlier round " << round << (was_screening ? " (after the robust screening solve)" : "")
        << ": threshold " << fmt::format("{:.3g}", threshold) << " px, " << new_outliers
        << " beads removed";
    out.num_outliers += new_outliers;
  }
  out.num_observations = 0;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!prep.usable[i] || !Used(use, i)) continue;
    for (bool b : out.inlier[i]) out.num_observations += b ? 1 : 0;
  }
  out.message = "converged";
  return out;
}

std::string Describe(const CameraIntrinsics& c) {
  return "fx " + fmt::format("{:.6g}", c.fx) + " fy " + fmt::format("{:.6g}", c.fy) + " cx " +
         fmt::format("{:.6g}", c.cx) + " cy " + fmt::format("{:.6g}", c.cy) + " skew " +
         fmt::format("{:.3g}", c.skew);
}

// A camera that any real lens is within a factor of a few of: square pixels, the principal
// point at the image centre (or the centroid of the beads), focal length the image diagonal.
struct NominalCamera {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double diagonal = 1.0;
  bool from_image_size = false;
};

NominalCamera MakeNominalCamera(const Zhang1dInput& input) {
  NominalCamera nominal;
  if (input.image_width > 0 && input.image_height > 0) {
    nominal.centre = Eigen::Vector2d(0.5 * (input.image_width - 1), 0.5 * (input.image_height - 1));
    nominal.diagonal = std::hypot(input.image_width, input.image_height);
    nominal.from_image_size = true;
    return nominal;
  }
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  int count = 0;
  for (const auto& o : input.observations) {
    for (const auto& uv : o.uv) {
      c += uv;
      ++count;
    }
  }
  c /= std::max(count, 1);
  double radius = 0.0;
  for (const auto& o : input.observations) {
    for (const auto& uv : o.uv) radius = std::max(radius, (uv - c).norm());
  }
  nominal.centre = c;
  nominal.diagonal = std::max(2.0 * radius, 1.0);
  return nominal;
}

// Singular values of the 3xN matrix whose scatter is given, divided by the largest.
Eigen::Vector3d SpreadOf(const Eigen::Matrix3d& scatter) {
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues().cwiseMax(0.0);
  if (!(ev[2] > 0.0)) return Eigen::Vector3d::Zero();
  return Eigen::Vector3d(1.0, std::sqrt(ev[1] / ev[2]), std::sqrt(ev[0] / ev[2]));
}

// Spread of the string directions that the images alone show: the projective map of each
// instant gives h = K n / z, and K^-1 of the nominal camera maps the h back to directions that
// are wrong by an affine map but keep its rank: a planar swing stays planar, one direction one.
Eigen::Vector3d NominalDirectionSpread(const Zhang1dInput& input, const Prepared& prep,
                                       const std::vector<bool>& use,
                                       const std::vector<Eigen::Vector2d>& fixed_point_images,
                                       const NominalCamera& nominal) {
  CameraIntrinsics k0;
  k0.fx = k0.fy = nominal.diagonal;
  k0.cx = nominal.centre.x();
  k0.cy = nominal.centre.y();
  const Eigen::Matrix3d k0_inv = k0.K().inverse();
  const double unit = input.string.bead_distances_m.back();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!prep.usable[i] || !Used(use, i)) continue;
    Eigen::Vector3d h;
    if (!FitDirectionImage(input, prep, i, Eigen::Matrix3d::Identity(),
                           fixed_point_images[prep.hanging_index[i]], unit, &h)) {
      continue;
    }
    const Eigen::Vector3d d = (k0_inv * h).normalized();
    if (d.allFinite()) scatter += d * d.transpose();
  }
  return SpreadOf(scatter);
}

// Intrinsics that no camera has: a sign that the optimizer followed a degenerate valley.
bool Plausible(const Zhang1dState& state, const Zhang1dOptions& options,
               const NominalCamera& nominal, std::string* why) {
  const CameraIntrinsics& c = state.intrinsics;
  if (!c.AllFinite() || !(c.fx > 0.0) || !(c.fy > 0.0)) {
    *why = "non-positive focal length";
    return false;
  }
  const double f = std::sqrt(c.fx * c.fy);
  if (f < kMinFocalOfDiagonal * nominal.diagonal || f > kMaxFocalOfDiagonal * nominal.diagonal) {
    *why = "focal length " + fmt::format("{:.4g}", f) + " px for an image diagonal of " +
           fmt::format("{:.4g}", nominal.diagonal) + " px";
    return false;
  }
  if (!options.fix_aspect_ratio &&
      (c.fy / c.fx > kMaxAspectRatio || c.fx / c.fy > kMaxAspectRatio)) {
    *why = "aspect ratio fy/fx = " + fmt::format("{:.4g}", c.fy / c.fx);
    return false;
  }
  if (std::abs(c.skew) > kMaxSkewOfFocal * std::min(c.fx, c.fy)) {
    *why = "skew " + fmt::format("{:.4g}", c.skew) + " px for fx " + fmt::format("{:.4g}", c.fx) +
           " px";
    return false;
  }
  if (nominal.from_image_size &&
      (Eigen::Vector2d(c.cx, c.cy) - nominal.centre).norm() > nominal.diagonal) {
    *why = "principal point (" + fmt::format("{:.4g}", c.cx) + ", " + fmt::format("{:.4g}", c.cy) +
           ") far outside the image";
    return false;
  }
  for (const Eigen::Vector3d& a : state.fixed_points_in_cam) {
    if (!(a.z() > 0.0)) {
      *why = "fixed point behind the camera";
      return false;
    }
  }
  return true;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

Status Zhang1dOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(fixed_point.Check().WithContext("fixed_point"));
  if (fix_aspect_ratio && !(aspect_ratio > 0.0 && std::isfinite(aspect_ratio))) {
    return InvalidArgument("aspect_ratio must be a positive number");
  }
  if (!(loss_scale_px > 0.0)) return InvalidArgument("loss_scale_px must be > 0");
  if (max_outlier_rounds < 0) return InvalidArgument("max_outlier_rounds must be >= 0");
  if (!(max_outlier_fraction >= 0.0 && max_outlier_fraction <= 1.0)) {
    return InvalidArgument("max_outlier_fraction must be in [0, 1]");
  }
  if (max_iterations < 1) return InvalidArgument("max_iterations must be >= 1");
  if (!(function_tolerance >= 0.0 && gradient_tolerance >= 0.0 && parameter_tolerance >= 0.0)) {
    return InvalidArgument("tolerances must be >= 0");
  }
  if (num_threads < 1) return InvalidArgument("num_threads must be >= 1");
  PLUMB_RETURN_IF_ERROR(DistortionSelectionOptions{distortion_test_level}.Check());
  if (num_fallback_starts < 0) return InvalidArgument("num_fallback_starts must be >= 0");
  if (!(restart_noise_ratio >= 1.0)) return InvalidArgument("restart_noise_ratio must be >= 1");
  if (direction_search_samples < 8) return InvalidArgument("direction_search_samples must be >= 8");
  if (!(min_reciprocal_condition >= 0.0 && min_reciprocal_condition < 1.0)) {
    return InvalidArgument("min_reciprocal_condition must be in [0, 1)");
  }
  if (!(max_relative_focal_stddev > 0.0)) {
    return InvalidArgument("max_relative_focal_stddev must be > 0");
  }
  return Status::Ok();
}

StatusOr<Zhang1dInput> Zhang1dInput::FromDataset(const Dataset& dataset, CameraIndex camera) {
  if (camera.value() < 0 || camera.value() >= dataset.rig.NumCameras()) {
    return OutOfRange("camera index " + std::to_string(camera.value()) + " is not in the rig");
  }
  Zhang1dInput input;
  input.string = dataset.rig.string;
  input.image_width = dataset.rig.cameras[camera.value()].width;
  input.image_height = dataset.rig.cameras[camera.value()].height;
  std::map<int64_t, StringObservation> by_instant;
  for (const BeadPoint& p : dataset.points) {
    if (p.camera != camera) continue;
    StringObservation& o = by_instant[p.instant.value()];
    if (o.beads.empty()) {
      o.instant = p.instant;
      o.hanging = p.hanging;
    } else if (o.hanging != p.hanging) {
      return InvalidArgument("instant " + std::to_string(p.instant.value()) +
                             " appears with two hangings");
    }
    o.beads.push_back(p.bead);
    o.uv.push_back(p.uv);
  }
  for (auto& [instant, o] : by_instant) input.observations.push_back(std::move(o));
  PLUMB_RETURN_IF_ERROR(input.Check());
  return input;
}

Status Zhang1dInput::Check() const {
  PLUMB_RETURN_IF_ERROR(string.Check().WithContext("string"));
  std::set<int64_t> instants;
  for (size_t i = 0; i < observations.size(); ++i) {
    const StringObservation& o = observations[i];
    const std::string where = "instant " + std::to_string(o.instant.value());
    if (!instants.insert(o.instant.value()).second) {
      return InvalidArgument(where + " appears twice");
    }
    if (o.beads.size() != o.uv.size()) {
      return InvalidArgument(where + ": " + std::to_string(o.beads.size()) + " bead indices but " +
                             std::to_string(o.uv.size()) + " pixel positions");
    }
    std::set<int> seen;
    for (size_t k = 0; k < o.beads.size(); ++k) {
      if (o.beads[k] < 0 || o.beads[k] >= string.NumBeads()) {
        return OutOfRange(where + ": bead index " + std::to_string(o.beads[k]) + " is outside 0.." +
                          std::to_string(string.NumBeads() - 1));
      }
      if (!seen.insert(o.beads[k]).second) {
        return InvalidArgument(where + ": bead " + std::to_string(o.beads[k]) + " observed twice");
      }
      if (!o.uv[k].allFinite()) {
        return InvalidArgument(where + ": bead " + std::to_string(o.beads[k]) +
                               " has non-finite pixel coordinates");
      }
    }
  }
  if (image_width < 0 || image_height < 0) return InvalidArgument("negative image size");
  return Status::Ok();
}

Eigen::Matrix3d AbsoluteConic(const CameraIntrinsics& c) {
  // B = A^-T A^-1 with A^-1 = [1/a, -g/(a b), (g v0 - b u0)/(a b); 0, 1/b, -v0/b; 0, 0, 1].
  const double a = c.fx, b = c.fy, g = c.skew, u0 = c.cx, v0 = c.cy;
  const double e = g * v0 - b * u0;
  Eigen::Matrix3d B;
  B(0, 0) = 1.0 / (a * a);
  B(0, 1) = -g / (a * a * b);
  B(1, 1) = g * g / (a * a * b * b) + 1.0 / (b * b);
  B(0, 2) = e / (a * a * b);
  B(1, 2) = -g * e / (a * a * b * b) - v0 / (b * b);
  B(2, 2) = e * e / (a * a * b * b) + v0 * v0 / (b * b) + 1.0;
  B(1, 0) = B(0, 1);
  B(2, 0) = B(0, 2);
  B(2, 1) = B(1, 2);
  return B;
}

StatusOr<CameraIntrinsics> IntrinsicsFromConicVector(const Eigen::Matrix<double, 6, 1>& x,
                                                     double* z_fixed_point) {
  // x = z^2 [B11 B12 B22 B13 B23 B33]. With D = x1 x3 - x2^2 = z^4 / (a^2 b^2):
  //   v0 = (x2 x4 - x1 x5) / D
  //   z^2 = x6 - (x4^2 + v0 (x2 x4 - x1 x5)) / x1
  //   a = sqrt(z^2 / x1),  b = sqrt(z^2 x1 / D)
  //   g = -x2 a^2 b / z^2,  u0 = g v0 / b - x4 a^2 / z^2
  // (Zhang (2004), §2.5.4, prints z instead of z^2 in a, b, g, u0 and g v0 / a for g v0 / b).
  const double x1 = x[0], x2 = x[1], x3 = x[2], x4 = x[3], x5 = x[4], x6 = x[5];
  if (!x.allFinite()) return FailedPrecondition("the closed form gave a non-finite conic");
  if (!(x1 > 0.0)) {
    return FailedPrecondition("the closed form is not real: B11 = 1/fx^2 came out " +
                              fmt::format("{:.4g}", x1) + " (<= 0)");
  }
  const double det2 = x1 * x3 - x2 * x2;
  if (!(det2 > 0.0)) {
    return FailedPrecondition(
        "the closed form is not real: B11 B22 - B12^2 = 1/(fx fy)^2 came out <= 0");
  }
  const double v0 = (x2 * x4 - x1 * x5) / det2;
  const double z2 = x6 - (x4 * x4 + v0 * (x2 * x4 - x1 * x5)) / x1;
  if (!(z2 > 0.0)) {
    return FailedPrecondition(
        "the closed form is not real: the squared depth of the fixed point came out <= 0");
  }
  const double alpha = std::sqrt(z2 / x1);
  const double beta = std::sqrt(z2 * x1 / det2);
  const double gamma = -x2 * alpha * alpha * beta / z2;
  const double u0 = gamma * v0 / beta - x4 * alpha * alpha / z2;
  CameraIntrinsics c;
  c.fx = alpha;
  c.fy = beta;
  c.skew = gamma;
  c.cx = u0;
  c.cy = v0;
  if (!c.AllFinite()) return FailedPrecondition("the closed form gave non-finite intrinsics");
  if (z_fixed_point != nullptr) *z_fixed_point = std::sqrt(z2);
  return c;
}

StatusOr<ClosedFormResult> ClosedFormZhang1d(const Zhang1dInput& input,
                                             const std::vector<HangingId>& hangings,
                                             const std::vector<Eigen::Vector2d>& fixed_point_images,
                                             const std::vector<bool>& use,
                                             const Zhang1dOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(input.Check());
  const Prepared prep = Prepare(input);
  if (hangings != prep.hangings || fixed_point_images.size() != hangings.size()) {
    return InvalidArgument("one fixed-point image per hanging of the observations is needed");
  }
  if (!use.empty() && use.size() != input.observations.size()) {
    return InvalidArgument("`use` must have one entry per observation");
  }
  const size_t num_h = hangings.size();

  // Normalization of the image points and the distances.
  std::vector<Eigen::Vector2d> points;
  std::vector<size_t> rows_of;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!prep.usable[i] || !Used(use, i)) continue;
    rows_of.push_back(i);
    for (int k : prep.moving[i]) points.push_back(input.observations[i].uv[k]);
  }
  for (const auto& a : fixed_point_images) points.push_back(a);
  if (static_cast<int>(rows_of.size()) < kMinInstants) {
    return FailedPrecondition("the closed form needs at least " + std::to_string(kMinInstants) +
                              " instants with two or more moving beads, got " +
                              std::to_string(rows_of.size()));
  }
  const Eigen::Matrix3d t =
      options.normalize ? NormalizingSimilarity2d(points) : Eigen::Matrix3d::Identity();
  const double unit = options.normalize ? input.string.bead_distances_m.back() : 1.0;
  std::vector<Eigen::Vector2d> a_frame(num_h);
  for (size_t h = 0; h < num_h; ++h)
    a_frame[h] = (t * fixed_point_images[h].homogeneous()).hnormalized();

  // Rows of (2.44), one per instant; hangings after the first add an unknown t_h = z_0^2/z_h^2.
  const int num_unknowns = 6 + static_cast<int>(num_h) - 1;
  Eigen::MatrixXd m(rows_of.size(), num_unknowns);
  Eigen::VectorXd rhs(rows_of.size());
  std::vector<Eigen::Vector3d> h_of(input.observations.size(), Eigen::Vector3d::Zero());
  std::vector<bool> have_h(input.observations.size(), false);
  Eigen::MatrixXd v_only(rows_of.size(), 6);
  int row = 0;
  for (size_t i : rows_of) {
    const int hi = prep.hanging_index[i];
    Eigen::Vector3d h;
    if (!FitDirectionImage(input, prep, i, t, a_frame[hi], unit, &h)) continue;
    h_of[i] = h;
    have_h[i] = true;
    m.row(row).setZero();
    m.row(row).head<6>() = ConicRow(h).transpose();
    v_only.row(row) = ConicRow(h).transpose();
    if (hi == 0) {
      rhs[row] = 1.0;
    } else {
      m(row, 6 + hi - 1) = -1.0;
      rhs[row] = 0.0;
    }
    ++row;
  }
  if (row < kMinInstants) {
    return FailedPrecondition("only " + std::to_string(row) +
                              " instants give a projective map of the string");
  }
  m.conservativeResize(row, Eigen::NoChange);
  rhs.conservativeResize(row);
  v_only.conservativeResize(row, Eigen::NoChange);

  ClosedFormResult result;
  {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(v_only.transpose() * v_only);
    const Eigen::Matrix<double, 6, 1> ev = eig.eigenvalues().cwiseMax(0.0);
    const double top = std::sqrt(ev[5]);
    for (int j = 0; j < 6; ++j) {
      result.v_singular_values[j] = top > 0.0 ? std::sqrt(ev[5 - j]) / top : 0.0;
    }
  }
  const Eigen::VectorXd y = m.colPivHouseholderQr().solve(rhs);
  const Eigen::Matrix<double, 6, 1> x = y.head<6>();
  double z0 = 0.0;
  PLUMB_ASSIGN_OR_RETURN(CameraIntrinsics kn, IntrinsicsFromConicVector(x, &z0));
  // K = T^-1 K_n: the normalized camera back in pixels.
  const Eigen::Matrix3d k = t.inverse() * kn.K();
  CameraIntrinsics camera = CameraIntrinsics::FromK(k / k(2, 2));
  if (!camera.AllFinite() || !(camera.fx > 0.0) || !(camera.fy > 0.0)) {
    return FailedPrecondition("the closed form gave a camera with non-positive focal lengths");
  }
  std::vector<double> z(num_h, z0 * unit);
  for (size_t h = 1; h < num_h; ++h) {
    const double th = y[6 + h - 1];
    if (!(th > 0.0)) {
      return FailedPrecondition("the closed form is not real: the depth ratio of hanging " +
                                std::to_string(hangings[h].value()) + " came out <= 0");
    }
    z[h] = z0 * unit / std::sqrt(th);
  }
  result.state.intrinsics = camera;
  const Eigen::Matrix3d k_inv = camera.K().inverse();
  for (size_t h = 0; h < num_h; ++h) {
    result.state.fixed_points_in_cam.push_back(z[h] *
                                               (k_inv * fixed_point_images[h].homogeneous()));
  }
  const Eigen::Matrix3d kn_inv = kn.K().inverse();
  result.state.directions_in_cam.assign(input.observations.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (have_h[i]) result.state.directions_in_cam[i] = (kn_inv * h_of[i]).normalized();
  }
  result.message = "closed form from " + std::to_string(row) + " instants: " + Describe(camera);
  return result;
}

StatusOr<Zhang1dCovariance> ComputeZhang1dCovariance(const Zhang1dInput& input,
                                                     const std::vector<HangingId>& hangings,
                                                     const Zhang1dState& state, double sigma_px,
                                                     const Zhang1dOptions& options,
                                                     const std::vector<bool>& use,
                                                     const std::vector<std::vector<bool>>& inlier) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  const Prepared prep = Prepare(input);
  if (hangings != prep.hangings || state.fixed_points_in_cam.size() != hangings.size() ||
      state.directions_in_cam.size() != input.observations.size()) {
    return InvalidArgument("the state does not match the observations");
  }
  const Eigen::MatrixXd bi = IntrinsicsBasis(options);
  const Eigen::MatrixXd bd = DistortionBasis(options);
  const bool with_distortion = AnyDistortion(options);
  const int ni = static_cast<int>(bi.cols());
  const int nd = static_cast<int>(bd.cols());
  const int nh = static_cast<int>(hangings.size());
  const int g = ni + nd + 3 * nh;

  std::array<double, kNumIntrinsicParams> intrinsics = state.intrinsics.IntrinsicParams();
  std::array<double, kNumDistortionParams> distortion = state.intrinsics.dist;
  ceres::SphereManifold<3> sphere;

  // Per instant only the camera block (intrinsics, distortion) and the instant's fixed point
  // have Jacobians: accumulate them in a local block of at most 13 columns, eliminate the
  // direction, and add the result to the reduced matrix.
  const int nc = ni + nd;
  const int nl = nc + 3;
  using Local = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 13, 13>;
  using LocalRows = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, 13>;
  using LocalW = Eigen::Matrix<double, Eigen::Dynamic, 2, 0, 13, 2>;
  Eigen::MatrixXd s = Eigen::MatrixXd::Zero(g, g);
  Zhang1dCovariance out;
  int instants = 0;
  Local u(nl, nl);
  LocalW w(nl, 2);
  LocalRows jl(2, nl);
  std::vector<Eigen::Vector2d> px;
  std::vector<double> dist;
  std::vector<double> jac_i, jac_fp, jac_dir, res;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!prep.usable[i] || !Used(use, i)) continue;
    const StringObservation& o = input.observations[i];
    const int hi = prep.hanging_index[i];
    const Eigen::Vector3d& fp = state.fixed_points_in_cam[hi];
    const Eigen::Vector3d dir = state.directions_in_cam[i].normalized();
    Eigen::Matrix<double, 3, 2, Eigen::RowMajor> pj;
    sphere.PlusJacobian(dir.data(), pj.data());
    u.setZero();
    w.setZero();
    Eigen::Matrix2d v = Eigen::Matrix2d::Zero();
    // Jacobian rows of the instant's inlier beads.
    auto add_rows = [&](const Eigen::Matrix<double, 2, 5, Eigen::RowMajor>& j_intr,
                        const Eigen::Matrix<double, 2, 5, Eigen::RowMajor>* j_dist,
                        const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>& j_fp,
                        const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>& j_dir) {
      jl.leftCols(ni) = j_intr * bi;
      if (nd > 0) jl.middleCols(ni, nd) = *j_dist * bd;
      jl.rightCols(3) = j_fp;
      const Eigen::Matrix2d jd = j_dir * pj;
      u.noalias() += jl.transpose() * jl;
      w.noalias() += jl.transpose() * jd;
      v.noalias() += jd.transpose() * jd;
      out.num_residuals += 2;
    };
    int beads = 0;
    if (!with_distortion) {
      px.clear();
      dist.clear();
      for (size_t k = 0; k < o.beads.size(); ++k) {
        if (!inlier.empty() && !inlier[i][k]) continue;
        px.push_back(o.uv[k]);
        dist.push_back(input.string.bead_distances_m[o.beads[k]]);
      }
      beads = static_cast<int>(px.size());
      if (beads == 0) continue;
      const StringReprojectionCost cost(px, dist);
      res.resize(2 * beads);
      jac_i.resize(2 * beads * 5);
      jac_fp.resize(2 * beads * 3);
      jac_dir.resize(2 * beads * 3);
      const double* blocks[] = {intrinsics.data(), fp.data(), dir.data()};
      double* jac[] = {jac_i.data(), jac_fp.data(), jac_dir.data()};
      if (!cost.Evaluate(blocks, res.data(), jac)) {
        return FailedPrecondition("instant " + std::to_string(o.instant.value()) +
                                  ": a bead is not in front of the camera");
      }
      for (int b = 0; b < beads; ++b) {
        add_rows(Eigen::Map<const Eigen::Matrix<double, 2, 5, Eigen::RowMajor>>(&jac_i[10 * b]),
                 nullptr,
                 Eigen::Map<const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>(&jac_fp[6 * b]),
                 Eigen::Map<const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>(&jac_dir[6 * b]));
      }
    } else {
      for (size_t k = 0; k < o.beads.size(); ++k) {
        if (!inlier.empty() && !inlier[i][k]) continue;
        std::unique_ptr<ceres::CostFunction> cost(CreateBeadReprojectionCost(
            o.uv[k], input.string.bead_distances_m[o.beads[k]], true, false));
        Eigen::Matrix<double, 2, 5, Eigen::RowMajor> j_intr, j_dist;
        Eigen::Matrix<double, 2, 3, Eigen::RowMajor> j_fp, j_dir;
        double residuals[2];
        const double* blocks[] = {intrinsics.data(), distortion.data(), fp.data(), dir.data()};
        double* jac[] = {j_intr.data(), j_dist.data(), j_fp.data(), j_dir.data()};
        if (!cost->Evaluate(blocks, residuals, jac)) {
          return FailedPrecondition("instant " + std::to_string(o.instant.value()) +
                                    ": a bead is not in front of the camera");
        }
        add_rows(j_intr, &j_dist, j_fp, j_dir);
        ++beads;
      }
      if (beads == 0) continue;
    }
    ++instants;
    // Scatter the local block [camera | fixed point hi] into the reduced matrix.
    Local reduced = u;
    const Eigen::LDLT<Eigen::Matrix2d> v_ldlt(v);
    // A direction the beads do not fix carries no information on the rest.
    if (v_ldlt.info() == Eigen::Success && v.determinant() > 1e-12 * v.squaredNorm()) {
      reduced.noalias() -= w * v_ldlt.solve(w.transpose());
    }
    const int fp_col = nc + 3 * hi;
    s.topLeftCorner(nc, nc) += reduced.topLeftCorner(nc, nc);
    s.block(0, fp_col, nc, 3) += reduced.topRightCorner(nc, 3);
    s.block(fp_col, 0, 3, nc) += reduced.bottomLeftCorner(3, nc);
    s.block(fp_col, fp_col, 3, 3) += reduced.bottomRightCorner(3, 3);
  }
  out.num_parameters = g + 2 * instants;
  const InformationInverse inverse =
      InvertInformation(s, sigma_px * sigma_px, /*min_reciprocal_condition=*/0.0);
  out.reciprocal_condition = inverse.reciprocal_condition;
  if (inverse.outcome == InformationInverse::Outcome::kNoInformation) {
    return FailedPrecondition(
        "a parameter has no information at all (a hanging or the camera "
        "is unobserved)");
  }
  if (inverse.outcome == InformationInverse::Outcome::kSingular) {
    return FailedPrecondition("the reduced information matrix is singular (reciprocal condition " +
                              fmt::format("{:.4g}", out.reciprocal_condition) + ")");
  }
  const Eigen::MatrixXd& cov = inverse.covariance;

  Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(10, ni + nd);
  basis.topLeftCorner(5, ni) = bi;
  if (nd > 0) basis.bottomRightCorner(5, nd) = bd;
  out.camera = IntrinsicsCovariance::FromMatrix(basis * cov.topLeftCorner(ni + nd, ni + nd) *
                                                basis.transpose());
  for (int h = 0; h < nh; ++h) {
    out.fixed_point_covariance.push_back(cov.block<3, 3>(ni + nd + 3 * h, ni + nd + 3 * h));
  }
  return out;
}

double Zhang1dCost(const Zhang1dInput& input, const std::vector<HangingId>& hangings,
                   const Zhang1dState& state, const std::vector<bool>& use) {
  const Prepared prep = Prepare(input);
  if (hangings != prep.hangings) return kNaN;
  double cost = 0.0;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!prep.usable[i] || !Used(use, i)) continue;
    cost +=
        InstantCost(input, i, state.intrinsics, state.fixed_points_in_cam[prep.hanging_index[i]],
                    state.directions_in_cam[i]);
  }
  return 0.5 * cost;
}

namespace {

// CalibrateZhang1d for the distortion model of the options as it is (no selection); the input
// and the options are valid.
StatusOr<Zhang1dResult> CalibrateFixedModel(const Zhang1dInput& input,
                                            const Zhang1dOptions& options) {
  const Prepared prep = Prepare(input);
  const size_t n = input.observations.size();

  Zhang1dResult result;
  result.hangings = prep.hangings;
  result.used = prep.usable;
  result.estimated_distortion = options.estimate_distortion;
  result.distortion_model = DistortionModelName(options.estimate_distortion);
  result.distortion_selection = "fixed by the options";
  auto fail = [&](const std::string& message) -> StatusOr<Zhang1dResult> {
    result.summary.success = false;
    result.summary.message = message;
    PLUMB_LOG(kInfo, kLogCategory) << message;
    return result;
  };

  int usable = 0;
  for (bool b : prep.usable) usable += b ? 1 : 0;
  if (usable < kMinInstants) {
    return fail("too few instants: " + std::to_string(usable) +
                " show two or more moving beads, at least " + std::to_string(kMinInstants) +
                " are needed (" + std::to_string(n) + " instants in total)");
  }

  // Step 1: lines and fixed-point images, per hanging.
  const bool visible = input.string.FixedPointVisible();
  std::vector<ImageLine> lines(n);
  std::vector<bool> have_line(n, false);
  double collinear_rss = 0.0;
  int collinear_dof = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!prep.usable[i]) continue;
    std::vector<Eigen::Vector2d> pts;
    for (int k : prep.moving[i]) pts.push_back(input.observations[i].uv[k]);
    have_line[i] = FitImageLine(pts, &lines[i]);
    if (!have_line[i]) {
      result.used[i] = false;
      continue;
    }
    collinear_rss += lines[i].residual_px2;
    collinear_dof += lines[i].num_points - 2;
  }
  std::vector<bool> closed_form_use = result.used;
  for (size_t h = 0; h < prep.hangings.size(); ++h) {
    std::vector<ImageLine> hl;
    std::vector<Eigen::Vector2d> hp;
    std::vector<size_t> line_owner;
    for (size_t i = 0; i < n; ++i) {
      if (!result.used[i] || prep.hanging_index[i] != static_cast<int>(h)) continue;
      hl.push_back(lines[i]);
      line_owner.push_back(i);
      if (visible && prep.fixed_bead[i] >= 0)
        hp.push_back(input.observations[i].uv[prep.fixed_bead[i]]);
    }
    StatusOr<FixedPointResult> fp = visible && !hp.empty()
                                        ? EstimateVisibleFixedPoint(hl, hp, options.fixed_point)
                                        : EstimateHiddenFixedPoint(hl, options.fixed_point);
    if (!fp.ok()) {
      return fail("hanging " + std::to_string(prep.hangings[h].value()) +
                  ": fixed-point image: " + fp.status().message());
    }
    result.fixed_point_images.push_back(fp->image_point);
    collinear_rss += fp->sigma_px * fp->sigma_px * fp->degrees_of_freedom;
    collinear_dof += fp->degrees_of_freedom;
    // Lines that miss the fixed point stay out of the closed form; the refinement judges their
    // beads one by one.
    for (size_t j = 0; j < line_owner.size(); ++j) {
      if (!fp->line_inlier[j]) closed_form_use[line_owner[j]] = false;
    }
    if (fp->num_outliers > 0) {
      PLUMB_LOG(kInfo, kLogCategory)
          << "hanging " << prep.hangings[h].value() << ": " << fp->num_outliers
          << " image lines miss the fixed point; they are left out of the closed form";
    }
  }
  result.collinearity_sigma_px =
      collinear_dof > 0 ? std::sqrt(collinear_rss / collinear_dof) : kNaN;
  // The same robustly: the median over instants of the line-fit variance of all their beads,
  // scaled by the median of chi^2_nu / nu, so that a few wrong beads do not raise it.
  // How far below sigma the robust estimate may plausibly fall (its ratio to sigma at
  // kMisfitSigmas standard errors of the sample median); NaN when not computed.
  double robust_sigma_low_ratio = kNaN;
  {
    std::vector<double> variances;
    std::vector<int> dofs;
    for (size_t i = 0; i < n; ++i) {
      if (!result.used[i] || input.observations[i].uv.size() < 3) continue;
      ImageLine all;
      if (!FitImageLine(input.observations[i].uv, &all)) continue;
      const int nu = all.num_points - 2;
      variances.push_back(all.residual_px2 / nu);
      dofs.push_back(nu);
    }
    if (variances.size() >= static_cast<size_t>(kMinInstants)) {
      const double nu = Median(std::vector<double>(dofs.begin(), dofs.end()));
      const double chi2_median = ChiSquareQuantile(nu, 0.5);
      result.robust_collinearity_sigma_px = std::sqrt(Median(variances) * nu / chi2_median);
      // The sample median of N values sits at a sample quantile with standard error
      // 0.5 / sqrt(N); chi^2_nu is skewed (nu = 1, 2 for 3, 4 beads), so the low side is taken
      // through the quantile function rather than a linearization.
      const double q_low =
          0.5 - kMisfitSigmas * 0.5 / std::sqrt(static_cast<double>(variances.size()));
      robust_sigma_low_ratio =
          q_low > 0.0 ? std::sqrt(ChiSquareQuantile(nu, q_low) / chi2_median) : 0.0;
    } else {
      result.robust_collinearity_sigma_px = kNaN;
    }
  }
  int used_count = 0;
  int closed_form_count = 0;
  for (size_t i = 0; i < n; ++i) {
    used_count += result.used[i] ? 1 : 0;
    closed_form_count += closed_form_use[i] ? 1 : 0;
  }
  if (closed_form_count < kMinInstants) {
    return fail("too few instants: " + std::to_string(closed_form_count) +
                " consistent with the fixed point, at least " + std::to_string(kMinInstants) +
                " are needed");
  }

  // Step 2: closed form.
  Zhang1dState closed_state;
  StatusOr<ClosedFormResult> closed =
      ClosedFormZhang1d(input, prep.hangings, result.fixed_point_images, closed_form_use, options);
  if (closed.ok()) {
    result.closed_form_ok = true;
    result.closed_form = closed->state.intrinsics;
    result.v_singular_values = closed->v_singular_values;
    closed_state = closed->state;
  } else {
    result.warnings.push_back("closed form: " + closed.status().message());
    PLUMB_LOG(kInfo, kLogCategory) << "closed form failed: " << closed.status().message();
  }

  if (!options.refine) {
    if (!closed.ok()) return fail("closed form: " + closed.status().message());
    result.state = closed_state;
    SearchDirections(input, prep, result.used, options, &result.state);
    result.summary.success = true;
    result.summary.message = closed->message;
    result.num_instants = used_count;
    return result;
  }

  // Steps 3-5: refine from the closed form, and from the fallback starts when needed.
  const NominalCamera nominal = MakeNominalCamera(input);
  const Eigen::Vector3d motion_spread =
      NominalDirectionSpread(input, prep, result.used, result.fixed_point_images, nominal);
  auto motion_reason = [&]() -> std::string {
    if (motion_spread[1] < kMinSpread) {
      return "the string directions are too similar (spread about " +
             fmt::format("{:.3g}", std::asin(std::min(1.0, motion_spread[1])) * 180.0 / kPi) +
             " deg): swing it in all directions";
    }
    if (motion_spread[2] < kMinSpread) {
      return "the string swings (nearly) in one plane (out-of-plane spread about " +
             fmt::format("{:.3g}", std::asin(std::min(1.0, motion_spread[2])) * 180.0 / kPi) +
             " deg): swing it in a circle or an ellipse, not to and fro";
    }
    return "the motion or the bead identities do not determine the camera";
  };
  const int num_global =
      static_cast<int>(IntrinsicsBasis(options).cols() + DistortionBasis(options).cols()) +
      3 * static_cast<int>(prep.hangings.size());
  auto ml_sigma = [&](const RefineOutcome& r) {
    const int m = 2 * r.num_observations;
    const int p = num_global + 2 * used_count;
    return m > p ? std::sqrt(2.0 * r.final_cost / (m - p)) : kNaN;
  };

  RefineOutcome best;
  std::string best_implausible;  // Why the best implausible solution was rejected.
  double best_score = std::numeric_limits<double>::infinity();
  bool best_plausible = false;
  int starts = 0;
  const double common_tau_px =
      options.outlier_threshold_sigmas > 0.0 && result.robust_collinearity_sigma_px > 0.0
          ? std::max(kMinOutlierThresholdPx,
                     options.outlier_threshold_sigmas * result.robust_collinearity_sigma_px)
          : kNaN;
  std::string last_failure = "no start kept every bead in front of the camera";
  // `search`: the start's directions need the direction search (fallback starts have none).
  auto try_start = [&](Zhang1dState start, bool search) {
    if (search && SearchDirections(input, prep, result.used, options, &start) > 0) return;
    RefineOutcome r = Refine(input, prep, result.used, start, options);
    ++starts;
    if (!r.ok) {
      last_failure = r.message;
      return;
    }
    std::string why;
    const bool plausible = Plausible(r.state, options, nominal, &why);
    // Starts are compared at one truncation, from the model-free collinearity noise when there
    // is one: a start's own threshold follows its own noise estimate, which a bad minimum
    // inflates.
    const double tau = std::isfinite(common_tau_px) ? common_tau_px : r.outlier_threshold_px;
    const double tau2 = std::isfinite(tau) ? tau * tau : std::numeric_limits<double>::infinity();
    const double score = RobustScore(input, prep, result.used, r.state, tau2);
    // A plausible solution beats any implausible one; among equals the lower score wins.
    if ((plausible && !best_plausible) || (plausible == best_plausible && score < best_score)) {
      best_score = score;
      best_plausible = plausible;
      best_implausible = why;
      best = std::move(r);
    }
  };
  if (closed.ok() && options.closed_form_start) {
    try_start(closed_state, options.search_directions);
  }
  const bool suspicious =
      !best.ok || !best_plausible || !std::isfinite(result.collinearity_sigma_px) ||
      (ml_sigma(best) > options.restart_noise_ratio * result.collinearity_sigma_px &&
       ml_sigma(best) > 1e-6);
  if (suspicious && options.num_fallback_starts > 0) {
    // Square pixels, no skew, the principal point at the nominal centre, a range of focal
    // lengths; the fixed point at the median depth that the conic constraint gives each instant.
    const double unit = input.string.bead_distances_m.back();
    for (int k = 0; k < options.num_fallback_starts; ++k) {
      const double t = options.num_fallback_starts > 1
                           ? static_cast<double>(k) / (options.num_fallback_starts - 1)
                           : 0.5;
      const double f =
          nominal.diagonal * kFallbackFocalMin * std::pow(kFallbackFocalMax / kFallbackFocalMin, t);
      Zhang1dState start;
      start.intrinsics.fx = f;
      start.intrinsics.fy = options.fix_aspect_ratio ? options.aspect_ratio * f : f;
      start.intrinsics.cx = nominal.centre.x();
      start.intrinsics.cy = nominal.centre.y();
      const Eigen::Matrix3d b = AbsoluteConic(start.intrinsics);
      const Eigen::Matrix3d k_inv = start.intrinsics.K().inverse();
      bool ok = true;
      for (size_t h = 0; h < prep.hangings.size() && ok; ++h) {
        std::vector<double> depths;
        for (size_t i = 0; i < n; ++i) {
          if (!result.used[i] || prep.hanging_index[i] != static_cast<int>(h)) continue;
          Eigen::Vector3d hv;
          if (!FitDirectionImage(input, prep, i, Eigen::Matrix3d::Identity(),
                                 result.fixed_point_images[h], unit, &hv)) {
            continue;
          }
          const double q = hv.dot(b * hv);
          if (q > 0.0) depths.push_back(unit / std::sqrt(q));
        }
        if (depths.empty()) {
          ok = false;
          break;
        }
        const double z = UpperMedian(std::move(depths));
        start.fixed_points_in_cam.push_back(z *
                                            (k_inv * result.fixed_point_images[h].homogeneous()));
      }
      if (!ok) continue;
      start.directions_in_cam.assign(n, Eigen::Vector3d::Zero());
      try_start(start, true);
    }
  }
  result.summary.num_starts = starts;
  if (!best.ok) {
    return fail(closed.ok()
                    ? "the refinement did not converge from any start (" + last_failure + ")"
                    : "closed form: " + closed.status().message() +
                          ", and no fallback start converged (" + last_failure + ")");
  }
  result.state = best.state;
  result.inlier = best.inlier;
  if (!best_plausible) {
    return fail("degenerate motion: the best solution is implausible (" + best_implausible + "); " +
                motion_reason());
  }

  result.num_outliers = best.num_outliers;
  result.num_observations = best.num_observations;
  result.num_instants = used_count;
  result.summary.iterations = best.iterations;
  result.summary.initial_cost = best.initial_cost;
  result.summary.final_cost = best.final_cost;
  result.rms_px = best.num_observations > 0
                      ? std::sqrt(2.0 * best.final_cost / (2.0 * best.num_observations))
                      : kNaN;
  result.sigma_px = ml_sigma(best);

  // Spread of the estimated directions (reported; the verdict's wording uses the estimate-free
  // spread of the nominal camera).
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    if (!result.used[i]) continue;
    const Eigen::Vector3d& d = result.state.directions_in_cam[i];
    scatter += d * d.transpose();
  }
  result.direction_spread = SpreadOf(scatter);

  // Step 6: covariance and verdict.
  const double sigma = std::isfinite(result.sigma_px) ? result.sigma_px : 0.0;
  StatusOr<Zhang1dCovariance> cov = ComputeZhang1dCovariance(
      input, prep.hangings, result.state, sigma, options, result.used, best.inlier);
  if (!cov.ok()) {
    return fail("degenerate motion: " + cov.status().message() + "; " + motion_reason());
  }
  result.reciprocal_condition = cov->reciprocal_condition;
  if (cov->reciprocal_condition < options.min_reciprocal_condition) {
    return fail("degenerate motion: the reciprocal condition " +
                fmt::format("{:.4g}", cov->reciprocal_condition) +
                " of the information matrix is below " +
                fmt::format("{:.4g}", options.min_reciprocal_condition) + "; " + motion_reason());
  }
  if (options.compute_covariance) {
    result.covariance = *cov;
  }
  const double rel_f = cov->camera.RelativeFocalStddev(result.state.intrinsics);
  if (rel_f > options.max_relative_focal_stddev) {
    return fail("poorly constrained: the focal length is known only to " +
                fmt::format("{:.3g}", 100.0 * rel_f) + " % (limit " +
                fmt::format("{:.3g}", 100.0 * options.max_relative_focal_stddev) + " %); " +
                motion_reason());
  }
  if (rel_f > kWarnRelativeFocalStddev) {
    result.warnings.push_back("weakly constrained: the focal length is known to " +
                              fmt::format("{:.3g}", 100.0 * rel_f) + " %; " + motion_reason());
  }
  // The ML noise and the collinearity noise estimate the same sigma when the model fits: a
  // ratio beyond kMisfitSigmas standard errors of both (and kMinMisfitRatio) is a misfit.
  const double ml_sigma_rel_se =
      1.0 / std::sqrt(2.0 * std::max(1, 2 * result.num_observations - num_global - 2 * used_count));
  const double misfit_ratio = robust_sigma_low_ratio > 0.0
                                  ? std::max(kMinMisfitRatio, 1.0 / robust_sigma_low_ratio +
                                                                  kMisfitSigmas * ml_sigma_rel_se)
                                  : std::numeric_limits<double>::infinity();
  if (std::isfinite(result.robust_collinearity_sigma_px) && std::isfinite(misfit_ratio) &&
      result.sigma_px > misfit_ratio * result.robust_collinearity_sigma_px &&
      result.sigma_px > kMinOutlierThresholdPx) {
    result.warnings.push_back(
        "the reprojection noise (" + fmt::format("{:.3g}", result.sigma_px) + " px) is " +
        fmt::format("{:.3g}", result.sigma_px / result.robust_collinearity_sigma_px) +
        " times what the collinearity of the beads shows (" +
        fmt::format("{:.3g}", result.robust_collinearity_sigma_px) +
        " px): wrong bead identities or outliers (use a robust loss) or an unmodelled lens "
        "distortion");
  }
  if (best.misfit) {
    result.warnings.push_back(
        fmt::format("{:.3g}", 100.0 * best.misfit_fraction) + " % of the beads lie beyond " +
        fmt::format("{:.3g}", options.outlier_threshold_sigmas) +
        " sigmas: the camera model does not fit (lens distortion not estimated?) or the bead "
        "identities are wrong; no bead was rejected");
  }
  if (result.num_outliers > 0) {
    result.warnings.push_back(std::to_string(result.num_outliers) +
                              " beads rejected as outliers (residual above " +
                              fmt::format("{:.3g}", best.outlier_threshold_px) + " px)");
  }
  PLUMB_LOG(kInfo, kLogCategory) << "distortion " << result.distortion_model << ": ML noise "
                                 << fmt::format("{:.4g}", result.sigma_px)
                                 << " px, collinearity noise "
                                 << fmt::format("{:.4g}", result.collinearity_sigma_px)
                                 << " px (robust "
                                 << fmt::format("{:.4g}", result.robust_collinearity_sigma_px)
                                 << " px, misfit beyond x" << fmt::format("{:.3g}", misfit_ratio)
                                 << ")";
  for (const std::string& w : result.warnings) PLUMB_LOG(kWarning, kLogCategory) << w;
  result.summary.success = true;
  result.summary.message = "calibrated from " + std::to_string(used_count) + " instants, " +
                           std::to_string(result.num_observations) + " beads, rms " +
                           fmt::format("{:.3g}", result.rms_px) + " px, " + std::to_string(starts) +
                           (starts == 1 ? " start: " : " starts: ") +
                           Describe(result.state.intrinsics);
  return result;
}

// Sum of squared reprojection errors of `state` over the beads marked in `inlier`.
double MaskedSquaredError(const Zhang1dInput& input, const Prepared& prep,
                          const std::vector<bool>& used, const Zhang1dState& state,
                          const std::vector<std::vector<bool>>& inlier) {
  double sum = 0.0;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!prep.usable[i] || !used[i]) continue;
    sum += InstantCost(input, i, state.intrinsics, state.fixed_points_in_cam[prep.hanging_index[i]],
                       state.directions_in_cam[i], &inlier[i]);
  }
  return sum;
}

}  // namespace

StatusOr<Zhang1dResult> CalibrateZhang1d(const Zhang1dInput& input, const Zhang1dOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(input.Check());
  // Without the refinement there is no likelihood to compare.
  if (!options.select_distortion || !options.refine) return CalibrateFixedModel(input, options);

  // Each model of the ladder calibrated alone; the smaller ones compared with the reference
  // on the beads the reference kept.
  std::vector<Zhang1dResult> fits;
  Status error;
  const auto fit = [&](const DistortionSet& set) {
    DistortionFit out;
    if (!error.ok()) return out;
    Zhang1dOptions o = options;
    o.estimate_distortion = set;
    StatusOr<Zhang1dResult> r = CalibrateFixedModel(input, o);
    if (!r.ok()) {
      error = r.status();
      return out;
    }
    out.success = r->summary.success;
    out.sigma_px = r->sigma_px;
    out.sum_squared = 2.0 * r->summary.final_cost;
    out.message = r->summary.message;
    fits.push_back(std::move(*r));
    return out;
  };
  const Prepared prep = Prepare(input);
  const auto sum_squared_on_reference = [&](int j, int reference) {
    const Zhang1dResult& ref = fits[reference];
    return MaskedSquaredError(input, prep, ref.used, fits[j].state, ref.inlier);
  };
  DistortionSelection sel = SelectDistortion(
      options.estimate_distortion, DistortionSelectionOptions{options.distortion_test_level}, fit,
      sum_squared_on_reference);
  PLUMB_RETURN_IF_ERROR(error);
  // Nothing calibrated: the simplest model's failure says why.
  Zhang1dResult result = std::move(fits[sel.chosen >= 0 ? sel.chosen : 0]);
  result.distortion_selection = sel.verdict;
  result.distortion_candidates = std::move(sel.candidates);
  if (sel.chosen >= 0) {
    PLUMB_LOG(kInfo, kLogCategory) << "distortion model: " << result.distortion_selection;
  }
  return result;
}

}  // namespace plumb
