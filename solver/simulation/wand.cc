// SPDX-License-Identifier: Apache-2.0
// Simulation of a free-moving wand in a room of cameras.
#include "solver/simulation/wand.h"

#include <cmath>

#include "solver/math/constants.h"
#include "solver/simulation/random.h"

namespace plumb::sim {

Status WandSimOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(room.Check());
  if (num_instants < 1) return InvalidArgument("WandSimOptions.num_instants must be >= 1");
  BeadString wand;
  wand.bead_distances_m = bead_distances_m;
  wand.motion = StringMotion::kFree;
  PLUMB_RETURN_IF_ERROR(wand.Check().WithContext("WandSimOptions.bead_distances_m"));
  if (!(noise_px >= 0.0) || !volume_half_size_m.allFinite() ||
      !(volume_half_size_m.minCoeff() >= 0.0) || min_cameras < 1) {
    return InvalidArgument(
        "WandSimOptions: noise_px >= 0, a finite half size >= 0 and min_cameras >= 1 are needed");
  }
  return Status::Ok();
}

StatusOr<WandSimulation> SimulateWand(const WandSimOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  WandSimulation sim;
  PLUMB_ASSIGN_OR_RETURN(
      sim.cameras, MakeRoomCameras(options.room, options.volume_center_in_room, options.seed));
  Rig& rig = sim.dataset.rig;
  for (const SimCamera& cam : sim.cameras) rig.cameras.push_back(cam.info);
  rig.string.bead_distances_m = options.bead_distances_m;
  rig.string.motion = StringMotion::kFree;
  std::mt19937_64 motion = MakeRng(options.seed, RandomStream::kMotion);
  std::mt19937_64 noise = MakeRng(options.seed, RandomStream::kObservation);
  const double half_length = 0.5 * options.bead_distances_m.back();
  const int nb = static_cast<int>(options.bead_distances_m.size());
  for (int i = 0; i < options.num_instants; ++i) {
    WandPose pose;
    Eigen::Vector3d centre;
    for (int k = 0; k < 3; ++k) {
      centre[k] = options.volume_center_in_room[k] +
                  Uniform(motion, -options.volume_half_size_m[k], options.volume_half_size_m[k]);
    }
    pose.direction_in_room = RandomUnitVector(motion);
    pose.origin_in_room = centre - half_length * pose.direction_in_room;
    sim.poses.push_back(pose);
    // The cameras that see every bead.
    std::vector<std::vector<Eigen::Vector2d>> seen(sim.cameras.size());
    int num_seeing = 0;
    for (size_t c = 0; c < sim.cameras.size(); ++c) {
      for (int b = 0; b < nb; ++b) {
        const PointProjection proj =
            ProjectToCamera(sim.cameras[c], pose.origin_in_room + options.bead_distances_m[b] *
                                                                      pose.direction_in_room);
        if (!proj.in_image) break;
        seen[c].push_back(proj.uv);
      }
      if (static_cast<int>(seen[c].size()) == nb) ++num_seeing;
    }
    if (num_seeing < options.min_cameras) continue;
    for (size_t c = 0; c < sim.cameras.size(); ++c) {
      if (static_cast<int>(seen[c].size()) != nb) continue;
      for (int b = 0; b < nb; ++b) {
        BeadPoint p;
        p.camera = CameraIndex(static_cast<int>(c));
        p.instant = InstantId(i);
        p.bead = b;
        p.uv = seen[c][b] + Eigen::Vector2d(Gaussian(noise, options.noise_px),
                                            Gaussian(noise, options.noise_px));
        sim.dataset.points.push_back(p);
      }
    }
  }
  return sim;
}

Status WandMotionOptions::Check() const {
  if (!volume_center_in_room.allFinite() || !volume_half_size_m.allFinite() ||
      !(volume_half_size_m.minCoeff() >= 0.0)) {
    return InvalidArgument("wand: the volume centre must be finite and its half size >= 0");
  }
  if (!(wave_period_s > 0.0) || !std::isfinite(wave_period_s)) {
    return InvalidArgument("wand: wave_period_s must be positive");
  }
  return Status::Ok();
}

WandTrajectory::WandTrajectory(const WandMotionOptions& options, double length_m, uint64_t seed,
                               uint64_t index)
    : options_(options), half_length_m_(0.5 * length_m) {
  std::mt19937_64 rng = MakeRng(seed, RandomStream::kMotion, index);
  const double w = 2.0 * kPi / options.wave_period_s;
  for (int k = 0; k < 3; ++k) {
    w_[k][0] = w * Uniform(rng, 0.7, 1.3);
    w_[k][1] = w * Uniform(rng, 1.7, 2.9);
    p_[k][0] = Uniform(rng, 0.0, 2.0 * kPi);
    p_[k][1] = Uniform(rng, 0.0, 2.0 * kPi);
  }
  elevation_w_ = w * Uniform(rng, 0.5, 0.9);
  elevation_p_ = Uniform(rng, 0.0, 2.0 * kPi);
  azimuth0_ = Uniform(rng, 0.0, 2.0 * kPi);
  azimuth_rate_ = w * Uniform(rng, 0.4, 0.7);
  wobble_w_ = w * Uniform(rng, 1.1, 1.5);
  wobble_p_ = Uniform(rng, 0.0, 2.0 * kPi);
}

WandPose WandTrajectory::PoseAt(double t_s) const {
  Eigen::Vector3d centre = options_.volume_center_in_room;
  for (int k = 0; k < 3; ++k) {
    const double s =
        0.5 * (std::sin(w_[k][0] * t_s + p_[k][0]) + std::sin(w_[k][1] * t_s + p_[k][1]));
    centre[k] += options_.volume_half_size_m[k] * s;
  }
  const double elevation = 0.375 * kPi * std::sin(elevation_w_ * t_s + elevation_p_);
  const double azimuth =
      azimuth0_ + azimuth_rate_ * t_s + 0.6 * std::sin(wobble_w_ * t_s + wobble_p_);
  WandPose pose;
  pose.direction_in_room =
      Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                      std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  pose.origin_in_room = centre - half_length_m_ * pose.direction_in_room;
  return pose;
}

}  // namespace plumb::sim
