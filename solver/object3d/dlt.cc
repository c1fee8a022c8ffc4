// SPDX-License-Identifier: Apache-2.0
// Normalized DLT of P and its decomposition (seed 2.3.2, 2.3.3).
#include "solver/object3d/dlt.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <sstream>

#include "solver/math/geometry.h"

namespace plumb {
namespace {

// sqrt(smallest / largest eigenvalue) of the points' scatter: their thickness off the best
// plane relative to their extent.
double ThicknessRatio(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
  return ev(2) > 0.0 ? std::sqrt(std::max(0.0, ev(0)) / ev(2)) : 0.0;
}

double RmsError(const ProjectionMatrix& p, const std::vector<Eigen::Vector3d>& points,
                const std::vector<Eigen::Vector2d>& pixels) {
  double sum = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    sum += ((p * points[i].homogeneous()).hnormalized() - pixels[i]).squaredNorm();
  }
  return std::sqrt(sum / (2.0 * points.size()));
}

}  // namespace

Status DltOptions::Check() const {
  if (!(min_thickness_ratio >= 0.0 && min_thickness_ratio < 1.0)) {
    return InvalidArgument("dlt.min_thickness_ratio must be in [0, 1)");
  }
  return Status::Ok();
}

StatusOr<DltResult> EstimateProjectionDlt(const std::vector<Eigen::Vector3d>& points,
                                          const std::vector<Eigen::Vector2d>& pixels,
                                          const DltOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  if (points.size() != pixels.size()) {
    return InvalidArgument("DLT: " + std::to_string(points.size()) + " object points but " +
                           std::to_string(pixels.size()) + " image points");
  }
  if (points.size() < 6) {
    return FailedPrecondition("DLT: P has 11 degrees of freedom and needs at least 6 points, got " +
                              std::to_string(points.size()));
  }
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite() || !pixels[i].allFinite()) {
      return InvalidArgument("DLT: correspondence " + std::to_string(i) + " is not finite");
    }
  }
  DltResult out;
  out.thickness_ratio = ThicknessRatio(points);
  if (!(out.thickness_ratio > options.min_thickness_ratio)) {
    return FailedPrecondition(
        "DLT: the " + std::to_string(points.size()) +
        " target points are coplanar (thickness off their best plane " +
        fmt::format("{:.3g}", out.thickness_ratio) + " of their extent, needs > " +
        fmt::format("{:.3g}", options.min_thickness_ratio) +
        "): P has no unique linear solution (2.3.2); calibrate a planar target with the "
        "plane-based method (calibrate-plane)");
  }
  const Eigen::Matrix4d tw =
      options.normalize ? NormalizingSimilarity3d(points) : Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d ti =
      options.normalize ? NormalizingSimilarity2d(pixels) : Eigen::Matrix3d::Identity();
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(2 * points.size(), 12);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::RowVector4d m = (tw * points[i].homogeneous()).transpose();
    const Eigen::Vector2d uv = (ti * pixels[i].homogeneous()).hnormalized();
    g.block<1, 4>(2 * i, 0) = m;
    g.block<1, 4>(2 * i, 8) = -uv.x() * m;
    g.block<1, 4>(2 * i + 1, 4) = m;
    g.block<1, 4>(2 * i + 1, 8) = -uv.y() * m;
  }
  const NullVector nv = SmallestRightSingularVector(g);
  out.singular_values = nv.relative_singular_values;
  ProjectionMatrix pn;
  for (int r = 0; r < 3; ++r) pn.row(r) = nv.x.segment<4>(4 * r).transpose();
  ProjectionMatrix p = ti.inverse() * pn * tw;
  p /= p.norm();
  out.p = p;
  out.rms_px = RmsError(p, points, pixels);
  return out;
}

StatusOr<ProjectionDecomposition> DecomposeProjectionMatrix(const ProjectionMatrix& p) {
  if (!p.allFinite()) return InvalidArgument("P is not finite");
  Eigen::Matrix3d b = p.leftCols<3>();
  Eigen::Vector3d bb = p.col(3);
  const Eigen::Matrix3d k = b * b.transpose();
  if (!(k(2, 2) > 0.0)) return FailedPrecondition("P: its first three columns are singular");
  // Normalize K33 = 1: P / sqrt(K33), with the sign that gives det R = +1 (det A > 0).
  const double s = (b.determinant() < 0.0 ? -1.0 : 1.0) / std::sqrt(k(2, 2));
  b *= s;
  bb *= s;
  const Eigen::Matrix3d kn = k / k(2, 2);
  const double u0 = kn(0, 2), v0 = kn(1, 2);  // (2.7), (2.8)
  const double beta2 = kn(1, 1) - v0 * v0;    // (2.9): k_v = v0^2 + beta^2
  if (!(beta2 > 0.0)) return FailedPrecondition("P: beta^2 = k_v - v0^2 came out <= 0");
  const double beta = std::sqrt(beta2);
  const double gamma = (kn(0, 1) - u0 * v0) / beta;          // (2.10): k_c = u0 v0 + gamma beta
  const double alpha2 = kn(0, 0) - u0 * u0 - gamma * gamma;  // (2.11)
  if (!(alpha2 > 0.0)) return FailedPrecondition("P: alpha^2 = k_u - u0^2 - gamma^2 came out <= 0");
  ProjectionDecomposition out;
  out.intrinsics.fx = std::sqrt(alpha2);
  out.intrinsics.fy = beta;
  out.intrinsics.skew = gamma;
  out.intrinsics.cx = u0;
  out.intrinsics.cy = v0;
  const Eigen::Matrix3d a_inv = out.intrinsics.K().inverse();
  out.raw_rotation = a_inv * b;  // (2.12)
  out.orthogonality_error =
      (out.raw_rotation * out.raw_rotation.transpose() - Eigen::Matrix3d::Identity()).norm();
  const Eigen::Matrix3d r = NearestRotation(out.raw_rotation);
  out.cam_from_world = Rigid3d(Eigen::Quaterniond(r).normalized(), a_inv * bb);  // (2.13)
  const Eigen::AngleAxisd aa(r);
  out.rotation_axis = aa.axis();
  out.rotation_angle_rad = aa.angle();
  return out;
}

ProjectionMatrix ComposeProjectionMatrix(const CameraIntrinsics& intrinsics,
                                         const Rigid3d& cam_from_world) {
  return intrinsics.K() * cam_from_world.Matrix();
}

}  // namespace plumb
