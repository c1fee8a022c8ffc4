// SPDX-License-Identifier: Apache-2.0
// Standard deviations from a camera's covariance (see intrinsics_covariance.h).
#include "solver/intrinsics_covariance.h"

#include <algorithm>
#include <cmath>

namespace plumb {

IntrinsicsCovariance IntrinsicsCovariance::FromMatrix(const Matrix& matrix) {
  IntrinsicsCovariance c;
  c.matrix = matrix;
  for (int p = 0; p < kNumIntrinsicParams; ++p) {
    c.intrinsics_stddev[p] = std::sqrt(std::max(0.0, matrix(p, p)));
  }
  for (int p = 0; p < kNumDistortionParams; ++p) {
    const int k = kNumIntrinsicParams + p;
    c.distortion_stddev[p] = std::sqrt(std::max(0.0, matrix(k, k)));
  }
  return c;
}

double IntrinsicsCovariance::RelativeFocalStddev(const CameraIntrinsics& intrinsics) const {
  return std::max(intrinsics_stddev[kFx] / intrinsics.fx, intrinsics_stddev[kFy] / intrinsics.fy);
}

}  // namespace plumb
