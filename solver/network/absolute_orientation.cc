// SPDX-License-Identifier: Apache-2.0
// Umeyama's closed-form absolute orientation with an optional scale.
#include "solver/network/absolute_orientation.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <cmath>

namespace plumb {

Status AbsoluteOrientationOptions::Check() const {
  if (!(min_relative_singular_value >= 0.0) || !(min_relative_singular_value < 1.0)) {
    return InvalidArgument(
        "AbsoluteOrientationOptions.min_relative_singular_value must be in [0, 1)");
  }
  return Status::Ok();
}

StatusOr<AbsoluteOrientation> EstimateAbsoluteOrientation(
    const std::vector<Eigen::Vector3d>& points_a, const std::vector<Eigen::Vector3d>& points_b,
    const std::vector<double>& weights, const AbsoluteOrientationOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  const size_t n = points_a.size();
  if (points_b.size() != n) {
    return InvalidArgument("absolute orientation: " + std::to_string(n) + " points in a but " +
                           std::to_string(points_b.size()) + " in b");
  }
  if (!weights.empty() && weights.size() != n) {
    return InvalidArgument("absolute orientation: " + std::to_string(weights.size()) +
                           " weights for " + std::to_string(n) + " points");
  }
  if (n < 3) {
    return FailedPrecondition("absolute orientation needs at least 3 point pairs, got " +
                              std::to_string(n));
  }
  double total_weight = 0.0;
  Eigen::Vector3d mean_a = Eigen::Vector3d::Zero(), mean_b = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!std::isfinite(w) || w < 0.0) {
      return InvalidArgument("absolute orientation: weight " + std::to_string(i) +
                             " is negative or not finite");
    }
    if (!points_a[i].allFinite() || !points_b[i].allFinite()) {
      return InvalidArgument("absolute orientation: point pair " + std::to_string(i) +
                             " is not finite");
    }
    total_weight += w;
    mean_a += w * points_a[i];
    mean_b += w * points_b[i];
  }
  if (!(total_weight > 0.0)) return FailedPrecondition("absolute orientation: all weights are 0");
  mean_a /= total_weight;
  mean_b /= total_weight;

  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
  double var_a = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    const Eigen::Vector3d da = points_a[i] - mean_a;
    cross += w * (points_b[i] - mean_b) * da.transpose();
    var_a += w * da.squaredNorm();
  }
  cross /= total_weight;
  var_a /= total_weight;

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d& sv = svd.singularValues();
  if (!(sv(0) > 0.0) || sv(1) <= options.min_relative_singular_value * sv(0)) {
    return FailedPrecondition(
        "absolute orientation: the points lie on one line (or one point), so the rotation about "
        "that line is undetermined");
  }
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) s(2, 2) = -1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * s * svd.matrixV().transpose();
  double scale = 1.0;
  if (options.estimate_scale) {
    if (!(var_a > 0.0)) return FailedPrecondition("absolute orientation: points a coincide");
    scale = (sv.asDiagonal() * s).trace() / var_a;
  }

  AbsoluteOrientation result;
  result.b_from_a.rotation = Eigen::Quaterniond(rotation).normalized();
  result.scale = scale;
  result.b_from_a.translation = mean_b - scale * (rotation * mean_a);
  double sum_sq = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    sum_sq += w * (points_b[i] - (scale * (rotation * points_a[i]) + result.b_from_a.translation))
                      .squaredNorm();
  }
  result.rms = std::sqrt(sum_sq / total_weight);
  result.num_points = static_cast<int>(n);
  return result;
}

}  // namespace plumb
