// SPDX-License-Identifier: Apache-2.0
// The geometric simulator: a room of cameras, a bead string hanging from one or more fixed
// points (hangings, one after another), its motion, and the exact ground truth of every instant
// (string direction, bead world positions, per-camera capture times, bead image positions and
// visibility). No images: solver tests and benchmarks use this directly; the renderer of
// capture/synthetic draws the same scene.
//
// Usage:
//   sim::SceneOptions options;                 // 8 cameras, 4 beads, a pushed spherical swing
//   options.SetNumInstantsPerHanging(200);
//   StatusOr<sim::SimulatedScene> scene = sim::SimulateScene(options);
//   sim::ObservationOptions noise;  noise.noise_sigma_px = 0.5;   (observation_generator.h)
//   StatusOr<sim::SimulatedObservations> obs = sim::MakeObservations(*scene, noise);
//   // obs->dataset is a plumb::Dataset; scene->cameras hold the true intrinsics and poses.
//
// All positions are in plumb's world frame (room.h): origin at the first fixed point, +Z against
// gravity, +X towards camera 0. Times are seconds since the start of the scene; timestamps are
// CLOCK_REALTIME nanoseconds (start_time_ns + t).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "solver/dataset.h"
#include "solver/ids.h"
#include "solver/math/constants.h"
#include "solver/rigid3.h"
#include "solver/simulation/pendulum.h"
#include "solver/simulation/room.h"
#include "solver/simulation/wand.h"
#include "solver/status.h"

namespace plumb::sim {

enum class MotionMode {
  kSpherical,         // Physical spherical pendulum with damping and random pushes.
  kPlanar,            // Physical pendulum confined to one vertical plane (degenerate data).
  kRandomDirections,  // An independent random direction per instant (Zhang (2004), §2.5.7).
};
const char* MotionModeName(MotionMode mode);  // "spherical", "planar", "random_directions"
StatusOr<MotionMode> ParseMotionMode(const std::string& name);

// Frame in which kRandomDirections samples (theta, phi):
// d = (sin theta cos phi, sin theta sin phi, cos theta).
enum class DirectionFrame {
  kWorld,        // World frame (theta from +Z, i.e. upwards).
  kFirstCamera,  // Camera 0's frame, as in Zhang (2004), §2.5.7 (theta from the optical axis).
};
const char* DirectionFrameName(DirectionFrame frame);  // "world", "first_camera"
StatusOr<DirectionFrame> ParseDirectionFrame(const std::string& name);

struct MotionOptions {
  MotionMode mode = MotionMode::kSpherical;
  // Physical modes (kSpherical, kPlanar).
  double gravity_mps2 = 9.81;
  // Equivalent pendulum length, metres; 0 = from the beads (rigid rod, equal bead masses).
  double equivalent_length_m = 0.0;
  double damping_per_s = 0.01;       // 1/s.
  double push_rate_hz = 0.15;        // Mean rate of random pushes.
  double push_strength_rad_s = 0.8;  // Typical angular-velocity change of a push.
  double max_swing_angle_deg = 40.0;
  // Release of each hanging: angle from the vertical, degrees, and sideways speed as a fraction
  // of a conical pendulum's (0: planar until the first push, 1: circular). The release azimuth
  // is random per hanging.
  double initial_swing_angle_deg = 25.0;
  double initial_ellipticity = 0.4;
  // kPlanar: azimuth of the swing plane in the world frame, degrees from +X; NaN = random.
  double plane_azimuth_deg = std::nan("");
  double step_s = 0.005;  // Integrator step, seconds.
  // kRandomDirections: uniform theta in [theta_min, theta_max], phi in [phi_min, phi_max],
  // radians, in `direction_frame`. Defaults are those of Zhang (2004), §2.5.7 (theta in [pi/6,
  // 5pi/6], phi in [pi, 2pi], camera frame). The direction changes at every instant (1 /
  // instant_rate_hz).
  double theta_min_rad = kPi / 6.0;
  double theta_max_rad = 5.0 * kPi / 6.0;
  double phi_min_rad = kPi;
  double phi_max_rad = 2.0 * kPi;
  DirectionFrame direction_frame = DirectionFrame::kFirstCamera;

  Status Check() const;
};

struct HangingOptions {
  HangingOptions() = default;
  HangingOptions(const Eigen::Vector3d& fixed_point, double duration)
      : fixed_point_in_room(fixed_point), duration_s(duration) {}

  // The fixed point of this hanging in the room frame, metres. A free hanging (string.MotionOf(h)
  // == free: a hand-held wand) has none: its wand.volume_center_in_room stands for it (the world
  // origin when it is the first hanging).
  Eigen::Vector3d fixed_point_in_room{0.0, 0.0, 2.5};
  // How long the string swings from this fixed point (or the wand is waved), seconds.
  double duration_s = 30.0;
  WandMotionOptions wand;  // A free hanging's waving.
};

struct SceneOptions {
  RoomOptions room;
  // Bead distances from the fixed point, metres (a 0 makes the fixed point a visible bead).
  BeadString string{{0.25, 0.5, 0.75, 1.0}, StringMotion::kFixedPoint, {}};
  // Radius of every bead, metres (its image disk; beads hide beads behind them).
  double bead_radius_m = 0.012;
  // The hangings, in recording order; the first fixed point is the world origin.
  std::vector<HangingOptions> hangings{HangingOptions{}};
  MotionOptions motion;
  // Rate of the sampled instants (a synchronized trigger of all cameras), Hz.
  double instant_rate_hz = 10.0;
  // Time of the scene start, CLOCK_REALTIME ns (default 2024-01-01T00:00:00Z).
  int64_t start_time_ns = 1704067200000000000LL;
  uint64_t seed = 1;

  Status Check() const;
  // Instants sampled in hanging h: max(1, round(duration_s * instant_rate_hz)).
  int NumInstantsInHanging(int h) const;
  int NumInstants() const;
  // Sets every hanging's duration to n instants.
  void SetNumInstantsPerHanging(int n);
};

// The simulation of Zhang (2004), §2.5.7: one camera, alpha = beta = 1000, u0 = 320, v0 = 240,
// 640x480, no distortion; a 70 cm stick with the fixed point A at [0, 35, 150] cm in the camera
// frame and beads A (visible fixed point, d = 0), C (d = 0.35) and B (d = 0.70); `num_instants`
// random directions with theta in [pi/6, 5pi/6], phi in [pi, 2pi] in the camera frame.
SceneOptions Zhang2004ExperimentOptions(int num_instants = 100, uint64_t seed = 1);

// Where the string is at one time.
struct StringPose {
  HangingId hanging{0};
  // A free hanging (wand): bead 0's point (distance 0), moving with the wand.
  Eigen::Vector3d fixed_point_world{0.0, 0.0, 0.0};
  Eigen::Vector3d direction_world{0.0, 0.0, -1.0};  // Unit, from the fixed point along the string.
};

// The continuous-time motion of the string through all hangings. Hanging h occupies
// [HangingStart(h), HangingStart(h+1)); the last one continues forever (a long-running backend).
// Thread-safe.
class StringMotion {
 public:
  // Built by BuildScene(); `first_camera_from_world` is used by kRandomDirections in the first
  // camera's frame, `world_from_room` by the free hangings (wands, waved in the room frame).
  static StatusOr<std::shared_ptr<const StringMotion>> Create(
      const SceneOptions& options, const std::vector<Eigen::Vector3d>& fixed_points_world,
      const Rigid3d& first_camera_from_world, const Rigid3d& world_from_room = Rigid3d());

  StringPose PoseAt(double t_s) const;
  int NumHangings() const { return static_cast<int>(hangings_.size()); }
  double HangingStart(int h) const;
  // The pendulum of hanging h (nullptr in kRandomDirections and for a free hanging).
  const PendulumTrajectory* Pendulum(int h) const;

 private:
  struct Hanging {
    double start_s = 0.0;
    Eigen::Vector3d fixed_point_world;
    std::unique_ptr<PendulumTrajectory> pendulum;
    std::unique_ptr<WandTrajectory> wand;  // A free hanging.
  };
  StringMotion() = default;
  Eigen::Vector3d RandomDirection(int h, int64_t slot) const;

  MotionOptions motion_;
  double instant_rate_hz_ = 10.0;
  uint64_t seed_ = 1;
  Eigen::Matrix3d world_from_first_camera_ = Eigen::Matrix3d::Identity();
  Rigid3d world_from_room_;
  std::vector<Hanging> hangings_;
};

// The exact position of bead k: fixed point + distance * direction.
inline Eigen::Vector3d BeadInWorld(const StringPose& pose, const BeadString& string, int k) {
  return pose.fixed_point_world + string.bead_distances_m[k] * pose.direction_world;
}

// One bead as seen by one camera at one capture.
struct BeadProjection : PointProjection {
  double radius_px = 0.0;  // Approximate radius of the bead's image disk, pixels.
  bool occluded = false;   // Its centre lies behind a nearer bead's disk.
  bool visible() const { return in_image && !occluded; }
};

// One camera's frame of one instant.
struct CameraCapture {
  bool dropped = false;               // The frame was lost: the camera reports nothing.
  double capture_time_s = 0.0;        // True centre of the exposure, seconds since the scene start.
  int64_t timestamp_ns = 0;           // What the camera reports (bias and jitter included).
  StringPose pose;                    // The string at capture_time_s.
  std::vector<BeadProjection> beads;  // One per bead of the string.
};

struct SimInstant {
  InstantId id{0};
  HangingId hanging{0};
  double time_s = 0.0;  // Nominal (trigger) time, seconds since the scene start.
  int64_t time_ns = 0;  // start_time_ns + time_s.
  StringPose pose;      // The string at the nominal time.
  std::vector<Eigen::Vector3d> beads_in_world;
  std::vector<CameraCapture> cameras;  // Indexed like SimulatedScene::cameras.
};

struct SimulationSummary {
  bool success = false;
  int64_t iterations = 0;   // Integrator steps of the pendulums.
  double final_cost = 0.0;  // Unused (no optimisation); 0.
  std::string message;
  int num_instants = 0;
  std::vector<int> visible_beads_per_camera;  // Over all instants, dropped frames excluded.
};

struct SimulatedScene {
  SceneOptions options;
  std::vector<SimCamera> cameras;  // Exact intrinsics, distortion, cam_from_world (world frame).
  Rigid3d world_from_room;
  std::vector<Eigen::Vector3d> fixed_points_world;  // One per hanging; the first is the origin.
  std::shared_ptr<const StringMotion> motion;       // Continuous-time motion (renderers).
  std::vector<SimInstant> instants;                 // Empty after BuildScene().
  SimulationSummary summary;

  // The rig of the offline contract (camera ids, image sizes, bead distances).
  Rig MakeRig() const;
  int NumCameras() const { return static_cast<int>(cameras.size()); }
};

// The room, world frame, fixed points and motion, without sampled instants (for renderers that
// draw frames at their own times).
StatusOr<SimulatedScene> BuildScene(const SceneOptions& options);
// BuildScene() plus every instant's exact ground truth, with per-camera capture timing
// (offsets, jitter, drops) drawn from the scene seed.
StatusOr<SimulatedScene> SimulateScene(const SceneOptions& options);

// The beads of the string at `pose` as seen by `camera`, with bead-on-bead occlusion.
std::vector<BeadProjection> ProjectString(const SimCamera& camera, const StringPose& pose,
                                          const BeadString& string, double bead_radius_m);

// The beads as `camera` sees them in the frame whose row 0 is exposed at capture_time_s: with a
// rolling shutter (SimCamera::line_delay_ns > 0) each bead is where the string is when its own
// row is exposed (t = capture_time_s + line_delay * row(t), solved by fixed-point iteration);
// with a global shutter, ProjectString at capture_time_s. `pose_at` gives the string at a time
// (the scene's motion, kept within the instant's hanging). Bead-on-bead occlusion is judged on
// the projections so found.
std::vector<BeadProjection> ProjectStringInFrame(const SimCamera& camera,
                                                 const std::function<StringPose(double)>& pose_at,
                                                 double capture_time_s, const BeadString& string,
                                                 double bead_radius_m);

}  // namespace plumb::sim
