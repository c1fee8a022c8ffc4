// SPDX-License-Identifier: Apache-2.0
// Helpers for the network tests and benchmarks: simulated rooms (solver/simulation), their
// ground truth as a BundleProblem, and the comparison of an estimate with the truth in the
// gauge-free form the Cramér-Rao bound speaks about (intrinsics, and poses relative to the
// gauge camera). Header-only; not part of the library's API.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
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
  // A hand-held wand instead of the swinging string (one free hanging, `num_instants` over
  // num_instants / instant_rate_hz seconds): 3 beads over 0.5 m waved through a box of
  // +-0.35 x 0.35 x 0.25 m around [0, 0, 1.8] (room frame), WandMotionOptions' default period.
  bool wand = false;
};

// The timed room of the continuous-time tests: 5 cameras, 300 instants at 60 fps, 0.3 px;
// free running: random phases over a frame period and stamp latencies within +-8 ms.
inline RoomSpec TimedRoom(bool free_running, uint64_t seed) {
  RoomSpec spec;
  spec.num_cameras = 5;
  spec.num_instants = 300;
  spec.instant_rate_hz = 60.0;
  spec.noise_px = 0.3;
  spec.free_running = free_running;
  spec.latency_spread_ns = 8'000'000;
  spec.seed = seed;
  return spec;
}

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
  if (spec.wand) {
    sim::HangingOptions ho;
    ho.wand.volume_center_in_room = Eigen::Vector3d(0.0, 0.0, 1.8);
    ho.wand.volume_half_size_m = Eigen::Vector3d(0.35, 0.35, 0.25);
    ho.fixed_point_in_room = ho.wand.volume_center_in_room;
    so.hangings = {ho};
    so.string.bead_distances_m = {0.0, 0.2, 0.5};
    so.string.hanging_motions = {StringMotion::kFree};
  }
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

// Calls fn(camera, parameter, error, sd) for every parameter of every active camera that the
// bound covers (sd > 0); both problems in the same gauge frame.
template <typename Fn>
void ForEachBoundedError(const BundleProblem& est_gauge, const BundleProblem& truth_gauge,
                         const NetworkCovariance& bound, Fn fn) {
  for (size_t c = 0; c < est_gauge.cameras.size(); ++c) {
    if (!est_gauge.cameras[c].active) continue;
    const auto e = CameraErrors(est_gauge.cameras[c], truth_gauge.cameras[c]);
    for (int k = 0; k < kNumCameraParams; ++k) {
      const double sd = bound.StdDev(static_cast<int>(c), k);
      if (sd > 0.0) fn(static_cast<int>(c), k, e[k], sd);
    }
  }
}

// Normalised errors (error / sd) of every parameter the bound covers (sd > 0).
inline std::vector<double> NormalizedErrors(const BundleProblem& est_gauge,
                                            const BundleProblem& truth_gauge,
                                            const NetworkCovariance& bound) {
  std::vector<double> z;
  ForEachBoundedError(est_gauge, truth_gauge, bound,
                      [&](int, int, double e, double sd) { z.push_back(e / sd); });
  return z;
}

// The normalized errors (error / reported sd) of a calibration against the truth, summarized:
// the mean z^2 over every covered parameter and over the pose parameters (rotation and
// translation), their counts, and the largest |z| with the camera and parameter it belongs to.
struct Z2Summary {
  double mean_z2 = 0.0;
  int n = 0;
  double pose_mean_z2 = 0.0;
  int pose_n = 0;
  double worst_abs_z = 0.0;
  std::string worst;  // "camera 2 fx error 0.31 sd 0.12".
};

// `truth` and `est` in the same gauge frame (InGaugeFrame), `covariance` the estimate's.
inline Z2Summary WandZ2(const BundleProblem& truth, const BundleProblem& est,
                        const NetworkCovariance& covariance) {
  Z2Summary s;
  ForEachBoundedError(est, truth, covariance, [&](int c, int k, double e, double sd) {
    const double z = e / sd;
    s.mean_z2 += z * z;
    ++s.n;
    if (k >= kParamRx) {
      s.pose_mean_z2 += z * z;
      ++s.pose_n;
    }
    if (std::abs(z) > s.worst_abs_z) {
      s.worst_abs_z = std::abs(z);
      s.worst = "camera " + std::to_string(c) + " " + CameraParamName(k) + " error " +
                std::to_string(e) + " sd " + std::to_string(sd);
    }
  });
  if (s.n > 0) s.mean_z2 /= s.n;
  if (s.pose_n > 0) s.pose_mean_z2 /= s.pose_n;
  return s;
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

// The truth of a wand simulation laid out like `layout` (a problem of its dataset, e.g. the one
// InitializeWandNetwork returns: same cameras, instants and observations), in the frame of
// camera `gauge` (its pose the identity, as the bundle holds it): the true intrinsics and poses,
// every instant's true origin and direction.
inline BundleProblem WandTruthStart(const sim::WandSimulation& wand, const BundleProblem& layout,
                                    int gauge) {
  BundleProblem truth = layout;
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    truth.cameras[c].intrinsics = wand.cameras[c].intrinsics;
    truth.cameras[c].cam_from_world = wand.cameras[c].cam_from_world;
  }
  for (BundleInstant& in : truth.instants) {
    const sim::WandPose& pose = wand.poses[in.id.value()];
    in.origin = pose.origin_in_room;
    in.direction = pose.direction_in_room.normalized();
  }
  TransformBundleProblem(wand.cameras[gauge].cam_from_world, &truth);
  return truth;
}

// A start `fraction` away from `start` (e.g. 0.05 for 5 %), drawn from `seed`: every camera's
// fx fy cx cy scaled by 1 + fraction N(0, 1) and its distortion zeroed; every camera but the
// gauge turned by fraction N(0, 1) radians per axis and its centre moved by fraction x its
// distance from the gauge camera's (N(0, 1/3) per axis); every instant's direction turned by
// fraction N(0, 1) radians per axis and a wand's origin moved by fraction x the string's length
// per axis.
inline BundleProblem PerturbedStart(const BundleProblem& start, int gauge, double fraction,
                                    uint64_t seed) {
  BundleProblem p = start;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  auto vec = [&](double sd) { return Eigen::Vector3d(sd * n(rng), sd * n(rng), sd * n(rng)); };
  auto turn = [&](double sd) {
    const Eigen::Vector3d w = vec(sd);
    if (!(w.norm() > 0.0)) return Eigen::Quaterniond::Identity();
    return Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized()));
  };
  const Eigen::Vector3d gauge_centre = start.cameras[gauge].cam_from_world.Inverse().translation;
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    CameraIntrinsics& k = p.cameras[c].intrinsics;
    k.fx *= 1.0 + fraction * n(rng);
    k.fy *= 1.0 + fraction * n(rng);
    k.cx *= 1.0 + fraction * n(rng);
    k.cy *= 1.0 + fraction * n(rng);
    k.dist.fill(0.0);
    if (static_cast<int>(c) == gauge) continue;
    Rigid3d world_from_cam = p.cameras[c].cam_from_world.Inverse();
    const double distance = (world_from_cam.translation - gauge_centre).norm();
    world_from_cam.translation += vec(fraction * distance / std::sqrt(3.0));
    world_from_cam.rotation = (turn(fraction) * world_from_cam.rotation).normalized();
    p.cameras[c].cam_from_world = world_from_cam.Inverse();
  }
  const double length = *std::max_element(p.bead_distances_m.begin(), p.bead_distances_m.end());
  for (BundleInstant& in : p.instants) {
    in.direction = (turn(fraction) * in.direction).normalized();
    if (p.IsFree(in.hanging)) in.origin += vec(fraction * length);
  }
  return p;
}

// The largest |a - b| / sd over the camera parameters `bound` covers (both problems in the same
// gauge frame), with the camera and parameter it belongs to in `where` (optional).
inline double LargestDifferenceInSd(const BundleProblem& a, const BundleProblem& b,
                                    const NetworkCovariance& bound, std::string* where = nullptr) {
  double largest = 0.0;
  ForEachBoundedError(a, b, bound, [&](int c, int k, double e, double sd) {
    if (std::abs(e) / sd <= largest) return;
    largest = std::abs(e) / sd;
    if (where != nullptr) *where = "camera " + std::to_string(c) + " " + CameraParamName(k);
  });
  return largest;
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
