// SPDX-License-Identifier: Apache-2.0
// The camera model of plumb: pinhole with skew (Zhang (2004), eq. (2.2)) and OpenCV's
// radial-tangential distortion (k1 k2 p1 p2 k3), in templated form for Ceres autodiff and in plain
// form.
//
// Pixel coordinates follow OpenCV: the centre of the top-left pixel is (0, 0).
// Projection of a point X_cam = (X, Y, Z), Z > 0:
//   x = X/Z, y = Y/Z;  r2 = x^2 + y^2;  radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//   xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//   yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx xd + skew yd + cx,   v = fy yd + cy
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace plumb {

// Layout of the Ceres parameter blocks of a camera.
constexpr int kNumIntrinsicParams = 5;   // fx, fy, cx, cy, skew
constexpr int kNumDistortionParams = 5;  // k1, k2, p1, p2, k3 (OpenCV order)
enum IntrinsicIndex { kFx = 0, kFy = 1, kCx = 2, kCy = 3, kSkew = 4 };
enum DistortionIndex { kK1 = 0, kK2 = 1, kP1 = 2, kP2 = 3, kK3 = 4 };
// The names of the parameters, in that order (file keys, option lists, messages).
inline constexpr const char* kIntrinsicParamNames[kNumIntrinsicParams] = {"fx", "fy", "cx", "cy",
                                                                          "skew"};
inline constexpr const char* kDistortionParamNames[kNumDistortionParams] = {"k1", "k2", "p1", "p2",
                                                                            "k3"};

// Which distortion coefficients a calibration estimates (the others stay 0), by name: a preset
// or a comma list of coefficient names ("k1,p1,p2"). The presets, smallest first: "none",
// "k1", "k1k2", "k1k2k3", "k1k2p1p2", "full" (all five).
struct DistortionPreset {
  const char* name;
  std::array<bool, kNumDistortionParams> estimate;
};
const std::vector<DistortionPreset>& DistortionPresets();
std::vector<std::string> DistortionPresetNames();
// A preset name or a comma list naming each coefficient at most once; false for anything else.
bool ParseDistortionModel(const std::string& text,
                          std::array<bool, kNumDistortionParams>* estimate);
// The inverse: the preset name when there is one, else the comma list.
std::string DistortionModelName(const std::array<bool, kNumDistortionParams>& estimate);

struct CameraIntrinsics {
  double fx = 1.0;                                  // Focal length along u, pixels (Zhang: alpha).
  double fy = 1.0;                                  // Focal length along v, pixels (Zhang: beta).
  double cx = 0.0;                                  // Principal point, pixels (Zhang: u0).
  double cy = 0.0;                                  // (Zhang: v0)
  double skew = 0.0;                                // Zhang: gamma; 0 for rectangular pixels.
  std::array<double, kNumDistortionParams> dist{};  // k1 k2 p1 p2 k3; all 0 = no distortion.

  // Zhang's matrix A = [fx skew cx; 0 fy cy; 0 0 1] (2004, eq. (2.2)).
  Eigen::Matrix3d K() const;
  static CameraIntrinsics FromK(const Eigen::Matrix3d& K,
                                const std::array<double, kNumDistortionParams>& dist = {});
  std::array<double, kNumIntrinsicParams> IntrinsicParams() const;
  void SetIntrinsicParams(const double* params);
  bool HasDistortion() const;
  bool AllFinite() const;

  // Projects a point in the camera frame; false when it is not in front of the camera (Z <= 0).
  bool Project(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* pixel) const;
  // The undistorted normalized image coordinates (x, y) of a pixel, i.e. the ray (x, y, 1).
  // Inverts the distortion by Gauss-Newton; false when it does not converge (far outside the
  // domain where the polynomial model is monotonic).
  bool Unproject(const Eigen::Vector2d& pixel, Eigen::Vector2d* normalized) const;
  // Applies only the distortion (no K) to a normalized point.
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Removes the distortion from a pixel and reapplies K without distortion (an ideal pinhole
  // pixel of the same camera); false when Unproject fails.
  bool UndistortPixel(const Eigen::Vector2d& pixel, Eigen::Vector2d* undistorted) const;

  std::string ToString() const;
};

// Distortion of normalized coordinates (templated for autodiff).
template <typename T>
inline void DistortNormalized(const T* dist, const T& x, const T& y, T* xd, T* yd) {
  const T r2 = x * x + y * y;
  const T radial = T(1) + r2 * (dist[kK1] + r2 * (dist[kK2] + r2 * dist[kK3]));
  const T xy = x * y;
  *xd = x * radial + T(2) * dist[kP1] * xy + dist[kP2] * (r2 + T(2) * x * x);
  *yd = y * radial + dist[kP1] * (r2 + T(2) * y * y) + T(2) * dist[kP2] * xy;
}

// Pixel of normalized distorted coordinates through K.
template <typename T>
inline void NormalizedToPixel(const T* intrinsics, const T& xd, const T& yd, T* pixel) {
  pixel[0] = intrinsics[kFx] * xd + intrinsics[kSkew] * yd + intrinsics[kCx];
  pixel[1] = intrinsics[kFy] * yd + intrinsics[kCy];
}

// Full projection of a point in the camera frame. `dist` may be nullptr for a pure pinhole.
// Returns the depth Z so that callers can reject points behind the camera.
template <typename T>
inline T ProjectToPixel(const T* intrinsics, const T* dist, const T* point_in_cam, T* pixel) {
  const T& z = point_in_cam[2];
  const T x = point_in_cam[0] / z;
  const T y = point_in_cam[1] / z;
  if (dist == nullptr) {
    NormalizedToPixel(intrinsics, x, y, pixel);
    return z;
  }
  T xd, yd;
  DistortNormalized(dist, x, y, &xd, &yd);
  NormalizedToPixel(intrinsics, xd, yd, pixel);
  return z;
}

}  // namespace plumb
