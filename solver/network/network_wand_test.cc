// SPDX-License-Identifier: Apache-2.0
// A free-moving wand mixed with a fixed hanging in one dataset (issue 12): the world frame comes
// from the fixed hanging, the wand's instants add to the bundle, and the suggestions where to hang
// the string next come from the fixed hanging's plane only (a wand's hanging has no point on the
// ceiling: its fixed_points entry is unused and must not move them).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "solver/network/network_calibrate.h"
#include "solver/network/network_test_util.h"
#include "solver/network/next_hanging.h"
#include "solver/network/wand_init.h"
#include "solver/network/world_frame.h"
#include "solver/simulation/observation_generator.h"
#include "solver/simulation/scene.h"
#include "solver/simulation/wand.h"

namespace plumb {
namespace {

// 6 cameras of the ring; hanging 0 swings from [0, 0, 2.5] (room frame) for 150 instants, then
// the same 4-bead string (1 m) is waved as a wand through the volume below for 250 instants.
struct MixedRoom {
  sim::SimulatedScene scene;
  sim::SimulatedObservations observations;
};

StatusOr<MixedRoom> SimulateMixedRoom(uint64_t seed) {
  sim::SceneOptions so;
  so.seed = seed;
  so.room.num_cameras = 6;
  so.hangings.resize(2);
  so.hangings[0].fixed_point_in_room = Eigen::Vector3d(0.0, 0.0, 2.5);
  so.hangings[0].duration_s = 15.0;
  so.hangings[1].wand.volume_center_in_room = Eigen::Vector3d(0.0, 0.0, 1.8);
  so.hangings[1].wand.volume_half_size_m = Eigen::Vector3d(0.35, 0.35, 0.25);
  so.hangings[1].fixed_point_in_room = so.hangings[1].wand.volume_center_in_room;
  so.hangings[1].duration_s = 25.0;
  so.string.hanging_motions = {StringMotion::kFixedPoint, StringMotion::kFree};
  MixedRoom room;
  PLUMB_ASSIGN_OR_RETURN(room.scene, sim::SimulateScene(so));
  sim::ObservationOptions oo;
  oo.noise_sigma_px = 0.3;
  oo.seed = seed + 1000;
  PLUMB_ASSIGN_OR_RETURN(room.observations, sim::MakeObservations(room.scene, oo));
  return room;
}

// Triggered cameras: the scene's observations carry the trigger times; these tests solve them
// synchronized (the continuous-time tests are below).
NetworkCalibrationOptions Options() {
  NetworkCalibrationOptions options;
  options.bundle.num_threads = 2;
  options.init.num_threads = 2;
  options.continuous_time = false;
  return options;
}

// 5 cameras film a wand (3 beads over 0.5 m) waved for 5 s at 60 fps, 0.3 px (TimedRoom).
testing::RoomSpec TimedWandRoom(bool free_running) {
  testing::RoomSpec spec = testing::TimedRoom(free_running, 41);
  spec.wand = true;
  return spec;
}

struct TimedWandSolve {
  testing::SimulatedRoom room;
  NetworkCalibrationResult result;
  testing::Z2Summary z;
};

std::optional<TimedWandSolve> SolveTimedWand(const testing::RoomSpec& spec, bool continuous) {
  auto room = testing::SimulateRoom(spec);
  EXPECT_TRUE(room.ok()) << room.status().ToString();
  if (!room.ok()) return std::nullopt;
  NetworkCalibrationOptions options = Options();
  options.continuous_time = continuous;
  auto r = CalibrateNetwork(room->observations.dataset, options);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok()) return std::nullopt;
  EXPECT_TRUE(r->has_covariance);
  const int gauge = r->gauge_camera;
  testing::Z2Summary z = testing::WandZ2(testing::InGaugeFrame(testing::TruthProblem(*room), gauge),
                                         testing::InGaugeFrame(r->problem, gauge), r->covariance);
  return TimedWandSolve{std::move(*room), std::move(*r), std::move(z)};
}

// Free-running cameras filming a wand: the continuous-time model moves each wand instant's
// centre and direction with their refitted velocities, so the clock offsets are estimated from
// the wand alone: within 0.2 ms of the truth and 3 reported sd, and the intrinsics and poses
// meet their reported uncertainty (mean z^2 <= 2, none beyond 4.5 sd).
TEST(NetworkWandTime, FreeRunningCamerasGetTheirOffsetsFromTheWand) {
  const std::optional<TimedWandSolve> s = SolveTimedWand(TimedWandRoom(true), true);
  ASSERT_TRUE(s.has_value());
  const BundleProblem& p = s->result.problem;
  ASSERT_TRUE(p.continuous_time) << s->result.calibration.message;
  ASSERT_TRUE(p.AnyFree());
  const int reference = p.time_reference_camera;
  ASSERT_GE(reference, 0);
  const std::vector<double> truth = testing::TrueTimeOffsetsNs(s->room, reference);
  double largest_true_offset = 0.0;
  for (size_t c = 0; c < truth.size(); ++c) {
    const CameraCalibration& cc = s->result.calibration.cameras[c];
    ASSERT_TRUE(cc.calibrated) << c;
    largest_true_offset = std::max(largest_true_offset, std::abs(truth[c]));
    if (static_cast<int>(c) == reference) continue;
    const double error = cc.time_offset_ns - truth[c];
    EXPECT_LT(std::abs(error), 0.2e6) << "camera " << c << " offset " << cc.time_offset_ns;
    ASSERT_GT(cc.time_offset_stddev_ns, 0.0) << c;
    EXPECT_LT(std::abs(error), 3.0 * cc.time_offset_stddev_ns)
        << "camera " << c << " error " << error << " ns, sd " << cc.time_offset_stddev_ns;
  }
  EXPECT_GT(largest_true_offset,
            3e6);  // The offsets are milliseconds: the data is not synchronized.
  EXPECT_LT(s->z.worst_abs_z, 4.5) << s->z.worst;
  EXPECT_LE(s->z.mean_z2, 2.0) << s->result.calibration.message;
}

// The same free-running wand with every camera counting its frames from its own start (plumb
// track on folders whose counters do not correspond): a wand gives no swing to align clocks
// from, so the frames are regrouped by their times as stamped (latencies within +-8 ms, inside
// half a frame period of the bundle's reach), said in a warning, and the result meets the same
// bounds as with common counters.
TEST(NetworkWandTime, OwnCountersAreRegroupedByTheStampedTimes) {
  auto room = testing::SimulateRoom(TimedWandRoom(true));
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  Dataset d = room->observations.dataset;
  for (BeadPoint& p : d.points) {
    p.instant = InstantId(p.instant.value() + 100'003 * (p.camera.value() + 1));
  }
  NetworkCalibrationOptions options = Options();
  options.continuous_time = true;
  auto r = CalibrateNetwork(d, options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  bool said = false;
  for (const std::string& w : r->calibration.warnings) {
    said |= w.find("as stamped") != std::string::npos;
  }
  EXPECT_TRUE(said) << r->calibration.message;
  const int reference = r->problem.time_reference_camera;
  ASSERT_GE(reference, 0);
  const std::vector<double> truth = testing::TrueTimeOffsetsNs(*room, reference);
  for (size_t c = 0; c < truth.size(); ++c) {
    const CameraCalibration& cc = r->calibration.cameras[c];
    ASSERT_TRUE(cc.calibrated) << c;
    if (static_cast<int>(c) == reference) continue;
    const double error = cc.time_offset_ns - truth[c];
    EXPECT_LT(std::abs(error), 0.2e6) << "camera " << c << " offset " << cc.time_offset_ns;
    EXPECT_LT(std::abs(error), 3.0 * cc.time_offset_stddev_ns)
        << "camera " << c << " error " << error << " ns, sd " << cc.time_offset_stddev_ns;
  }
  const int gauge = r->gauge_camera;
  const testing::Z2Summary z =
      testing::WandZ2(testing::InGaugeFrame(testing::TruthProblem(*room), gauge),
                      testing::InGaugeFrame(r->problem, gauge), r->covariance);
  EXPECT_LT(z.worst_abs_z, 4.5) << z.worst;
  EXPECT_LE(z.mean_z2, 2.0) << r->calibration.message;
}

// The same free-running wand solved as synchronized is far from its reported uncertainty: the
// test above can fail.
TEST(NetworkWandTime, SynchronizedModelFailsOnAFreeRunningWand) {
  const std::optional<TimedWandSolve> s = SolveTimedWand(TimedWandRoom(true), false);
  ASSERT_TRUE(s.has_value());
  EXPECT_FALSE(s->result.problem.continuous_time);
  EXPECT_GT(s->z.mean_z2, 20.0);
}

// A synchronized wand solved with the time model keeps the accuracy of the synchronized model
// and finds offsets consistent with 0.
TEST(NetworkWandTime, SynchronizedWandCostsNothingInTheTimeModel) {
  const std::optional<TimedWandSolve> timed = SolveTimedWand(TimedWandRoom(false), true);
  const std::optional<TimedWandSolve> sync = SolveTimedWand(TimedWandRoom(false), false);
  ASSERT_TRUE(timed.has_value() && sync.has_value());
  ASSERT_TRUE(timed->result.problem.continuous_time);
  for (const CameraCalibration& cc : timed->result.calibration.cameras) {
    EXPECT_LT(std::abs(cc.time_offset_ns), 3.0 * std::max(cc.time_offset_stddev_ns, 1.0))
        << cc.camera.id << " offset " << cc.time_offset_ns << " sd " << cc.time_offset_stddev_ns;
  }
  EXPECT_LE(timed->z.mean_z2, 2.0);
  EXPECT_LE(sync->z.mean_z2, 2.0);
  EXPECT_LT(timed->z.worst_abs_z, 4.5) << timed->z.worst;
}

TEST(NetworkWand, MixedDatasetTakesItsWorldFrameFromTheFixedHanging) {
  auto room = SimulateMixedRoom(21);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  const Dataset& dataset = room->observations.dataset;
  ASSERT_TRUE(dataset.rig.string.AnyFree() && dataset.rig.string.AnyFixed());
  auto r = CalibrateNetwork(dataset, Options());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->has_covariance);
  const Calibration& c = r->calibration;
  EXPECT_NE(c.world_frame.find("origin at the fixed point of hanging 0"), std::string::npos)
      << c.world_frame;
  // The poses relative to the gauge camera within their reported uncertainty (mean z^2 <= 2, no
  // error beyond 4.5 sd), the metric scale from the bead distances of both kinds of hanging.
  BundleProblem truth;
  for (const sim::SimCamera& cam : room->scene.cameras) {
    BundleCamera bc;
    bc.intrinsics = cam.intrinsics;
    bc.cam_from_world = cam.cam_from_world;
    truth.cameras.push_back(bc);
  }
  const int gauge = r->gauge_camera;
  for (int cam = 0; cam < 6; ++cam) ASSERT_TRUE(c.cameras[cam].calibrated) << cam;
  const testing::Z2Summary z = testing::WandZ2(
      testing::InGaugeFrame(truth, gauge), testing::InGaugeFrame(r->problem, gauge), r->covariance);
  EXPECT_LT(z.worst_abs_z, 4.5) << z.worst;
  ASSERT_GT(z.n, 50);
  EXPECT_LE(z.mean_z2, 2.0);
  // The world frame itself: origin at the true fixed point, +Z up. Its vertical comes from the
  // mean direction of a 15 s swing (tenths of a degree), so the camera centres, 2-3 m away, are
  // within 1 degree's arc (5 cm) of the truth and their axes within 1 degree.
  ASSERT_FALSE(c.fixed_points_world.empty());
  EXPECT_LT(c.fixed_points_world[0].norm(), 1e-6);
  for (int cam = 0; cam < 6; ++cam) {
    const Rigid3d& pose = c.cameras[cam].cam_from_world;
    const Rigid3d& true_pose = room->scene.cameras[cam].cam_from_world;
    EXPECT_LT((pose.Inverse().translation - true_pose.Inverse().translation).norm(), 0.05) << cam;
    EXPECT_LT(Eigen::AngleAxisd(pose.rotation * true_pose.rotation.inverse()).angle(), kPi / 180.0)
        << cam;
  }
  // Suggestions on the fixed hanging's plane (z of its fixed point), none at the wand.
  ASSERT_FALSE(c.suggested_hangings.empty());
  for (const SuggestedHanging& s : c.suggested_hangings) {
    EXPECT_NEAR(s.fixed_point_world.z(), c.fixed_points_world[0].z(), 1e-9);
  }
}

// SuggestNextHangings does not read a wand hanging's fixed_points entry: moving it far away (where
// it would widen the candidate grid and be a candidate itself) changes no suggestion.
TEST(NetworkWand, NextHangingIgnoresTheWandsUnusedFixedPoint) {
  auto room = SimulateMixedRoom(22);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  auto r = CalibrateNetwork(room->observations.dataset, Options());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->has_covariance);
  BundleProblem bundle = r->problem;  // World frame: back to the covariance's bundle frame.
  TransformBundleProblem(r->world_frame.world_from_bundle.Inverse(), &bundle);
  ASSERT_EQ(bundle.fixed_points.size(), 2u);
  ASSERT_TRUE(bundle.IsFree(1));
  ASSERT_FALSE(bundle.IsFree(0));
  std::vector<Eigen::Vector2i> sizes;
  std::vector<std::string> names;
  for (const CameraInfo& info : room->observations.dataset.rig.cameras) {
    sizes.emplace_back(info.width, info.height);
    names.push_back(info.id);
  }
  auto suggest = [&](const Eigen::Vector3d& wand_entry_world) {
    BundleProblem p = bundle;
    p.fixed_points[1] = r->world_frame.world_from_bundle.Inverse() * wand_entry_world;
    NextHangingInput input;
    input.problem = &p;
    input.covariance = &r->covariance;
    input.world_from_bundle = r->world_frame.world_from_bundle;
    input.image_sizes = sizes;
    input.camera_names = names;
    NextHangingOptions options;
    options.num_threads = 2;
    return SuggestNextHangings(input, options);
  };
  auto near = suggest(Eigen::Vector3d(0.2, 0.1, -0.7));
  auto far = suggest(Eigen::Vector3d(40.0, -30.0, 5.0));
  ASSERT_TRUE(near.ok()) << near.status().ToString();
  ASSERT_TRUE(far.ok()) << far.status().ToString();
  EXPECT_EQ(near->summary.num_grid_points, far->summary.num_grid_points);
  ASSERT_EQ(near->suggestions.size(), far->suggestions.size());
  ASSERT_FALSE(near->suggestions.empty());
  for (size_t i = 0; i < near->suggestions.size(); ++i) {
    EXPECT_LT(
        (near->suggestions[i].fixed_point_world - far->suggestions[i].fixed_point_world).norm(),
        1e-9);
    EXPECT_NEAR(near->suggestions[i].fixed_point_world.z(), 0.0, 1e-9);  // The fixed point's plane.
  }
  for (const CandidateHanging& cand : far->candidates) {
    EXPECT_LT(cand.fixed_point_world.head<2>().norm(), 10.0);  // Not at the far wand entry.
  }
}

// A room mixing wide (350 px) and narrow (2800 px) lenses on 1280x1024 sensors. The shared
// focal length guess lands on the wide lenses (the strongest pair's), 8x off for the narrow ones;
// each camera's own guess (RefineFocalPerCamera) starts the bundle so that no instant is lost
// and no bead flagged (with the shared guess alone: 59 instants and 21 beads lost,
// seed 31), and the calibration meets its reported uncertainty as in a room of one lens.
TEST(NetworkWand, WideAndNarrowLensesInitializeWithTheirOwnFocalLengths) {
  sim::WandSimOptions o = testing::WandRoom(4, 300, 0.3, 31);
  for (int c = 0; c < 4; ++c) {
    sim::CameraOverride lens;
    lens.index = c;
    lens.fx = lens.fy = c % 2 == 0 ? 350.0 : 2800.0;
    o.room.overrides.push_back(lens);
  }
  o.volume_half_size_m = Eigen::Vector3d(0.4, 0.4, 0.3);  // Inside the narrow lenses' view.
  auto wand = sim::SimulateWand(o);
  ASSERT_TRUE(wand.ok()) << wand.status().ToString();
  NetworkCalibrationOptions options = Options();
  options.wand_init.focal_steps = 12;  // A coarser shared search (test time).
  options.wand_init.max_pair_instants = 150;
  auto r = CalibrateNetwork(wand->dataset, options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->has_covariance);
  EXPECT_EQ(r->calibration.num_instants, 300);
  EXPECT_EQ(r->calibration.num_outliers, 0);
  for (int c = 0; c < 4; ++c) ASSERT_TRUE(r->calibration.cameras[c].calibrated) << c;
  const testing::Z2Summary z =
      testing::WandZ2(testing::InGaugeFrame(testing::WandTruthCameras(*wand), 0),
                      testing::InGaugeFrame(r->problem, 0), r->covariance);
  EXPECT_LT(z.worst_abs_z, 4.5) << z.worst;
  ASSERT_GT(z.n, 30);
  EXPECT_LE(z.mean_z2, 2.0);
}

// The wand start (pairwise essential matrices, the focal search, multi-view triangulation) is
// good enough: the bundle from it reaches the minimum the bundle reaches from the truth (every
// camera parameter within 0.05 of its reported sd, the same cost and inliers), and so does a
// start 5 % off the truth.
TEST(NetworkWand, InitReachesTheMinimumOfATruthStart) {
  auto wand = sim::SimulateWand(testing::WandRoom(4, 300, 0.3, 51));
  ASSERT_TRUE(wand.ok()) << wand.status().ToString();
  WandInitOptions init_options;
  auto init = InitializeWandNetwork(wand->dataset, init_options);
  ASSERT_TRUE(init.ok()) << init.status().ToString();
  const int gauge = init->root;
  NetworkBundleOptions options;
  options.num_threads = 2;
  options.parameterization.gauge_camera = gauge;
  auto solve = [&](BundleProblem p) {
    for (BundleCamera& cam : p.cameras) cam.intrinsics.skew = 0.0;  // Held, as CalibrateNetwork.
    StatusOr<NetworkBundleSummary> s = SolveNetworkBundle(options, &p);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return std::make_pair(p, s.ok() ? *s : NetworkBundleSummary{});
  };
  const BundleProblem truth_start = testing::WandTruthStart(*wand, init->problem, gauge);
  const auto [from_truth, truth_summary] = solve(truth_start);
  const auto [from_init, init_summary] = solve(init->problem);
  const auto [from_perturbed, perturbed_summary] =
      solve(testing::PerturbedStart(truth_start, gauge, 0.05, 52));
  NetworkCovarianceOptions cov_options;
  cov_options.parameterization = options.parameterization;
  cov_options.num_threads = 2;
  auto cov = ComputeNetworkCovariance(from_truth, cov_options);
  ASSERT_TRUE(cov.ok()) << cov.status().ToString();
  std::string where;
  EXPECT_LT(testing::LargestDifferenceInSd(from_init, from_truth, *cov, &where), 0.05) << where;
  EXPECT_LT(testing::LargestDifferenceInSd(from_perturbed, from_truth, *cov, &where), 0.05)
      << where;
  EXPECT_NEAR(init_summary.final_cost, truth_summary.final_cost, 1e-6 * truth_summary.final_cost);
  EXPECT_NEAR(perturbed_summary.final_cost, truth_summary.final_cost,
              1e-6 * truth_summary.final_cost);
  EXPECT_EQ(init_summary.num_inliers, truth_summary.num_inliers);
  EXPECT_EQ(perturbed_summary.num_inliers, truth_summary.num_inliers);
}

}  // namespace
}  // namespace plumb
