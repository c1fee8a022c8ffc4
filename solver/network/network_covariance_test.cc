// SPDX-License-Identifier: Apache-2.0
// The reduced information of the network bundle against a dense finite-difference computation,
// the bound against the empirical spread of repeated solves, and refusal of undetermined data.
#include "solver/network/network_covariance.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "solver/network/network_test_util.h"

namespace plumb {
namespace {

using testing::RoomSpec;

// All inlier residuals of `p` with the parameters perturbed by `delta` in the layout of
// `cov` (free camera parameters and fixed points) followed by 2 tangent coordinates per instant.
Eigen::VectorXd Residuals(const BundleProblem& p, const NetworkCovariance& cov,
                          const Eigen::VectorXd& delta) {
  BundleProblem q = p;
  const int n = static_cast<int>(cov.covariance.rows());
  for (size_t c = 0; c < q.cameras.size(); ++c) {
    for (int k = 0; k < kNumCameraParams; ++k) {
      const int g = cov.camera_index[c][k];
      if (g < 0) continue;
      const double d = delta[g];
      CameraIntrinsics& in = q.cameras[c].intrinsics;
      Rigid3d& pose = q.cameras[c].cam_from_world;
      switch (k) {
        case kParamFx:
          in.fx += d;
          break;
        case kParamFy:
          in.fy += d;
          break;
        case kParamCx:
          in.cx += d;
          break;
        case kParamCy:
          in.cy += d;
          break;
        case kParamSkew:
          in.skew += d;
          break;
        case kParamRx:
        case kParamRy:
        case kParamRz: {
          Eigen::Vector3d w = Eigen::Vector3d::Zero();
          w[k - kParamRx] = d;
          pose.rotation =
              Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized())) * pose.rotation;
          break;
        }
        case kParamTx:
        case kParamTy:
        case kParamTz:
          pose.translation[k - kParamTx] += d;
          break;
        default:
          in.dist[k - kParamK1] += d;
          break;
      }
    }
  }
  for (size_t h = 0; h < q.fixed_points.size(); ++h) {
    for (int k = 0; k < 3; ++k) {
      if (cov.fixed_point_index[h][k] >= 0) {
        q.fixed_points[h][k] += delta[cov.fixed_point_index[h][k]];
      }
    }
  }
  for (size_t i = 0; i < q.instants.size(); ++i) {
    const Eigen::Vector3d n0 = p.instants[i].direction;
    const Eigen::Vector3d b1 = n0.cross(Eigen::Vector3d::UnitX()).normalized();
    const Eigen::Vector3d b2 = n0.cross(b1);
    q.instants[i].direction = (n0 + delta[n + 2 * i] * b1 + delta[n + 2 * i + 1] * b2).normalized();
  }
  std::vector<double> r;
  for (const BundleObservation& o : q.observations) {
    if (!o.inlier) continue;
    Eigen::Vector2d e;
    EXPECT_TRUE(q.Residual(o, &e));
    r.push_back(e.x());
    r.push_back(e.y());
  }
  return Eigen::Map<Eigen::VectorXd>(r.data(), r.size());
}

TEST(NetworkCovariance, MatchesADenseFiniteDifferenceSchurComplement) {
  RoomSpec spec;
  spec.num_cameras = 3;
  spec.num_instants = 12;
  spec.bead_distances_m = {0.3, 0.6, 0.9};
  spec.seed = 21;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  const BundleProblem truth = testing::TruthProblem(*room);
  NetworkCovarianceOptions options;
  options.sigma_px = 0.5;
  options.parameterization.estimate_skew = true;  // Every parameter kind once.
  options.parameterization.estimate_distortion = {true, true, true, true, true};
  options.parameterization.gauge_camera = 1;
  auto cov = ComputeNetworkCovariance(truth, options);
  ASSERT_TRUE(cov.ok()) << cov.status().ToString();
  const int n = static_cast<int>(cov->covariance.rows());
  const int total = n + 2 * static_cast<int>(truth.instants.size());
  // Central differences on every parameter, directions included.
  const Eigen::VectorXd r0 = Residuals(truth, *cov, Eigen::VectorXd::Zero(total));
  Eigen::MatrixXd j(r0.size(), total);
  for (int a = 0; a < total; ++a) {
    const double h = a < n ? 1e-6 : 1e-7;
    Eigen::VectorXd d = Eigen::VectorXd::Zero(total);
    d[a] = h;
    const Eigen::VectorXd rp = Residuals(truth, *cov, d);
    d[a] = -h;
    const Eigen::VectorXd rm = Residuals(truth, *cov, d);
    j.col(a) = (rp - rm) / (2 * h);
  }
  // The inverse of the full information restricted to the global block is the inverse of the
  // Schur complement.
  const Eigen::MatrixXd info = j.transpose() * j / (0.5 * 0.5);
  const Eigen::MatrixXd full_cov = info.ldlt().solve(Eigen::MatrixXd::Identity(total, total));
  const Eigen::MatrixXd expected = full_cov.topLeftCorner(n, n);
  for (int a = 0; a < n; ++a) {
    const double sd_expected = std::sqrt(expected(a, a));
    const double sd = std::sqrt(cov->covariance(a, a));
    EXPECT_NEAR(sd, sd_expected, 2e-4 * sd_expected) << "parameter " << a;
  }
  // Correlations too.
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < a; ++b) {
      const double ce = expected(a, b) / std::sqrt(expected(a, a) * expected(b, b));
      const double cg =
          cov->covariance(a, b) / std::sqrt(cov->covariance(a, a) * cov->covariance(b, b));
      EXPECT_NEAR(cg, ce, 1e-3);
    }
  }
  // The gauge camera's pose and nothing else is held fixed.
  EXPECT_EQ(cov->StdDev(1, kParamTx), 0.0);
  EXPECT_GT(cov->StdDev(1, kParamFx), 0.0);
  EXPECT_GT(cov->StdDev(0, kParamTx), 0.0);
  EXPECT_EQ(cov->num_parameters, total);
}

TEST(NetworkCovariance, BoundAndReportedStdDevsMatchTheEmpiricalSpread) {
  RoomSpec spec;
  spec.num_cameras = 3;
  spec.num_instants = 120;
  spec.seed = 31;
  auto clean = testing::SimulateRoom(spec);
  ASSERT_TRUE(clean.ok());
  const BundleProblem truth = testing::TruthProblem(*clean);
  NetworkCovarianceOptions bound_options;
  bound_options.sigma_px = spec.noise_px;
  auto bound = ComputeNetworkCovariance(truth, bound_options);
  ASSERT_TRUE(bound.ok());
  // The same scene with fresh noise: solve from the truth each time.
  const int trials = 24;
  double sum_z2 = 0.0, sum_ratio = 0.0;
  int count = 0, ratio_count = 0;
  for (int t = 0; t < trials; ++t) {
    sim::ObservationOptions oo;
    oo.noise_sigma_px = spec.noise_px;
    oo.seed = 500 + t;
    auto obs = sim::MakeObservations(clean->scene, oo);
    ASSERT_TRUE(obs.ok());
    BundleProblem p = truth;
    for (size_t j = 0; j < p.observations.size(); ++j) {
      p.observations[j].uv = obs->dataset.points[p.observations[j].point].uv;
    }
    NetworkBundleOptions options;
    options.loss = RobustLoss::kNone;
    options.max_outlier_rounds = 0;
    auto summary = SolveNetworkBundle(options, &p);
    ASSERT_TRUE(summary.ok());
    for (double z : testing::NormalizedErrors(p, truth, *bound)) {
      sum_z2 += z * z;
      ++count;
    }
    auto reported = ComputeNetworkCovariance(p, NetworkCovarianceOptions());
    ASSERT_TRUE(reported.ok());
    for (size_t c = 0; c < p.cameras.size(); ++c) {
      for (int k = 0; k < kNumCameraParams; ++k) {
        const double sd = bound->StdDev(static_cast<int>(c), k);
        if (sd <= 0.0) continue;
        sum_ratio += reported->StdDev(static_cast<int>(c), k) / sd;
        ++ratio_count;
      }
    }
  }
  // mean z^2 = 1 for an efficient estimator; 24 trials of ~40 correlated parameters.
  EXPECT_NEAR(sum_z2 / count, 1.0, 0.3);
  EXPECT_NEAR(sum_ratio / ratio_count, 1.0, 0.05);
}

TEST(NetworkCovariance, RefusesAPlanarSwingNamingTheUndeterminedParameters) {
  RoomSpec spec;
  spec.num_cameras = 3;
  spec.num_instants = 100;
  spec.planar = true;
  spec.noise_px = 0.0;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok());
  NetworkCovarianceOptions options;
  options.sigma_px = 0.3;
  options.camera_names = {"left", "middle", "right"};
  // Without distortion a planar swing leaves each camera's K undetermined exactly (a plane seen
  // through a homography constrains K twice); with distortion only numerically (condition
  // ~1e10, focal sds of hundreds of pixels): both are refused. A known, fixed distortion would
  // break the exact homography ambiguity, so the case without it has distortion-free cameras.
  for (bool distortion : {false, true}) {
    BundleProblem truth = testing::TruthProblem(*room);
    if (!distortion) {
      for (BundleCamera& c : truth.cameras) c.intrinsics.dist = {};
    }
    options.parameterization.estimate_distortion = {distortion, distortion, distortion, distortion,
                                                    false};
    auto cov = ComputeNetworkCovariance(truth, options);
    ASSERT_FALSE(cov.ok()) << "distortion " << distortion;
    EXPECT_EQ(cov.status().code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(cov.status().message().find("do not determine"), std::string::npos)
        << cov.status().message();
    EXPECT_NE(cov.status().message().find("camera '"), std::string::npos);
    // The failure names, as a kind and an index, the camera whose name the sentence gives first.
    EXPECT_EQ(cov.failure().kind, NetworkFailureKind::kCameraUndetermined)
        << NetworkFailureKindName(cov.failure().kind);
    const int c = cov.failure().camera;
    ASSERT_TRUE(c >= 0 && c < 3) << c;
    const std::string& message = cov.status().message();
    const size_t named = message.find("camera '" + options.camera_names[c] + "'");
    ASSERT_NE(named, std::string::npos) << message;
    for (const std::string& other : options.camera_names) {
      EXPECT_GE(message.find("camera '" + other + "'"), named) << message;
    }
  }
}

TEST(NetworkCovariance, FailuresThatNameNoCameraSayWhatIsMissing) {
  RoomSpec spec;
  spec.num_cameras = 3;
  spec.num_instants = 60;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok());
  BundleProblem p = testing::TruthProblem(*room);
  for (BundleObservation& o : p.observations) o.inlier = false;
  auto cov = ComputeNetworkCovariance(p, NetworkCovarianceOptions());
  ASSERT_FALSE(cov.ok());
  EXPECT_EQ(cov.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(cov.failure().kind, NetworkFailureKind::kUndetermined);
  EXPECT_EQ(cov.failure().camera, -1);
  EXPECT_NE(cov.status().message().find("no inlier"), std::string::npos) << cov.status().message();

  NetworkCovarianceOptions bad;
  bad.sigma_px = -1.0;
  cov = ComputeNetworkCovariance(testing::TruthProblem(*room), bad);
  ASSERT_FALSE(cov.ok());
  EXPECT_EQ(cov.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(cov.failure().kind, NetworkFailureKind::kInvalidInput);
}

TEST(NetworkCovariance, RefusesBadOptions) {
  BundleProblem p;
  EXPECT_FALSE(ComputeNetworkCovariance(p, NetworkCovarianceOptions()).ok());
  NetworkCovarianceOptions options;
  options.sigma_px = -1.0;
  EXPECT_FALSE(options.Check(2).ok());
  options.sigma_px = 0.0;
  options.min_relative_eigenvalue = 0.0;
  EXPECT_FALSE(options.Check(2).ok());
}

}  // namespace
}  // namespace plumb
