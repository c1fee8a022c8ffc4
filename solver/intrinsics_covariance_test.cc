// SPDX-License-Identifier: Apache-2.0
// Tests of a camera's covariance: standard deviations from the matrix, "not computed" by
// default.
#include "solver/intrinsics_covariance.h"

#include <gtest/gtest.h>

#include <cmath>

namespace plumb {
namespace {

TEST(IntrinsicsCovariance, StandardDeviationsAreTheRootsOfTheDiagonal) {
  IntrinsicsCovariance::Matrix m = IntrinsicsCovariance::Matrix::Zero();
  for (int p = 0; p < IntrinsicsCovariance::kSize; ++p) m(p, p) = (p + 1) * (p + 1);
  m(0, 1) = m(1, 0) = 0.5;
  m(kNumIntrinsicParams + kP1, kNumIntrinsicParams + kP1) = 0.0;  // Held fixed.
  const IntrinsicsCovariance c = IntrinsicsCovariance::FromMatrix(m);
  EXPECT_EQ(c.matrix, m);
  EXPECT_EQ(c.intrinsics_stddev[kFx], 1.0);
  EXPECT_EQ(c.intrinsics_stddev[kSkew], 5.0);
  EXPECT_EQ(c.distortion_stddev[kK1], 6.0);
  EXPECT_EQ(c.distortion_stddev[kP1], 0.0);
  CameraIntrinsics k;
  k.fx = 100.0;
  k.fy = 10.0;
  EXPECT_DOUBLE_EQ(c.RelativeFocalStddev(k), 2.0 / 10.0);
}

TEST(IntrinsicsCovariance, ADefaultCovarianceIsNotComputed) {
  const IntrinsicsCovariance c;
  for (double s : c.intrinsics_stddev) EXPECT_TRUE(std::isnan(s));
  for (double s : c.distortion_stddev) EXPECT_TRUE(std::isnan(s));
  EXPECT_TRUE(c.matrix.isZero());
  EXPECT_TRUE(std::isnan(c.RelativeFocalStddev(CameraIntrinsics())));
}

}  // namespace
}  // namespace plumb
