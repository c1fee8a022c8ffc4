// SPDX-License-Identifier: Apache-2.0
// The geometric simulator: world frame, hangings, string motion and exact per-instant ground truth.
#include "solver/simulation/scene.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "solver/math/constants.h"
#include "solver/simulation/random.h"

namespace plumb::sim {
namespace {

int64_t SecondsToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

}  // namespace

const char* MotionModeName(MotionMode mode) {
  switch (mode) {
    case MotionMode::kSpherical:
      return "spherical";
    case MotionMode::kPlanar:
      return "planar";
    case MotionMode::kRandomDirections:
      return "random_directions";
  }
  return "?";
}

StatusOr<MotionMode> ParseMotionMode(const std::string& name) {
  if (name == "spherical") return MotionMode::kSpherical;
  if (name == "planar") return MotionMode::kPlanar;
  if (name == "random_directions") return MotionMode::kRandomDirections;
  return InvalidArgument("unknown motion mode '" + name +
                         "' (expected spherical, planar or random_directions)");
}

const char* DirectionFrameName(DirectionFrame frame) {
  return frame == DirectionFrame::kWorld ? "world" : "first_camera";
}

StatusOr<DirectionFrame> ParseDirectionFrame(const std::string& name) {
  if (name == "world") return DirectionFrame::kWorld;
  if (name == "first_camera") return DirectionFrame::kFirstCamera;
  return InvalidArgument("unknown direction frame '" + name + "' (expected world or first_camera)");
}

Status MotionOptions::Check() const {
  if (!(gravity_mps2 > 0.0) || !std::isfinite(gravity_mps2)) {
    return InvalidArgument("motion: gravity_mps2 must be positive");
  }
  if (!(equivalent_length_m >= 0.0) || !std::isfinite(equivalent_length_m)) {
    return InvalidArgument("motion: equivalent_length_m must be >= 0 (0 = from the beads)");
  }
  if (!(damping_per_s >= 0.0) || !(push_rate_hz >= 0.0) || !(push_strength_rad_s >= 0.0) ||
      !std::isfinite(damping_per_s) || !std::isfinite(push_rate_hz) ||
      !std::isfinite(push_strength_rad_s)) {
    return InvalidArgument(
        "motion: damping_per_s, push_rate_hz and push_strength_rad_s must be >= 0");
  }
  if (!(max_swing_angle_deg > 0.0 && max_swing_angle_deg <= 90.0)) {
    return InvalidArgument("motion: max_swing_angle_deg must be in (0, 90]");
  }
  if (!(initial_swing_angle_deg >= 0.0 && initial_swing_angle_deg <= max_swing_angle_deg)) {
    return InvalidArgument("motion: initial_swing_angle_deg must be in [0, max_swing_angle_deg]");
  }
  if (!(std::abs(initial_ellipticity) <= 1.0)) {
    return InvalidArgument("motion: initial_ellipticity must be in [-1, 1]");
  }
  if (std::isinf(plane_azimuth_deg)) {
    return InvalidArgument("motion: plane_azimuth_deg must be finite (or NaN for random)");
  }
  if (!(step_s > 0.0 && step_s <= 0.1)) {
    return InvalidArgument("motion: step_s must be in (0, 0.1] seconds");
  }
  if (!std::isfinite(theta_min_rad) || !std::isfinite(theta_max_rad) ||
      !std::isfinite(phi_min_rad) || !std::isfinite(phi_max_rad) || theta_min_rad > theta_max_rad ||
      phi_min_rad > phi_max_rad) {
    return InvalidArgument(
        "motion: theta/phi ranges must be finite with min <= max (random_directions)");
  }
  return Status::Ok();
}

Status SceneOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(room.Check());
  PLUMB_RETURN_IF_ERROR(string.Check().WithContext("string"));
  PLUMB_RETURN_IF_ERROR(motion.Check());
  if (!(bead_radius_m >= 0.0) || !std::isfinite(bead_radius_m)) {
    return InvalidArgument("string: bead_radius_m must be >= 0");
  }
  if (hangings.empty()) return InvalidArgument("hangings: at least one hanging is needed");
  for (size_t h = 0; h < hangings.size(); ++h) {
    if (!hangings[h].fixed_point_in_room.allFinite()) {
      return InvalidArgument("hangings[" + std::to_string(h) + "].fixed_point is not finite");
    }
    if (!(hangings[h].duration_s > 0.0) || !std::isfinite(hangings[h].duration_s)) {
      return InvalidArgument("hangings[" + std::to_string(h) + "].duration_s must be positive");
    }
  }
  if (!string.hanging_motions.empty() && string.hanging_motions.size() != hangings.size()) {
    return InvalidArgument("string: one motion per hanging is needed (" +
                           std::to_string(string.hanging_motions.size()) + " motions, " +
                           std::to_string(hangings.size()) + " hangings)");
  }
  for (size_t h = 0; h < hangings.size(); ++h) {
    if (string.MotionOf(static_cast<int64_t>(h)) != ::plumb::StringMotion::kFree) continue;
    PLUMB_RETURN_IF_ERROR(
        hangings[h].wand.Check().WithContext("hangings[" + std::to_string(h) + "]"));
  }
  if (!(instant_rate_hz > 0.0) || !std::isfinite(instant_rate_hz)) {
    return InvalidArgument("instant_rate_hz must be positive");
  }
  if (motion.mode != MotionMode::kRandomDirections && motion.equivalent_length_m == 0.0 &&
      EquivalentPendulumLength(string.bead_distances_m) <= 0.0) {
    return InvalidArgument("motion: the beads give no pendulum length; set equivalent_length_m");
  }
  return Status::Ok();
}

int SceneOptions::NumInstantsInHanging(int h) const {
  return std::max(1, static_cast<int>(std::lround(hangings[h].duration_s * instant_rate_hz)));
}

int SceneOptions::NumInstants() const {
  int n = 0;
  for (int h = 0; h < static_cast<int>(hangings.size()); ++h) n += NumInstantsInHanging(h);
  return n;
}

void SceneOptions::SetNumInstantsPerHanging(int n) {
  for (HangingOptions& h : hangings) h.duration_s = n / instant_rate_hz;
}

SceneOptions Zhang2004ExperimentOptions(int num_instants, uint64_t seed) {
  SceneOptions o;
  o.seed = seed;
  o.string.bead_distances_m = {0.0, 0.35, 0.70};
  o.bead_radius_m = 0.0;  // Points, as in Zhang (2004), §2.5.7: no bead hides another.
  o.hangings = {HangingOptions{Eigen::Vector3d(0.0, 0.0, 2.5), 1.0}};
  o.instant_rate_hz = 10.0;
  o.SetNumInstantsPerHanging(num_instants);
  o.motion.mode = MotionMode::kRandomDirections;
  o.motion.direction_frame = DirectionFrame::kFirstCamera;
  RoomOptions& r = o.room;
  r.num_cameras = 1;
  r.image_width = 640;
  r.image_height = 480;
  CameraOverride c;
  c.index = 0;
  c.fx = 1000.0;
  c.fy = 1000.0;
  c.cx = 320.0;
  c.cy = 240.0;
  c.skew = 0.0;
  c.dist = std::array<double, kNumDistortionParams>{};
  // Camera axes in the room: x = +X, y (down) = -Z, z (forward) = +Y. The fixed point at
  // (0, 0, 2.5) is then at [0, 0.35, 1.5] in the camera.
  c.position_in_room = Eigen::Vector3d(0.0, -1.5, 2.85);
  c.look_at_in_room = Eigen::Vector3d(0.0, 0.0, 2.85);
  c.roll_deg = 0.0;
  r.overrides = {c};
  return o;
}

StatusOr<std::shared_ptr<const StringMotion>> StringMotion::Create(
    const SceneOptions& options, const std::vector<Eigen::Vector3d>& fixed_points_world,
    const Rigid3d& first_camera_from_world, const Rigid3d& world_from_room) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  if (fixed_points_world.size() != options.hangings.size()) {
    return InvalidArgument("StringMotion: one fixed point per hanging is needed");
  }
  std::shared_ptr<StringMotion> m(new StringMotion());
  m->motion_ = options.motion;
  m->instant_rate_hz_ = options.instant_rate_hz;
  m->seed_ = options.seed;
  m->world_from_first_camera_ = first_camera_from_world.RotationMatrix().transpose();
  m->world_from_room_ = world_from_room;
  const double length = options.motion.equivalent_length_m > 0.0
                            ? options.motion.equivalent_length_m
                            : EquivalentPendulumLength(options.string.bead_distances_m);
  double start = 0.0;
  for (size_t h = 0; h < options.hangings.size(); ++h) {
    Hanging hanging;
    hanging.start_s = start;
    hanging.fixed_point_world = fixed_points_world[h];
    start += options.NumInstantsInHanging(static_cast<int>(h)) / options.instant_rate_hz;
    if (options.string.MotionOf(static_cast<int64_t>(h)) == ::plumb::StringMotion::kFree) {
      hanging.wand = std::make_unique<WandTrajectory>(
          options.hangings[h].wand, options.string.bead_distances_m.back(), options.seed, 2000 + h);
    } else if (options.motion.mode != MotionMode::kRandomDirections) {
      const MotionOptions& mo = options.motion;
      std::mt19937_64 rng = MakeRng(options.seed, RandomStream::kMotion, 1000 + h);
      PendulumOptions po;
      po.gravity_mps2 = mo.gravity_mps2;
      po.equivalent_length_m = length;
      po.damping_per_s = mo.damping_per_s;
      po.push_rate_hz = mo.push_rate_hz;
      po.push_strength_rad_s = mo.push_strength_rad_s;
      po.max_swing_angle_deg = mo.max_swing_angle_deg;
      po.step_s = mo.step_s;
      po.seed = MixSeed(options.seed) ^ MixSeed(h + 17);
      double azimuth = Uniform(rng, 0.0, 2.0 * kPi);
      double ellipticity = mo.initial_ellipticity;
      if (mo.mode == MotionMode::kPlanar) {
        if (!std::isnan(mo.plane_azimuth_deg)) azimuth = mo.plane_azimuth_deg * kDegToRad;
        po.planar = true;
        po.plane_normal = Eigen::Vector3d(-std::sin(azimuth), std::cos(azimuth), 0.0);
        ellipticity = 0.0;
      }
      PLUMB_RETURN_IF_ERROR(po.Check());
      const PendulumState release = ReleaseState(mo.initial_swing_angle_deg * kDegToRad, azimuth,
                                                 ellipticity, mo.gravity_mps2, length);
      hanging.pendulum = std::make_unique<PendulumTrajectory>(po, release);
    }
    m->hangings_.push_back(std::move(hanging));
  }
  return std::shared_ptr<const StringMotion>(m);
}

double StringMotion::HangingStart(int h) const { return hangings_[h].start_s; }

const PendulumTrajectory* StringMotion::Pendulum(int h) const {
  return hangings_[h].pendulum.get();
}

Eigen::Vector3d StringMotion::RandomDirection(int h, int64_t slot) const {
  std::mt19937_64 rng = MakeRng(seed_, RandomStream::kMotion,
                                (static_cast<uint64_t>(h) << 40) + static_cast<uint64_t>(slot));
  const double theta = Uniform(rng, motion_.theta_min_rad, motion_.theta_max_rad);
  const double phi = Uniform(rng, motion_.phi_min_rad, motion_.phi_max_rad);
  const Eigen::Vector3d d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                          std::cos(theta));
  return motion_.direction_frame == DirectionFrame::kFirstCamera ? world_from_first_camera_ * d : d;
}

StringPose StringMotion::PoseAt(double t_s) const {
  int h = 0;
  while (h + 1 < NumHangings() && t_s >= hangings_[h + 1].start_s) ++h;
  StringPose pose;
  pose.hanging = HangingId(h);
  pose.fixed_point_world = hangings_[h].fixed_point_world;
  const double local = t_s - hangings_[h].start_s;
  if (hangings_[h].wand) {
    const WandPose wand = hangings_[h].wand->PoseAt(local);
    pose.fixed_point_world = world_from_room_ * wand.origin_in_room;
    pose.direction_world = world_from_room_.rotation * wand.direction_in_room;
  } else if (hangings_[h].pendulum) {
    pose.direction_world = hangings_[h].pendulum->StateAt(local).direction;
  } else {
    // One direction per instant slot; the small epsilon keeps t = k / rate in slot k.
    const int64_t slot =
        static_cast<int64_t>(std::floor(std::max(0.0, local) * instant_rate_hz_ + 1e-6));
    pose.direction_world = RandomDirection(h, slot);
  }
  return pose;
}

Rig SimulatedScene::MakeRig() const {
  Rig rig;
  for (const SimCamera& c : cameras) rig.cameras.push_back(c.info);
  rig.string = options.string;
  return rig;
}

namespace {

// Bead k seen by `camera` at `pose`, with its disk radius.
BeadProjection ProjectBead(const SimCamera& camera, const StringPose& pose,
                           const BeadString& string, double bead_radius_m, int k) {
  BeadProjection b;
  const PointProjection p = ProjectToCamera(camera, BeadInWorld(pose, string, k));
  static_cast<PointProjection&>(b) = p;
  if (p.in_front) {
    b.radius_px = 0.5 * (camera.intrinsics.fx + camera.intrinsics.fy) * bead_radius_m / p.depth_m;
  }
  return b;
}

// Marks each bead whose centre lies inside a nearer bead's disk occluded.
void MarkOccluded(std::vector<BeadProjection>* beads_ptr) {
  std::vector<BeadProjection>& beads = *beads_ptr;
  const int n = static_cast<int>(beads.size());
  for (int j = 0; j < n; ++j) {
    if (!beads[j].projectable) continue;
    for (int i = 0; i < n; ++i) {
      if (i == j || !beads[i].projectable || !(beads[i].depth_m < beads[j].depth_m)) continue;
      if ((beads[i].uv - beads[j].uv).norm() < beads[i].radius_px) beads[j].occluded = true;
    }
  }
}

}  // namespace

std::vector<BeadProjection> ProjectString(const SimCamera& camera, const StringPose& pose,
                                          const BeadString& string, double bead_radius_m) {
  std::vector<BeadProjection> beads;
  for (int k = 0; k < string.NumBeads(); ++k) {
    beads.push_back(ProjectBead(camera, pose, string, bead_radius_m, k));
  }
  MarkOccluded(&beads);
  return beads;
}

std::vector<BeadProjection> ProjectStringInFrame(const SimCamera& camera,
                                                 const std::function<StringPose(double)>& pose_at,
                                                 double capture_time_s, const BeadString& string,
                                                 double bead_radius_m) {
  const StringPose first = pose_at(capture_time_s);
  if (!(camera.line_delay_ns > 0.0)) {
    return ProjectString(camera, first, string, bead_radius_m);
  }
  // Each fixed-point step shrinks the error by line delay x image row speed (25 us x 500 px/s =
  // 0.0125 for a fast swing): four steps leave far below a micro-pixel.
  constexpr int kIterations = 4;
  std::vector<BeadProjection> beads;
  for (int k = 0; k < string.NumBeads(); ++k) {
    BeadProjection b = ProjectBead(camera, first, string, bead_radius_m, k);
    for (int it = 0; it < kIterations && b.projectable; ++it) {
      const double t = capture_time_s + camera.line_delay_ns * 1e-9 * b.uv.y();
      b = ProjectBead(camera, pose_at(t), string, bead_radius_m, k);
    }
    beads.push_back(b);
  }
  MarkOccluded(&beads);
  return beads;
}

StatusOr<SimulatedScene> BuildScene(const SceneOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  SimulatedScene scene;
  scene.options = options;
  const Eigen::Vector3d first_fixed = options.hangings.front().fixed_point_in_room;
  const double max_distance = options.string.bead_distances_m.back();
  // The swing volume's centre, or the first wand's.
  const Eigen::Vector3d default_look_at =
      options.string.MotionOf(0) == ::plumb::StringMotion::kFree
          ? first_fixed
          : Eigen::Vector3d(first_fixed - Eigen::Vector3d(0, 0, 0.55 * max_distance));
  PLUMB_ASSIGN_OR_RETURN(std::vector<SimCamera> cameras,
                         MakeRoomCameras(options.room, default_look_at, options.seed));
  scene.cameras = std::move(cameras);
  // MakeRoomCameras gives cam_from_room; move everything into the world frame.
  const Rigid3d cam0_from_room = scene.cameras.front().cam_from_world;
  scene.world_from_room = WorldFromRoom(first_fixed, cam0_from_room.Inverse().translation);
  const Rigid3d room_from_world = scene.world_from_room.Inverse();
  for (SimCamera& c : scene.cameras) c.cam_from_world = c.cam_from_world * room_from_world;
  for (const HangingOptions& h : options.hangings) {
    scene.fixed_points_world.push_back(scene.world_from_room * h.fixed_point_in_room);
  }
  scene.fixed_points_world.front() = Eigen::Vector3d::Zero();  // Exactly, not to rounding.
  PLUMB_ASSIGN_OR_RETURN(scene.motion, StringMotion::Create(options, scene.fixed_points_world,
                                                            scene.cameras.front().cam_from_world,
                                                            scene.world_from_room));
  scene.summary.success = true;
  scene.summary.message = "built a room of " + std::to_string(scene.cameras.size()) +
                          " cameras and " + std::to_string(options.hangings.size()) + " hanging(s)";
  return scene;
}

StatusOr<SimulatedScene> SimulateScene(const SceneOptions& options) {
  PLUMB_ASSIGN_OR_RETURN(SimulatedScene scene, BuildScene(options));
  const int num_cameras = scene.NumCameras();
  std::vector<std::mt19937_64> timing_rng;
  for (int c = 0; c < num_cameras; ++c) {
    timing_rng.push_back(MakeRng(options.seed, RandomStream::kTiming, static_cast<uint64_t>(c)));
  }
  scene.summary.visible_beads_per_camera.assign(num_cameras, 0);
  int64_t next_id = 0;
  for (int h = 0; h < static_cast<int>(options.hangings.size()); ++h) {
    const int n = options.NumInstantsInHanging(h);
    const double start = scene.motion->HangingStart(h);
    for (int k = 0; k < n; ++k) {
      SimInstant instant;
      instant.id = InstantId(next_id++);
      instant.hanging = HangingId(h);
      instant.time_s = start + k / options.instant_rate_hz;
      instant.time_ns = options.start_time_ns + SecondsToNs(instant.time_s);
      instant.pose = scene.motion->PoseAt(instant.time_s);
      instant.pose.hanging = HangingId(h);
      for (int b = 0; b < options.string.NumBeads(); ++b) {
        instant.beads_in_world.push_back(BeadInWorld(instant.pose, options.string, b));
      }
      for (int c = 0; c < num_cameras; ++c) {
        const SimCamera& cam = scene.cameras[c];
        std::mt19937_64& rng = timing_rng[c];
        CameraCapture capture;
        // Always draw the same numbers so that one camera's settings never shift another's.
        const double drop_draw = Uniform(rng, 0.0, 1.0);
        const double capture_jitter = Gaussian(rng, cam.capture_jitter_ns);
        const double stamp_jitter = Gaussian(rng, cam.timestamp_jitter_ns);
        capture.dropped = drop_draw < cam.drop_probability;
        const int64_t capture_ns = SecondsToNs(instant.time_s) + cam.time_offset_ns +
                                   static_cast<int64_t>(std::llround(capture_jitter));
        capture.capture_time_s = capture_ns * 1e-9;
        capture.timestamp_ns = options.start_time_ns + capture_ns + cam.timestamp_bias_ns +
                               static_cast<int64_t>(std::llround(stamp_jitter));
        if (capture_ns == SecondsToNs(instant.time_s)) {
          capture.pose = instant.pose;
        } else {
          capture.pose = scene.motion->PoseAt(capture.capture_time_s);
          if (capture.pose.hanging != instant.hanging) {
            // A capture across a re-hanging: keep the instant's string (at its nominal time).
            capture.pose = instant.pose;
          }
        }
        // Rows of a rolling shutter: the string when each bead's row was exposed, within the
        // instant's hanging.
        auto pose_at = [&](double t) {
          const StringPose p = scene.motion->PoseAt(t);
          return p.hanging == instant.hanging ? p : capture.pose;
        };
        capture.beads =
            cam.line_delay_ns > 0.0
                ? ProjectStringInFrame(cam, pose_at, capture.capture_time_s, options.string,
                                       options.bead_radius_m)
                : ProjectString(cam, capture.pose, options.string, options.bead_radius_m);
        if (!capture.dropped) {
          for (const BeadProjection& b : capture.beads) {
            if (b.visible()) ++scene.summary.visible_beads_per_camera[c];
          }
        }
        instant.cameras.push_back(std::move(capture));
      }
      scene.instants.push_back(std::move(instant));
    }
  }
  for (int h = 0; h < scene.motion->NumHangings(); ++h) {
    if (const PendulumTrajectory* p = scene.motion->Pendulum(h)) {
      scene.summary.iterations += p->num_steps();
    }
  }
  scene.summary.num_instants = static_cast<int>(scene.instants.size());
  scene.summary.success = true;
  scene.summary.message = "simulated " + std::to_string(scene.instants.size()) + " instants of " +
                          std::to_string(num_cameras) + " cameras (" +
                          MotionModeName(options.motion.mode) + " motion)";
  return scene;
}

}  // namespace plumb::sim
