// SPDX-License-Identifier: Apache-2.0
// Tests of the cross-product matrix and the tangent basis.
#include "solver/math/geometry.h"

#include <gtest/gtest.h>

#include <random>

namespace plumb {
namespace {

TEST(Geometry, CrossProductMatrixIsTheCrossProduct) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  for (int k = 0; k < 20; ++k) {
    const Eigen::Vector3d v(normal(rng), normal(rng), normal(rng));
    const Eigen::Vector3d w(normal(rng), normal(rng), normal(rng));
    EXPECT_LT((CrossProductMatrix(v) * w - v.cross(w)).norm(), 1e-14 * (1 + v.norm() * w.norm()));
    EXPECT_EQ(CrossProductMatrix(v).transpose(), -CrossProductMatrix(v));
  }
}

TEST(Geometry, TangentBasisIsOrthonormalAndRightHanded) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  std::vector<Eigen::Vector3d> dirs = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                       Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitX()};
  for (int k = 0; k < 50; ++k) {
    dirs.push_back(Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized());
  }
  for (const Eigen::Vector3d& n : dirs) {
    Eigen::Vector3d b1, b2;
    TangentBasis(n, &b1, &b2);
    EXPECT_NEAR(b1.norm(), 1.0, 1e-14);
    EXPECT_NEAR(b2.norm(), 1.0, 1e-14);
    EXPECT_NEAR(b1.dot(n), 0.0, 1e-14);
    EXPECT_NEAR(b2.dot(n), 0.0, 1e-14);
    EXPECT_NEAR(b1.dot(b2), 0.0, 1e-14);
    EXPECT_GT(n.cross(b1).dot(b2), 0.0);
  }
}

}  // namespace
}  // namespace plumb
