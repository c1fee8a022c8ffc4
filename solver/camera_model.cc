// SPDX-License-Identifier: Apache-2.0
// Plain (non-templated) operations of the camera model: K, projection, undistortion.
#include "solver/camera_model.h"

#include <Eigen/Dense>
#include <cmath>
#include <sstream>

namespace plumb {

Eigen::Matrix3d CameraIntrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, skew, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return k;
}

CameraIntrinsics CameraIntrinsics::FromK(const Eigen::Matrix3d& K,
                                         const std::array<double, kNumDistortionParams>& dist) {
  CameraIntrinsics c;
  c.fx = K(0, 0);
  c.fy = K(1, 1);
  c.cx = K(0, 2);
  c.cy = K(1, 2);
  c.skew = K(0, 1);
  c.dist = dist;
  return c;
}

std::array<double, kNumIntrinsicParams> CameraIntrinsics::IntrinsicParams() const {
  std::array<double, kNumIntrinsicParams> p{};
  p[kFx] = fx;
  p[kFy] = fy;
  p[kCx] = cx;
  p[kCy] = cy;
  p[kSkew] = skew;
  return p;
}

void CameraIntrinsics::SetIntrinsicParams(const double* params) {
  fx = params[kFx];
  fy = params[kFy];
  cx = params[kCx];
  cy = params[kCy];
  skew = params[kSkew];
}

bool CameraIntrinsics::HasDistortion() const {
  for (double d : dist) {
    if (d != 0.0) return true;
  }
  return false;
}

bool CameraIntrinsics::AllFinite() const {
  if (!std::isfinite(fx) || !std::isfinite(fy) || !std::isfinite(cx) || !std::isfinite(cy) ||
      !std::isfinite(skew)) {
    return false;
  }
  for (double d : dist) {
    if (!std::isfinite(d)) return false;
  }
  return true;
}

bool CameraIntrinsics::Project(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* pixel) const {
  if (!(point_in_cam.z() > 0.0)) return false;
  const auto params = IntrinsicParams();
  ProjectToPixel(params.data(), dist.data(), point_in_cam.data(), pixel->data());
  return std::isfinite((*pixel)[0]) && std::isfinite((*pixel)[1]);
}

Eigen::Vector2d CameraIntrinsics::Distort(const Eigen::Vector2d& normalized) const {
  Eigen::Vector2d out;
  DistortNormalized(dist.data(), normalized.x(), normalized.y(), &out.x(), &out.y());
  return out;
}

bool CameraIntrinsics::Unproject(const Eigen::Vector2d& pixel, Eigen::Vector2d* normalized) const {
  // Invert K (upper triangular).
  const double yd = (pixel.y() - cy) / fy;
  const double xd = (pixel.x() - cx - skew * yd) / fx;
  if (!std::isfinite(xd) || !std::isfinite(yd)) return false;
  if (!HasDistortion()) {
    *normalized = Eigen::Vector2d(xd, yd);
    return true;
  }
  // Gauss-Newton on Distort(p) = (xd, yd), starting from the distorted point, with the
  // analytic Jacobian of the OpenCV model.
  const double k1 = dist[kK1], k2 = dist[kK2], p1 = dist[kP1], p2 = dist[kP2], k3 = dist[kK3];
  Eigen::Vector2d p(xd, yd);
  const Eigen::Vector2d target(xd, yd);
  for (int iter = 0; iter < 50; ++iter) {
    const double x = p.x(), y = p.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial_dr2 = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
    const Eigen::Vector2d f = Distort(p) - target;
    Eigen::Matrix2d J;
    J(0, 0) = radial + 2.0 * x * x * dradial_dr2 + 2.0 * p1 * y + 6.0 * p2 * x;
    J(0, 1) = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
    J(1, 0) = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
    J(1, 1) = radial + 2.0 * y * y * dradial_dr2 + 6.0 * p1 * y + 2.0 * p2 * x;
    const double det = J.determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-12) return false;
    const Eigen::Vector2d step = J.inverse() * f;
    p -= step;
    if (!p.allFinite()) return false;
    if (step.norm() < 1e-15 * (1.0 + p.norm())) break;
  }
  if ((Distort(p) - target).norm() > 1e-10 * (1.0 + target.norm())) return false;
  *normalized = p;
  return true;
}

bool CameraIntrinsics::UndistortPixel(const Eigen::Vector2d& pixel,
                                      Eigen::Vector2d* undistorted) const {
  Eigen::Vector2d n;
  if (!Unproject(pixel, &n)) return false;
  *undistorted = Eigen::Vector2d(fx * n.x() + skew * n.y() + cx, fy * n.y() + cy);
  return true;
}

const std::vector<DistortionPreset>& DistortionPresets() {
  static const std::vector<DistortionPreset> kPresets = {
      {"none", {false, false, false, false, false}}, {"k1", {true, false, false, false, false}},
      {"k1k2", {true, true, false, false, false}},   {"k1k2k3", {true, true, false, false, true}},
      {"k1k2p1p2", {true, true, true, true, false}}, {"full", {true, true, true, true, true}},
  };
  return kPresets;
}

std::vector<std::string> DistortionPresetNames() {
  std::vector<std::string> names;
  for (const DistortionPreset& p : DistortionPresets()) names.push_back(p.name);
  return names;
}

bool ParseDistortionModel(const std::string& text,
                          std::array<bool, kNumDistortionParams>* estimate) {
  for (const DistortionPreset& p : DistortionPresets()) {
    if (text == p.name) {
      *estimate = p.estimate;
      return true;
    }
  }
  std::array<bool, kNumDistortionParams> out{};
  std::stringstream list(text);
  std::string item;
  int count = 0;
  while (std::getline(list, item, ',')) {
    bool found = false;
    for (int d = 0; d < kNumDistortionParams; ++d) {
      if (item == kDistortionParamNames[d]) {
        if (out[d]) return false;  // Named twice.
        out[d] = true;
        found = true;
      }
    }
    if (!found) return false;
    ++count;
  }
  if (count == 0) return false;
  *estimate = out;
  return true;
}

std::string DistortionModelName(const std::array<bool, kNumDistortionParams>& estimate) {
  for (const DistortionPreset& p : DistortionPresets()) {
    if (estimate == p.estimate) return p.name;
  }
  std::string list;
  for (int d = 0; d < kNumDistortionParams; ++d) {
    if (!estimate[d]) continue;
    if (!list.empty()) list += ",";
    list += kDistortionParamNames[d];
  }
  return list;
}

std::string CameraIntrinsics::ToString() const {
  std::ostringstream os;
  os << "fx=" << fx << " fy=" << fy << " cx=" << cx << " cy=" << cy << " skew=" << skew << " dist=["
     << dist[0] << " " << dist[1] << " " << dist[2] << " " << dist[3] << " " << dist[4] << "]";
  return os.str();
}

}  // namespace plumb
