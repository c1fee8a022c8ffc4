// SPDX-License-Identifier: Apache-2.0
// Small linear-algebra pieces of the target-based calibrations (plane, stereo, 3D object): the
// nearest rotation, Hartley normalization of 2D and 3D points, and the null vector of a
// homogeneous linear system.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace plumb {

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
