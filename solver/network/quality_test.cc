// SPDX-License-Identifier: Apache-2.0
// Tests of the network calibration's quality figures (bead spacing by free triangulation,
// coverage, direction spread of planar and spherical swings, weak parameters) and of its world
// frame (the simulator's convention recovered from an arbitrary bundle frame).
#include "solver/network/quality.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "solver/math/constants.h"
#include "solver/network/network_test_util.h"
#include "solver/network/world_frame.h"
#include "solver/simulation/pendulum.h"

namespace plumb {
namespace {

using sim::PendulumOptions;
using sim::PendulumTrajectory;
using sim::ReleaseState;
using testing::RoomSpec;

RoomSpec Room(double noise, bool planar = false) {
  RoomSpec spec;
  spec.num_cameras = 4;
  spec.num_instants = 200;
  spec.noise_px = noise;
  spec.planar = planar;
  spec.seed = 21;
  return spec;
}

TEST(WorldFrame, RecoversTheSimulatorsWorldFromAnArbitraryBundleFrame) {
  auto room = testing::SimulateRoom(Room(0.0));
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  const BundleProblem truth = testing::TruthProblem(*room);
  BundleProblem p = truth;
  const Rigid3d other_from_world(
      Eigen::Quaterniond(Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -1, 0.4).normalized())),
      Eigen::Vector3d(2.0, -0.5, 7.0));
  TransformBundleProblem(other_from_world, &p);
  auto frame = ComputeWorldFrame(p, 0, {"a", "b", "c", "d"});
  ASSERT_TRUE(frame.ok()) << frame.status().ToString();
  EXPECT_NE(frame->description.find("'a'"), std::string::npos);
  TransformBundleProblem(frame->world_from_bundle, &p);
  EXPECT_LT(p.fixed_points[0].norm(), 1e-9);
  // +X towards camera 0: its centre has y = 0 and x > 0.
  const Eigen::Vector3d centre = p.cameras[0].cam_from_world.Inverse().translation;
  EXPECT_NEAR(centre.y(), 0.0, 1e-9);
  EXPECT_GT(centre.x(), 0.0);
  // The vertical is the mean string direction: within a fraction of a degree of gravity.
  const Eigen::Matrix3d world_est_from_true =
      p.cameras[0].cam_from_world.RotationMatrix().transpose() *
      truth.cameras[0].cam_from_world.RotationMatrix();
  EXPECT_LT(Eigen::AngleAxisd(world_est_from_true).angle(), 1.0 * kPi / 180.0);
  // Every camera agrees on that rotation (a rigid change of frame).
  for (size_t c = 1; c < p.cameras.size(); ++c) {
    const Eigen::Matrix3d r = p.cameras[c].cam_from_world.RotationMatrix().transpose() *
                              truth.cameras[c].cam_from_world.RotationMatrix();
    EXPECT_LT((r - world_est_from_true).norm(), 1e-9);
  }
}

TEST(WorldFrame, RefusesAnInactiveCameraAndNoObservation) {
  auto room = testing::SimulateRoom(Room(0.0));
  ASSERT_TRUE(room.ok());
  BundleProblem p = testing::TruthProblem(*room);
  p.cameras[2].active = false;
  EXPECT_FALSE(ComputeWorldFrame(p, 2).ok());
  for (BundleObservation& o : p.observations) o.inlier = false;
  auto frame = ComputeWorldFrame(p, 0);
  ASSERT_FALSE(frame.ok());
  EXPECT_EQ(frame.status().code(), StatusCode::kFailedPrecondition);
}

// A camera whose beads are all outliers, or most of them, fits poorly and is named with its
// counts; a few outliers, the kept (gauge) camera and an inactive camera are not.
TEST(Quality, ACameraWhoseBeadsAreMostlyOutliersFitsPoorly) {
  auto room = testing::SimulateRoom(Room(0.0));
  ASSERT_TRUE(room.ok());
  BundleProblem p = testing::TruthProblem(*room);
  std::string reason;
  EXPECT_EQ(PoorlyFittingCamera(p, 0, 0.5, &reason), -1) << reason;
  int k = 0;
  for (BundleObservation& o : p.observations) {
    if (o.camera == 2) o.inlier = (k++ % 10) == 0;  // 10 % inliers.
  }
  const CameraFit fit = FitOfCamera(p, 2);
  EXPECT_EQ(fit.beads, k);
  EXPECT_EQ(fit.inliers, (k + 9) / 10);
  EXPECT_EQ(PoorlyFittingCamera(p, 0, 0.5, &reason), 2);
  EXPECT_NE(reason.find("only " + std::to_string(fit.inliers) + " of its " +
                        std::to_string(fit.beads) + " beads fit"),
            std::string::npos)
      << reason;
  EXPECT_EQ(PoorlyFittingCamera(p, 2, 0.5, &reason), -1);  // Kept.
  for (BundleObservation& o : p.observations) {
    if (o.camera == 2) o.inlier = false;
  }
  EXPECT_EQ(PoorlyFittingCamera(p, 0, 0.0, &reason), 2);  // None at all: even at fraction 0.
  p.cameras[2].active = false;
  EXPECT_EQ(PoorlyFittingCamera(p, 0, 0.5, &reason), -1);
  p.cameras[2].active = true;
  k = 0;
  for (BundleObservation& o : p.observations) {
    if (o.camera == 2) o.inlier = (k++ % 10) != 0;  // 90 % inliers.
  }
  EXPECT_EQ(PoorlyFittingCamera(p, 0, 0.5, &reason), -1) << reason;
}

TEST(Quality, BeadSpacingIsExactWithoutNoiseAndSmallWithIt) {
  auto exact = testing::SimulateRoom(Room(0.0));
  ASSERT_TRUE(exact.ok());
  const BeadSpacingStats s0 = MeasureBeadSpacing(testing::TruthProblem(*exact));
  ASSERT_GT(s0.num_pairs, 100);
  EXPECT_LT(s0.std_over_mean_pct, 1e-6);
  EXPECT_LT(std::abs(s0.mean_error_mm), 1e-6);
  auto noisy = testing::SimulateRoom(Room(0.3));
  ASSERT_TRUE(noisy.ok());
  const BeadSpacingStats s1 = MeasureBeadSpacing(testing::TruthProblem(*noisy));
  EXPECT_EQ(s1.num_pairs, s0.num_pairs);
  // 0.3 px at ~2.5 m with f ~1300 px is ~0.6 mm per view; four views, 25 cm spacings.
  EXPECT_GT(s1.std_over_mean_pct, 0.01);
  EXPECT_LT(s1.std_over_mean_pct, 0.3);
  EXPECT_NEAR(s1.mean_triangulation_rms_px, 0.3, 0.15);
}

TEST(Quality, DirectionSpreadSeparatesPlanarFromSphericalSwings) {
  auto spherical = testing::SimulateRoom(Room(0.0));
  auto planar = testing::SimulateRoom(Room(0.0, true));
  ASSERT_TRUE(spherical.ok() && planar.ok());
  const auto s = DirectionSpreads(testing::TruthProblem(*spherical));
  const auto p = DirectionSpreads(testing::TruthProblem(*planar));
  ASSERT_EQ(s.size(), 1u);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_NEAR(s[0](0), 1.0, 1e-12);
  EXPECT_GT(s[0](2), QualityOptions().min_planar_spread);
  EXPECT_LT(p[0](2), 1e-6);
  EXPECT_GT(p[0](1), QualityOptions().min_second_spread);
  const QualityReport report =
      AssessQuality(testing::TruthProblem(*planar), nullptr, {},
                    {{1280, 1024}, {1280, 1024}, {1280, 1024}, {1280, 1024}});
  EXPECT_TRUE(report.degenerate);
}

TEST(Quality, GridCoverageCountsCells) {
  EXPECT_EQ(GridCoverage({}, 800, 600, 8, 6), 0.0);
  EXPECT_NEAR(GridCoverage({{10, 10}}, 800, 600, 8, 6), 1.0 / 48.0, 1e-12);
  std::vector<Eigen::Vector2d> all;
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 8; ++c) all.emplace_back(50 + 100 * c, 50 + 100 * r);
  }
  EXPECT_NEAR(GridCoverage(all, 800, 600, 8, 6), 1.0, 1e-12);
  // Outside the image counts nothing.
  EXPECT_EQ(GridCoverage({{-5, 10}, {900, 10}}, 800, 600, 8, 6), 0.0);
}

TEST(Quality, ReportsRmsWeakParametersAndASuggestion) {
  auto room = testing::SimulateRoom(Room(0.3));
  ASSERT_TRUE(room.ok());
  const BundleProblem truth = testing::TruthProblem(*room);
  NetworkCovarianceOptions co;
  co.sigma_px = 0.3;
  auto cov = ComputeNetworkCovariance(truth, co);
  ASSERT_TRUE(cov.ok()) << cov.status().ToString();
  QualityOptions qo;
  qo.weak_rotation_rad = 1e-6;  // Everything is weak at this threshold: a weakest camera.
  const std::vector<Eigen::Vector2i> sizes(4, Eigen::Vector2i(1280, 1024));
  const QualityReport q = AssessQuality(truth, &*cov, {"a", "b", "c", "d"}, sizes, qo);
  ASSERT_EQ(q.cameras.size(), 4u);
  EXPECT_NEAR(q.rms_px, 0.3 * std::sqrt(2.0), 0.05);
  for (size_t c = 1; c < 4; ++c) {
    EXPECT_NEAR(q.cameras[c].rms_px, 0.3 * std::sqrt(2.0), 0.06);
    EXPECT_GT(q.cameras[c].coverage, 0.0);
    EXPECT_FALSE(q.cameras[c].weak_parameters.empty()) << c;
  }
  EXPECT_GE(q.weakest_camera, 0);
  EXPECT_FALSE(q.degenerate);
}

// Directions of a damped, pushed spherical pendulum sampled at 60 Hz with direction noise, in a
// bundle frame rotated away from the world.
BundleProblem SwingProblem(double noise_rad, bool timed, const Rigid3d& bundle_from_world) {
  PendulumOptions po;
  po.damping_per_s = 0.05;
  po.push_rate_hz = 0.3;
  po.seed = 7;
  PendulumTrajectory swing(po,
                           ReleaseState(0.35, 0.4, 0.3, po.gravity_mps2, po.equivalent_length_m));
  BundleProblem p;
  p.bead_distances_m = {0.3, 0.6, 0.9};
  p.fixed_points.push_back(Eigen::Vector3d::Zero());
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, noise_rad);
  for (int i = 0; i < 400; ++i) {
    const double t = i / 60.0;
    BundleInstant in;
    in.id = InstantId(i);
    Eigen::Vector3d d = swing.StateAt(t).direction;
    d = (d + Eigen::Vector3d(n(rng), n(rng), n(rng))).normalized();
    in.direction = bundle_from_world.rotation * d;
    in.time_ns = timed ? static_cast<int64_t>(1e9 * t) + 1'700'000'000'000'000'000 : -1;
    p.instants.push_back(in);
  }
  return p;
}

TEST(WorldFrame, GravityFromTheSwingDynamicsBeatsTheMeanDirection) {
  const Rigid3d bundle_from_world(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized())),
      Eigen::Vector3d::Zero());
  const Eigen::Vector3d up_truth = bundle_from_world.rotation * Eigen::Vector3d::UnitZ();
  const BundleProblem p = SwingProblem(1e-4, true, bundle_from_world);
  auto g = EstimateGravityFromSwing(p, {});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  const double error = std::acos(std::min(1.0, g->up.dot(up_truth)));
  EXPECT_LT(error, 4.0 * g->tilt_stddev_rad + 1e-5);
  EXPECT_LT(error, 0.2 * kPi / 180.0);
  EXPECT_GT(g->num_triples, 300);  // Pushes are trimmed, the rest is kept.
  EXPECT_NEAR(g->damping_per_s, 0.05, 0.05);
  // The mean direction of this asymmetric, pushed swing is further off.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const BundleInstant& in : p.instants) mean += in.direction;
  EXPECT_GT(std::acos(std::min(1.0, -mean.normalized().dot(up_truth))), 5.0 * error);
  // Without timestamps there are no dynamics to use.
  EXPECT_EQ(
      EstimateGravityFromSwing(SwingProblem(1e-4, false, bundle_from_world), {}).status().code(),
      StatusCode::kFailedPrecondition);
}

TEST(WorldFrame, PlanarSwingDynamicsStillGiveGravity) {
  // The equations across the plane force G into it; those along its normal place it there.
  PendulumOptions po;
  po.planar = true;
  PendulumTrajectory swing(po,
                           ReleaseState(0.35, 0.0, 0.0, po.gravity_mps2, po.equivalent_length_m));
  BundleProblem p;
  p.fixed_points.push_back(Eigen::Vector3d::Zero());
  for (int i = 0; i < 200; ++i) {
    BundleInstant in;
    in.id = InstantId(i);
    in.direction = swing.StateAt(i / 60.0).direction;
    in.time_ns = static_cast<int64_t>(1e9 * i / 60.0);
    p.instants.push_back(in);
  }
  auto g = EstimateGravityFromSwing(p, {});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_LT(std::acos(std::min(1.0, g->up.z())), 1e-6);
}

}  // namespace
}  // namespace plumb
