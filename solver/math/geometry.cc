// SPDX-License-Identifier: Apache-2.0
// Nearest rotation, Hartley normalization and null vectors (see geometry.h).
#include "solver/math/geometry.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>

namespace plumb {
namespace {

template <int D>
Eigen::Matrix<double, D + 1, D + 1> NormalizingSimilarity(
    const std::vector<Eigen::Matrix<double, D, 1>>& points) {
  using Vec = Eigen::Matrix<double, D, 1>;
  Vec centroid = Vec::Zero();
  for (const Vec& p : points) centroid += p;
  if (!points.empty()) centroid /= static_cast<double>(points.size());
  double mean = 0.0;
  for (const Vec& p : points) mean += (p - centroid).norm();
  if (!points.empty()) mean /= static_cast<double>(points.size());
  const double scale = mean > 0.0 ? std::sqrt(static_cast<double>(D)) / mean : 1.0;
  Eigen::Matrix<double, D + 1, D + 1> t = Eigen::Matrix<double, D + 1, D + 1>::Identity();
  t.template topLeftCorner<D, D>() *= scale;
  t.template topRightCorner<D, 1>() = -scale * centroid;
  return t;
}

}  // namespace

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) d(2, 2) = -1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

Eigen::Matrix3d NormalizingSimilarity2d(const std::vector<Eigen::Vector2d>& points) {
  return NormalizingSimilarity<2>(points);
}

Eigen::Matrix4d NormalizingSimilarity3d(const std::vector<Eigen::Vector3d>& points) {
  return NormalizingSimilarity<3>(points);
}

NullVector SmallestRightSingularVector(const Eigen::MatrixXd& m) {
  NullVector out;
  // A thin SVD gives only min(rows, cols) right vectors: pad a short system with zero rows so
  // that the null space of an underdetermined system is reported as such.
  Eigen::MatrixXd padded = m;
  if (m.rows() < m.cols()) {
    padded = Eigen::MatrixXd::Zero(m.cols(), m.cols());
    padded.topRows(m.rows()) = m;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(padded, Eigen::ComputeFullV);
  out.x = svd.matrixV().col(padded.cols() - 1);
  const Eigen::VectorXd& s = svd.singularValues();
  out.relative_singular_values = s(0) > 0.0 ? Eigen::VectorXd(s / s(0)) : s;
  return out;
}

}  // namespace plumb
