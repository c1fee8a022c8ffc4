// SPDX-License-Identifier: Apache-2.0
// The hand-written Jacobian of NetworkBeadCost against autodiff of the same model and against
// numeric differentiation (ceres::GradientChecker), with and without distortion and skew.
#include "solver/cost_functions/network_bead_cost.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <ceres/rotation.h>
#include <ceres/sphere_manifold.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <memory>
#include <random>

namespace plumb {
namespace {

// The same residual written once, templated, for autodiff.
struct AutoDiffBead {
  AutoDiffBead(double d, const Eigen::Vector2d& uv) : d_(d), uv_(uv) {}
  template <typename T>
  bool operator()(const T* intr, const T* dist, const T* q, const T* t, const T* fp, const T* dir,
                  T* residuals) const {
    const T bead[3] = {fp[0] + d_ * dir[0], fp[1] + d_ * dir[1], fp[2] + d_ * dir[2]};
    const T q_wxyz[4] = {q[3], q[0], q[1], q[2]};
    T x[3];
    ceres::UnitQuaternionRotatePoint(q_wxyz, bead, x);
    for (int i = 0; i < 3; ++i) x[i] += t[i];
    T pixel[2];
    ProjectToPixel(intr, dist, x, pixel);
    residuals[0] = pixel[0] - uv_[0];
    residuals[1] = pixel[1] - uv_[1];
    return true;
  }
  double d_;
  Eigen::Vector2d uv_;
};

struct Params {
  double intr[5] = {1210.0, 1195.0, 640.5, 511.0, 0.0};
  double dist[5] = {-0.15, 0.07, 0.0011, -0.0009, -0.01};
  double q[4];
  double t[3] = {0.12, -0.3, 3.1};
  double fp[3] = {0.05, 0.1, 0.2};
  double dir[3];
  std::vector<double*> Blocks() { return {intr, dist, q, t, fp, dir}; }
};

Params RandomParams(std::mt19937* rng, bool distortion, bool skew) {
  std::normal_distribution<double> g(0.0, 1.0);
  Params p;
  Eigen::Quaterniond q(
      Eigen::AngleAxisd(0.3 * g(*rng), Eigen::Vector3d(g(*rng), g(*rng), g(*rng)).normalized()));
  p.q[0] = q.x();
  p.q[1] = q.y();
  p.q[2] = q.z();
  p.q[3] = q.w();
  Eigen::Vector3d dir(0.3 * g(*rng), 0.3 * g(*rng), -1.0);
  dir.normalize();
  for (int i = 0; i < 3; ++i) p.dir[i] = dir[i];
  if (!distortion) {
    for (double& d : p.dist) d = 0.0;
  }
  if (skew) p.intr[kSkew] = 2.5;
  return p;
}

TEST(NetworkBeadCost, JacobianMatchesAutoDiff) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 40; ++trial) {
    Params p = RandomParams(&rng, trial % 2 == 0, trial % 3 == 0);
    const double d = 0.25 + 0.25 * (trial % 4);
    const Eigen::Vector2d uv(600.0 + trial, 480.0 - trial);
    NetworkBeadCost analytic(d, uv);
    ceres::AutoDiffCostFunction<AutoDiffBead, 2, 5, 5, 4, 3, 3, 3> autodiff(
        new AutoDiffBead(d, uv));
    const std::vector<double*> blocks = p.Blocks();
    const int sizes[6] = {5, 5, 4, 3, 3, 3};
    double r_a[2], r_b[2];
    std::vector<std::vector<double>> j_a(6), j_b(6);
    double* ja[6];
    double* jb[6];
    for (int k = 0; k < 6; ++k) {
      j_a[k].resize(2 * sizes[k]);
      j_b[k].resize(2 * sizes[k]);
      ja[k] = j_a[k].data();
      jb[k] = j_b[k].data();
    }
    ASSERT_TRUE(analytic.Evaluate(blocks.data(), r_a, ja));
    ASSERT_TRUE(autodiff.Evaluate(blocks.data(), r_b, jb));
    EXPECT_NEAR(r_a[0], r_b[0], 1e-9);
    EXPECT_NEAR(r_a[1], r_b[1], 1e-9);
    for (int k = 0; k < 6; ++k) {
      for (int i = 0; i < 2 * sizes[k]; ++i) {
        EXPECT_NEAR(j_a[k][i], j_b[k][i], 1e-9 * (1.0 + std::abs(j_b[k][i])))
            << "block " << k << " entry " << i << " trial " << trial;
      }
    }
  }
}

TEST(NetworkBeadCost, GradientCheckerAcceptsTheJacobianOnTheManifolds) {
  std::mt19937 rng(4);
  Params p = RandomParams(&rng, true, true);
  NetworkBeadCost cost(0.75, Eigen::Vector2d(700.0, 420.0));
  ceres::EigenQuaternionManifold quaternion;
  ceres::SphereManifold<3> sphere;
  std::vector<const ceres::Manifold*> manifolds = {nullptr, nullptr, &quaternion,
                                                   nullptr, nullptr, &sphere};
  ceres::NumericDiffOptions numeric;
  ceres::GradientChecker checker(&cost, &manifolds, numeric);
  ceres::GradientChecker::ProbeResults results;
  const std::vector<double*> blocks = p.Blocks();
  EXPECT_TRUE(checker.Probe(blocks.data(), 1e-5, &results)) << results.error_log;
}

TEST(NetworkBeadCost, RefusesPointsBehindTheCamera) {
  std::mt19937 rng(5);
  Params p = RandomParams(&rng, false, false);
  p.t[2] = -5.0;
  NetworkBeadCost cost(0.5, Eigen::Vector2d(0, 0));
  const std::vector<double*> blocks = p.Blocks();
  double r[2];
  EXPECT_FALSE(cost.Evaluate(blocks.data(), r, nullptr));
}

}  // namespace
}  // namespace plumb
