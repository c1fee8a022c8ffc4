// SPDX-License-Identifier: Apache-2.0
// The covariance of one camera's intrinsics (CameraIntrinsics: pinhole and distortion) and the
// standard deviations it gives: what every calibration path (1D, plane, stereo, 3D target) reports
// for a camera, as one value that is computed, stored and copied whole.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>

#include "solver/camera_model.h"

namespace plumb {

namespace internal {
template <int N>
std::array<double, N> NaNs() {
  std::array<double, N> a;
  a.fill(std::numeric_limits<double>::quiet_NaN());
  return a;
}
}  // namespace internal

struct IntrinsicsCovariance {
  // The parameters of CameraIntrinsics in covariance order: fx fy cx cy skew, then k1 k2 p1 p2
  // k3.
  static constexpr int kSize = kNumIntrinsicParams + kNumDistortionParams;
  using Matrix = Eigen::Matrix<double, kSize, kSize>;

  // px^2 and px x unit; rows and columns of parameters held fixed are zero.
  Matrix matrix = Matrix::Zero();
  // 1-sigma standard deviations: 0 for a parameter held fixed, NaN when not computed (the
  // default).
  std::array<double, kNumIntrinsicParams> intrinsics_stddev = internal::NaNs<kNumIntrinsicParams>();
  std::array<double, kNumDistortionParams> distortion_stddev =
      internal::NaNs<kNumDistortionParams>();

  // The covariance `matrix` and the standard deviations of its diagonal.
  static IntrinsicsCovariance FromMatrix(const Matrix& matrix);
  // The larger of sd(fx) / fx and sd(fy) / fy (NaN when not computed).
  double RelativeFocalStddev(const CameraIntrinsics& intrinsics) const;
};

}  // namespace plumb
