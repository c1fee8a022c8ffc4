// SPDX-License-Identifier: Apache-2.0
// Small geometric and linear-algebra helpers shared by the solver stages: the cross-product
// matrix, a tangent basis of a unit vector (the local coordinates of a direction on the sphere),
// the nearest rotation, Hartley normalization of 2D and 3D points, and the null vector of a
// homogeneous linear system.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

namespace plumb {

// [v]x: CrossProductMatrix(v) * w == v.cross(w).
inline Eigen::Matrix3d CrossProductMatrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// Two unit vectors b1, b2 that span the plane perpendicular to the unit vector n, with
// (n, b1, b2) right-handed; a fixed function of n (the first of x, y not nearly parallel to n).
inline void TangentBasis(const Eigen::Vector3d& n, Eigen::Vector3d* b1, Eigen::Vector3d* b2) {
  const Eigen::Vector3d a =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  *b1 = n.cross(a).normalized();
  *b2 = n.cross(*b1);
}

// The rotation nearest to `m` in the Frobenius norm (U V^T of its SVD, the sign of the last
// singular direction flipped when det(U V^T) < 0).
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m);

// Hartley normalization: the similarity that moves the centroid of `points` to the origin and
// makes their mean distance from it sqrt(2) (2D) or sqrt(3) (3D). Identity scale for a single
// point or coincident points.
Eigen::Matrix3d NormalizingSimilarity2d(const std::vector<Eigen::Vector2d>& points);
Eigen::Matrix4d NormalizingSimilarity3d(const std::vector<Eigen::Vector3d>& points);

// The unit vector x minimizing |M x| (the right singular vector of the smallest singular value)
// and the singular values of M in decreasing order, divided by the largest.
struct NullVector {
  Eigen::VectorXd x;
  Eigen::VectorXd relative_singular_values;
};
NullVector SmallestRightSingularVector(const Eigen::MatrixXd& m);

}  // namespace plumb
