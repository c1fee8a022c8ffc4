// SPDX-License-Identifier: Apache-2.0
// Tests of the robust-loss names and their Ceres functions.
#include "solver/math/robust_loss.h"

#include <gtest/gtest.h>

#include <cmath>

namespace plumb {
namespace {

TEST(RobustLoss, NamesRoundTrip) {
  const std::vector<std::string> names = RobustLossNames();
  EXPECT_EQ(names, (std::vector<std::string>{"none", "huber", "cauchy"}));
  for (const std::string& name : names) {
    RobustLoss loss = RobustLoss::kCauchy;
    ASSERT_TRUE(ParseRobustLoss(name, &loss)) << name;
    EXPECT_EQ(RobustLossName(loss), name);
  }
  RobustLoss untouched = RobustLoss::kHuber;
  EXPECT_FALSE(ParseRobustLoss("Huber", &untouched));
  EXPECT_FALSE(ParseRobustLoss("", &untouched));
  EXPECT_EQ(untouched, RobustLoss::kHuber);
}

TEST(RobustLoss, CeresFunctionsHaveTheirThreshold) {
  EXPECT_EQ(MakeLossFunction(RobustLoss::kNone, 2.0), nullptr);
  const double scale = 2.0;  // Residuals up to 2 are quadratic for Huber.
  double rho[3];
  auto huber = MakeLossFunction(RobustLoss::kHuber, scale);
  ASSERT_NE(huber, nullptr);
  huber->Evaluate(3.0, rho);  // s = r^2 = 3 < scale^2: least squares.
  EXPECT_DOUBLE_EQ(rho[0], 3.0);
  huber->Evaluate(16.0, rho);  // |r| = 4: linear, 2 b |r| - b^2 with b = scale.
  EXPECT_DOUBLE_EQ(rho[0], 2.0 * scale * 4.0 - scale * scale);
  auto cauchy = MakeLossFunction(RobustLoss::kCauchy, scale);
  ASSERT_NE(cauchy, nullptr);
  cauchy->Evaluate(16.0, rho);
  EXPECT_NEAR(rho[0], scale * scale * std::log1p(16.0 / (scale * scale)), 1e-12);
}

}  // namespace
}  // namespace plumb
