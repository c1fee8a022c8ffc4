// SPDX-License-Identifier: Apache-2.0
// Small 3D helpers shared by the solver stages: the cross-product matrix and a tangent basis of a
// unit vector (the local coordinates of a direction on the sphere).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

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

}  // namespace plumb
