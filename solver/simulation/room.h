// SPDX-License-Identifier: Apache-2.0
// The simulated capture room: cameras on a ring looking at the swing volume, each with its own
// intrinsics, OpenCV distortion, image size, frame rate, exposure and clock behaviour, and the
// exact projection of world points into them (with visibility).
//
// Frames. The user describes the room in a *room frame*: metres, +Z up (against gravity), e.g.
// the floor centre as origin. The simulator reports everything in the *world frame* that the
// network solver also produces: origin at the first fixed point, +Z against gravity, +X towards
// the first camera's centre projected on the horizontal plane (see WorldFromRoom()).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "solver/camera_model.h"
#include "solver/dataset.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb::sim {

// One simulated camera with its exact ground truth.
struct SimCamera {
  CameraInfo info;              // id, image width and height.
  CameraIntrinsics intrinsics;  // K and OpenCV distortion k1 k2 p1 p2 k3.
  Rigid3d cam_from_world;       // x_cam = R x_world + t (or cam_from_room inside MakeRoom()).
  double frame_rate_hz = 30.0;  // Free-running rate of the renderer/backend.
  double exposure_us = 3000.0;  // Exposure time (motion blur of the renderer).
  // Clock behaviour (for the synchronizer). The exposure of instant k is centred at
  //   nominal_k + time_offset_ns + N(0, capture_jitter_ns)
  // and the camera reports it as that time + timestamp_bias_ns + N(0, timestamp_jitter_ns).
  int64_t time_offset_ns = 0;
  double capture_jitter_ns = 0.0;
  int64_t timestamp_bias_ns = 0;
  double timestamp_jitter_ns = 0.0;
  // Rolling shutter: row r is exposed line_delay_ns * r after row 0 (whose exposure centre is the
  // capture time above); 0 = a global shutter. MakeRoomCameras marks a camera with a positive
  // delay rolling in `info` (its delay not given: the calibration estimates it).
  double line_delay_ns = 0.0;
  double drop_probability = 0.0;  // Probability that a frame is lost.
  // Largest undistorted normalized radius sqrt(x^2 + y^2) where the radial distortion is still
  // monotonic; farther points are treated as outside the image (the polynomial folds back).
  double max_valid_radius = 10.0;

  Eigen::Vector3d CenterInWorld() const { return cam_from_world.Inverse().translation; }
};

// Largest simulated sensor, pixels (keeps a renderer's memory bounded).
constexpr int64_t kMaxImagePixels = 100'000'000;

// Optional per-camera settings that replace the ring's generated values.
struct CameraOverride {
  int index = 0;  // Camera index in the ring, 0 .. num_cameras-1.
  std::optional<std::string> id;
  std::optional<int> width;
  std::optional<int> height;
  std::optional<double> fx, fy, cx, cy, skew;
  std::optional<std::array<double, kNumDistortionParams>> dist;
  std::optional<Eigen::Vector3d> position_in_room;  // Camera centre, room frame, metres.
  std::optional<Eigen::Vector3d> look_at_in_room;   // Point on the optical axis, room frame.
  std::optional<double> roll_deg;                   // Rotation about the optical axis.
  std::optional<double> frame_rate_hz;
  std::optional<double> exposure_us;
  std::optional<int64_t> time_offset_ns;
  std::optional<double> line_delay_ns;
  std::optional<double> drop_probability;
};

struct RoomOptions {
  // Number of cameras on the ring.
  int num_cameras = 8;
  // Ring radius (horizontal distance of the cameras from the ring axis), metres.
  double ring_radius_m = 2.0;
  // Height of the camera centres in the room frame, metres.
  double ring_height_m = 2.2;
  // Ring axis (a vertical line) through this horizontal point of the room frame, metres.
  Eigen::Vector2d ring_center_in_room{0.0, 0.0};
  // Azimuth of camera 0 around the ring axis, degrees from room +X towards +Y.
  double start_azimuth_deg = 0.0;
  // Point every camera looks at, room frame; unset = the centre of the swing volume (below the
  // first fixed point, at 55 % of the string length).
  std::optional<Eigen::Vector3d> look_at_in_room;
  // Nominal image size and focal length, pixels (fy = fx * (1 + aspect variation)).
  int image_width = 1280;
  int image_height = 1024;
  double focal_length_px = 1300.0;
  // Per-camera variations, each drawn uniformly in [-value, +value].
  double focal_variation = 0.03;    // Relative, of fx.
  double aspect_variation = 0.002;  // Relative, fy / fx - 1.
  double principal_point_variation_px = 8.0;
  // Nominal distortion k1 k2 p1 p2 k3 and its per-camera variation.
  std::array<double, kNumDistortionParams> distortion{-0.12, 0.05, 0.0, 0.0, 0.0};
  std::array<double, kNumDistortionParams> distortion_variation{0.03, 0.02, 2e-4, 2e-4, 0.0};
  // Placement variations: along the ring (degrees), of the centre (metres), of the aim point
  // (metres) and about the optical axis (degrees).
  double azimuth_jitter_deg = 3.0;
  double position_jitter_m = 0.05;
  double look_at_jitter_m = 0.05;
  double roll_jitter_deg = 1.0;
  // Capture settings shared by all cameras.
  double frame_rate_hz = 30.0;
  double exposure_us = 3000.0;
  // Clock behaviour shared by all cameras (see SimCamera), plus a per-camera exposure offset
  // drawn uniformly in [-time_offset_spread_ns, +time_offset_spread_ns] and a per-camera stamp
  // latency drawn uniformly in [-timestamp_bias_spread_ns, +timestamp_bias_spread_ns]: a
  // free-running room has both (its cameras' phases and latencies differ).
  int64_t time_offset_ns = 0;
  int64_t time_offset_spread_ns = 0;
  double capture_jitter_ns = 0.0;
  int64_t timestamp_bias_ns = 0;
  int64_t timestamp_bias_spread_ns = 0;
  double timestamp_jitter_ns = 0.0;
  double line_delay_ns = 0.0;  // Rolling-shutter row delay of every camera (see SimCamera).
  double drop_probability = 0.0;
  // Camera ids are "<id_prefix><index>".
  std::string id_prefix = "cam";
  std::vector<CameraOverride> overrides;

  Status Check() const;
};

// The cameras of the room, cam_from_world holding cam_from_room (room frame), deterministic
// from `seed`. `default_look_at_in_room` is used when options.look_at_in_room is unset.
StatusOr<std::vector<SimCamera>> MakeRoomCameras(const RoomOptions& options,
                                                 const Eigen::Vector3d& default_look_at_in_room,
                                                 uint64_t seed);

// The world frame of plumb expressed from the room frame: origin at `first_fixed_point_in_room`,
// +Z = room +Z (against gravity), +X towards `first_camera_center_in_room` projected on the
// horizontal plane (room +X when the camera is straight above or below the fixed point).
Rigid3d WorldFromRoom(const Eigen::Vector3d& first_fixed_point_in_room,
                      const Eigen::Vector3d& first_camera_center_in_room);

// cam_from_<frame> for a camera at `center` looking at `target` with image "up" as close to +Z
// as possible, rotated by `roll_rad` about the optical axis (x right, y down, z forward).
Rigid3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target, double roll_rad);

// The largest normalized radius where r (1 + k1 r^2 + k2 r^4 + k3 r^6) still increases (capped
// at 10).
double MaxMonotonicRadius(const std::array<double, kNumDistortionParams>& dist);

// The exact image of a world point in one camera.
struct PointProjection {
  Eigen::Vector2d uv{0.0, 0.0};  // Pixel, OpenCV convention; meaningful when `projectable`.
  double depth_m = 0.0;          // Z of the point in the camera frame.
  bool in_front = false;         // Z > 0.
  bool projectable = false;      // In front and within the distortion's valid radius.
  // Inside the image: projectable and -0.5 <= u <= width - 0.5, -0.5 <= v <= height - 0.5 (the
  // outer edges of the border pixels).
  bool in_image = false;
};
PointProjection ProjectToCamera(const SimCamera& camera, const Eigen::Vector3d& point_in_world);

}  // namespace plumb::sim
