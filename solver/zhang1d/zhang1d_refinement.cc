// SPDX-License-Identifier: Apache-2.0
// The maximum-likelihood refinement of the 1D calibration and its loop of
// solve, direction re-search and outlier screening (see zhang1d_refinement.h).
#include "solver/zhang1d/zhang1d_refinement.h"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/sphere_manifold.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "solver/logging.h"
#include "solver/math/constants.h"
#include "solver/math/statistics.h"
#include "solver/zhang1d/bead_reprojection.h"
#include "solver/zhang1d/string_reprojection_cost.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "solver.zhang1d";
// Scale of the Cauchy loss of the screening solve, in estimated noise sigmas.
constexpr double kScreeningScaleSigmas = 3.0;
// Re-solves after the direction search found better per-instant minima.
constexpr int kMaxDirectionRounds = 3;
// Relative cost decrease of one instant that makes a re-searched direction
// worth a new solve.
constexpr double kSignificantImprovement = 0.01;

// x + B delta for a constant basis B: holds fixed combinations of a parameter
// block (skew = 0, fy = aspect * fx) while the others move.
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

// What every stage of the loop reads.
struct RefinementContext {
  const Zhang1dInput& input;
  const Zhang1dProblem& problem;
  const std::vector<bool>& use;
  const RefinementOptions& options;
  int num_parameters = 0;  // Free parameters: camera, fixed points, 2 per direction.
};

// Where the loop of stages stands.
struct RefinementLoop {
  int outlier_round = 0;     // Outlier rounds begun (the screening solve does not count).
  int direction_rounds = 0;  // Re-solves after stage 2.
  bool screening = false;    // The next solve is the screening solve (Cauchy loss).
  bool screened = false;     // The screening solve has been done.
  double screening_scale_px = 0.0;
};

// The parameter blocks of one solve, copied from the estimate and back.
struct ParameterBlocks {
  std::array<double, kNumIntrinsicParams> intrinsics{};
  std::array<double, kNumDistortionParams> distortion{};
  std::vector<Eigen::Vector3d> fixed_points;
  std::vector<Eigen::Vector3d> directions;

  explicit ParameterBlocks(const Zhang1dState& state)
      : intrinsics(state.intrinsics.IntrinsicParams()),
        distortion(state.intrinsics.dist),
        fixed_points(state.fixed_points_in_cam),
        directions(state.directions_in_cam) {}
  void CopyTo(Zhang1dState* state) const {
    state->intrinsics.SetIntrinsicParams(intrinsics.data());
    state->intrinsics.dist = distortion;
    state->fixed_points_in_cam = fixed_points;
    for (size_t i = 0; i < directions.size(); ++i) {
      state->directions_in_cam[i] = directions[i].normalized();
    }
  }
};

// The residual blocks of the inlier beads; returns how many. Without distortion
// and robust loss (a loss must act on each bead alone) every instant is one
// block with a hand-written Jacobian; otherwise one autodiff block per bead.
int AddResidualBlocks(const RefinementContext& ctx, const RefinementResult& out,
                      ceres::LossFunction* loss, ceres::Manifold* sphere, ParameterBlocks* blocks,
                      ceres::ParameterBlockOrdering* ordering, ceres::Problem* problem) {
  const bool with_distortion = ctx.options.parameterization.AnyDistortion();
  const bool per_instant_blocks = !with_distortion && loss == nullptr;
  const std::vector<double>& distances = ctx.input.string.bead_distances_m;
  int num_residual_blocks = 0;
  for (size_t i = 0; i < ctx.input.observations.size(); ++i) {
    if (!ctx.problem.Takes(ctx.use, i)) continue;
    const StringObservation& o = ctx.input.observations[i];
    double* fp = blocks->fixed_points[ctx.problem.hanging_index[i]].data();
    double* dir = blocks->directions[i].data();
    if (per_instant_blocks) {
      // One analytic block for every inlier bead of the instant.
      std::vector<Eigen::Vector2d> px;
      std::vector<double> dist;
      for (size_t k = 0; k < o.beads.size(); ++k) {
        if (!out.inlier[i][k]) continue;
        px.push_back(o.uv[k]);
        dist.push_back(distances[o.beads[k]]);
      }
      if (!px.empty()) {
        problem->AddResidualBlock(new StringReprojectionCost(std::move(px), std::move(dist)),
                                  nullptr, blocks->intrinsics.data(), fp, dir);
        ++num_residual_blocks;
      }
    }
    for (size_t k = 0; k < o.beads.size() && !per_instant_blocks; ++k) {
      if (!out.inlier[i][k]) continue;
      ceres::CostFunction* cost =
          CreateBeadReprojectionCost(o.uv[k], distances[o.beads[k]], with_distortion, false);
      if (with_distortion) {
        problem->AddResidualBlock(cost, loss, blocks->intrinsics.data(), blocks->distortion.data(),
                                  fp, dir);
      } else {
        problem->AddResidualBlock(cost, loss, blocks->intrinsics.data(), fp, dir);
      }
      ++num_residual_blocks;
    }
    if (problem->HasParameterBlock(dir)) {
      problem->SetManifold(dir, sphere);
      ordering->AddElementToGroup(dir, 0);
    }
  }
  return num_residual_blocks;
}

ceres::Solver::Options SolverOptions(const RefinementOptions& options,
                                     std::shared_ptr<ceres::ParameterBlockOrdering> ordering) {
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_SCHUR;
  solver_options.linear_solver_ordering = std::move(ordering);
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.num_threads = options.num_threads;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  return solver_options;
}

// Stage 1: one Levenberg-Marquardt solve of the inliers from out->state. False
// when the loop must end here: nothing to solve, or no usable solution (out
// keeps the previous one).
bool SolveStage(const RefinementContext& ctx, const RefinementLoop& loop, RefinementResult* out) {
  const Zhang1dParameterization& param = ctx.options.parameterization;
  ParameterBlocks blocks(out->state);
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.enable_fast_removal = false;
  ceres::Problem problem(problem_options);
  std::unique_ptr<ceres::LossFunction> loss =
      MakeLossFunction(ctx.options.loss, ctx.options.loss_scale_px);
  if (loop.screening) loss = std::make_unique<ceres::CauchyLoss>(loop.screening_scale_px);
  ceres::SphereManifold<3> sphere;
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  if (AddResidualBlocks(ctx, *out, loss.get(), &sphere, &blocks, ordering.get(), &problem) == 0) {
    out->summary.message = "no observation to refine";
    return false;
  }
  LinearSubspaceManifold intrinsics_manifold(param.IntrinsicsBasis());
  if (param.fix_skew || param.fix_aspect_ratio) {
    problem.SetManifold(blocks.intrinsics.data(), &intrinsics_manifold);
  }
  ordering->AddElementToGroup(blocks.intrinsics.data(), 1);
  std::unique_ptr<ceres::SubsetManifold> distortion_manifold;
  if (param.AnyDistortion()) {
    std::vector<int> constant;
    for (int d = 0; d < kNumDistortionParams; ++d) {
      if (!param.estimate_distortion[d]) constant.push_back(d);
    }
    if (!constant.empty()) {
      distortion_manifold = std::make_unique<ceres::SubsetManifold>(kNumDistortionParams, constant);
      problem.SetManifold(blocks.distortion.data(), distortion_manifold.get());
    }
    ordering->AddElementToGroup(blocks.distortion.data(), 1);
  }
  for (auto& fp : blocks.fixed_points) {
    if (problem.HasParameterBlock(fp.data())) ordering->AddElementToGroup(fp.data(), 1);
  }

  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(ctx.options, ordering), &problem, &summary);
  PLUMB_LOG(kDebug, kLogCategory) << summary.FullReport();
  // The cost at the start of the last solve before any outlier or direction
  // round (the screening solve and the plain one after it begin at round 0
  // again).
  if (loop.outlier_round == 0 && loop.direction_rounds == 0) {
    out->summary.initial_cost = summary.initial_cost;
  }
  out->summary.iterations += static_cast<int>(summary.iterations.size()) - 1;
  ++out->summary.num_solves;
  if (!summary.IsSolutionUsable()) {
    out->summary.message = "Ceres: " + summary.message;
    return false;
  }
  out->summary.final_cost = summary.final_cost;
  blocks.CopyTo(&out->state);
  out->summary.success = true;
  return true;
}

// Stage 2: a direction may have converged to the mirror image of the right one
// (tilted towards instead of away from the camera): search every direction
// again for the refined camera. True when one found a better minimum and the
// problem is to be solved again.
bool ResearchStage(const RefinementContext& ctx, RefinementLoop* loop, RefinementResult* out) {
  if (!ctx.options.search_directions) return false;
  DirectionSearchOptions search = ctx.options.direction_search;
  search.min_relative_improvement = kSignificantImprovement;
  const DirectionSearchSummary s =
      SearchDirections(ctx.input, ctx.problem, ctx.use, search, &out->state, &out->inlier);
  if (s.num_changed == 0 || loop->direction_rounds >= kMaxDirectionRounds) return false;
  ++loop->direction_rounds;
  return true;
}

// The residual norm of one inlier bead.
struct BeadResidual {
  size_t i = 0;  // Observation.
  size_t k = 0;  // Bead position in it.
  double r = 0.0;
};

double ResidualNorm(const Zhang1dInput& input, const Zhang1dProblem& problem,
                    const Zhang1dState& state, size_t i, size_t k, Eigen::Vector2d* r) {
  const StringObservation& o = input.observations[i];
  Eigen::Vector2d px;
  const Eigen::Vector3d p = state.fixed_points_in_cam[problem.hanging_index[i]] +
                            input.string.bead_distances_m[o.beads[k]] * state.directions_in_cam[i];
  *r = state.intrinsics.Project(p, &px)
           ? Eigen::Vector2d(px - o.uv[k])
           : Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  return r->norm();
}

// The residuals of the inliers and the noise they show: the MAD of pooled
// components underestimates sigma (the residuals of different beads have
// different variances: the fixed-point bead keeps all of its noise, the far
// beads give part to their direction), so it only screens: sigma is the
// dof-corrected RMS of the beads within twice the screening threshold.
struct ResidualScreen {
  std::vector<BeadResidual> beads;
  double sigma = 0.0;
  double threshold_px = 0.0;
};

ResidualScreen MeasureResiduals(const RefinementContext& ctx, const RefinementResult& out) {
  ResidualScreen screen;
  std::vector<double> components;
  for (size_t i = 0; i < ctx.input.observations.size(); ++i) {
    if (!ctx.problem.Takes(ctx.use, i)) continue;
    for (size_t k = 0; k < ctx.input.observations[i].beads.size(); ++k) {
      if (!out.inlier[i][k]) continue;
      Eigen::Vector2d r;
      const double norm = ResidualNorm(ctx.input, ctx.problem, out.state, i, k, &r);
      components.push_back(std::abs(r.x()));
      components.push_back(std::abs(r.y()));
      screen.beads.push_back({i, k, norm});
    }
  }
  const size_t m = components.size();
  const int n = ctx.num_parameters;
  const double mad = UpperMedian(std::move(components));
  const double dof_ratio =
      m > static_cast<size_t>(n) ? std::sqrt(static_cast<double>(m) / (m - n)) : 1.0;
  const double sigma_mad = kMadToSigma * mad * dof_ratio;
  const double limit = 2.0 * ctx.options.outlier_threshold_sigmas * sigma_mad;
  double sum2 = 0.0;
  int kept = 0;
  for (const BeadResidual& b : screen.beads) {
    if (b.r <= limit) {
      sum2 += b.r * b.r;
      kept += 2;
    }
  }
  screen.sigma = kept > n ? std::sqrt(sum2 / (kept - n)) : sigma_mad;
  screen.threshold_px =
      std::max(kZhang1dMinOutlierThresholdPx, ctx.options.outlier_threshold_sigmas * screen.sigma);
  return screen;
}

// After the screening solve: the robust solution leaves an instant's direction
// where its outlier had pulled it (Cauchy is not convex): re-hypothesize those
// directions from single beads and measure their beads again.
void RehypothesizePulledDirections(const RefinementContext& ctx, ResidualScreen* screen,
                                   RefinementResult* out) {
  std::vector<bool> touched(ctx.input.observations.size(), false);
  for (const BeadResidual& b : screen->beads) {
    if (b.r > screen->threshold_px) touched[b.i] = true;
  }
  RehypothesizeDirections(ctx.input, ctx.problem, touched, screen->threshold_px, out->inlier,
                          &out->state);
  for (BeadResidual& b : screen->beads) {
    if (!touched[b.i]) continue;
    Eigen::Vector2d r;
    b.r = ResidualNorm(ctx.input, ctx.problem, out->state, b.i, b.k, &r);
  }
}

// So many large residuals are a misfit of the model, not outliers: every bead
// back. True when one more solve with all of them is needed.
bool DeclareMisfit(int new_outliers, int total, bool was_screening, const RefinementContext& ctx,
                   RefinementLoop* loop, RefinementResult* out) {
  out->misfit = true;
  out->misfit_fraction = static_cast<double>(out->num_outliers + new_outliers) / total;
  const bool any_removed = out->num_outliers > 0;
  for (auto& flags : out->inlier) flags.assign(flags.size(), true);
  out->num_outliers = 0;
  out->outlier_threshold_px = std::numeric_limits<double>::infinity();
  if (!any_removed && !was_screening) return false;
  loop->outlier_round = ctx.options.max_outlier_rounds;  // The next solve is the last.
  return true;
}

// Stage 3: outliers are beads whose residual norm is beyond the threshold of
// the estimated noise. True when the problem is to be solved again (see the
// header for the cases).
bool ScreenStage(const RefinementContext& ctx, RefinementLoop* loop, RefinementResult* out) {
  const RefinementOptions& options = ctx.options;
  if (!(options.outlier_threshold_sigmas > 0.0) || out->misfit ||
      (loop->outlier_round >= options.max_outlier_rounds && !loop->screening)) {
    return false;
  }
  ++loop->outlier_round;
  ResidualScreen screen = MeasureResiduals(ctx, *out);
  out->outlier_threshold_px = screen.threshold_px;
  if (loop->screening) RehypothesizePulledDirections(ctx, &screen, out);
  int new_outliers = 0;
  for (const BeadResidual& b : screen.beads) new_outliers += b.r > screen.threshold_px ? 1 : 0;
  const bool was_screening = loop->screening;
  loop->screening = false;
  if (new_outliers == 0) {
    if (!was_screening) return false;
    --loop->outlier_round;  // The plain solve after the screening one.
    return true;
  }
  if (options.loss == RobustLoss::kNone && !loop->screened) {
    // Without a robust loss of the user's, the first outliers found send the
    // problem through one screening solve with a Cauchy loss: a gross outlier
    // pulls its instant's direction and the camera so that its neighbours look
    // wrong and it looks right (masking); the robust solution separates them,
    // and the following solves are plain least squares on the inliers.
    loop->screened = true;
    loop->screening = true;
    loop->screening_scale_px = kScreeningScaleSigmas * screen.sigma;
    --loop->outlier_round;  // The screening solve is not an outlier round.
    return true;
  }
  const int total = static_cast<int>(screen.beads.size()) + out->num_outliers;
  if (out->num_outliers + new_outliers > options.max_outlier_fraction * total) {
    return DeclareMisfit(new_outliers, total, was_screening, ctx, loop, out);
  }
  for (const BeadResidual& b : screen.beads) {
    if (b.r > screen.threshold_px) out->inlier[b.i][b.k] = false;
  }
  PLUMB_LOG(kInfo, kLogCategory) << "outlier round " << loop->outlier_round
                                 << (was_screening ? " (after the robust screening solve)" : "")
                                 << ": threshold " << fmt::format("{:.3g}", screen.threshold_px)
                                 << " px, " << new_outliers << " beads removed";
  out->num_outliers += new_outliers;
  return true;
}

}  // namespace

Status RefinementSolverOptions::Check() const {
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
  return Status::Ok();
}

Status RefinementOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(parameterization.Check());
  PLUMB_RETURN_IF_ERROR(RefinementSolverOptions::Check());
  return direction_search.Check();
}

RefinementResult Refine(const Zhang1dInput& input, const Zhang1dProblem& problem,
                        const std::vector<bool>& use, const Zhang1dState& start,
                        const RefinementOptions& options) {
  RefinementResult out;
  out.state = start;
  out.inlier.resize(input.observations.size());
  for (size_t i = 0; i < input.observations.size(); ++i) {
    out.inlier[i].assign(input.observations[i].beads.size(), true);
  }
  options.parameterization.Apply(&out.state.intrinsics);
  RefinementContext ctx{input, problem, use, options};
  int num_used_instants = 0;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (problem.Takes(use, i)) ++num_used_instants;
  }
  ctx.num_parameters = options.parameterization.NumFreeCameraParameters() +
                       3 * static_cast<int>(problem.hangings.size()) + 2 * num_used_instants;

  RefinementLoop loop;
  while (true) {
    if (!SolveStage(ctx, loop, &out)) return out;
    if (ResearchStage(ctx, &loop, &out)) continue;
    if (!ScreenStage(ctx, &loop, &out)) break;
  }
  out.num_observations = 0;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!problem.Takes(use, i)) continue;
    for (bool b : out.inlier[i]) out.num_observations += b ? 1 : 0;
  }
  out.summary.message = "converged";
  return out;
}

}  // namespace plumb
