// SPDX-License-Identifier: Apache-2.0
// The hand-written Jacobian of NetworkViewCost against autodiff of the shared bead functor
// (BeadReprojectionError) and against numeric differentiation (ceres::GradientChecker), with
// and without distortion and skew, with beads switched off, and in the free wand's form.
#include "solver/network/network_bead_cost.h"

#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>
#include <ceres/sphere_manifold.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <memory>
#include <random>

#include "solver/zhang1d/bead_reprojection.h"

namespace plumb {
namespace {

struct Params {
  double camera[kCameraBlockSize] = {1210.0, 1195.0, 640.5,  511.0,   0.0,  // intrinsics
                                     -0.15,  0.07,   0.0011, -0.0009, -0.01};
  double fp[3] = {0.05, 0.1, 0.2};
  double dir[3];
  std::vector<double*> Blocks() { return {camera, fp, dir}; }
};

Params RandomParams(std::mt19937* rng, bool distortion, bool skew) {
  std::normal_distribution<double> g(0.0, 1.0);
  Params p;
  const Eigen::Quaterniond q(
      Eigen::AngleAxisd(0.3 * g(*rng), Eigen::Vector3d(g(*rng), g(*rng), g(*rng)).normalized()));
  double* qa = p.camera + kCameraBlockRotation;
  qa[0] = q.x();
  qa[1] = q.y();
  qa[2] = q.z();
  qa[3] = q.w();
  double* t = p.camera + kCameraBlockTranslation;
  t[0] = 0.12 + 0.05 * g(*rng);
  t[1] = -0.3 + 0.05 * g(*rng);
  t[2] = 3.1;
  Eigen::Vector3d dir(0.3 * g(*rng), 0.3 * g(*rng), -1.0);
  dir.normalize();
  for (int i = 0; i < 3; ++i) p.dir[i] = dir[i];
  if (!distortion) {
    for (int k = 0; k < 5; ++k) p.camera[kCameraBlockDistortion + k] = 0.0;
  }
  if (skew) p.camera[kSkew] = 2.5;
  return p;
}

std::vector<NetworkViewCost::Bead> Beads(int trial) {
  std::vector<NetworkViewCost::Bead> beads;
  beads.reserve(4);
  for (int k = 0; k < 4; ++k) {
    beads.push_back({0.25 * (k + 1), Eigen::Vector2d(600.0 + trial + 10 * k, 480.0 - trial), true});
  }
  return beads;
}

TEST(NetworkViewCost, JacobianMatchesAutoDiffOfTheSharedFunctor) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 40; ++trial) {
    Params p = RandomParams(&rng, trial % 2 == 0, trial % 3 == 0);
    const auto beads = Beads(trial);
    NetworkViewCost analytic(beads);
    const std::vector<double*> blocks = p.Blocks();
    std::vector<double> residuals(2 * beads.size());
    std::vector<double> j_cam(2 * beads.size() * kCameraBlockSize), j_fp(6 * beads.size()),
        j_dir(6 * beads.size());
    double* jacobians[3] = {j_cam.data(), j_fp.data(), j_dir.data()};
    ASSERT_TRUE(analytic.Evaluate(blocks.data(), residuals.data(), jacobians));
    for (size_t k = 0; k < beads.size(); ++k) {
      // The shared functor with blocks intrinsics, distortion, rotation, translation, fp, dir.
      std::unique_ptr<ceres::CostFunction> autodiff(CreateBeadReprojectionCost(
          beads[k].observed_px, beads[k].distance_m, /*with_distortion=*/true,
          /*with_pose=*/true));
      double* ad_blocks[6] = {p.camera + kCameraBlockIntrinsics,
                              p.camera + kCameraBlockDistortion,
                              p.camera + kCameraBlockRotation,
                              p.camera + kCameraBlockTranslation,
                              p.fp,
                              p.dir};
      const int sizes[6] = {5, 5, 4, 3, 3, 3};
      const int offsets[4] = {kCameraBlockIntrinsics, kCameraBlockDistortion, kCameraBlockRotation,
                              kCameraBlockTranslation};
      std::vector<std::vector<double>> j(6);
      double* jp[6];
      for (int b = 0; b < 6; ++b) {
        j[b].resize(2 * sizes[b]);
        jp[b] = j[b].data();
      }
      double r[2];
      ASSERT_TRUE(autodiff->Evaluate(ad_blocks, r, jp));
      EXPECT_NEAR(residuals[2 * k], r[0], 1e-9);
      EXPECT_NEAR(residuals[2 * k + 1], r[1], 1e-9);
      for (int row = 0; row < 2; ++row) {
        const int arow = 2 * static_cast<int>(k) + row;
        for (int b = 0; b < 4; ++b) {
          for (int col = 0; col < sizes[b]; ++col) {
            const double expected = j[b][row * sizes[b] + col];
            const double got = j_cam[arow * kCameraBlockSize + offsets[b] + col];
            EXPECT_NEAR(got, expected, 1e-9 * (1.0 + std::abs(expected)))
                << "camera sub-block " << b << " row " << row << " col " << col;
          }
        }
        for (int col = 0; col < 3; ++col) {
          EXPECT_NEAR(j_fp[arow * 3 + col], j[4][row * 3 + col],
                      1e-9 * (1 + std::abs(j[4][row * 3 + col])));
          EXPECT_NEAR(j_dir[arow * 3 + col], j[5][row * 3 + col],
                      1e-9 * (1 + std::abs(j[5][row * 3 + col])));
        }
      }
    }
  }
}

TEST(NetworkViewCost, GradientCheckerAcceptsTheJacobianOnTheManifolds) {
  std::mt19937 rng(4);
  Params p = RandomParams(&rng, true, true);
  NetworkViewCost cost(Beads(1));
  ceres::ProductManifold<ceres::EuclideanManifold<10>, ceres::EigenQuaternionManifold,
                         ceres::EuclideanManifold<3>>
      camera_manifold;
  ceres::SphereManifold<3> sphere;
  std::vector<const ceres::Manifold*> manifolds = {&camera_manifold, nullptr, &sphere};
  ceres::NumericDiffOptions numeric;
  ceres::GradientChecker checker(&cost, &manifolds, numeric);
  ceres::GradientChecker::ProbeResults results;
  const std::vector<double*> blocks = p.Blocks();
  EXPECT_TRUE(checker.Probe(blocks.data(), 1e-5, &results)) << results.error_log;
}

TEST(NetworkViewCost, DisabledBeadsContributeNothing) {
  std::mt19937 rng(6);
  Params p = RandomParams(&rng, true, false);
  NetworkViewCost cost(Beads(2));
  cost.SetEnabled(1, false);
  const std::vector<double*> blocks = p.Blocks();
  double residuals[8];
  std::vector<double> j_cam(8 * kCameraBlockSize, 1.0), j_fp(24, 1.0), j_dir(24, 1.0);
  double* jacobians[3] = {j_cam.data(), j_fp.data(), j_dir.data()};
  ASSERT_TRUE(cost.Evaluate(blocks.data(), residuals, jacobians));
  EXPECT_EQ(residuals[2], 0.0);
  EXPECT_EQ(residuals[3], 0.0);
  EXPECT_NE(residuals[0], 0.0);
  for (int row = 2; row < 4; ++row) {
    for (int col = 0; col < kCameraBlockSize; ++col) {
      EXPECT_EQ(j_cam[row * kCameraBlockSize + col], 0.0);
    }
    for (int col = 0; col < 3; ++col) {
      EXPECT_EQ(j_fp[row * 3 + col], 0.0);
      EXPECT_EQ(j_dir[row * 3 + col], 0.0);
    }
  }
}

TEST(NetworkViewCost, RefusesPointsBehindTheCamera) {
  std::mt19937 rng(5);
  Params p = RandomParams(&rng, false, false);
  p.camera[kCameraBlockTranslation + 2] = -5.0;
  NetworkViewCost cost(Beads(0));
  const std::vector<double*> blocks = p.Blocks();
  double r[8];
  EXPECT_FALSE(cost.Evaluate(blocks.data(), r, nullptr));
}

// The free-wand form (one instant block: origin then direction): the same residuals as the
// three-block form at the same numbers, its Jacobian accepted by numeric differentiation on
// Euclidean x sphere, a disabled bead contributing nothing.
TEST(NetworkViewCost, WandFormMatchesTheThreeBlockFormAndItsJacobianChecks) {
  std::mt19937 rng(8);
  Params p = RandomParams(&rng, true, true);
  NetworkViewCost three(Beads(3));
  NetworkViewCost wand(Beads(3), /*free_wand=*/true);
  double instant[6] = {p.fp[0], p.fp[1], p.fp[2], p.dir[0], p.dir[1], p.dir[2]};
  const std::vector<double*> blocks3 = p.Blocks();
  const std::vector<double*> blocks2 = {p.camera, instant};
  double r3[8], r2[8];
  ASSERT_TRUE(three.Evaluate(blocks3.data(), r3, nullptr));
  ASSERT_TRUE(wand.Evaluate(blocks2.data(), r2, nullptr));
  for (int k = 0; k < 8; ++k) EXPECT_EQ(r2[k], r3[k]) << k;

  ceres::ProductManifold<ceres::EuclideanManifold<10>, ceres::EigenQuaternionManifold,
                         ceres::EuclideanManifold<3>>
      camera_manifold;
  ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::SphereManifold<3>> instant_manifold;
  std::vector<const ceres::Manifold*> manifolds = {&camera_manifold, &instant_manifold};
  ceres::NumericDiffOptions numeric;
  ceres::GradientChecker checker(&wand, &manifolds, numeric);
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(blocks2.data(), 1e-5, &results)) << results.error_log;

  wand.SetEnabled(2, false);
  std::vector<double> j_cam(8 * kCameraBlockSize, 1.0), j_instant(8 * 6, 1.0);
  double* jacobians[2] = {j_cam.data(), j_instant.data()};
  ASSERT_TRUE(wand.Evaluate(blocks2.data(), r2, jacobians));
  EXPECT_EQ(r2[4], 0.0);
  EXPECT_EQ(r2[5], 0.0);
  for (int row = 4; row < 6; ++row) {
    for (int col = 0; col < 6; ++col) EXPECT_EQ(j_instant[row * 6 + col], 0.0);
  }
  EXPECT_NE(j_instant[0], 0.0);
}

// The continuous-time cost: its Jacobians (camera, fixed point, direction, time block) against
// numeric differentiation on the manifolds, for a moving instant with beads at their own stamps,
// one without a stamp; with zero motion it equals the synchronized cost.
TEST(NetworkTimedViewCost, GradientCheckerAcceptsTheJacobianAndZeroMotionIsStatic) {
  std::mt19937 rng(7);
  Params p = RandomParams(&rng, true, true);
  const std::vector<NetworkViewCost::Bead> plain = Beads(2);
  std::vector<NetworkTimedViewCost::Bead> beads;
  for (size_t k = 0; k < plain.size(); ++k) {
    beads.push_back(
        {plain[k].distance_m, plain[k].observed_px, 0.004 * (k + 1.0) - 0.01, k != 2, true});
  }
  const double motion[6] = {0.9, -0.4, 0.3, -3.0, 1.5, 0.7};
  double time[kTimeBlockSize] = {4.5, 21.0};  // 4.5 ms, 21 us per row.
  NetworkTimedViewCost cost(beads, motion);
  ceres::ProductManifold<ceres::EuclideanManifold<10>, ceres::EigenQuaternionManifold,
                         ceres::EuclideanManifold<3>>
      camera_manifold;
  ceres::SphereManifold<3> sphere;
  std::vector<const ceres::Manifold*> manifolds = {&camera_manifold, nullptr, &sphere, nullptr};
  ceres::NumericDiffOptions numeric;
  ceres::GradientChecker checker(&cost, &manifolds, numeric);
  ceres::GradientChecker::ProbeResults results;
  std::vector<double*> blocks = p.Blocks();
  blocks.push_back(time);
  EXPECT_TRUE(checker.Probe(blocks.data(), 1e-5, &results)) << results.error_log;

  const double still[6] = {0, 0, 0, 0, 0, 0};
  NetworkTimedViewCost timed(beads, still);
  NetworkViewCost synchronized(plain);
  std::vector<double> r_timed(2 * beads.size()), r_sync(2 * beads.size());
  ASSERT_TRUE(timed.Evaluate(blocks.data(), r_timed.data(), nullptr));
  ASSERT_TRUE(synchronized.Evaluate(blocks.data(), r_sync.data(), nullptr));
  for (size_t k = 0; k < r_sync.size(); ++k) EXPECT_NEAR(r_timed[k], r_sync[k], 1e-9);
}

// The continuous-time cost in the free wand's form (camera, [origin, direction], time block):
// its Jacobians against numeric differentiation with a moving origin and direction; with the
// origin's motion zero it equals the fixed-point form at the same numbers.
TEST(NetworkTimedViewCost, WandFormMovesItsOriginAndItsJacobianChecks) {
  std::mt19937 rng(9);
  Params p = RandomParams(&rng, true, false);
  const std::vector<NetworkViewCost::Bead> plain = Beads(4);
  std::vector<NetworkTimedViewCost::Bead> beads;
  for (size_t k = 0; k < plain.size(); ++k) {
    beads.push_back(
        {plain[k].distance_m, plain[k].observed_px, 0.003 * (k + 1.0) - 0.008, k != 1, true});
  }
  double motion[kMotionSize] = {0.9, -0.4, 0.3, -3.0, 1.5, 0.7, 0.6, -0.2, 0.4, 2.0, -1.0, 0.5};
  double time[kTimeBlockSize] = {-3.5, 12.0};
  double instant[6] = {p.fp[0], p.fp[1], p.fp[2], p.dir[0], p.dir[1], p.dir[2]};
  NetworkTimedViewCost wand(beads, motion, /*free_wand=*/true);
  ceres::ProductManifold<ceres::EuclideanManifold<10>, ceres::EigenQuaternionManifold,
                         ceres::EuclideanManifold<3>>
      camera_manifold;
  ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::SphereManifold<3>> instant_manifold;
  std::vector<const ceres::Manifold*> manifolds = {&camera_manifold, &instant_manifold, nullptr};
  ceres::NumericDiffOptions numeric;
  ceres::GradientChecker checker(&wand, &manifolds, numeric);
  ceres::GradientChecker::ProbeResults results;
  const std::vector<double*> blocks = {p.camera, instant, time};
  EXPECT_TRUE(checker.Probe(blocks.data(), 1e-5, &results)) << results.error_log;

  // A moving origin moves the beads: the residuals differ from those of a still origin.
  std::vector<double> r_moving(2 * beads.size()), r_still(2 * beads.size());
  ASSERT_TRUE(wand.Evaluate(blocks.data(), r_moving.data(), nullptr));
  for (int k = kMotionOrigin; k < kMotionSize; ++k) motion[k] = 0.0;
  ASSERT_TRUE(wand.Evaluate(blocks.data(), r_still.data(), nullptr));
  EXPECT_GT(std::abs(r_moving[0] - r_still[0]), 1e-3);
  NetworkTimedViewCost fixed(beads, motion);
  std::vector<double*> fixed_blocks = p.Blocks();
  fixed_blocks.push_back(time);
  std::vector<double> r_fixed(2 * beads.size());
  ASSERT_TRUE(fixed.Evaluate(fixed_blocks.data(), r_fixed.data(), nullptr));
  for (size_t k = 0; k < r_fixed.size(); ++k) EXPECT_NEAR(r_still[k], r_fixed[k], 1e-9) << k;
}

}  // namespace
}  // namespace plumb
