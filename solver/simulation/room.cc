// SPDX-License-Identifier: Apache-2.0
// Generation of the ring of cameras, the world frame, and exact projection with visibility.
#include "solver/simulation/room.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <set>

#include "solver/math/constants.h"
#include "solver/simulation/random.h"

namespace plumb::sim {
namespace {

bool FiniteNonNegative(double x) { return std::isfinite(x) && x >= 0.0; }

}  // namespace

Status RoomOptions::Check() const {
  if (num_cameras < 1 || num_cameras > 256) {
    return InvalidArgument("room: num_cameras must be in 1..256, got " +
                           std::to_string(num_cameras));
  }
  if (!(ring_radius_m > 0.0) || !std::isfinite(ring_radius_m)) {
    return InvalidArgument("room: ring_radius_m must be positive, got " +
                           std::to_string(ring_radius_m));
  }
  if (!std::isfinite(ring_height_m) || !ring_center_in_room.allFinite() ||
      !std::isfinite(start_azimuth_deg)) {
    return InvalidArgument("room: ring_height_m, ring_center and start_azimuth_deg must be finite");
  }
  if (look_at_in_room && !look_at_in_room->allFinite()) {
    return InvalidArgument("room: look_at must be finite");
  }
  if (image_width < 2 || image_height < 2 || image_width > 65536 || image_height > 65536 ||
      static_cast<int64_t>(image_width) * image_height > kMaxImagePixels) {
    return InvalidArgument(
        "room: image size must be in 2..65536 pixels and at most 100 "
        "megapixels, got " +
        std::to_string(image_width) + "x" + std::to_string(image_height));
  }
  if (!(focal_length_px > 0.0) || !std::isfinite(focal_length_px)) {
    return InvalidArgument("room: focal_length_px must be positive, got " +
                           std::to_string(focal_length_px));
  }
  if (!FiniteNonNegative(focal_variation) || focal_variation >= 0.5 ||
      !FiniteNonNegative(aspect_variation) || aspect_variation >= 0.5 ||
      !FiniteNonNegative(principal_point_variation_px)) {
    return InvalidArgument(
        "room: focal_variation and aspect_variation must be in [0, 0.5), "
        "principal_point_variation_px >= 0");
  }
  for (int i = 0; i < kNumDistortionParams; ++i) {
    if (!std::isfinite(distortion[i]) || !FiniteNonNegative(distortion_variation[i])) {
      return InvalidArgument("room: distortion[" + std::to_string(i) +
                             "] must be finite and its variation >= 0");
    }
  }
  if (!FiniteNonNegative(azimuth_jitter_deg) || !FiniteNonNegative(position_jitter_m) ||
      !FiniteNonNegative(look_at_jitter_m) || !FiniteNonNegative(roll_jitter_deg)) {
    return InvalidArgument("room: placement jitters must be finite and >= 0");
  }
  if (!(frame_rate_hz > 0.0) || !std::isfinite(frame_rate_hz)) {
    return InvalidArgument("room: frame_rate_hz must be positive, got " +
                           std::to_string(frame_rate_hz));
  }
  if (!(exposure_us > 0.0) || exposure_us * 1e-6 > 1.0 / frame_rate_hz) {
    return InvalidArgument("room: exposure_us must be positive and at most one frame period, got " +
                           std::to_string(exposure_us));
  }
  if (time_offset_spread_ns < 0 || timestamp_bias_spread_ns < 0 ||
      !FiniteNonNegative(capture_jitter_ns) || !FiniteNonNegative(timestamp_jitter_ns)) {
    return InvalidArgument(
        "room: time_offset_spread_ns, timestamp_bias_spread_ns and the jitters must be >= 0");
  }
  if (!FiniteNonNegative(line_delay_ns) || line_delay_ns * image_height > 1e9 / frame_rate_hz) {
    return InvalidArgument(
        "room: line_delay_ns must be >= 0 and its readout (line delay x image height) at most "
        "one frame period, got " +
        std::to_string(line_delay_ns));
  }
  if (!(drop_probability >= 0.0 && drop_probability < 1.0)) {
    return InvalidArgument("room: drop_probability must be in [0, 1), got " +
                           std::to_string(drop_probability));
  }
  std::set<int> seen;
  for (size_t k = 0; k < overrides.size(); ++k) {
    const CameraOverride& o = overrides[k];
    const std::string where = "room: overrides[" + std::to_string(k) + "]";
    if (o.index < 0 || o.index >= num_cameras) {
      return OutOfRange(where + ".index " + std::to_string(o.index) + " is not in 0.." +
                        std::to_string(num_cameras - 1));
    }
    if (!seen.insert(o.index).second) {
      return InvalidArgument(where + ": camera " + std::to_string(o.index) + " overridden twice");
    }
    const int64_t w = o.width.value_or(image_width), h = o.height.value_or(image_height);
    if (w < 2 || h < 2 || w > 65536 || h > 65536 || w * h > kMaxImagePixels) {
      return InvalidArgument(where +
                             ": image size must be in 2..65536 pixels and at most 100 "
                             "megapixels");
    }
    if ((o.fx && !(*o.fx > 0.0)) || (o.fy && !(*o.fy > 0.0))) {
      return InvalidArgument(where + ": focal lengths must be positive");
    }
    if ((o.frame_rate_hz && !(*o.frame_rate_hz > 0.0)) ||
        (o.exposure_us && !(*o.exposure_us > 0.0))) {
      return InvalidArgument(where + ": frame_rate_hz and exposure_us must be positive");
    }
    if (o.line_delay_ns && !FiniteNonNegative(*o.line_delay_ns)) {
      return InvalidArgument(where + ": line_delay_ns must be >= 0");
    }
    if (o.drop_probability && !(*o.drop_probability >= 0.0 && *o.drop_probability < 1.0)) {
      return InvalidArgument(where + ": drop_probability must be in [0, 1)");
    }
    if (o.id && o.id->empty()) return InvalidArgument(where + ": id is empty");
  }
  return Status::Ok();
}

Rigid3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target, double roll_rad) {
  const Eigen::Vector3d z = (target - center).normalized();
  // Image "down" is as close to -Z (gravity) as possible.
  Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
  down -= down.dot(z) * z;
  if (down.norm() < 1e-9) {  // Looking straight up or down: pick any perpendicular.
    down = z.unitOrthogonal();
  }
  const Eigen::Vector3d y = down.normalized();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d world_from_cam;
  world_from_cam.col(0) = x;
  world_from_cam.col(1) = y;
  world_from_cam.col(2) = z;
  const Eigen::Matrix3d roll = Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).matrix();
  const Eigen::Matrix3d cam_from_world = roll * world_from_cam.transpose();
  Eigen::Quaterniond q(cam_from_world);
  q.normalize();
  return Rigid3d(q, -(q * center));
}

Rigid3d WorldFromRoom(const Eigen::Vector3d& first_fixed_point_in_room,
                      const Eigen::Vector3d& first_camera_center_in_room) {
  const Eigen::Vector3d d = first_camera_center_in_room - first_fixed_point_in_room;
  const double azimuth = std::hypot(d.x(), d.y()) > 1e-12 ? std::atan2(d.y(), d.x()) : 0.0;
  const Eigen::Quaterniond r(Eigen::AngleAxisd(-azimuth, Eigen::Vector3d::UnitZ()));
  return Rigid3d(r, -(r * first_fixed_point_in_room));
}

double MaxMonotonicRadius(const std::array<double, kNumDistortionParams>& dist) {
  const double k1 = dist[kK1], k2 = dist[kK2], k3 = dist[kK3];
  constexpr double kMax = 10.0;
  constexpr double kStep = 1e-3;
  for (double r = 0.0; r < kMax; r += kStep) {
    const double r2 = r * r;
    const double slope = 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2 + 7.0 * k3 * r2 * r2 * r2;
    if (slope <= 0.0) return std::max(0.0, r - kStep);
  }
  return kMax;
}

StatusOr<std::vector<SimCamera>> MakeRoomCameras(const RoomOptions& options,
                                                 const Eigen::Vector3d& default_look_at_in_room,
                                                 uint64_t seed) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  std::vector<SimCamera> cameras;
  const Eigen::Vector3d look_at = options.look_at_in_room.value_or(default_look_at_in_room);
  for (int i = 0; i < options.num_cameras; ++i) {
    // One stream per camera: overriding one camera leaves the others unchanged.
    std::mt19937_64 rng = MakeRng(seed, RandomStream::kRoom, static_cast<uint64_t>(i));
    auto jitter = [&rng](double amplitude) { return Uniform(rng, -amplitude, amplitude); };
    SimCamera c;
    c.info.id = options.id_prefix + std::to_string(i);
    c.info.width = options.image_width;
    c.info.height = options.image_height;
    CameraIntrinsics& k = c.intrinsics;
    k.fx = options.focal_length_px * (1.0 + jitter(options.focal_variation));
    k.fy = k.fx * (1.0 + jitter(options.aspect_variation));
    const double pp_u = jitter(options.principal_point_variation_px);
    const double pp_v = jitter(options.principal_point_variation_px);
    k.skew = 0.0;
    for (int j = 0; j < kNumDistortionParams; ++j) {
      k.dist[j] = options.distortion[j] + jitter(options.distortion_variation[j]);
    }
    const double azimuth = (options.start_azimuth_deg + 360.0 * i / options.num_cameras +
                            jitter(options.azimuth_jitter_deg)) *
                           kDegToRad;
    Eigen::Vector3d center(
        options.ring_center_in_room.x() + options.ring_radius_m * std::cos(azimuth),
        options.ring_center_in_room.y() + options.ring_radius_m * std::sin(azimuth),
        options.ring_height_m);
    center += Eigen::Vector3d(jitter(options.position_jitter_m), jitter(options.position_jitter_m),
                              jitter(options.position_jitter_m));
    Eigen::Vector3d target = look_at + Eigen::Vector3d(jitter(options.look_at_jitter_m),
                                                       jitter(options.look_at_jitter_m),
                                                       jitter(options.look_at_jitter_m));
    double roll = jitter(options.roll_jitter_deg) * kDegToRad;
    c.frame_rate_hz = options.frame_rate_hz;
    c.exposure_us = options.exposure_us;
    c.time_offset_ns = options.time_offset_ns;
    if (options.time_offset_spread_ns > 0) {
      c.time_offset_ns += static_cast<int64_t>(
          std::llround(jitter(static_cast<double>(options.time_offset_spread_ns))));
    }
    c.capture_jitter_ns = options.capture_jitter_ns;
    c.timestamp_bias_ns = options.timestamp_bias_ns;
    if (options.timestamp_bias_spread_ns > 0) {
      c.timestamp_bias_ns += static_cast<int64_t>(
          std::llround(jitter(static_cast<double>(options.timestamp_bias_spread_ns))));
    }
    c.timestamp_jitter_ns = options.timestamp_jitter_ns;
    c.line_delay_ns = options.line_delay_ns;
    c.drop_probability = options.drop_probability;

    for (const CameraOverride& o : options.overrides) {
      if (o.index != i) continue;
      if (o.id) c.info.id = *o.id;
      if (o.width) c.info.width = *o.width;
      if (o.height) c.info.height = *o.height;
      if (o.fx) k.fx = *o.fx;
      if (o.fy) k.fy = *o.fy;
      if (o.skew) k.skew = *o.skew;
      if (o.dist) k.dist = *o.dist;
      if (o.position_in_room) center = *o.position_in_room;
      if (o.look_at_in_room) target = *o.look_at_in_room;
      if (o.roll_deg) roll = *o.roll_deg * kDegToRad;
      if (o.frame_rate_hz) c.frame_rate_hz = *o.frame_rate_hz;
      if (o.exposure_us) c.exposure_us = *o.exposure_us;
      if (o.time_offset_ns) c.time_offset_ns = *o.time_offset_ns;
      if (o.line_delay_ns) c.line_delay_ns = *o.line_delay_ns;
      if (o.drop_probability) c.drop_probability = *o.drop_probability;
    }
    if (c.line_delay_ns > 0.0) c.info.shutter = Shutter::kRolling;
    // The principal point follows the (possibly overridden) image size unless given.
    k.cx = 0.5 * (c.info.width - 1) + pp_u;
    k.cy = 0.5 * (c.info.height - 1) + pp_v;
    for (const CameraOverride& o : options.overrides) {
      if (o.index != i) continue;
      if (o.cx) k.cx = *o.cx;
      if (o.cy) k.cy = *o.cy;
    }
    if ((target - center).norm() < 1e-6) {
      return InvalidArgument("room: camera " + c.info.id +
                             " looks at its own centre (look_at equals the camera position)");
    }
    if (c.exposure_us * 1e-6 > 1.0 / c.frame_rate_hz) {
      return InvalidArgument("room: camera " + c.info.id +
                             ": exposure_us is longer than one frame period");
    }
    c.cam_from_world = LookAt(center, target, roll);
    c.max_valid_radius = MaxMonotonicRadius(k.dist);
    cameras.push_back(c);
  }
  std::set<std::string> ids;
  for (const SimCamera& c : cameras) {
    if (!ids.insert(c.info.id).second) {
      return InvalidArgument("room: camera id '" + c.info.id + "' appears twice");
    }
  }
  return cameras;
}

PointProjection ProjectToCamera(const SimCamera& camera, const Eigen::Vector3d& point_in_world) {
  PointProjection p;
  const Eigen::Vector3d x = camera.cam_from_world * point_in_world;
  p.depth_m = x.z();
  p.in_front = x.z() > 0.0;
  if (!p.in_front) return p;
  const double r = std::hypot(x.x() / x.z(), x.y() / x.z());
  if (!(r <= camera.max_valid_radius)) return p;
  if (!camera.intrinsics.Project(x, &p.uv)) return p;
  p.projectable = true;
  p.in_image = p.uv.x() >= -0.5 && p.uv.x() <= camera.info.width - 0.5 && p.uv.y() >= -0.5 &&
               p.uv.y() <= camera.info.height - 0.5;
  return p;
}

}  // namespace plumb::sim
