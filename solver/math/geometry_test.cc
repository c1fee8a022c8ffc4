// SPDX-License-Identifier: Apache-2.0
// Tests of the cross-product matrix, the tangent basis, the nearest rotation, Hartley
// normalization and the null vector.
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

TEST(Geometry, NearestRotationUndoesAPerturbationAndKeepsRotations) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  for (int k = 0; k < 20; ++k) {
    const Eigen::Matrix3d r = Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng))
                                  .normalized()
                                  .toRotationMatrix();
    EXPECT_LT((NearestRotation(r) - r).norm(), 1e-12);
    EXPECT_LT((NearestRotation(2.5 * r) - r).norm(), 1e-12);  // Scale does not matter.
    Eigen::Matrix3d noisy = r;
    for (int i = 0; i < 9; ++i) noisy(i / 3, i % 3) += 1e-3 * normal(rng);
    const Eigen::Matrix3d q = NearestRotation(noisy);
    EXPECT_LT((q.transpose() * q - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(q.determinant(), 1.0, 1e-12);
    EXPECT_LT((q - r).norm(), 1e-2);
  }
  // A reflection is mapped to a proper rotation.
  EXPECT_NEAR(NearestRotation(Eigen::Vector3d(1, 1, -1).asDiagonal().toDenseMatrix()).determinant(),
              1.0, 1e-12);
}

TEST(Geometry, NormalizingSimilarityCentresAndScalesThePoints) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> normal(100.0, 30.0);
  std::vector<Eigen::Vector2d> p2;
  std::vector<Eigen::Vector3d> p3;
  for (int k = 0; k < 40; ++k) {
    p2.emplace_back(normal(rng), normal(rng));
    p3.emplace_back(normal(rng), normal(rng), normal(rng));
  }
  const Eigen::Matrix3d t2 = NormalizingSimilarity2d(p2);
  const Eigen::Matrix4d t3 = NormalizingSimilarity3d(p3);
  Eigen::Vector2d c2 = Eigen::Vector2d::Zero();
  Eigen::Vector3d c3 = Eigen::Vector3d::Zero();
  double d2 = 0.0, d3 = 0.0;
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector2d q2 = (t2 * p2[k].homogeneous()).hnormalized();
    const Eigen::Vector3d q3 = (t3 * p3[k].homogeneous()).hnormalized();
    c2 += q2 / 40.0;
    c3 += q3 / 40.0;
    d2 += q2.norm() / 40.0;
    d3 += q3.norm() / 40.0;
  }
  EXPECT_LT(c2.norm(), 1e-12);
  EXPECT_LT(c3.norm(), 1e-12);
  EXPECT_NEAR(d2, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(d3, std::sqrt(3.0), 1e-12);
  // A similarity: equal scales, no rotation.
  EXPECT_EQ(t2(0, 0), t2(1, 1));
  EXPECT_EQ(t2(0, 1), 0.0);
  // Coincident points: a translation only.
  const Eigen::Matrix3d same = NormalizingSimilarity2d({{3.0, 4.0}, {3.0, 4.0}});
  EXPECT_EQ(same(0, 0), 1.0);
  EXPECT_EQ(same(0, 2), -3.0);
}

TEST(Geometry, NullVectorOfARankDeficientSystem) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  const Eigen::Vector4d x = Eigen::Vector4d(1.0, -2.0, 0.5, 3.0).normalized();
  Eigen::MatrixXd m(6, 4);
  for (int r = 0; r < 6; ++r) {
    Eigen::Vector4d row(normal(rng), normal(rng), normal(rng), normal(rng));
    row -= row.dot(x) * x;  // Every row is orthogonal to x.
    m.row(r) = row.transpose();
  }
  const NullVector nv = SmallestRightSingularVector(m);
  EXPECT_NEAR(std::abs(nv.x.dot(x)), 1.0, 1e-12);
  ASSERT_EQ(nv.relative_singular_values.size(), 4);
  EXPECT_EQ(nv.relative_singular_values(0), 1.0);
  EXPECT_LT(nv.relative_singular_values(3), 1e-12);
  // Fewer equations than unknowns: the missing rows count as zero singular values.
  const NullVector short_nv = SmallestRightSingularVector(m.topRows(2));
  ASSERT_EQ(short_nv.relative_singular_values.size(), 4);
  EXPECT_EQ(short_nv.relative_singular_values(3), 0.0);
  EXPECT_LT((m.topRows(2) * short_nv.x).norm(), 1e-12);
}

}  // namespace
}  // namespace plumb
