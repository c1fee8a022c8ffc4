// SPDX-License-Identifier: Apache-2.0
// Helpers for the network tests and benchmarks: simulated rooms (solver/simulation), their
// ground truth as a BundleProblem, and the comparison of an estimate with the truth in the
// gauge-free form the Cramér-Rao bound speaks about (intrinsics, and poses relative to the
// gauge camera). Header-only; not part of the library's API.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <vector>

#include "solver/math/constants.h"
#include "solver/network/network_bundle.h"
#include "solver/network/network_covariance.h"
#include "solver/network/world_frame.h"
#include "solver/simulation/observation_generator.h"
#include "solver/simulation/scene.h"
#include "solver/simulation/wand.h"

namespace plumb::testing {

struct RoomSpec {
  int num_cameras = 8;
  int num_instants = 300;  // In total, split over the hangings.
  int num_hangings = 1;
  double hanging_radius_m = 0.6;  // Hangings on a horizontal circle around the first.
  std::vector<double> bead_distances_m{0.25, 0.5, 0.75, 1.0};
  double noise_px = 0.3;
  double outlier_fraction = 0.0;
  bool planar = false;
  uint64_t seed = 1;
  // Timing: the rate of the instants (every camera's frame rate); free-running cameras get a
  // random exposure phase over one frame period and a random stamp latency within
  // +-latency_spread_ns; a positive line delay makes every camera a rolling shutter.
  double instant_rate_hz = 10.0;
  bool free_running = false;
  int64_t latency_spread_ns = 8'000'000;
  double line_delay_ns = 0.0;
};

struct SimulatedRoom {
  sim::SimulatedScene scene;
  sim::SimulatedObservations observations;
};

inline sim::SceneOptions SceneOptionsFor(const RoomSpec& spec) {
  sim::SceneOptions so;
  so.seed = spec.seed;
  so.room.num_cameras = spec.num_cameras;
  so.string.bead_distances_m = spec.bead_distances_m;
  if (spec.num_hangings > 1) {
    so.hangings.clear();
    for (int h = 0; h < spec.num_hangings; ++h) {
      sim::HangingOptions ho;
      const double a = 2.0 * kPi * h / spec.num_hangings;
      ho.fixed_point_in_room = Eigen::Vector3d(spec.hanging_radius_m * std::cos(a),
                                               spec.hanging_radius_m * std::sin(a), 2.5);
      so.hangings.push_back(ho);
    }
  }
  so.instant_rate_hz = spec.instant_rate_hz;
  so.room.frame_rate_hz = spec.instant_rate_hz;
  so.room.exposure_us = std::min(so.room.exposure_us, 0.5e6 / spec.instant_rate_hz);
  if (spec.free_running) {
    const auto half_period_ns = static_cast<int64_t>(0.5e9 / spec.instant_rate_hz);
    so.room.time_offset_ns = half_period_ns;
    so.room.time_offset_spread_ns = half_period_ns;
    so.room.timestamp_bias_spread_ns = spec.latency_spread_ns;
  }
  so.room.line_delay_ns = spec.line_delay_ns;
  so.SetNumInstantsPerHanging(spec.num_instants / spec.num_hangings);
  if (spec.planar) so.motion.mode = sim::MotionMode::kPlanar;
  return so;
}

inline StatusOr<SimulatedRoom> SimulateRoom(const RoomSpec& spec) {
  PLUMB_ASSIGN_OR_RETURN(sim::SimulatedScene scene, sim::SimulateScene(SceneOptionsFor(spec)));
  sim::ObservationOptions oo;
  oo.noise_sigma_px = spec.noise_px;
  oo.outlier_fraction = spec.outlier_fraction;
  oo.seed = spec.seed + 1000;
  PLUMB_ASSIGN_OR_RETURN(sim::SimulatedObservations obs, sim::MakeObservations(scene, oo));
  return SimulatedRoom{std::move(scene), std::move(obs)};
}

// The truth as a BundleProblem over the room's dataset (observation order of
// BundleProblemFromDataset), with the simulated outliers flagged as such.
inline BundleProblem TruthProblem(const SimulatedRoom& room) {
  BundleProblem truth = BundleProblemFromDataset(room.observations.dataset);
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    truth.cameras[c].intrinsics = room.scene.cameras[c].intrinsics;
    truth.cameras[c].cam_from_world = room.scene.cameras[c].cam_from_world;
  }
  for (size_t h = 0; h < truth.fixed_points.size(); ++h) {
    truth.fixed_points[h] = room.scene.fixed_points_world[truth.hanging_ids[h].value()];
  }
  std::unordered_map<int64_t, Eigen::Vector3d> direction;
  for (const sim::SimInstant& in : room.scene.instants) {
    direction[in.id.value()] = in.pose.direction_world;
  }
  for (BundleInstant& in : truth.instants) in.direction = direction[in.id.value()];
  for (BundleObservation& o : truth.observations) {
    o.inlier = !room.observations.truth[o.point].outlier;
  }
  return truth;
}

// The true clock offset of every camera relative to camera `reference` in the bundle's
// convention (time_ns + offset is on the reference's clock): the difference of stamp latencies.
inline std::vector<double> TrueTimeOffsetsNs(const SimulatedRoom& room, int reference) {
  std::vector<double> offsets;
  for (const sim::SimCamera& cam : room.scene.cameras) {
    offsets.push_back(static_cast<double>(room.scene.cameras[reference].timestamp_bias_ns -
                                          cam.timestamp_bias_ns));
  }
  return offsets;
}

// A copy of `problem` in the frame of camera `gauge` (its pose becomes the identity).
inline BundleProblem InGaugeFrame(const BundleProblem& problem, int gauge) {
  BundleProblem out = problem;
  TransformBundleProblem(problem.cameras[gauge].cam_from_world, &out);
  return out;
}

// Per camera the 16 errors in CameraParam order (rotation as the left rotation vector of
// R_est R_true^T); both problems must be in the same gauge frame.
inline std::array<double, kNumCameraParams> CameraErrors(const BundleCamera& est,
                                                         const BundleCamera& truth) {
  std::array<double, kNumCameraParams> e{};
  const auto pe = est.intrinsics.IntrinsicParams(), pt = truth.intrinsics.IntrinsicParams();
  for (int k = 0; k < 5; ++k) e[kParamFx + k] = pe[k] - pt[k];
  for (int k = 0; k < 5; ++k) e[kParamK1 + k] = est.intrinsics.dist[k] - truth.intrinsics.dist[k];
  const Eigen::AngleAxisd aa(est.cam_from_world.rotation *
                             truth.cam_from_world.rotation.conjugate());
  const Eigen::Vector3d w = aa.angle() * aa.axis();
  for (int k = 0; k < 3; ++k) {
    e[kParamRx + k] = w[k];
    e[kParamTx + k] = est.cam_from_world.translation[k] - truth.cam_from_world.translation[k];
  }
  return e;
}

// Normalised errors (error / sd) of every parameter the bound covers (sd > 0).
inline std::vector<double> NormalizedErrors(const BundleProblem& est_gauge,
                                            const BundleProblem& truth_gauge,
                                            const NetworkCovariance& bound) {
  std::vector<double> z;
  for (size_t c = 0; c < est_gauge.cameras.size(); ++c) {
    if (!est_gauge.cameras[c].active) continue;
    const auto e = CameraErrors(est_gauge.cameras[c], truth_gauge.cameras[c]);
    for (int k = 0; k < kNumCameraParams; ++k) {
      const double sd = bound.StdDev(static_cast<int>(c), k);
      if (sd > 0.0) z.push_back(e[k] / sd);
    }
  }
  return z;
}

// The cameras of a wand simulation as a BundleProblem in the room frame (no instants), for
// CameraErrors after InGaugeFrame.
inline BundleProblem WandTruthCameras(const sim::WandSimulation& wand) {
  BundleProblem truth;
  for (const sim::SimCamera& cam : wand.cameras) {
    BundleCamera bc;
    bc.intrinsics = cam.intrinsics;
    bc.cam_from_world = cam.cam_from_world;
    truth.cameras.push_back(bc);
  }
  return truth;
}

// The wand room of the tests and of network_bundle_benchmark --section wand: `num_cameras` on
// the ring looking at the centre of the volume, 3 beads over 0.5 m.
inline sim::WandSimOptions WandRoom(int num_cameras, int num_instants, double noise_px,
                                    uint64_t seed) {
  sim::WandSimOptions o;
  o.room.num_cameras = num_cameras;
  o.num_instants = num_instants;
  o.noise_px = noise_px;
  o.seed = seed;
  return o;
}

}  // namespace plumb::testing
