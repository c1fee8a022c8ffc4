// SPDX-License-Identifier: Apache-2.0
// The network bundle on simulated rooms: exact recovery without noise, errors consistent with
// the Cramér-Rao bound with noise, outliers flagged, several hangings, linear solvers agreeing,
// bad input refused.
#include "solver/network/network_bundle.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "solver/math/constants.h"
#include "solver/network/network_covariance.h"
#include "solver/network/network_test_util.h"

namespace plumb {
namespace {

using testing::RoomSpec;

// Perturbs every camera but the gauge, the fixed points and the directions.
void Perturb(uint64_t seed, int gauge, BundleProblem* p) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  for (size_t c = 0; c < p->cameras.size(); ++c) {
    CameraIntrinsics& in = p->cameras[c].intrinsics;
    in.fx *= 1.0 + 0.01 * g(rng);
    in.fy = in.fx * (1.0 + 0.001 * g(rng));
    in.cx += 3.0 * g(rng);
    in.cy += 3.0 * g(rng);
    in.dist[kK1] += 0.01 * g(rng);
    if (static_cast<int>(c) == gauge) continue;
    Rigid3d& pose = p->cameras[c].cam_from_world;
    pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(
                        0.005, Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized())) *
                    pose.rotation;
    pose.translation += 0.01 * Eigen::Vector3d(g(rng), g(rng), g(rng));
  }
  for (Eigen::Vector3d& fp : p->fixed_points) fp += 0.01 * Eigen::Vector3d(g(rng), g(rng), g(rng));
  for (BundleInstant& in : p->instants) {
    in.direction = (in.direction + 0.01 * Eigen::Vector3d(g(rng), g(rng), g(rng))).normalized();
  }
  for (BundleObservation& o : p->observations) o.inlier = true;
}

RoomSpec SmallRoom() {
  RoomSpec spec;
  spec.num_cameras = 4;
  spec.num_instants = 200;
  return spec;
}

TEST(NetworkBundle, RecoversANoiselessRoomExactly) {
  RoomSpec spec = SmallRoom();
  spec.noise_px = 0.0;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  const BundleProblem truth = testing::TruthProblem(*room);
  BundleProblem p = truth;
  Perturb(3, 0, &p);
  NetworkBundleOptions options;
  auto summary = SolveNetworkBundle(options, &p);
  ASSERT_TRUE(summary.ok()) << summary.status().ToString();
  EXPECT_TRUE(summary->success);
  EXPECT_EQ(summary->num_outliers, 0);
  EXPECT_LT(summary->rms_px, 1e-6);
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    const auto e = testing::CameraErrors(p.cameras[c], truth.cameras[c]);
    EXPECT_LT(std::abs(e[kParamFx]) / truth.cameras[c].intrinsics.fx, 1e-8) << "camera " << c;
    EXPECT_LT(std::abs(e[kParamCx]), 1e-5);
    EXPECT_LT(std::abs(e[kParamK1]), 1e-8);
    for (int k = kParamRx; k <= kParamTz; ++k) EXPECT_LT(std::abs(e[k]), 1e-8) << k;
  }
  EXPECT_LT((p.fixed_points[0] - truth.fixed_points[0]).norm(), 1e-8);
}

TEST(NetworkBundle, NoisyErrorsAreConsistentWithTheCramerRaoBound) {
  RoomSpec spec = SmallRoom();
  spec.seed = 5;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok());
  const BundleProblem truth = testing::TruthProblem(*room);
  BundleProblem p = truth;
  Perturb(4, 0, &p);
  auto summary = SolveNetworkBundle(NetworkBundleOptions(), &p);
  ASSERT_TRUE(summary.ok()) << summary.status().ToString();
  // sigma is estimated per coordinate; its relative sd is ~1/sqrt(2 m).
  EXPECT_NEAR(summary->sigma_px, spec.noise_px, 0.05 * spec.noise_px);
  NetworkCovarianceOptions bound_options;
  bound_options.sigma_px = spec.noise_px;
  auto bound = ComputeNetworkCovariance(truth, bound_options);
  ASSERT_TRUE(bound.ok()) << bound.status().ToString();
  const std::vector<double> z = testing::NormalizedErrors(p, truth, *bound);
  ASSERT_GT(z.size(), 40u);
  double sum_sq = 0.0, worst = 0.0;
  for (double v : z) {
    sum_sq += v * v;
    worst = std::max(worst, std::abs(v));
  }
  // An efficient estimator: E z^2 = 1. The z of one room are correlated, so the mean of ~55 of
  // them varies more than chi-square would say; 2.5 and 5 sigma fail only for a biased or
  // inefficient estimate.
  EXPECT_LT(sum_sq / z.size(), 2.5);
  EXPECT_LT(worst, 5.0);
}

TEST(NetworkBundle, FlagsGrossOutliersAndStaysWithinTheBound) {
  RoomSpec spec = SmallRoom();
  spec.outlier_fraction = 0.02;
  spec.seed = 7;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok());
  const BundleProblem truth = testing::TruthProblem(*room);
  BundleProblem p = truth;
  Perturb(8, 0, &p);
  auto summary = SolveNetworkBundle(NetworkBundleOptions(), &p);
  ASSERT_TRUE(summary.ok()) << summary.status().ToString();
  int true_outliers = 0, missed = 0, false_flags = 0;
  for (size_t j = 0; j < p.observations.size(); ++j) {
    const bool outlier = !truth.observations[j].inlier;
    true_outliers += outlier;
    missed += outlier && p.observations[j].inlier;
    false_flags += !outlier && !p.observations[j].inlier;
  }
  ASSERT_GT(true_outliers, 20);
  EXPECT_EQ(missed, 0);
  EXPECT_LE(false_flags, 2);  // ~1 expected among Gaussian inliers at the automatic threshold.
  EXPECT_EQ(summary->num_outliers, true_outliers - missed + false_flags);
  NetworkCovarianceOptions bound_options;
  bound_options.sigma_px = spec.noise_px;
  auto bound = ComputeNetworkCovariance(truth, bound_options);  // Inliers of the truth.
  ASSERT_TRUE(bound.ok());
  double sum_sq = 0.0;
  const std::vector<double> z = testing::NormalizedErrors(p, truth, *bound);
  for (double v : z) sum_sq += v * v;
  EXPECT_LT(sum_sq / z.size(), 2.5);
}

TEST(NetworkBundle, EstimatesOneFixedPointPerHanging) {
  RoomSpec spec = SmallRoom();
  spec.num_hangings = 2;
  spec.num_instants = 240;
  spec.seed = 11;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok());
  const BundleProblem truth = testing::TruthProblem(*room);
  ASSERT_EQ(truth.fixed_points.size(), 2u);
  BundleProblem p = truth;
  Perturb(12, 0, &p);
  auto summary = SolveNetworkBundle(NetworkBundleOptions(), &p);
  ASSERT_TRUE(summary.ok()) << summary.status().ToString();
  NetworkCovarianceOptions bound_options;
  bound_options.sigma_px = spec.noise_px;
  auto bound = ComputeNetworkCovariance(truth, bound_options);
  ASSERT_TRUE(bound.ok());
  for (int h = 0; h < 2; ++h) {
    const Eigen::Vector3d e = p.fixed_points[h] - truth.fixed_points[h];
    const Eigen::Matrix3d cov = bound->FixedPointCovariance(h);
    // Mahalanobis distance^2 ~ chi2(3): 16 is beyond its 99.9 % quantile.
    EXPECT_LT(e.dot(cov.ldlt().solve(e)), 16.0) << "hanging " << h;
  }
  EXPECT_GT((truth.fixed_points[1] - truth.fixed_points[0]).norm(), 0.5);
}

TEST(NetworkBundle, LinearSolversReachTheSameOptimumAndTheGaugeStaysFixed) {
  RoomSpec spec = SmallRoom();
  spec.num_instants = 120;
  spec.seed = 13;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok());
  BundleProblem start = testing::TruthProblem(*room);
  Perturb(14, 2, &start);
  std::vector<double> costs;
  for (BundleLinearSolver solver :
       {BundleLinearSolver::kSparseSchur, BundleLinearSolver::kDenseSchur,
        BundleLinearSolver::kIterativeSchur}) {
    BundleProblem p = start;
    NetworkBundleOptions options;
    options.linear_solver = solver;
    options.parameterization.gauge_camera = 2;
    auto summary = SolveNetworkBundle(options, &p);
    ASSERT_TRUE(summary.ok()) << summary.status().ToString();
    costs.push_back(summary->final_cost);
    EXPECT_EQ(p.cameras[2].cam_from_world.translation, start.cameras[2].cam_from_world.translation);
    EXPECT_EQ(p.cameras[2].cam_from_world.rotation.coeffs(),
              start.cameras[2].cam_from_world.rotation.normalized().coeffs());
  }
  EXPECT_NEAR(costs[1], costs[0], 1e-6 * costs[0]);
  EXPECT_NEAR(costs[2], costs[0], 1e-4 * costs[0]);
}

TEST(NetworkBundle, ProgressIsReportedPerIteration) {
  RoomSpec spec = SmallRoom();
  spec.num_instants = 60;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok());
  BundleProblem p = testing::TruthProblem(*room);
  Perturb(15, 0, &p);
  std::vector<std::string> lines;
  NetworkBundleOptions options;
  options.progress = [&](const std::string& line) { lines.push_back(line); };
  ASSERT_TRUE(SolveNetworkBundle(options, &p).ok());
  ASSERT_GE(lines.size(), 2u);
  EXPECT_NE(lines.front().find("iteration 0"), std::string::npos);
}

// The motion fit's velocity of a string swinging +-20 deg with a 1.5 s period, seen at 30 fps:
// every offset is estimated through it, so its relative error is the offsets' relative bias (a
// quadratic's 1.2 % is 200 us on a 16 ms offset, above the offsets' ~80 us sd at 0.3 px; the
// bound 0.1 % is 16 us).
TEST(NetworkBundle, MotionFitFollowsASwingAt30Fps) {
  BundleProblem problem;
  problem.bead_distances_m = {1.0};
  problem.cameras.resize(1);
  problem.fixed_points = {Eigen::Vector3d::Zero()};
  const double amplitude = 20.0 * kDegToRad, omega = 2.0 * kPi / 1.5, rate_hz = 30.0;
  const int n = 31;
  std::vector<Eigen::Vector3d> truth_velocity;
  for (int i = 0; i < n; ++i) {
    const int from_middle = i - n / 2;  // Instants -15..15 around the middle one.
    const double t = from_middle / rate_hz;
    const double angle = amplitude * std::sin(omega * t);
    const double rate = amplitude * omega * std::cos(omega * t);
    BundleInstant in;
    in.direction = Eigen::Vector3d(std::sin(angle), 0.0, -std::cos(angle));
    in.reference_time_ns = 1'000'000'000 + static_cast<int64_t>(std::llround(t * 1e9));
    problem.instants.push_back(in);
    truth_velocity.push_back(rate * Eigen::Vector3d(std::cos(angle), 0.0, std::sin(angle)));
    BundleObservation o;
    o.instant = i;
    problem.observations.push_back(o);
  }
  const double peak = amplitude * omega;
  auto largest_error = [&](int degree) {
    EXPECT_EQ(FitInstantMotion(5, degree, 0.05, &problem), n);
    double largest = 0.0;
    for (int i = 2; i < n - 2; ++i) {
      largest = std::max(largest, (problem.instants[i].velocity - truth_velocity[i]).norm() / peak);
    }
    return largest;
  };
  const double quadratic = largest_error(2), cubic = largest_error(3);
  EXPECT_GT(quadratic, 0.005);  // The bias the cubic removes.
  EXPECT_LT(cubic, 0.001);
}

TEST(NetworkBundle, RefusesBadInput) {
  RoomSpec spec = SmallRoom();
  spec.num_instants = 30;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok());
  const BundleProblem truth = testing::TruthProblem(*room);
  {
    BundleProblem p = truth;
    p.cameras[0].active = false;
    auto r = SolveNetworkBundle(NetworkBundleOptions(), &p);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(r.status().message().find("gauge"), std::string::npos);
  }
  {
    BundleProblem p = truth;
    p.observations[3].bead = 17;
    EXPECT_EQ(SolveNetworkBundle(NetworkBundleOptions(), &p).status().code(),
              StatusCode::kInvalidArgument);
  }
  {
    BundleProblem p = truth;
    p.instants[1].direction *= 2.0;
    EXPECT_EQ(SolveNetworkBundle(NetworkBundleOptions(), &p).status().code(),
              StatusCode::kInvalidArgument);
  }
  {
    BundleProblem p = truth;
    NetworkBundleOptions options;
    options.parameterization.gauge_camera = 9;
    EXPECT_EQ(SolveNetworkBundle(options, &p).status().code(), StatusCode::kInvalidArgument);
    options = NetworkBundleOptions();
    options.max_iterations = 0;
    EXPECT_EQ(SolveNetworkBundle(options, &p).status().code(), StatusCode::kInvalidArgument);
  }
}

}  // namespace
}  // namespace plumb
