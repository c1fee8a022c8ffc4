// SPDX-License-Identifier: Apache-2.0
// A hand-held wand waved through the volume of a simulated room (RIG.yaml string.motion: free):
// the room's cameras (solver/simulation/room.h), one random wand pose per instant, its beads
// projected with Gaussian pixel noise. The ground truth is in the room frame.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "solver/dataset.h"
#include "solver/simulation/room.h"
#include "solver/status.h"

namespace plumb::sim {

struct WandSimOptions {
  RoomOptions room;  // The cameras (their look_at_in_room defaults to the volume's centre).
  int num_instants = 300;
  // Distances from bead 0 along the wand, metres (unequal gaps let the tracker tell the ends).
  std::vector<double> bead_distances_m{0.0, 0.2, 0.5};
  // The wand's centre is drawn uniformly in the box centre +- half_size (room frame, metres);
  // its direction uniformly on the sphere.
  Eigen::Vector3d volume_center_in_room{0.0, 0.0, 1.0};
  Eigen::Vector3d volume_half_size_m{0.7, 0.7, 0.5};
  double noise_px = 0.3;  // Per coordinate.
  // An instant is kept when at least this many cameras see every bead of the wand.
  int min_cameras = 2;
  uint64_t seed = 1;

  Status Check() const;
};

struct WandPose {
  Eigen::Vector3d origin_in_room;     // Bead 0's point (distance 0).
  Eigen::Vector3d direction_in_room;  // Unit, from bead 0 towards the last bead.
};

struct WandSimulation {
  Dataset dataset;                 // motion: free; instants numbered 0, 1, ...; no time_ns.
  std::vector<SimCamera> cameras;  // cam_from_world = cam_from_room.
  std::vector<WandPose> poses;     // Per instant id.
};

StatusOr<WandSimulation> SimulateWand(const WandSimOptions& options);

// A wand waved by hand in continuous time (the scene's free hangings, scene.h, hence `plumb
// simulate` and the synthetic capture backend): its centre sweeps the box centre +- half size
// (two sines per axis), its direction turns smoothly (azimuth all around, elevation within
// +-67.5 degrees of the horizontal).
struct WandMotionOptions {
  Eigen::Vector3d volume_center_in_room{0.0, 0.0, 1.2};
  Eigen::Vector3d volume_half_size_m{0.6, 0.6, 0.4};
  double wave_period_s = 4.0;  // The typical period of a sweep, seconds.

  Status Check() const;
};

class WandTrajectory {
 public:
  // `length_m`: bead 0 to the last bead. The frequencies and phases are drawn from `seed` and
  // `index` (one per hanging).
  WandTrajectory(const WandMotionOptions& options, double length_m, uint64_t seed, uint64_t index);
  // The pose at `t_s` seconds in the room frame.
  WandPose PoseAt(double t_s) const;

 private:
  WandMotionOptions options_;
  double half_length_m_ = 0.0;
  // Per axis two sines (angular frequency, phase); then elevation, azimuth drift and wobble.
  double w_[3][2] = {}, p_[3][2] = {};
  double elevation_w_ = 0.0, elevation_p_ = 0.0;
  double azimuth0_ = 0.0, azimuth_rate_ = 0.0, wobble_w_ = 0.0, wobble_p_ = 0.0;
};

}  // namespace plumb::sim
