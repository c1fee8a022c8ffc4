// SPDX-License-Identifier: Apache-2.0
// The single-camera 1D calibration (Zhang (2004), §2.5): the stages of zhang1d.h in order, the
// degeneracy verdict, and the distortion-model selection over whole calibrations.
#include "solver/zhang1d/zhang1d.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "solver/logging.h"
#include "solver/math/constants.h"
#include "solver/zhang1d/zhang1d_directions.h"
#include "solver/zhang1d/zhang1d_image_lines.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "solver.zhang1d";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Direction spread (relative singular value) below which the motion is called planar / one
// direction in the verdict's wording.
constexpr double kMinSpread = 0.05;
// Refined noise above the robust collinearity noise by kZhang1dMisfitSigmas standard errors of
// their ratio, and at least by this ratio, carries a warning.
constexpr double kMinMisfitRatio = 1.25;
// Relative focal standard deviation above which a success carries a warning.
constexpr double kWarnRelativeFocalStddev = 0.02;

// Why the motion does not determine the camera, from the direction spread the images show.
std::string MotionReason(const Eigen::Vector3d& spread) {
  if (spread[1] < kMinSpread) {
    return "the string directions are too similar (spread about " +
           fmt::format("{:.3g}", std::asin(std::min(1.0, spread[1])) * 180.0 / kPi) +
           " deg): swing it in all directions";
  }
  if (spread[2] < kMinSpread) {
    return "the string swings (nearly) in one plane (out-of-plane spread about " +
           fmt::format("{:.3g}", std::asin(std::min(1.0, spread[2])) * 180.0 / kPi) +
           " deg): swing it in a circle or an ellipse, not to and fro";
  }
  return "the motion or the bead identities do not determine the camera";
}

// The result of a camera that cannot be calibrated, with the reason.
Zhang1dResult Fail(const std::string& message, Zhang1dResult* result) {
  result->summary.success = false;
  result->summary.message = message;
  PLUMB_LOG(kInfo, kLogCategory) << message;
  return std::move(*result);
}

// What the verdict reads besides the result.
struct VerdictContext {
  const Zhang1dInput& input;
  const Zhang1dProblem& problem;
  const Zhang1dOptions& options;
  const RefinementResult& best;
  double robust_sigma_low_ratio = kNaN;
  Eigen::Vector3d motion_spread = Eigen::Vector3d::Zero();
  int num_global = 0;  // Free camera parameters and fixed-point coordinates.
};

// Step 6: the covariance and the degeneracy verdict. An empty string when the camera is
// determined, else why not.
std::string CheckDetermined(const VerdictContext& ctx, Zhang1dResult* result) {
  const Zhang1dOptions& options = ctx.options;
  const double sigma = std::isfinite(result->sigma_px) ? result->sigma_px : 0.0;
  StatusOr<Zhang1dCovariance> cov =
      ComputeReducedCovariance(ctx.input, ctx.problem, result->state,
                               {options.Parameterization(), sigma}, result->used, ctx.best.inlier);
  if (!cov.ok()) {
    return "degenerate motion: " + cov.status().message() + "; " + MotionReason(ctx.motion_spread);
  }
  result->reciprocal_condition = cov->reciprocal_condition;
  if (cov->reciprocal_condition < options.min_reciprocal_condition) {
    return "degenerate motion: the reciprocal condition " +
           fmt::format("{:.4g}", cov->reciprocal_condition) +
           " of the information matrix is below " +
           fmt::format("{:.4g}", options.min_reciprocal_condition) + "; " +
           MotionReason(ctx.motion_spread);
  }
  if (options.compute_covariance) result->covariance = *cov;
  const double rel_f = cov->camera.RelativeFocalStddev(result->state.intrinsics);
  if (rel_f > options.max_relative_focal_stddev) {
    return "poorly constrained: the focal length is known only to " +
           fmt::format("{:.3g}", 100.0 * rel_f) + " % (limit " +
           fmt::format("{:.3g}", 100.0 * options.max_relative_focal_stddev) + " %); " +
           MotionReason(ctx.motion_spread);
  }
  if (rel_f > kWarnRelativeFocalStddev) {
    result->warnings.push_back("weakly constrained: the focal length is known to " +
                               fmt::format("{:.3g}", 100.0 * rel_f) + " %; " +
                               MotionReason(ctx.motion_spread));
  }
  return "";
}

// The warnings of a calibrated camera about its fit: noise beyond what the collinearity shows,
// a misfit of the model, rejected outliers. Returns the misfit ratio (for the log).
double AddFitWarnings(const VerdictContext& ctx, Zhang1dResult* result) {
  // The ML noise and the collinearity noise estimate the same sigma when the model fits: a
  // ratio beyond kZhang1dMisfitSigmas standard errors of both (and kMinMisfitRatio) is a misfit.
  const double ml_sigma_rel_se =
      1.0 / std::sqrt(2.0 * std::max(1, 2 * result->num_observations - ctx.num_global -
                                            2 * result->num_instants));
  const double misfit_ratio =
      ctx.robust_sigma_low_ratio > 0.0
          ? std::max(kMinMisfitRatio,
                     1.0 / ctx.robust_sigma_low_ratio + kZhang1dMisfitSigmas * ml_sigma_rel_se)
          : std::numeric_limits<double>::infinity();
  const double robust = result->robust_collinearity_sigma_px;
  if (std::isfinite(robust) && std::isfinite(misfit_ratio) &&
      result->sigma_px > misfit_ratio * robust &&
      result->sigma_px > kZhang1dMinOutlierThresholdPx) {
    result->warnings.push_back(
        "the reprojection noise (" + fmt::format("{:.3g}", result->sigma_px) + " px) is " +
        fmt::format("{:.3g}", result->sigma_px / robust) +
        " times what the collinearity of the beads shows (" + fmt::format("{:.3g}", robust) +
        " px): wrong bead identities or outliers (use a robust loss) or an unmodelled lens "
        "distortion");
  }
  if (ctx.best.misfit) {
    result->warnings.push_back(
        fmt::format("{:.3g}", 100.0 * ctx.best.misfit_fraction) + " % of the beads lie beyond " +
        fmt::format("{:.3g}", ctx.options.outlier_threshold_sigmas) +
        " sigmas: the camera model does not fit (lens distortion not estimated?) or the bead "
        "identities are wrong; no bead was rejected");
  }
  if (result->num_outliers > 0) {
    result->warnings.push_back(std::to_string(result->num_outliers) +
                               " beads rejected as outliers (residual above " +
                               fmt::format("{:.3g}", ctx.best.outlier_threshold_px) + " px)");
  }
  return misfit_ratio;
}

// The accepted refinement in the result (counts, costs, noise, direction spread).
void TakeRefinement(const RefinementResult& best, int num_global, Zhang1dResult* result) {
  result->num_outliers = best.num_outliers;
  result->num_observations = best.num_observations;
  result->summary.iterations = best.summary.iterations;
  result->summary.initial_cost = best.summary.initial_cost;
  result->summary.final_cost = best.summary.final_cost;
  // Per point, sqrt(mean(dx^2 + dy^2)), as every rms_px in plumb (final_cost is half the sum).
  result->rms_px = best.num_observations > 0
                       ? std::sqrt(2.0 * best.summary.final_cost / best.num_observations)
                       : kNaN;
  result->sigma_px = FitSigma(best, num_global + 2 * result->num_instants);
  // Spread of the estimated directions (reported; the verdict's wording uses the estimate-free
  // spread of the nominal camera).
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < result->used.size(); ++i) {
    if (!result->used[i]) continue;
    const Eigen::Vector3d& d = result->state.directions_in_cam[i];
    scatter += d * d.transpose();
  }
  result->direction_spread = DirectionSpread(scatter);
}

// Step 2 into the result; the closed form's state, or null when it is not real.
std::unique_ptr<Zhang1dState> ClosedFormStage(const Zhang1dInput& input,
                                              const Zhang1dProblem& problem,
                                              const ImageLinesResult& lines,
                                              const Zhang1dOptions& options, Zhang1dResult* result,
                                              std::string* message) {
  StatusOr<ClosedFormResult> closed = SolveClosedForm(input, problem, lines.fixed_point_images,
                                                      lines.closed_form_use, options.ClosedForm());
  if (!closed.ok()) {
    *message = "closed form: " + closed.status().message();
    result->warnings.push_back(*message);
    PLUMB_LOG(kInfo, kLogCategory) << "closed form failed: " << closed.status().message();
    return nullptr;
  }
  result->closed_form_ok = true;
  result->closed_form = closed->state.intrinsics;
  result->v_singular_values = closed->v_singular_values;
  *message = closed->message;
  return std::make_unique<Zhang1dState>(std::move(closed->state));
}

// The result before any stage: what the options and the observations say.
Zhang1dResult NewResult(const Zhang1dProblem& problem, const Zhang1dOptions& options) {
  Zhang1dResult result;
  result.hangings = problem.hangings;
  result.used = problem.usable;
  result.estimated_distortion = options.estimate_distortion;
  result.distortion_model = DistortionModelName(options.estimate_distortion);
  result.distortion_selection = "fixed by the options";
  return result;
}

// CalibrateZhang1d for the distortion model of the options as it is (no selection); the input
// and the options are valid.
StatusOr<Zhang1dResult> CalibrateFixedModel(const Zhang1dInput& input,
                                            const Zhang1dOptions& options) {
  const Zhang1dProblem problem = Zhang1dProblem::FromInput(input);
  Zhang1dResult result = NewResult(problem, options);

  // Step 1.
  const ImageLinesResult lines = FitImageLines(input, problem, options.fixed_point);
  result.used = lines.used;
  result.fixed_point_images = lines.fixed_point_images;
  result.collinearity_sigma_px = lines.collinearity_sigma_px;
  result.robust_collinearity_sigma_px = lines.robust_collinearity_sigma_px;
  if (!lines.summary.success) return Fail(lines.summary.message, &result);

  // Step 2.
  std::string closed_form_message;
  const std::unique_ptr<Zhang1dState> closed_form =
      ClosedFormStage(input, problem, lines, options, &result, &closed_form_message);
  if (!options.refine) {
    if (closed_form == nullptr) return Fail(closed_form_message, &result);
    result.state = *closed_form;
    SearchDirections(input, problem, result.used, options.Refinement().direction_search,
                     &result.state);
    result.summary.success = true;
    result.summary.message = closed_form_message;
    result.num_instants = lines.num_used;
    return result;
  }

  // Steps 3-5.
  const NominalCamera nominal = MakeNominalCamera(input);
  const StartsInput starts_input{result.used,
                                 result.fixed_point_images,
                                 result.collinearity_sigma_px,
                                 result.robust_collinearity_sigma_px,
                                 closed_form.get(),
                                 nominal};
  const Eigen::Vector3d motion_spread =
      NominalDirectionSpread(input, problem, result.used, result.fixed_point_images, nominal);
  const StartsResult starts = RefineFromStarts(input, problem, starts_input, options.Starts());
  result.summary.num_starts = starts.summary.num_starts;
  if (!starts.best.summary.success) {
    return Fail(
        closed_form != nullptr
            ? "the refinement did not converge from any start (" + starts.summary.last_failure + ")"
            : closed_form_message + ", and no fallback start converged (" +
                  starts.summary.last_failure + ")",
        &result);
  }
  result.state = starts.best.state;
  result.inlier = starts.best.inlier;
  if (!starts.plausible) {
    return Fail("degenerate motion: the best solution is implausible (" +
                    starts.implausible_reason + "); " + MotionReason(motion_spread),
                &result);
  }
  result.num_instants = lines.num_used;
  VerdictContext ctx{input,        problem, options, starts.best, lines.robust_sigma_low_ratio,
                     motion_spread};
  ctx.num_global = options.Parameterization().NumFreeCameraParameters() +
                   3 * static_cast<int>(problem.hangings.size());
  TakeRefinement(starts.best, ctx.num_global, &result);

  // Step 6.
  const std::string undetermined = CheckDetermined(ctx, &result);
  if (!undetermined.empty()) return Fail(undetermined, &result);
  const double misfit_ratio = AddFitWarnings(ctx, &result);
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
  const int starts_count = result.summary.num_starts;
  result.summary.message =
      "calibrated from " + std::to_string(result.num_instants) + " instants, " +
      std::to_string(result.num_observations) + " beads, rms " +
      fmt::format("{:.3g}", result.rms_px) + " px, " + std::to_string(starts_count) +
      (starts_count == 1 ? " start: " : " starts: ") + DescribeIntrinsics(result.state.intrinsics);
  return result;
}

// Sum of squared reprojection errors of `state` over the beads marked in `inlier`.
double MaskedSquaredError(const Zhang1dInput& input, const Zhang1dProblem& problem,
                          const std::vector<bool>& used, const Zhang1dState& state,
                          const std::vector<std::vector<bool>>& inlier) {
  double sum = 0.0;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!problem.usable[i] || !used[i]) continue;
    sum +=
        InstantCost(input, i, state.intrinsics, state.fixed_points_in_cam[problem.hanging_index[i]],
                    state.directions_in_cam[i], &inlier[i]);
  }
  return sum;
}

}  // namespace

Status Zhang1dOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(fixed_point.Check().WithContext("fixed_point"));
  PLUMB_RETURN_IF_ERROR(ClosedForm().Check());
  PLUMB_RETURN_IF_ERROR(Starts().Check());  // The refinement's too.
  PLUMB_RETURN_IF_ERROR(DistortionSelectionOptions{distortion_test_level}.Check());
  if (!(min_reciprocal_condition >= 0.0 && min_reciprocal_condition < 1.0)) {
    return InvalidArgument("min_reciprocal_condition must be in [0, 1)");
  }
  if (!(max_relative_focal_stddev > 0.0)) {
    return InvalidArgument("max_relative_focal_stddev must be > 0");
  }
  return Status::Ok();
}

Zhang1dParameterization Zhang1dOptions::Parameterization() const {
  Zhang1dParameterization p;
  p.fix_skew = fix_skew;
  p.fix_aspect_ratio = fix_aspect_ratio;
  p.aspect_ratio = aspect_ratio;
  p.estimate_distortion = estimate_distortion;
  return p;
}

ClosedFormOptions Zhang1dOptions::ClosedForm() const {
  ClosedFormOptions o;
  o.normalize = normalize;
  return o;
}

RefinementOptions Zhang1dOptions::Refinement() const {
  RefinementOptions o;
  static_cast<RefinementSolverOptions&>(o) = *this;
  o.parameterization = Parameterization();
  o.search_directions = search_directions;
  o.direction_search.samples = direction_search_samples;
  return o;
}

StartsOptions Zhang1dOptions::Starts() const {
  StartsOptions o;
  o.refinement = Refinement();
  o.closed_form_start = closed_form_start;
  o.search_directions = search_directions;
  o.num_fallback_starts = num_fallback_starts;
  o.restart_noise_ratio = restart_noise_ratio;
  return o;
}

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
  const Zhang1dProblem problem = Zhang1dProblem::FromInput(input);
  const auto sum_squared_on_reference = [&](int j, int reference) {
    const Zhang1dResult& ref = fits[reference];
    return MaskedSquaredError(input, problem, ref.used, fits[j].state, ref.inlier);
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

StatusOr<ClosedFormResult> ClosedFormZhang1d(const Zhang1dInput& input,
                                             const std::vector<HangingId>& hangings,
                                             const std::vector<Eigen::Vector2d>& fixed_point_images,
                                             const std::vector<bool>& use,
                                             const Zhang1dOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(input.Check());
  const Zhang1dProblem problem = Zhang1dProblem::FromInput(input);
  if (hangings != problem.hangings || fixed_point_images.size() != hangings.size()) {
    return InvalidArgument("one fixed-point image per hanging of the observations is needed");
  }
  return SolveClosedForm(input, problem, fixed_point_images, use, options.ClosedForm());
}

StatusOr<Zhang1dCovariance> ComputeZhang1dCovariance(const Zhang1dInput& input,
                                                     const std::vector<HangingId>& hangings,
                                                     const Zhang1dState& state, double sigma_px,
                                                     const Zhang1dOptions& options,
                                                     const std::vector<bool>& use,
                                                     const std::vector<std::vector<bool>>& inlier) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  const Zhang1dProblem problem = Zhang1dProblem::FromInput(input);
  if (hangings != problem.hangings) {
    return InvalidArgument("the state does not match the observations");
  }
  return ComputeReducedCovariance(input, problem, state, {options.Parameterization(), sigma_px},
                                  use, inlier);
}

}  // namespace plumb
