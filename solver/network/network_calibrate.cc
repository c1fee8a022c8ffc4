// SPDX-License-Identifier: Apache-2.0
// The multi-camera calibration pipeline: initialization, bundle, resection, covariance, quality
// and world frame, into a plumb::Calibration.
#include "solver/network/network_calibrate.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <sstream>

#include "solver/logging.h"
#include "solver/math/geometry.h"
#include "solver/math/statistics.h"
#include "solver/network/coarse_offsets.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "solver.network";

// What the stages of CalibrateNetwork pass on to each other: the dataset's camera names and
// image sizes, the single-camera starts, the bundle problem as it stands, the warnings gathered,
// and the result being filled in.
struct PipelineState {
  const Dataset& dataset;
  std::vector<std::string> names;
  std::vector<Eigen::Vector2i> sizes;
  NetworkBundleOptions bundle_options;  // With the gauge camera of the initialization.
  std::vector<CameraInit> starts;       // NetworkInitResult::cameras.
  BundleProblem problem;
  std::vector<std::string> warnings;
  NetworkCalibrationResult out;
  CoarseOffsets coarse;  // The clocks' coarse offsets, when the instants were regrouped by time.

  explicit PipelineState(const Dataset& d) : dataset(d) {
    for (const CameraInfo& c : d.rig.cameras) {
      names.push_back(c.id);
      sizes.emplace_back(c.width, c.height);
    }
  }
  int NumCameras() const { return static_cast<int>(names.size()); }
};

// Wall time of consecutive stages; each lap is logged with its CPU time at debug level.
class StageClock {
 public:
  // Seconds since the previous lap (or the construction).
  double Lap() {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - last_).count();
    const std::clock_t cpu_now = std::clock();
    PLUMB_LOG(kDebug, kLogCategory)
        << "stage: " << s << " s wall, " << static_cast<double>(cpu_now - cpu_) / CLOCKS_PER_SEC
        << " s cpu";
    last_ = now;
    cpu_ = cpu_now;
    return s;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
  std::clock_t cpu_ = std::clock();
};

void Progress(const NetworkCalibrationOptions& options, const std::string& message) {
  if (options.progress) options.progress(message);
}

// --- Stage 1: initial values.

// The initialization's options: the single-camera starts estimate the fixed model of the
// network's parameterization (no model selection: the joint bundle has the data to pin the rest)
// restricted to `init_distortion`.
NetworkInitOptions InitOptionsFor(const NetworkCalibrationOptions& options) {
  NetworkInitOptions init = options.init;
  init.zhang.fix_skew = !options.parameterization.estimate_skew;
  init.zhang.select_distortion = false;
  for (int k = 0; k < kNumDistortionParams; ++k) {
    init.zhang.estimate_distortion[k] =
        options.init_distortion[k] && options.parameterization.estimate_distortion[k];
  }
  if (!init.progress) init.progress = options.progress;
  return init;
}

NetworkStatusOr<NetworkInitResult> InitializeAny(const NetworkCalibrationOptions& options,
                                                 const Dataset& dataset) {
  if (!dataset.rig.string.AnyFree()) return InitializeNetwork(dataset, InitOptionsFor(options));
  WandInitOptions wand = options.wand_init;
  if (!wand.progress) wand.progress = options.progress;
  return InitializeWandNetwork(dataset, wand);
}

// --- Stage 0: instants by time.

// The instants regrouped by time into `regrouped` when they do not follow the cameras' times
// (applied), else the dataset is used as it is.
StatusOr<CoarseOffsets> GroupByTime(const NetworkCalibrationOptions& options,
                                    const Dataset& dataset, Dataset* regrouped) {
  if (!options.group_by_time) return CoarseOffsets();
  CoarseOffsetOptions co;
  co.zhang = InitOptionsFor(options).zhang;
  co.max_start_instants = options.init.max_instants_per_camera;
  *regrouped = dataset;
  StatusOr<CoarseOffsets> result = AlignCameraClocks(co, regrouped);
  if (result.ok()) {
    PLUMB_LOG(kInfo, kLogCategory) << "instants: " << result->reason;
  }
  return result;
}

// "the frame numbers of the cameras do not follow their times: ..." (the coarse offsets).
std::string RegroupedMessage(const PipelineState& state) {
  if (!state.coarse.from_swing) {
    return fmt::format(
        "the cameras' instant numbers do not follow their timestamps (free-running cameras "
        "counting from their own start): the frames were regrouped by time into {} instants ({} "
        "frames without a partner) as stamped on camera '{}''s frame grid. A free wand gives no "
        "swing to measure clock offsets from, so the timestamps must agree within about half a "
        "frame period ({:.1f} ms; the bundle estimates offsets that small)",
        state.coarse.num_instants, state.coarse.num_own_instants,
        state.names[state.coarse.reference], 0.5e-6 * state.coarse.period_ns);
  }
  std::string offsets;
  for (int c = 0; c < state.NumCameras(); ++c) {
    if (std::isnan(state.coarse.offset_ns[c]) || c == state.coarse.reference) continue;
    offsets += fmt::format("{}'{}' {:+.1f} ms (correlation {:.2f})", offsets.empty() ? "" : ", ",
                           state.names[c], 1e-6 * state.coarse.offset_ns[c], state.coarse.peak[c]);
  }
  return fmt::format(
      "the cameras' instant numbers do not follow their timestamps (free-running cameras, or "
      "clock offsets beyond a frame period): the frames were regrouped by time into {} instants "
      "({} frames without a partner), with coarse clock offsets from the swing against camera "
      "'{}': {}",
      state.coarse.num_instants, state.coarse.num_own_instants, state.names[state.coarse.reference],
      offsets);
}

NetworkFailure Initialize(const NetworkCalibrationOptions& options, PipelineState* state) {
  NetworkStatusOr<NetworkInitResult> init = InitializeAny(options, state->dataset);
  if (!init.ok()) {
    if (init.failure().kind != NetworkFailureKind::kPlanarSwing) return init.failure();
    return NetworkFailure{NetworkFailureKind::kPlanarSwing, -1,
                          FailedPrecondition("degenerate motion (the string swung in one plane): " +
                                             init.status().message())};
  }
  for (const std::string& w : init->warnings) state->warnings.push_back(w);
  state->problem = std::move(init->problem);
  state->starts = std::move(init->cameras);
  // Parameters the bundle holds fixed keep their start: the model's values (zero skew), whatever
  // the starts estimated.
  if (!options.parameterization.estimate_skew) {
    for (BundleCamera& cam : state->problem.cameras) cam.intrinsics.skew = 0.0;
  }
  state->out.gauge_camera = init->root;
  if (options.continuous_time) {
    StatusOr<bool> timed = SetUpContinuousTime(state->dataset.rig, init->root, &state->problem);
    if (!timed.ok()) return NetworkFailure::FromStatus(timed.status());
    if (*timed && state->coarse.applied) StartTimeOffsets(state->coarse, &state->problem);
  }
  state->bundle_options = options.bundle;
  state->bundle_options.parameterization = options.parameterization;
  state->bundle_options.parameterization.gauge_camera = init->root;
  if (!state->bundle_options.progress) state->bundle_options.progress = options.progress;
  return NetworkFailure();
}

// A swing in one plane cannot determine the cameras whatever the bundle does: refused before
// spending time on it (the initial directions already show the plane).
NetworkFailure RefusePlanarSwing(const QualityOptions& quality, const BundleProblem& problem) {
  int used = 0, flat = 0;
  double worst = 0.0;
  for (const Eigen::Vector3d& s : DirectionSpreads(problem)) {
    if (s(0) == 0.0) continue;
    ++used;
    if (s(1) < quality.min_second_spread || s(2) < quality.min_planar_spread) {
      ++flat;
      worst = std::max(worst, s(2));
    }
  }
  if (used == 0 || flat < used) return NetworkFailure();
  return NetworkFailure{
      NetworkFailureKind::kPlanarSwing, -1,
      FailedPrecondition(
          "degenerate motion: in every hanging the string swung in one plane (or did not "
          "swing; out-of-plane spread of the directions at most " +
          fmt::format("{:.3f}", worst) + ", needs " +
          fmt::format("{:.3f}", quality.min_planar_spread) +
          "), which cannot determine the cameras; swing it in ellipses or circles, not back "
          "and forth along one line")};
}

// --- Stage 2: bundle, resection of the cameras the 1D method could not start, bundle again.

// The beads of camera c at the instants the active cameras reconstructed, with their positions
// in the bundle frame.
struct ResectionData {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> pixels;
  int num_instants = 0;
};

ResectionData ReconstructedBeadsSeenBy(const BundleProblem& problem, int c,
                                       const std::vector<char>& reconstructed) {
  ResectionData data;
  std::vector<char> instant_used(problem.instants.size(), 0);
  for (const BundleObservation& o : problem.observations) {
    if (o.camera != c || !reconstructed[o.instant]) continue;
    const BundleInstant& in = problem.instants[o.instant];
    data.points.push_back(problem.OriginOf(o.instant) +
                          problem.bead_distances_m[o.bead] * in.direction);
    data.pixels.push_back(o.uv);
    if (!instant_used[o.instant]) {
      instant_used[o.instant] = 1;
      ++data.num_instants;
    }
  }
  return data;
}

// Median reprojection error of the points through `cam` (infinite for a point behind it).
double MedianReprojectionError(const BundleCamera& cam, const ResectionData& data) {
  std::vector<double> err;
  for (size_t k = 0; k < data.points.size(); ++k) {
    Eigen::Vector2d px;
    err.push_back(cam.intrinsics.Project(cam.cam_from_world * data.points[k], &px)
                      ? (px - data.pixels[k]).norm()
                      : std::numeric_limits<double>::infinity());
  }
  return UpperMedian(std::move(err));
}

// Poses inactive cameras by DLT from the reconstructed beads; returns how many were added.
int ResectInactiveCameras(const NetworkCalibrationOptions& options, PipelineState* state) {
  if (options.min_resection_instants <= 0) return 0;
  BundleProblem& problem = state->problem;
  const std::vector<char> reconstructed = problem.ObservedInstants();
  int added = 0;
  for (int c = 0; c < state->NumCameras(); ++c) {
    if (problem.cameras[c].active) continue;
    const ResectionData data = ReconstructedBeadsSeenBy(problem, c, reconstructed);
    if (data.num_instants < options.min_resection_instants) continue;
    StatusOr<BundleCamera> cam = ResectCamera(data.points, data.pixels);
    const std::string name = "camera '" + state->names[c] + "'";
    if (!cam.ok()) {
      state->warnings.push_back(
          name +
          ": resection from the other cameras' reconstruction failed: " + cam.status().message());
      continue;
    }
    // Accept only a resection whose median reprojection error is moderate (the bundle then
    // adds distortion): a wrong start would only mislead the bundle.
    const double median = MedianReprojectionError(*cam, data);
    const double diagonal = std::hypot(state->sizes[c].x(), state->sizes[c].y());
    if (!(median < 0.02 * diagonal)) {
      state->warnings.push_back(name +
                                ": resection from the other cameras' reconstruction explains its "
                                "beads poorly (median error " +
                                fmt::format("{:.1f}", median) + " px); left uncalibrated");
      continue;
    }
    // The resection poses the camera; its clock stays as the continuous-time set-up left it (its
    // offset, line delay and whether the bundle estimates them): a resected free-running camera
    // taken as on the reference clock was posed from beads milliseconds off (a calibration
    // centimetres off, published as a success).
    const BundleCamera before = problem.cameras[c];
    problem.cameras[c] = *cam;
    problem.cameras[c].time_offset_ns = before.time_offset_ns;
    problem.cameras[c].line_delay_ns = before.line_delay_ns;
    problem.cameras[c].estimate_time_offset = before.estimate_time_offset;
    problem.cameras[c].estimate_line_delay = before.estimate_line_delay;
    // The DLT estimates a skew; a skew the bundle does not estimate is held at its start, so a
    // resected camera would keep the DLT's noisy skew (biasing all its other parameters and,
    // through the shared beads, the other cameras'). Start it at the model's zero skew.
    if (!options.parameterization.estimate_skew) problem.cameras[c].intrinsics.skew = 0.0;
    state->warnings.push_back(
        name + ": not posed by the network's start; posed by resection from " +
        std::to_string(data.num_instants) + " instants reconstructed by the other cameras");
    ++added;
  }
  return added;
}

Status BundleWithResection(const NetworkCalibrationOptions& options, PipelineState* state) {
  Progress(options,
           "bundle adjustment of " + std::to_string(state->problem.observations.size()) + " beads");
  PLUMB_ASSIGN_OR_RETURN(state->out.bundle,
                         SolveNetworkBundle(state->bundle_options, &state->problem));
  if (ResectInactiveCameras(options, state) > 0) {
    Progress(options, "bundle adjustment with the resected cameras");
    PLUMB_ASSIGN_OR_RETURN(state->out.bundle,
                           SolveNetworkBundle(state->bundle_options, &state->problem));
  }
  return Status::Ok();
}

// A bundle whose last pass stopped at the iteration limit is not at a minimum: its parameters
// and covariance describe no solution (of the plumbd runs on clocks seconds apart that ended so,
// every one was wrong or incomplete: 92 mm off at z^2 255, 13 mm at z^2 7.5, a camera lost).
NetworkFailure RefuseUnconvergedBundle(const PipelineState& state) {
  const NetworkBundleSummary& b = state.out.bundle;
  if (b.converged) return NetworkFailure();
  return NetworkFailure{
      NetworkFailureKind::kNotConverged, -1,
      NotConverged(fmt::format(
          "the bundle adjustment stopped at its iteration limit ({} iterations per solve, {} in "
          "{} passes) before converging, so its result is no calibration: raise the limit "
          "(plumbd: solver.max_iterations; plumb solve: --max-iterations), or look for what "
          "keeps it from settling (cameras without a common clock, wrong bead distances)",
          state.bundle_options.max_iterations, b.iterations, b.passes))};
}

// --- Stage 3: covariance; cameras the data do not determine are left out and the bundle
// repeated.

// A camera fewer than this fraction of whose beads are inliers after the bundle is left out.
constexpr double kMinInlierFraction = 0.5;

// The camera that a covariance leaves undetermined (its focal length too uncertain; never the
// gauge camera), with the reason; -1 when every camera is determined.
int UndeterminedCamera(const NetworkCalibrationOptions& options, const PipelineState& state,
                       const NetworkCovariance& cov, std::string* reason) {
  // A camera whose beads are (nearly) all outliers has a covariance of nothing (zero standard
  // deviations): seen in plumbd on free-running clocks, a resected camera 941 mm off, published
  // as calibrated.
  const int unfit =
      PoorlyFittingCamera(state.problem, state.out.gauge_camera, kMinInlierFraction, reason);
  if (unfit >= 0) return unfit;
  for (int c = 0; c < state.NumCameras(); ++c) {
    const BundleCamera& cam = state.problem.cameras[c];
    if (!cam.active) continue;
    const double rel = std::max(cov.StdDev(c, kParamFx) / cam.intrinsics.fx,
                                cov.StdDev(c, kParamFy) / cam.intrinsics.fy);
    if (rel > options.max_relative_focal_stddev && c != state.out.gauge_camera) {
      *reason = "its focal length is uncertain by " + fmt::format("{:.1f}", 100.0 * rel) + " %";
      return c;
    }
  }
  return -1;
}

NetworkFailure CovarianceOfDeterminedCameras(const NetworkCalibrationOptions& options,
                                             PipelineState* state) {
  NetworkCovarianceOptions cov_options;
  cov_options.parameterization = state->bundle_options.parameterization;
  cov_options.camera_names = state->names;
  cov_options.num_threads = state->bundle_options.num_threads;
  for (int attempt = 0;; ++attempt) {
    NetworkStatusOr<NetworkCovariance> cov = ComputeNetworkCovariance(state->problem, cov_options);
    int drop = -1;
    std::string reason;
    if (!cov.ok()) {
      drop = cov.failure().camera;
      reason = cov.status().message();
      if (drop < 0 || drop == state->out.gauge_camera) {
        return NetworkFailure{cov.failure().kind == NetworkFailureKind::kCameraUndetermined
                                  ? NetworkFailureKind::kCameraUndetermined
                                  : NetworkFailureKind::kUndetermined,
                              drop, FailedPrecondition("degenerate data: " + reason)};
      }
    } else {
      drop = UndeterminedCamera(options, *state, *cov, &reason);
      if (drop < 0) {
        state->out.covariance = std::move(*cov);
        state->out.has_covariance = true;
        return NetworkFailure();
      }
    }
    if (attempt >= state->NumCameras()) {
      return NetworkFailure{NetworkFailureKind::kCameraUndetermined, drop,
                            FailedPrecondition("degenerate data: " + reason)};
    }
    state->warnings.push_back("camera '" + state->names[drop] +
                              "' is left uncalibrated: the data do not determine it (" + reason +
                              ")");
    state->problem.cameras[drop].active = false;
    StatusOr<NetworkBundleSummary> bundle =
        SolveNetworkBundle(state->bundle_options, &state->problem);
    if (!bundle.ok()) return NetworkFailure::FromStatus(bundle.status());
    state->out.bundle = *bundle;
    // The repeated solve is the one published: it too must have converged.
    NetworkFailure unconverged = RefuseUnconvergedBundle(*state);
    if (!unconverged.ok()) return unconverged;
  }
}

// --- Stage 4: quality (bundle frame).

NetworkFailure AssessNetworkQuality(const NetworkCalibrationOptions& options,
                                    PipelineState* state) {
  Progress(options, "quality: triangulating beads, coverage, weak parameters");
  QualityOptions quality_options = options.quality;
  if (quality_options.num_threads == 0) {
    quality_options.num_threads = state->bundle_options.num_threads;
  }
  state->out.quality = AssessQuality(state->problem, &state->out.covariance, state->names,
                                     state->sizes, quality_options);
  if (!state->out.quality.degenerate) return NetworkFailure();
  return NetworkFailure{
      NetworkFailureKind::kPlanarSwing, -1,
      FailedPrecondition(
          "degenerate motion: in every hanging the string swung in one plane (or did not "
          "swing), which cannot determine the cameras; swing it in ellipses or circles, not "
          "back and forth along one line")};
}

// --- Stage 5: world frame.

Status FindWorldFrame(PipelineState* state) {
  int first_camera = -1;
  for (int c = 0; c < state->NumCameras() && first_camera < 0; ++c) {
    if (state->problem.cameras[c].active) {
      first_camera = c;
    }
  }
  PLUMB_ASSIGN_OR_RETURN(state->out.world_frame,
                         ComputeWorldFrame(state->problem, first_camera, state->names));
  if (state->out.world_frame.camera_frame) {
    state->warnings.push_back("world frame: " + state->out.world_frame.description);
  }
  return Status::Ok();
}

// --- Stage 6: where to hang the string next, from the covariance (bundle frame) and the world
// frame (the ceiling plane is horizontal in it). Not being able to predict is no failure of the
// calibration: it is logged and the suggestions stay empty.

void SuggestHangings(const NetworkCalibrationOptions& options, PipelineState* state) {
  // A free wand alone has no string to hang.
  if (!state->out.has_covariance || !state->problem.AnyFixed()) {
    return;
  }
  NextHangingInput input;
  input.problem = &state->problem;
  input.covariance = &state->out.covariance;
  input.world_from_bundle = state->out.world_frame.world_from_bundle;
  input.image_sizes = state->sizes;
  input.camera_names = state->names;
  NextHangingOptions next = options.next_hanging;
  if (next.num_threads == 0) {
    next.num_threads = state->bundle_options.num_threads;
  }
  StatusOr<NextHangingResult> result = SuggestNextHangings(input, next);
  if (!result.ok()) {
    PLUMB_LOG(kInfo, kLogCategory)
        << "no suggestion where to hang the string next: " << result.status().message();
    return;
  }
  PLUMB_LOG(kDebug, kLogCategory) << "next hanging: " << result->summary.message;
  state->out.next_hangings = std::move(*result);
}

// --- Stage 7: the problem into the world frame. Returns every camera's cam_from_bundle (for
// the pose covariances).

std::vector<Rigid3d> MoveToWorldFrame(PipelineState* state) {
  BundleProblem& problem = state->problem;
  std::vector<Rigid3d> cam_from_bundle;
  for (const BundleCamera& cam : problem.cameras) cam_from_bundle.push_back(cam.cam_from_world);
  TransformBundleProblem(state->out.world_frame.world_from_bundle, &problem);
  return cam_from_bundle;
}

// --- Stage 8: the Calibration.

// A camera left out of the bundle, with the reason.
CameraCalibration UncalibratedCamera(int c, PipelineState* state) {
  const CameraInit& start = state->starts[c];
  CameraCalibration cc;
  cc.camera = state->dataset.rig.cameras[c];
  cc.calibrated = false;
  cc.intrinsics = start.calibrated ? start.intrinsics : CameraIntrinsics();
  cc.rms_px = 0.0;
  std::string why;
  if (start.num_instants_seen == 0) {
    why = "it saw no bead";
  } else if (state->problem.AnyFree()) {
    why =
        start.calibrated ? "it shares too few instants with the calibrated cameras" : start.message;
    state->out.disconnected_cameras.push_back(c);
  } else if (start.calibrated) {
    why =
        "it shares too few instants with the calibrated cameras to be posed "
        "(disconnected); its intrinsics are its single-camera estimate";
    state->out.disconnected_cameras.push_back(c);
  } else {
    why = "the 1D method could not start it (" + start.message +
          ") and it shares too few instants with the calibrated cameras for resection";
    state->out.disconnected_cameras.push_back(c);
  }
  cc.warnings.push_back("camera '" + state->names[c] + "' is not calibrated: " + why);
  for (const std::string& w : cc.warnings) state->warnings.push_back(w);
  for (double& s : cc.intrinsics_stddev) s = std::nan("");
  for (double& s : cc.distortion_stddev) s = std::nan("");
  cc.pose_covariance.setConstant(std::nan(""));
  return cc;
}

// The timing of camera c: its clock offset (0 for the time reference) and line delay (0 for a
// global shutter, the given delay of a rolling one, or the estimate), with standard deviations;
// NaN where the continuous-time model did not estimate it.
void SetCameraTiming(int c, const PipelineState& state, CameraCalibration* cc) {
  const BundleProblem& p = state.problem;
  const BundleCamera& cam = p.cameras[c];
  const NetworkCovariance& cov = state.out.covariance;
  const bool rolling = cc->camera.shutter == Shutter::kRolling;
  if (!rolling) {
    cc->line_delay_ns = 0.0;
    cc->line_delay_stddev_ns = 0.0;
  } else if (cc->camera.LineDelayGiven()) {
    cc->line_delay_ns = cc->camera.line_delay_ns;
    cc->line_delay_stddev_ns = 0.0;
  }
  if (!p.continuous_time) return;
  if (c == p.time_reference_camera || cam.estimate_time_offset) {
    cc->time_offset_ns = cam.time_offset_ns;
    cc->time_offset_stddev_ns = cov.TimeStdDev(c, kParamTimeOffset);
  }
  if (cam.estimate_line_delay) {
    cc->line_delay_ns = cam.line_delay_ns;
    cc->line_delay_stddev_ns = cov.TimeStdDev(c, kParamLineDelay);
  }
}

// A camera of the bundle, in the world frame; `cam_from_bundle` is its pose before the move.
CameraCalibration CalibratedCamera(int c, const PipelineState& state,
                                   const Rigid3d& cam_from_bundle) {
  const NetworkCalibrationResult& out = state.out;
  const CameraQuality& q = out.quality.cameras[c];
  CameraCalibration cc;
  cc.camera = state.dataset.rig.cameras[c];
  cc.calibrated = true;
  cc.intrinsics = state.problem.cameras[c].intrinsics;
  cc.cam_from_world = state.problem.cameras[c].cam_from_world;
  for (int k = 0; k < kNumIntrinsicParams; ++k) {
    cc.intrinsics_stddev[k] = out.covariance.StdDev(c, kParamFx + k);
  }
  for (int k = 0; k < kNumDistortionParams; ++k) {
    cc.distortion_stddev[k] = out.covariance.StdDev(c, kParamK1 + k);
  }
  // Pose covariance in world axes (world frame held fixed relative to the gauge camera).
  const Rigid3d bundle_from_world = out.world_frame.world_from_bundle.Inverse();
  const Eigen::Vector3d a = cam_from_bundle.rotation * bundle_from_world.translation;
  Eigen::Matrix<double, 6, 6> j = Eigen::Matrix<double, 6, 6>::Identity();
  j.block<3, 3>(3, 0) = -CrossProductMatrix(a);
  cc.pose_covariance = j * out.covariance.PoseCovariance(c) * j.transpose();
  SetCameraTiming(c, state, &cc);
  cc.rms_px = q.rms_px;
  cc.num_observations = q.num_observations;
  cc.num_outliers = q.num_outliers;
  cc.num_instants = q.num_instants;
  cc.coverage = q.coverage;
  cc.warnings = q.warnings;
  return cc;
}

// "camera 'c' is the weakest (fx, k1 weak, coverage 30 %): hang the string next from (x, y, z)
// m (world frame, on the ceiling): predicted mean camera-centre sd ... mm (now ... mm), worst
// ... mm (now ... mm), gaining most: 'a', 'b'; next best (...), (...)".
std::string NextHangingSentence(const std::string& weakest, const CameraQuality& q,
                                const std::vector<SuggestedHanging>& next) {
  auto point = [](const Eigen::Vector3d& p) {
    return fmt::format("({:.2f}, {:.2f}, {:.2f})", p.x(), p.y(), p.z());
  };
  const SuggestedHanging& best = next.front();
  std::ostringstream os;
  os << "camera '" << weakest << "' is the weakest (";
  for (size_t k = 0; k < q.weak_parameters.size(); ++k) {
    os << (k ? ", " : "") << q.weak_parameters[k];
  }
  os << " weak, coverage " << fmt::format("{:.0f}", 100.0 * q.coverage)
     << " %): hang the string next from " << point(best.fixed_point_world)
     << " m (world frame, on the ceiling): predicted mean camera-centre sd "
     << fmt::format(
            "{:.2f} mm (now {:.2f} mm), worst {:.2f} mm (now {:.2f} mm)",
            1e3 * best.predicted_mean_center_stddev_m, 1e3 * best.current_mean_center_stddev_m,
            1e3 * best.predicted_max_center_stddev_m, 1e3 * best.current_max_center_stddev_m);
  for (size_t k = 0; k < best.cameras_gaining.size(); ++k) {
    os << (k ? ", '" : "; gaining most: '") << best.cameras_gaining[k] << "'";
  }
  for (size_t k = 1; k < next.size(); ++k) {
    os << (k > 1 ? ", " : "; next best ") << point(next[k].fixed_point_world) << " ("
       << fmt::format("{:.2f}", 1e3 * next[k].predicted_mean_center_stddev_m) << " mm)";
  }
  return os.str();
}

// The warnings after the cameras': quality, bead spacing, the suggestion, and first of all the
// disconnected cameras.
void AddNetworkWarnings(PipelineState* state) {
  const NetworkCalibrationResult& out = state->out;
  std::vector<std::string>& warnings = state->warnings;
  for (const std::string& w : out.quality.warnings) warnings.push_back(w);
  if (out.quality.spacing.num_pairs == 0) {
    warnings.push_back("bead spacing not measured: no bead was seen by two calibrated cameras");
  }
  // Where to hang the string next is a warning when a camera has weakly determined parameters
  // (it is in CALIB.json's suggested_hangings in any case).
  const std::vector<SuggestedHanging>& next = out.next_hangings.suggestions;
  if (out.quality.weakest_camera >= 0 && !next.empty()) {
    warnings.push_back("suggestion: " +
                       NextHangingSentence(state->names[out.quality.weakest_camera],
                                           out.quality.cameras[out.quality.weakest_camera], next));
  }
  if (!out.disconnected_cameras.empty()) {
    std::ostringstream os;
    os << "disconnected cameras (not calibrated):";
    for (size_t k = 0; k < out.disconnected_cameras.size(); ++k) {
      os << (k ? ", '" : " '") << state->names[out.disconnected_cameras[k]] << "'";
    }
    std::vector<char> timed(state->NumCameras(), 0);
    for (const BeadPoint& p : state->dataset.points) {
      if (p.time_ns >= 0) timed[p.camera.value()] = 1;
    }
    for (int c : out.disconnected_cameras) {
      if (timed[c]) continue;
      os << "; without time_ns a camera's frames are related to the others' only by equal "
            "instant numbers (free-running cameras that count their own frames need the time_ns "
            "column)";
      break;
    }
    warnings.insert(warnings.begin(), os.str());
  }
}

// "calibrated 7 of 8 cameras from ... beads at ... instants (... outliers), rms ... px, ...".
std::string CalibrationMessage(const Calibration& cal, const BeadSpacingStats& spacing,
                               int calibrated) {
  std::ostringstream msg;
  msg << "calibrated " << calibrated << " of " << cal.cameras.size() << " cameras from "
      << cal.num_observations << " beads at " << cal.num_instants << " instants ("
      << cal.num_outliers << " outliers), rms " << fmt::format("{:.3f}", cal.rms_px) << " px";
  if (spacing.num_pairs > 0) {
    msg << ", bead spacing " << fmt::format("{:.3f}", cal.bead_spacing_error_pct) << " % ("
        << fmt::format("{:.2f}", cal.bead_spacing_error_mm) << " mm rms)";
  }
  return msg.str();
}

void AssembleCalibration(const std::vector<Rigid3d>& cam_from_bundle, PipelineState* state) {
  const NetworkCalibrationResult& out = state->out;
  Calibration& cal = state->out.calibration;
  cal.created_unix_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
  cal.calibration_id = "network-" + std::to_string(cal.created_unix_ns);
  for (char s : state->problem.ObservedInstants()) cal.num_instants += s;
  cal.num_observations = out.bundle.num_inliers;
  cal.num_outliers = out.bundle.num_outliers;
  cal.rms_px = out.quality.rms_px;
  int calibrated = 0;
  for (int c = 0; c < state->NumCameras(); ++c) {
    if (state->problem.cameras[c].active) {
      cal.cameras.push_back(CalibratedCamera(c, *state, cam_from_bundle[c]));
      ++calibrated;
    } else {
      cal.cameras.push_back(UncalibratedCamera(c, state));
    }
  }
  // Fixed points in the order of the hanging ids (the bundle's order); a free wand's hanging has
  // none (it is left out).
  for (size_t h = 0; h < state->problem.fixed_points.size(); ++h) {
    if (!state->problem.IsFree(static_cast<int>(h))) {
      cal.fixed_points_world.push_back(state->problem.fixed_points[h]);
    }
  }
  cal.world_frame = out.world_frame.description + "; pose uncertainties are relative to camera '" +
                    state->names[out.gauge_camera] + "' (the gauge of the bundle adjustment)";
  if (state->problem.continuous_time && state->problem.time_reference_camera >= 0) {
    cal.world_frame += "; times are on the clock of camera '" +
                       state->names[state->problem.time_reference_camera] +
                       "' (time_offset_ns 0): an observation happened at its frame's time_ns + "
                       "time_offset_ns + line_delay_ns x image row";
  }
  const bool spacing = out.quality.spacing.num_pairs > 0;
  cal.bead_spacing_error_pct = spacing ? out.quality.spacing.std_over_mean_pct : std::nan("");
  cal.bead_spacing_error_mm = spacing ? out.quality.spacing.rms_error_mm : std::nan("");
  cal.suggested_hangings = out.next_hangings.suggestions;
  AddNetworkWarnings(state);
  cal.warnings = state->warnings;
  cal.success = calibrated > 0;
  cal.message = CalibrationMessage(cal, out.quality.spacing, calibrated);
}

}  // namespace

Status NetworkCalibrationOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(init.Check());
  PLUMB_RETURN_IF_ERROR(wand_init.Check());
  PLUMB_RETURN_IF_ERROR(quality.Check());
  PLUMB_RETURN_IF_ERROR(next_hanging.Check());
  if (min_resection_instants < 0) {
    return InvalidArgument("NetworkCalibrationOptions.min_resection_instants must be >= 0");
  }
  if (!(max_relative_focal_stddev > 0.0)) {
    return InvalidArgument("NetworkCalibrationOptions.max_relative_focal_stddev must be > 0");
  }
  return Status::Ok();
}

NetworkStatusOr<NetworkCalibrationResult> CalibrateNetwork(
    const Dataset& dataset, const NetworkCalibrationOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(dataset.Check());
  Dataset regrouped;
  StatusOr<CoarseOffsets> offsets = GroupByTime(options, dataset, &regrouped);
  if (!offsets.ok()) return NetworkFailure::FromStatus(offsets.status());
  if (!offsets->applied) regrouped = Dataset();  // The copy is not used: free it for the solve.
  PipelineState state(offsets->applied ? regrouped : dataset);
  NetworkCalibrationResult& out = state.out;
  StageClock clock;
  state.coarse = std::move(*offsets);
  if (state.coarse.applied) state.warnings.push_back(RegroupedMessage(state));
  for (const std::string& w : state.coarse.set_apart) state.warnings.push_back(w);

  NetworkFailure failure = Initialize(options, &state);
  if (!failure.ok()) return failure;
  out.init_seconds = clock.Lap();
  failure = RefusePlanarSwing(options.quality, state.problem);
  if (!failure.ok()) return failure;

  PLUMB_RETURN_IF_ERROR(BundleWithResection(options, &state));
  out.bundle_seconds = clock.Lap();
  failure = RefuseUnconvergedBundle(state);
  if (!failure.ok()) return failure;

  failure = CovarianceOfDeterminedCameras(options, &state);
  if (!failure.ok()) return failure;
  out.covariance_seconds = clock.Lap();

  failure = AssessNetworkQuality(options, &state);
  if (!failure.ok()) return failure;
  out.quality_seconds = clock.Lap();

  PLUMB_RETURN_IF_ERROR(FindWorldFrame(&state));
  SuggestHangings(options, &state);
  out.next_hanging_seconds = clock.Lap();
  const std::vector<Rigid3d> cam_from_bundle = MoveToWorldFrame(&state);
  AssembleCalibration(cam_from_bundle, &state);

  out.problem = std::move(state.problem);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Progress(options, out.calibration.message);
  return std::move(out);
}

}  // namespace plumb
