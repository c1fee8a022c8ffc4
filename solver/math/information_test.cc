// SPDX-License-Identifier: Apache-2.0
// Tests of the Jacobi-scaled inversion of an information matrix.
#include "solver/math/information.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

namespace plumb {
namespace {

Eigen::MatrixXd RandomInformation(int n, int rows, std::mt19937_64* rng) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd j(rows, n);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < n; ++c) j(r, c) = normal(*rng);
  }
  return j.transpose() * j;
}

TEST(Information, InverseIsTheVarianceTimesTheInverseWhateverTheUnits) {
  std::mt19937_64 rng(13);
  const Eigen::MatrixXd info = RandomInformation(6, 40, &rng);
  const InformationInverse inv = InvertInformation(info, 0.25, 1e-12);
  ASSERT_EQ(inv.outcome, InformationInverse::Outcome::kOk);
  const Eigen::MatrixXd expected = 0.25 * info.ldlt().solve(Eigen::MatrixXd::Identity(6, 6));
  EXPECT_LT((inv.covariance - expected).norm(), 1e-12 * expected.norm());
  // Parameters in other units (a diagonal change of variables): the covariance follows, the
  // reciprocal condition of the scaled matrix does not change.
  const Eigen::VectorXd units = (Eigen::VectorXd(6) << 1e-3, 1.0, 1e3, 10.0, 1e-2, 1e4).finished();
  const InformationInverse scaled =
      InvertInformation(units.asDiagonal() * info * units.asDiagonal(), 0.25, 1e-12);
  ASSERT_EQ(scaled.outcome, InformationInverse::Outcome::kOk);
  EXPECT_NEAR(scaled.reciprocal_condition, inv.reciprocal_condition,
              1e-9 * inv.reciprocal_condition);
  const Eigen::MatrixXd back = units.asDiagonal() * scaled.covariance * units.asDiagonal();
  EXPECT_LT((back - inv.covariance).norm(), 1e-9 * inv.covariance.norm());
  EXPECT_GT(inv.reciprocal_condition, 0.0);
  EXPECT_LE(inv.reciprocal_condition, 1.0);
}

TEST(Information, AnUndeterminedCombinationIsSingularAndNamed) {
  std::mt19937_64 rng(17);
  // Parameters 1 and 3 enter every residual only as their sum.
  std::normal_distribution<double> normal;
  Eigen::MatrixXd j(30, 4);
  for (int r = 0; r < 30; ++r) {
    const double shared = normal(rng);
    j.row(r) << normal(rng), shared, normal(rng), shared;
  }
  const InformationInverse inv = InvertInformation(j.transpose() * j, 1.0, 1e-12);
  EXPECT_EQ(inv.outcome, InformationInverse::Outcome::kSingular);
  EXPECT_LT(inv.reciprocal_condition, 1e-12);
  ASSERT_EQ(inv.weakest_direction.size(), 4);
  EXPECT_NEAR(std::abs(inv.weakest_direction(1)), std::sqrt(0.5), 1e-6);
  EXPECT_NEAR(inv.weakest_direction(1), -inv.weakest_direction(3), 1e-6);
  // A limit above the reciprocal condition of a regular matrix refuses it too.
  const Eigen::MatrixXd info = RandomInformation(3, 20, &rng);
  const InformationInverse regular = InvertInformation(info, 1.0, 0.0);
  ASSERT_EQ(regular.outcome, InformationInverse::Outcome::kOk);
  EXPECT_EQ(InvertInformation(info, 1.0, 2.0 * regular.reciprocal_condition).outcome,
            InformationInverse::Outcome::kSingular);
}

TEST(Information, AnUnobservedParameterHasNoInformation) {
  std::mt19937_64 rng(19);
  Eigen::MatrixXd info = RandomInformation(5, 20, &rng);
  info.row(2).setZero();
  info.col(2).setZero();
  const InformationInverse inv = InvertInformation(info, 1.0, 0.0);
  EXPECT_EQ(inv.outcome, InformationInverse::Outcome::kNoInformation);
  EXPECT_EQ(inv.uninformed_parameter, 2);
  // Nothing to estimate is not an error.
  EXPECT_EQ(InvertInformation(Eigen::MatrixXd(0, 0), 1.0, 0.0).outcome,
            InformationInverse::Outcome::kOk);
}

}  // namespace
}  // namespace plumb
