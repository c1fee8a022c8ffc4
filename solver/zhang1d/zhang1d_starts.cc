// SPDX-License-Identifier: Apache-2.0
// The starts of the 1D refinement and their ranking (see zhang1d_starts.h).
#include "solver/zhang1d/zhang1d_starts.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "solver/math/statistics.h"
#include "solver/zhang1d/zhang1d_closed_form.h"
#include "solver/zhang1d/zhang1d_directions.h"

namespace plumb {
namespace {

// Plausible cameras: focal length within these multiples of the image diagonal, aspect ratio
// and skew within these bounds.
constexpr double kMinFocalOfDiagonal = 0.05;
constexpr double kMaxFocalOfDiagonal = 100.0;
constexpr double kMaxAspectRatio = 4.0;
constexpr double kMaxSkewOfFocal = 0.1;
// Fallback starts: focal lengths from kFallbackFocalMin to kFallbackFocalMax image diagonals.
constexpr double kFallbackFocalMin = 0.3;
constexpr double kFallbackFocalMax = 5.0;

bool Plausible(const Zhang1dState& state, const Zhang1dParameterization& param,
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
  if (!param.fix_aspect_ratio && (c.fy / c.fx > kMaxAspectRatio || c.fx / c.fy > kMaxAspectRatio)) {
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

double RobustScore(const Zhang1dInput& input, const Zhang1dProblem& problem,
                   const std::vector<bool>& use, const Zhang1dState& state, double tau2) {
  double score = 0.0;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!problem.Takes(use, i)) continue;
    const StringObservation& o = input.observations[i];
    const Eigen::Vector3d& a = state.fixed_points_in_cam[problem.hanging_index[i]];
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

// Fallback start k of n: square pixels, no skew, the principal point at the nominal centre, a
// focal length from a geometric range; the fixed point at the median depth that the conic
// constraint gives each instant. False when a hanging has no instant to place it.
bool MakeFallbackStart(const Zhang1dInput& input, const Zhang1dProblem& problem,
                       const StartsInput& starts, const Zhang1dParameterization& param, int k,
                       int n, Zhang1dState* start) {
  const double unit = input.string.bead_distances_m.back();
  const double t = n > 1 ? static_cast<double>(k) / (n - 1) : 0.5;
  const double f = starts.nominal.diagonal * kFallbackFocalMin *
                   std::pow(kFallbackFocalMax / kFallbackFocalMin, t);
  start->intrinsics.fx = f;
  start->intrinsics.fy = param.fix_aspect_ratio ? param.aspect_ratio * f : f;
  start->intrinsics.cx = starts.nominal.centre.x();
  start->intrinsics.cy = starts.nominal.centre.y();
  const Eigen::Matrix3d b = AbsoluteConic(start->intrinsics);
  const Eigen::Matrix3d k_inv = start->intrinsics.K().inverse();
  for (size_t h = 0; h < problem.hangings.size(); ++h) {
    std::vector<double> depths;
    for (size_t i = 0; i < input.observations.size(); ++i) {
      if (!starts.used[i] || problem.hanging_index[i] != static_cast<int>(h)) continue;
      Eigen::Vector3d hv;
      if (!FitDirectionImage(input, problem, i, Eigen::Matrix3d::Identity(),
                             starts.fixed_point_images[h], unit, &hv)) {
        continue;
      }
      const double q = hv.dot(b * hv);
      if (q > 0.0) depths.push_back(unit / std::sqrt(q));
    }
    if (depths.empty()) return false;
    const double z = UpperMedian(std::move(depths));
    start->fixed_points_in_cam.push_back(z * (k_inv * starts.fixed_point_images[h].homogeneous()));
  }
  start->directions_in_cam.assign(input.observations.size(), Eigen::Vector3d::Zero());
  return true;
}

// Refines starts and keeps the best: a plausible solution beats any implausible one; among
// equals the lower robust score wins.
class StartRanking {
 public:
  StartRanking(const Zhang1dInput& input, const Zhang1dProblem& problem, const StartsInput& starts,
               const StartsOptions& options)
      : input_(input), problem_(problem), starts_(starts), options_(options) {
    // Starts are compared at one truncation, from the model-free collinearity noise when there
    // is one: a start's own threshold follows its own noise estimate, which a bad minimum
    // inflates.
    const double sigmas = options.refinement.outlier_threshold_sigmas;
    if (sigmas > 0.0 && starts.robust_collinearity_sigma_px > 0.0) {
      common_tau_px_ =
          std::max(kZhang1dMinOutlierThresholdPx, sigmas * starts.robust_collinearity_sigma_px);
    }
    out_.summary.last_failure = "no start kept every bead in front of the camera";
  }

  // `search`: the start's directions need the direction search (fallback starts have none).
  void Try(Zhang1dState start, bool search) {
    if (search && SearchDirections(input_, problem_, starts_.used,
                                   options_.refinement.direction_search, &start)
                          .num_failed > 0) {
      return;
    }
    RefinementResult r = Refine(input_, problem_, starts_.used, start, options_.refinement);
    ++out_.summary.num_starts;
    if (!r.summary.success) {
      out_.summary.last_failure = r.summary.message;
      return;
    }
    std::string why;
    const bool plausible =
        Plausible(r.state, options_.refinement.parameterization, starts_.nominal, &why);
    const double tau = std::isfinite(common_tau_px_) ? common_tau_px_ : r.outlier_threshold_px;
    const double tau2 = std::isfinite(tau) ? tau * tau : std::numeric_limits<double>::infinity();
    const double score = RobustScore(input_, problem_, starts_.used, r.state, tau2);
    if ((plausible && !out_.plausible) || (plausible == out_.plausible && score < best_score_)) {
      best_score_ = score;
      out_.plausible = plausible;
      out_.implausible_reason = why;
      out_.best = std::move(r);
    }
  }

  const StartsResult& result() const { return out_; }
  StartsResult Take() { return std::move(out_); }

 private:
  const Zhang1dInput& input_;
  const Zhang1dProblem& problem_;
  const StartsInput& starts_;
  const StartsOptions& options_;
  double common_tau_px_ = std::numeric_limits<double>::quiet_NaN();
  double best_score_ = std::numeric_limits<double>::infinity();
  StartsResult out_;
};

}  // namespace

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

Eigen::Vector3d DirectionSpread(const Eigen::Matrix3d& scatter) {
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues().cwiseMax(0.0);
  if (!(ev[2] > 0.0)) return Eigen::Vector3d::Zero();
  return Eigen::Vector3d(1.0, std::sqrt(ev[1] / ev[2]), std::sqrt(ev[0] / ev[2]));
}

Eigen::Vector3d NominalDirectionSpread(const Zhang1dInput& input, const Zhang1dProblem& problem,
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
    if (!problem.Takes(use, i)) continue;
    Eigen::Vector3d h;
    if (!FitDirectionImage(input, problem, i, Eigen::Matrix3d::Identity(),
                           fixed_point_images[problem.hanging_index[i]], unit, &h)) {
      continue;
    }
    const Eigen::Vector3d d = (k0_inv * h).normalized();
    if (d.allFinite()) scatter += d * d.transpose();
  }
  return DirectionSpread(scatter);
}

double FitSigma(const RefinementResult& fit, int num_parameters) {
  const int m = 2 * fit.num_observations;
  return m > num_parameters ? std::sqrt(2.0 * fit.summary.final_cost / (m - num_parameters))
                            : std::numeric_limits<double>::quiet_NaN();
}

Status StartsOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(refinement.Check());
  if (num_fallback_starts < 0) return InvalidArgument("num_fallback_starts must be >= 0");
  if (!(restart_noise_ratio >= 1.0)) return InvalidArgument("restart_noise_ratio must be >= 1");
  return Status::Ok();
}

StartsResult RefineFromStarts(const Zhang1dInput& input, const Zhang1dProblem& problem,
                              const StartsInput& starts, const StartsOptions& options) {
  StartRanking ranking(input, problem, starts, options);
  if (starts.closed_form != nullptr && options.closed_form_start) {
    ranking.Try(*starts.closed_form, options.search_directions);
  }
  int used_count = 0;
  for (bool b : starts.used) used_count += b ? 1 : 0;
  const int num_parameters = options.refinement.parameterization.NumFreeCameraParameters() +
                             3 * static_cast<int>(problem.hangings.size()) + 2 * used_count;
  const StartsResult& best = ranking.result();
  const double sigma = FitSigma(best.best, num_parameters);
  const bool suspicious =
      !best.best.summary.success || !best.plausible ||
      !std::isfinite(starts.collinearity_sigma_px) ||
      (sigma > options.restart_noise_ratio * starts.collinearity_sigma_px && sigma > 1e-6);
  if (suspicious) {
    for (int k = 0; k < options.num_fallback_starts; ++k) {
      Zhang1dState start;
      if (!MakeFallbackStart(input, problem, starts, options.refinement.parameterization, k,
                             options.num_fallback_starts, &start)) {
        continue;
      }
      ranking.Try(start, true);
    }
  }
  return ranking.Take();
}

}  // namespace plumb
