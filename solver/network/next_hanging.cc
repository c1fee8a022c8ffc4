// SPDX-License-Identifier: Apache-2.0
// The predicted information of a swing from candidate fixed points on the ceiling, and the
// suggestions where to hang the string next.
#include "solver/network/next_hanging.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "solver/math/geometry.h"
#include "solver/math/parallel.h"

namespace plumb {
namespace {

// d C / d [rotation vector, translation] of a camera centre C = -R^T t under the covariance's
// pose parameters (R' = exp([w]x) R, t' = t + dt): dC/dw = -R^T [t]x, dC/dt = -R^T.
Eigen::Matrix<double, 3, 6> CenterJacobian(const Rigid3d& cam_from_world) {
  const Eigen::Matrix3d rt = cam_from_world.RotationMatrix().transpose();
  Eigen::Matrix<double, 3, 6> j;
  j.leftCols<3>() = -rt * CrossProductMatrix(cam_from_world.translation);
  j.rightCols<3>() = -rt;
  return j;
}

double CenterStdDev(const Rigid3d& cam_from_world, const Eigen::Matrix<double, 6, 6>& pose_cov) {
  const Eigen::Matrix<double, 3, 6> j = CenterJacobian(cam_from_world);
  return std::sqrt(std::max(0.0, (j * pose_cov * j.transpose()).trace()));
}

// Largest normalized radius up to which the radial distortion r (1 + k1 r^2 + k2 r^4 + k3 r^6)
// still grows: beyond it the polynomial folds back and would put far points into the image.
double FoldRadius(const std::array<double, kNumDistortionParams>& dist) {
  constexpr int kSteps = 800;
  constexpr double kStep = 0.005;  // Up to a normalized radius of 4 (76 degrees off-axis).
  for (int k = 1; k <= kSteps; ++k) {
    const double r2 = (k * kStep) * (k * kStep);
    if (1.0 + r2 * (3.0 * dist[kK1] + r2 * (5.0 * dist[kK2] + r2 * 7.0 * dist[kK3])) <= 0.0) {
      return (k - 1) * kStep;
    }
  }
  return kSteps * kStep;
}

// Everything the candidates share: the frames, the swing, the posed cameras, the current
// information and the measures it gives.
struct Context {
  const BundleProblem* problem = nullptr;
  const NetworkCovariance* covariance = nullptr;
  const std::vector<Eigen::Vector2i>* image_sizes = nullptr;
  Rigid3d world_from_bundle, bundle_from_world;
  Eigen::Vector3d up_bundle{0.0, 0.0, 1.0};
  double ceiling_z = 0.0;                      // World z of the plane of the fixed points.
  std::vector<Eigen::Vector3d> swing;          // Directions, bundle frame.
  double swing_weight = 1.0;                   // Instants of the typical hanging per direction.
  std::vector<char> posed;                     // Per camera: active and in the covariance.
  std::vector<double> fold_radius;             // Per camera.
  std::vector<std::pair<int, int>> free_full;  // (free index, full-layout index), camera params.
  std::vector<int> pose_cameras;               // Non-gauge posed cameras (their centres vary).
  // The free indices with the poses of pose_cameras last (6 each, in their order).
  std::vector<int> order;
};

// The pixel of a bundle-frame point in camera c when it lies inside the image (in front, within
// the distortion's fold radius, inside the outer pixel edges).
bool InImage(const Context& ctx, int c, const Eigen::Vector3d& point, Eigen::Vector2d* pixel) {
  const BundleCamera& cam = ctx.problem->cameras[c];
  const Eigen::Vector3d x = cam.cam_from_world * point;
  if (!(x.z() > 0.0) || x.head<2>().norm() / x.z() > ctx.fold_radius[c]) {
    return false;
  }
  if (!cam.intrinsics.Project(x, pixel)) {
    return false;
  }
  const Eigen::Vector2i& size = (*ctx.image_sizes)[c];
  return pixel->x() >= -0.5 && pixel->y() >= -0.5 && pixel->x() <= size.x() - 0.5 &&
         pixel->y() <= size.y() - 0.5;
}

// Cameras in whose image every bead (the fixed point excepted) of the string hanging at rest
// from `fixed_point` (bundle frame) lies.
int CamerasSeeingAtRest(const Context& ctx, const Eigen::Vector3d& fixed_point) {
  int n = 0;
  for (size_t c = 0; c < ctx.posed.size(); ++c) {
    if (!ctx.posed[c]) {
      continue;
    }
    bool all = true;
    for (double d : ctx.problem->bead_distances_m) {
      Eigen::Vector2d px;
      if (d > 0.0 && !InImage(ctx, static_cast<int>(c), fixed_point - d * ctx.up_bundle, &px)) {
        all = false;
        break;
      }
    }
    n += all ? 1 : 0;
  }
  return n;
}

// The typical hanging's swing: the directions of the observed instants of the hanging whose
// count of them is the upper median, a regular subsample of at most `max_instants`.
void TypicalSwing(const BundleProblem& problem, int max_instants, Context* ctx, int* num_instants) {
  const std::vector<char> observed = problem.ObservedInstants();
  std::vector<std::vector<int>> by_hanging(problem.fixed_points.size());
  for (size_t i = 0; i < problem.instants.size(); ++i) {
    if (observed[i] && !problem.InstantIsFree(static_cast<int>(i))) {  // A wand does not swing.
      by_hanging[problem.instants[i].hanging].push_back(static_cast<int>(i));
    }
  }
  std::vector<int> order;
  for (size_t h = 0; h < by_hanging.size(); ++h) {
    if (!by_hanging[h].empty()) {
      order.push_back(static_cast<int>(h));
    }
  }
  *num_instants = 0;
  if (order.empty()) {
    return;
  }
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return by_hanging[a].size() < by_hanging[b].size(); });
  const std::vector<int>& instants = by_hanging[order[order.size() / 2]];
  const int n = static_cast<int>(instants.size());
  const int stride = max_instants > 0 ? (n + max_instants - 1) / max_instants : 1;
  for (int k = 0; k < n; k += stride) {
    ctx->swing.push_back(problem.instants[instants[k]].direction);
  }
  ctx->swing_weight = static_cast<double>(n) / ctx->swing.size();
  *num_instants = n;
}

Status CheckInput(const NextHangingInput& input) {
  if (input.problem == nullptr || input.covariance == nullptr) {
    return InvalidArgument("next hanging: no problem or no covariance");
  }
  const size_t nc = input.problem->cameras.size();
  if (input.image_sizes.size() != nc || input.covariance->camera_index.size() != nc) {
    return InvalidArgument("next hanging: " + std::to_string(nc) + " cameras but " +
                           std::to_string(input.image_sizes.size()) + " image sizes and " +
                           std::to_string(input.covariance->camera_index.size()) +
                           " cameras in the covariance");
  }
  if (input.covariance->information.rows() == 0 || !(input.covariance->sigma_px > 0.0)) {
    return InvalidArgument("next hanging: the covariance holds no information");
  }
  return input.problem->Check();
}

StatusOr<Context> MakeContext(const NextHangingInput& input, const NextHangingOptions& options,
                              int* num_instants) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(CheckInput(input));
  const BundleProblem& p = *input.problem;
  const NetworkCovariance& cov = *input.covariance;
  Context ctx;
  ctx.problem = &p;
  ctx.covariance = &cov;
  ctx.image_sizes = &input.image_sizes;
  ctx.world_from_bundle = input.world_from_bundle;
  ctx.bundle_from_world = input.world_from_bundle.Inverse();
  ctx.up_bundle = ctx.bundle_from_world.rotation * Eigen::Vector3d::UnitZ();
  TypicalSwing(p, options.max_swing_instants, &ctx, num_instants);
  if (ctx.swing.empty()) {
    return FailedPrecondition("next hanging: no observed instant to take the swing from");
  }
  const std::vector<char> observed = p.ObservedInstants();
  std::vector<char> hanging_seen(p.fixed_points.size(), 0);
  for (size_t i = 0; i < p.instants.size(); ++i) {
    if (observed[i] && !p.InstantIsFree(static_cast<int>(i))) {  // A wand has no fixed point.
      hanging_seen[p.instants[i].hanging] = 1;
    }
  }
  double z_sum = 0.0;
  int z_count = 0;
  for (size_t h = 0; h < p.fixed_points.size(); ++h) {
    if (!hanging_seen[h]) {
      continue;
    }
    z_sum += (ctx.world_from_bundle * p.fixed_points[h]).z();
    ++z_count;
  }
  ctx.ceiling_z = z_sum / z_count;
  const int nc = static_cast<int>(p.cameras.size());
  ctx.posed.assign(nc, 0);
  ctx.fold_radius.assign(nc, 0.0);
  for (int c = 0; c < nc; ++c) {
    const auto& idx = cov.camera_index[c];
    ctx.posed[c] = p.cameras[c].active && *std::max_element(idx.begin(), idx.end()) >= 0;
    ctx.fold_radius[c] = FoldRadius(p.cameras[c].intrinsics.dist);
    for (int k = 0; k < kNumCameraParams; ++k) {
      if (idx[k] >= 0) {
        ctx.free_full.push_back({idx[k], kNumCameraParams * c + k});
      }
    }
    if (ctx.posed[c] && idx[kParamRx] >= 0) {
      ctx.pose_cameras.push_back(c);
    }
  }
  if (ctx.pose_cameras.empty()) {
    return FailedPrecondition("next hanging: no posed camera besides the gauge");
  }
  std::vector<char> is_pose(cov.information.rows(), 0);
  std::vector<int> poses;
  for (int c : ctx.pose_cameras) {
    for (int k = kParamRx; k <= kParamTz; ++k) {
      is_pose[cov.camera_index[c][k]] = 1;
      poses.push_back(cov.camera_index[c][k]);
    }
  }
  for (int a = 0; a < static_cast<int>(is_pose.size()); ++a) {
    if (!is_pose[a]) {
      ctx.order.push_back(a);
    }
  }
  ctx.order.insert(ctx.order.end(), poses.begin(), poses.end());
  return ctx;
}

// The information (free layout of the covariance, 1 / sigma^2 included) of the predicted swing
// from `fixed_point` (bundle frame), its fixed point eliminated; adds it to `total`. Counts the
// cameras that see a bead of it and those beads into `out`.
void AddSwingInformation(const Context& ctx, const Eigen::Vector3d& fixed_point,
                         Eigen::MatrixXd* total, CandidateHanging* out) {
  const BundleProblem& p = *ctx.problem;
  BundleProblem swing;
  swing.bead_distances_m = p.bead_distances_m;
  swing.cameras = p.cameras;
  swing.fixed_points = {fixed_point};
  std::vector<char> seeing(p.cameras.size(), 0);
  for (size_t i = 0; i < ctx.swing.size(); ++i) {
    BundleInstant in;
    in.id = InstantId(static_cast<int64_t>(i));
    in.direction = ctx.swing[i];
    swing.instants.push_back(in);
    for (size_t c = 0; c < p.cameras.size(); ++c) {
      if (!ctx.posed[c]) {
        continue;
      }
      for (size_t b = 0; b < p.bead_distances_m.size(); ++b) {
        BundleObservation o;
        if (!InImage(ctx, static_cast<int>(c), fixed_point + p.bead_distances_m[b] * in.direction,
                     &o.uv)) {
          continue;
        }
        o.camera = static_cast<int>(c);
        o.instant = static_cast<int>(i);
        o.bead = static_cast<int>(b);
        swing.observations.push_back(o);
        seeing[c] = 1;
      }
    }
  }
  out->num_cameras_seeing = std::accumulate(seeing.begin(), seeing.end(), 0);
  out->num_observations = ctx.swing_weight * static_cast<double>(swing.observations.size());
  if (swing.observations.empty()) {
    return;
  }
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    swing.cameras[c].active = ctx.posed[c] != 0;
  }
  const Eigen::MatrixXd full = FullLayoutInformation(swing, 1);
  const int m = static_cast<int>(full.rows()) - 3;
  // Eliminate the new fixed point: A - B^T C^+ B, C^+ the pseudo-inverse (a fixed point seen
  // along one line only leaves a direction undetermined, which then adds nothing).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(full.bottomRightCorner<3, 3>());
  Eigen::Matrix3d c_pinv = Eigen::Matrix3d::Zero();
  const double cmax = eig.eigenvalues().maxCoeff();
  for (int k = 0; k < 3; ++k) {
    const double lambda = eig.eigenvalues()[k];
    if (lambda > 1e-12 * cmax && lambda > 0.0) {
      c_pinv += eig.eigenvectors().col(k) * eig.eigenvectors().col(k).transpose() / lambda;
    }
  }
  const Eigen::MatrixXd b = full.bottomLeftCorner(3, m);
  const Eigen::MatrixXd reduced = full.topLeftCorner(m, m) - b.transpose() * c_pinv * b;
  const double sigma = ctx.covariance->sigma_px;
  const double scale = ctx.swing_weight / (sigma * sigma);
  for (const auto& [fa, ga] : ctx.free_full) {
    for (const auto& [fb, gb] : ctx.free_full) {
      (*total)(fa, fb) += scale * reduced(ga, gb);
    }
  }
}

// The centre standard deviations (per camera) under the information `total`; false when it is
// not positive definite.
bool CenterStdDevsOf(const Context& ctx, const Eigen::MatrixXd& total, std::vector<double>* sd) {
  // The poses of the non-gauge cameras are ordered last (ctx.order): the trailing block L_pp of
  // the Cholesky factor of the Jacobi-scaled information is then the factor of their Schur
  // complement, so their covariance is D_p L_pp^-T L_pp^-1 D_p without inverting the rest.
  const Eigen::MatrixXd permuted = total(ctx.order, ctx.order);
  const Eigen::VectorXd scale = permuted.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::LLT<Eigen::MatrixXd> llt(scale.asDiagonal() * permuted * scale.asDiagonal());
  if (llt.info() != Eigen::Success) {
    return false;
  }
  const Eigen::Index np = 6 * static_cast<Eigen::Index>(ctx.pose_cameras.size());
  const Eigen::MatrixXd l_pp = llt.matrixL().toDenseMatrix().bottomRightCorner(np, np);
  const Eigen::MatrixXd y =
      l_pp.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd(scale.tail(np).asDiagonal()));
  sd->assign(ctx.posed.size(), 0.0);
  for (size_t q = 0; q < ctx.pose_cameras.size(); ++q) {
    const int c = ctx.pose_cameras[q];
    const auto block = y.middleCols(6 * static_cast<Eigen::Index>(q), 6);
    const Eigen::Matrix<double, 6, 6> pose = block.transpose() * block;
    (*sd)[c] = CenterStdDev(ctx.problem->cameras[c].cam_from_world, pose);
  }
  return true;
}

void MeanAndMax(const Context& ctx, const std::vector<double>& sd, double* mean, double* max) {
  *mean = 0.0;
  *max = 0.0;
  for (int c : ctx.pose_cameras) {
    *mean += sd[c];
    *max = std::max(*max, sd[c]);
  }
  *mean /= ctx.pose_cameras.size();
}

// The prediction for one world-frame fixed point; false when the swing there adds no
// information that can be inverted.
bool Evaluate(const Context& ctx, const Eigen::Vector3d& fixed_point_world, CandidateHanging* out) {
  Eigen::MatrixXd total = ctx.covariance->information;
  out->fixed_point_world = fixed_point_world;
  AddSwingInformation(ctx, ctx.bundle_from_world * fixed_point_world, &total, out);
  if (!CenterStdDevsOf(ctx, total, &out->center_stddev_m)) {
    return false;
  }
  MeanAndMax(ctx, out->center_stddev_m, &out->mean_center_stddev_m, &out->max_center_stddev_m);
  return true;
}

// The grid over the horizontal bounding box of the posed camera centres and the fixed points,
// then the fixed points themselves, all on the ceiling plane (world frame); `step` receives the
// grid's spacing along x and y.
std::vector<Eigen::Vector3d> CandidatePoints(const Context& ctx, int grid_size,
                                             Eigen::Vector2d* step) {
  const BundleProblem& p = *ctx.problem;
  std::vector<Eigen::Vector3d> fixed;
  for (size_t h = 0; h < p.fixed_points.size(); ++h) {
    if (p.IsFree(static_cast<int>(h))) {
      continue;  // A wand's hanging: its fixed_points entry is unused (no point on the ceiling).
    }
    Eigen::Vector3d w = ctx.world_from_bundle * p.fixed_points[h];
    w.z() = ctx.ceiling_z;
    fixed.push_back(w);
  }
  Eigen::Vector2d lo = fixed.front().head<2>(), hi = lo;
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    if (!ctx.posed[c]) {
      continue;
    }
    const Eigen::Vector2d centre =
        (ctx.world_from_bundle * p.cameras[c].cam_from_world.Inverse().translation).head<2>();
    lo = lo.cwiseMin(centre);
    hi = hi.cwiseMax(centre);
  }
  for (const Eigen::Vector3d& f : fixed) {
    lo = lo.cwiseMin(f.head<2>());
    hi = hi.cwiseMax(f.head<2>());
  }
  *step = (hi - lo) / (grid_size - 1.0);
  std::vector<Eigen::Vector3d> points;
  for (int iy = 0; iy < grid_size; ++iy) {
    for (int ix = 0; ix < grid_size; ++ix) {
      const Eigen::Vector2d t(ix / (grid_size - 1.0), iy / (grid_size - 1.0));
      const Eigen::Vector2d xy = lo + t.cwiseProduct(hi - lo);
      points.emplace_back(xy.x(), xy.y(), ctx.ceiling_z);
    }
  }
  points.insert(points.end(), fixed.begin(), fixed.end());
  return points;
}

double Ranked(const CandidateHanging& c, NextHangingMeasure measure) {
  return measure == NextHangingMeasure::kMeanCenterStdDev ? c.mean_center_stddev_m
                                                          : c.max_center_stddev_m;
}

// The cameras whose centre standard deviation drops by at least `fraction` of the largest drop,
// largest first, by name.
std::vector<std::string> CamerasGaining(const NextHangingResult& result,
                                        const CandidateHanging& candidate,
                                        const std::vector<std::string>& names, double fraction) {
  std::vector<std::pair<double, int>> drops;
  for (size_t c = 0; c < candidate.center_stddev_m.size(); ++c) {
    const double drop = result.current_center_stddev_m[c] - candidate.center_stddev_m[c];
    if (drop > 0.0) {
      drops.push_back({drop, static_cast<int>(c)});
    }
  }
  std::sort(drops.rbegin(), drops.rend());
  std::vector<std::string> gaining;
  for (const auto& [drop, c] : drops) {
    if (drop < fraction * drops.front().first) {
      break;
    }
    gaining.push_back(c < static_cast<int>(names.size()) ? names[c] : std::to_string(c));
  }
  return gaining;
}

// The indices of the best (first) `count` candidates at least `separation` apart.
std::vector<size_t> SpacedBest(const std::vector<CandidateHanging>& candidates, int count,
                               double separation) {
  std::vector<size_t> best;
  for (size_t i = 0; i < candidates.size() && static_cast<int>(best.size()) < count; ++i) {
    bool far = true;
    for (size_t b : best) {
      far = far && (candidates[b].fixed_point_world - candidates[i].fixed_point_world).norm() >=
                       separation;
    }
    if (far) {
      best.push_back(i);
    }
  }
  return best;
}

// The best candidates at least `separation` apart, best first.
void SelectSuggestions(const NextHangingInput& input, const NextHangingOptions& options,
                       double separation, NextHangingResult* result) {
  for (size_t i : SpacedBest(result->candidates, options.max_suggestions, separation)) {
    const CandidateHanging& c = result->candidates[i];
    SuggestedHanging s;
    s.fixed_point_world = c.fixed_point_world;
    s.predicted_mean_center_stddev_m = c.mean_center_stddev_m;
    s.predicted_max_center_stddev_m = c.max_center_stddev_m;
    s.current_mean_center_stddev_m = result->current_mean_center_stddev_m;
    s.current_max_center_stddev_m = result->current_max_center_stddev_m;
    s.cameras_gaining = CamerasGaining(*result, c, input.camera_names, options.gaining_fraction);
    result->suggestions.push_back(std::move(s));
  }
}

// Evaluates the points from which the string at rest is seen by enough cameras (in parallel),
// adds them to the result's candidates and keeps those ranked, best first.
void EvaluatePoints(const Context& ctx, const NextHangingOptions& options,
                    std::vector<Eigen::Vector3d> points, NextHangingResult* result) {
  points.erase(std::remove_if(points.begin(), points.end(),
                              [&](const Eigen::Vector3d& w) {
                                return CamerasSeeingAtRest(ctx, ctx.bundle_from_world * w) <
                                       options.min_cameras;
                              }),
               points.end());
  std::vector<CandidateHanging> evaluated(points.size());
  std::vector<char> ok(points.size(), 0);
  ParallelFor(static_cast<int>(points.size()), ResolveNumThreads(options.num_threads),
              [&](int i) { ok[i] = Evaluate(ctx, points[i], &evaluated[i]) ? 1 : 0; });
  for (size_t i = 0; i < points.size(); ++i) {
    if (ok[i]) {
      result->candidates.push_back(std::move(evaluated[i]));
    }
  }
  result->summary.iterations += static_cast<int64_t>(points.size());
  std::stable_sort(result->candidates.begin(), result->candidates.end(),
                   [&](const CandidateHanging& a, const CandidateHanging& b) {
                     return Ranked(a, options.rank_by) < Ranked(b, options.rank_by);
                   });
}

}  // namespace

Status NextHangingOptions::Check() const {
  if (grid_size < 2) {
    return InvalidArgument("NextHangingOptions.grid_size must be >= 2");
  }
  if (refinements < 0) {
    return InvalidArgument("NextHangingOptions.refinements must be >= 0");
  }
  if (min_cameras < 1) {
    return InvalidArgument("NextHangingOptions.min_cameras must be >= 1");
  }
  if (max_suggestions < 1) {
    return InvalidArgument("NextHangingOptions.max_suggestions must be >= 1");
  }
  if (!(min_separation_m >= 0.0) || !std::isfinite(min_separation_m)) {
    return InvalidArgument("NextHangingOptions.min_separation_m must be >= 0");
  }
  if (max_swing_instants < 0) {
    return InvalidArgument("NextHangingOptions.max_swing_instants must be >= 0");
  }
  if (!(gaining_fraction > 0.0 && gaining_fraction <= 1.0)) {
    return InvalidArgument("NextHangingOptions.gaining_fraction must be in (0, 1]");
  }
  if (num_threads < 0) {
    return InvalidArgument("NextHangingOptions.num_threads must be >= 0");
  }
  return Status::Ok();
}

std::vector<double> CameraCenterStdDevs(const BundleProblem& problem,
                                        const NetworkCovariance& covariance) {
  std::vector<double> sd(problem.cameras.size(), 0.0);
  for (size_t c = 0; c < problem.cameras.size() && c < covariance.camera_index.size(); ++c) {
    if (covariance.camera_index[c][kParamRx] < 0) {
      continue;
    }
    sd[c] = CenterStdDev(problem.cameras[c].cam_from_world,
                         covariance.PoseCovariance(static_cast<int>(c)));
  }
  return sd;
}

StatusOr<CandidateHanging> PredictHanging(const NextHangingInput& input,
                                          const Eigen::Vector3d& fixed_point_world,
                                          const NextHangingOptions& options) {
  int num_instants = 0;
  PLUMB_ASSIGN_OR_RETURN(const Context ctx, MakeContext(input, options, &num_instants));
  CandidateHanging out;
  if (!Evaluate(ctx, fixed_point_world, &out)) {
    return FailedPrecondition("next hanging: the information is not positive definite");
  }
  return out;
}

StatusOr<NextHangingResult> SuggestNextHangings(const NextHangingInput& input,
                                                const NextHangingOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  NextHangingResult result;
  PLUMB_ASSIGN_OR_RETURN(const Context ctx,
                         MakeContext(input, options, &result.summary.num_swing_instants));
  result.current_center_stddev_m = CameraCenterStdDevs(*input.problem, *input.covariance);
  MeanAndMax(ctx, result.current_center_stddev_m, &result.current_mean_center_stddev_m,
             &result.current_max_center_stddev_m);

  Eigen::Vector2d step;
  std::vector<Eigen::Vector3d> points = CandidatePoints(ctx, options.grid_size, &step);
  result.summary.num_grid_points = static_cast<int>(points.size());
  EvaluatePoints(ctx, options, points, &result);
  if (result.candidates.empty()) {
    return FailedPrecondition(
        "next hanging: no candidate point on the ceiling from which the string would be seen "
        "whole by " +
        std::to_string(options.min_cameras) + " cameras");
  }
  const double separation = options.min_separation_m > 0.0
                                ? options.min_separation_m
                                : *std::max_element(input.problem->bead_distances_m.begin(),
                                                    input.problem->bead_distances_m.end());
  // Refinement: around each of the best few, the 8 neighbours at half the previous spacing.
  for (int round = 0; round < options.refinements; ++round) {
    step /= 2.0;
    std::vector<Eigen::Vector3d> finer;
    for (size_t i : SpacedBest(result.candidates, options.max_suggestions, separation)) {
      const Eigen::Vector3d centre = result.candidates[i].fixed_point_world;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx != 0 || dy != 0) {
            finer.push_back(centre + Eigen::Vector3d(dx * step.x(), dy * step.y(), 0.0));
          }
        }
      }
    }
    result.summary.num_grid_points += static_cast<int>(finer.size());
    EvaluatePoints(ctx, options, finer, &result);
  }
  SelectSuggestions(input, options, separation, &result);

  NextHangingSummary& summary = result.summary;
  summary.success = true;
  summary.final_cost = Ranked(result.candidates.front(), options.rank_by);
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary.message = fmt::format(
      "{} of {} candidate fixed points seen by {}+ cameras; best: mean camera-centre sd {:.2f} "
      "mm (now {:.2f} mm), worst {:.2f} mm (now {:.2f} mm)",
      result.candidates.size(), summary.num_grid_points, options.min_cameras,
      1e3 * result.candidates.front().mean_center_stddev_m,
      1e3 * result.current_mean_center_stddev_m,
      1e3 * result.candidates.front().max_center_stddev_m,
      1e3 * result.current_max_center_stddev_m);
  return result;
}

}  // namespace plumb
