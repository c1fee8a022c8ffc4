// SPDX-License-Identifier: Apache-2.0
// The analytic per-instant string cost against the autodiff bead functor (values and Jacobians)
// and against finite differences on the manifolds (ceres::GradientChecker).
#include "solver/zhang1d/string_reprojection_cost.h"

#include <ceres/gradient_checker.h>
#include <ceres/sphere_manifold.h>
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "solver/zhang1d/bead_reprojection.h"

namespace plumb {
namespace {

TEST(StringReprojectionCost, MatchesTheAutodiffBeadFunctor) {
  std::mt19937 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    double intrinsics[5] = {900 + 50 * normal(rng), 950 + 50 * normal(rng), 320 + 5 * normal(rng),
                            240 + 5 * normal(rng), 2.0 * normal(rng)};
    double fixed_point[3] = {0.1 * normal(rng), 0.3 + 0.1 * normal(rng), 1.6};
    Eigen::Vector3d n(0.4 * normal(rng), -1.0, 0.4 * normal(rng));
    n.normalize();
    const std::vector<double> d = {0.0, 0.2, 0.45, 0.7};
    std::vector<Eigen::Vector2d> obs;
    for (size_t k = 0; k < d.size(); ++k) {
      obs.emplace_back(300 + 40 * normal(rng), 200 + 40 * normal(rng));
    }
    const double sigma = 0.7;
    StringReprojectionCost cost(obs, d, sigma);
    ASSERT_EQ(cost.num_residuals(), 8);

    const double* blocks[] = {intrinsics, fixed_point, n.data()};
    double r[8];
    double j0[8 * 5], j1[8 * 3], j2[8 * 3];
    double* jac[] = {j0, j1, j2};
    ASSERT_TRUE(cost.Evaluate(blocks, r, jac));
    for (size_t k = 0; k < d.size(); ++k) {
      std::unique_ptr<ceres::CostFunction> bead(
          CreateBeadReprojectionCost(obs[k], d[k], false, false, sigma));
      double rb[2], b0[10], b1[6], b2[6];
      double* jb[] = {b0, b1, b2};
      ASSERT_TRUE(bead->Evaluate(blocks, rb, jb));
      for (int row = 0; row < 2; ++row) {
        EXPECT_NEAR(r[2 * k + row], rb[row], 1e-10);
        for (int c = 0; c < 5; ++c) EXPECT_NEAR(j0[(2 * k + row) * 5 + c], b0[row * 5 + c], 1e-10);
        for (int c = 0; c < 3; ++c) {
          EXPECT_NEAR(j1[(2 * k + row) * 3 + c], b1[row * 3 + c], 1e-10);
          EXPECT_NEAR(j2[(2 * k + row) * 3 + c], b2[row * 3 + c], 1e-10);
        }
      }
    }

    ceres::SphereManifold<3> sphere;
    std::vector<const ceres::Manifold*> manifolds = {nullptr, nullptr, &sphere};
    ceres::NumericDiffOptions numeric;
    numeric.ridders_relative_initial_step_size = 1e-3;
    ceres::GradientChecker checker(&cost, &manifolds, numeric);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(blocks, 1e-6, &results)) << results.error_log;
  }
}

TEST(StringReprojectionCost, RejectsBeadsBehindTheCamera) {
  double intrinsics[5] = {1000, 1000, 320, 240, 0};
  double fixed_point[3] = {0, 0, 1.0};
  double n[3] = {0, 0, -1};
  StringReprojectionCost cost({{1, 1}, {2, 2}}, {0.5, 1.5});
  const double* blocks[] = {intrinsics, fixed_point, n};
  double r[4];
  EXPECT_FALSE(cost.Evaluate(blocks, r, nullptr));
}

}  // namespace
}  // namespace plumb
