// SPDX-License-Identifier: Apache-2.0
// The reprojection residuals of the network bundle adjustment, with hand-written Jacobians (the
// bundle evaluates them for every detected bead of every camera at every iteration, so this is
// the hot loop; network_bundle_benchmark compares it with autodiff of BeadReprojectionError and
// network_bead_cost_test checks it against autodiff and with ceres::GradientChecker).
//
// A bead lies at bead_in_world = fixed_point_in_world + d * direction (direction a unit vector
// along the string), the camera sees it at x_cam = R(q) bead_in_world + t (cam_from_world), and
// projects it with ProjectToPixel of solver/camera_model.h. Residual = projection - observed
// pixel, in pixels.
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <utility>
#include <vector>

#include "solver/camera_model.h"
#include "solver/math/geometry.h"

namespace plumb {

// Projection of a camera-frame point with the derivatives the bundle needs: d pixel / d
// intrinsics (2x5), d pixel / d distortion (2x5) and d pixel / d point_in_cam (2x3). Any
// Jacobian pointer may be null. Returns false when the point is not in front of the camera.
inline bool ProjectWithJacobians(const double* intrinsics, const double* dist,
                                 const double* point_in_cam, double* pixel,
                                 Eigen::Matrix<double, 2, 5, Eigen::RowMajor>* d_intrinsics,
                                 Eigen::Matrix<double, 2, 5, Eigen::RowMajor>* d_dist,
                                 Eigen::Matrix<double, 2, 3, Eigen::RowMajor>* d_point) {
  const double z = point_in_cam[2];
  if (!(z > 0.0)) return false;
  const double inv_z = 1.0 / z;
  const double x = point_in_cam[0] * inv_z;
  const double y = point_in_cam[1] * inv_z;
  const double k1 = dist[kK1], k2 = dist[kK2], p1 = dist[kP1], p2 = dist[kP2], k3 = dist[kK3];
  const double r2 = x * x + y * y;
  const double r4 = r2 * r2;
  const double r6 = r4 * r2;
  const double radial = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
  const double xy = x * y;
  const double xd = x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * xy;
  const double fx = intrinsics[kFx], fy = intrinsics[kFy], skew = intrinsics[kSkew];
  pixel[0] = fx * xd + skew * yd + intrinsics[kCx];
  pixel[1] = fy * yd + intrinsics[kCy];
  if (d_intrinsics != nullptr) {
    *d_intrinsics << xd, 0.0, 1.0, 0.0, yd,  //
        0.0, yd, 0.0, 1.0, 0.0;
  }
  if (d_dist == nullptr && d_point == nullptr) return true;
  // d (xd, yd) / d distortion, then through K's upper 2x2 [fx skew; 0 fy].
  if (d_dist != nullptr) {
    const double dxd[5] = {x * r2, x * r4, 2.0 * xy, r2 + 2.0 * x * x, x * r6};
    const double dyd[5] = {y * r2, y * r4, r2 + 2.0 * y * y, 2.0 * xy, y * r6};
    for (int k = 0; k < 5; ++k) {
      (*d_dist)(0, k) = fx * dxd[k] + skew * dyd[k];
      (*d_dist)(1, k) = fy * dyd[k];
    }
  }
  if (d_point != nullptr) {
    const double dradial_dr2 = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;
    // d (xd, yd) / d (x, y).
    const double a00 = radial + 2.0 * x * x * dradial_dr2 + 2.0 * p1 * y + 6.0 * p2 * x;
    const double a01 = 2.0 * xy * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
    const double a11 = radial + 2.0 * y * y * dradial_dr2 + 6.0 * p1 * y + 2.0 * p2 * x;
    // d pixel / d (x, y) = [fx skew; 0 fy] * [a00 a01; a01 a11].
    const double b00 = fx * a00 + skew * a01, b01 = fx * a01 + skew * a11;
    const double b10 = fy * a01, b11 = fy * a11;
    // d (x, y) / d point = [1/z 0 -x/z; 0 1/z -y/z].
    *d_point << b00 * inv_z, b01 * inv_z, -(b00 * x + b01 * y) * inv_z,  //
        b10 * inv_z, b11 * inv_z, -(b10 * x + b11 * y) * inv_z;
  }
  return true;
}

// Layout of the camera block of the network bundle: intrinsics, distortion, then
// cam_from_world as an Eigen quaternion (x y z w) and a translation.
constexpr int kCameraBlockSize = 17;
constexpr int kCameraBlockIntrinsics = 0;    // fx fy cx cy skew
constexpr int kCameraBlockDistortion = 5;    // k1 k2 p1 p2 k3
constexpr int kCameraBlockRotation = 10;     // qx qy qz qw
constexpr int kCameraBlockTranslation = 14;  // tx ty tz

// The 2 x kCameraBlockSize (row-major, at `out`) Jacobian of a bead's pixel with respect to the
// camera block, from the projection's derivatives, the bead in the world and the quaternion
// q = (v, w) of cam_from_world.
inline void CameraBlockJacobian(const Eigen::Matrix<double, 2, 5, Eigen::RowMajor>& d_intr,
                                const Eigen::Matrix<double, 2, 5, Eigen::RowMajor>& d_dist,
                                const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>& d_point,
                                const Eigen::Vector3d& bead, const Eigen::Vector3d& v, double w,
                                double* out) {
  Eigen::Map<Eigen::Matrix<double, 2, kCameraBlockSize, Eigen::RowMajor>> j(out);
  j.block<2, 5>(0, kCameraBlockIntrinsics) = d_intr;
  j.block<2, 5>(0, kCameraBlockDistortion) = d_dist;
  // R(q) X = X + 2 w (v x X) + 2 v x (v x X) for q = (v, w):
  //   d/dv = -2 w [X]x + 2 ((v.X) I + v X^T - 2 X v^T),   d/dw = 2 v x X.
  Eigen::Matrix<double, 3, 4> d_rot;
  d_rot.leftCols<3>() = -2.0 * w * CrossProductMatrix(bead) +
                        2.0 * (v.dot(bead) * Eigen::Matrix3d::Identity() + v * bead.transpose() -
                               2.0 * bead * v.transpose());
  d_rot.col(3) = 2.0 * v.cross(bead);
  j.block<2, 4>(0, kCameraBlockRotation) = d_point * d_rot;
  j.block<2, 3>(0, kCameraBlockTranslation) = d_point;
}

// All beads of one camera at one instant: 2 residuals per bead, three parameter blocks
// (camera[17] as above, fixed_point_in_world[3], direction[3]), or for a free wand two
// (camera[17], instant[6] = the wand's origin then its direction). Grouping the beads of a view
// shares the rotation and keeps the problem at one residual block per view; a bead can be
// switched off (outlier) without rebuilding the problem: its residuals and Jacobian rows are 0.
class NetworkViewCost final : public ceres::CostFunction {
 public:
  struct Bead {
    double distance_m = 0.0;
    Eigen::Vector2d observed_px{0, 0};
    bool enabled = true;
  };

  explicit NetworkViewCost(std::vector<Bead> beads, bool free_wand = false)
      : beads_(std::move(beads)), free_wand_(free_wand) {
    set_num_residuals(2 * static_cast<int>(beads_.size()));
    if (free_wand_) {
      mutable_parameter_block_sizes()->assign({kCameraBlockSize, 6});
    } else {
      mutable_parameter_block_sizes()->assign({kCameraBlockSize, 3, 3});
    }
  }

  int NumBeads() const { return static_cast<int>(beads_.size()); }
  void SetEnabled(int k, bool enabled) { beads_[k].enabled = enabled; }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* camera = parameters[0];
    const double* intrinsics = camera + kCameraBlockIntrinsics;
    const double* dist = camera + kCameraBlockDistortion;
    const double* q = camera + kCameraBlockRotation;  // x y z w
    const double* t = camera + kCameraBlockTranslation;
    const Eigen::Map<const Eigen::Vector3d> fixed_point(parameters[1]);
    const Eigen::Map<const Eigen::Vector3d> direction(free_wand_ ? parameters[1] + 3
                                                                 : parameters[2]);
    const Eigen::Map<const Eigen::Quaterniond> rotation(q);
    const Eigen::Matrix3d r = rotation.toRotationMatrix();
    const Eigen::Vector3d translation(t[0], t[1], t[2]);
    const Eigen::Vector3d v(q[0], q[1], q[2]);
    const double w = q[3];
    const bool need = jacobians != nullptr;
    const int nb = NumBeads();
    for (int k = 0; k < nb; ++k) {
      const Bead& b = beads_[k];
      double* res = residuals + 2 * k;
      if (!b.enabled) {
        res[0] = res[1] = 0.0;
        if (need) {
          const std::vector<int32_t>& sizes = parameter_block_sizes();
          for (size_t blk = 0; blk < sizes.size(); ++blk) {
            if (jacobians[blk] == nullptr) continue;
            const int size = sizes[blk];
            std::fill(jacobians[blk] + 2 * k * size, jacobians[blk] + 2 * (k + 1) * size, 0.0);
          }
        }
        continue;
      }
      const Eigen::Vector3d bead = fixed_point + b.distance_m * direction;
      const Eigen::Vector3d point_in_cam = r * bead + translation;
      Eigen::Matrix<double, 2, 5, Eigen::RowMajor> d_intr, d_dist;
      Eigen::Matrix<double, 2, 3, Eigen::RowMajor> d_point;
      double pixel[2];
      if (!ProjectWithJacobians(intrinsics, dist, point_in_cam.data(), pixel,
                                need ? &d_intr : nullptr, need ? &d_dist : nullptr,
                                need ? &d_point : nullptr)) {
        return false;  // Behind the camera: Ceres rejects the step.
      }
      res[0] = pixel[0] - b.observed_px[0];
      res[1] = pixel[1] - b.observed_px[1];
      if (!need) continue;
      if (jacobians[0] != nullptr) {
        CameraBlockJacobian(d_intr, d_dist, d_point, bead, v, w,
                            jacobians[0] + 2 * k * kCameraBlockSize);
      }
      if (free_wand_) {
        if (jacobians[1] != nullptr) {
          const Eigen::Matrix<double, 2, 3, Eigen::RowMajor> d_bead = d_point * r;
          Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> j(jacobians[1] + 12 * k);
          j.leftCols<3>() = d_bead;
          j.rightCols<3>() = b.distance_m * d_bead;
        }
      } else if (jacobians[1] != nullptr || jacobians[2] != nullptr) {
        const Eigen::Matrix<double, 2, 3, Eigen::RowMajor> d_bead = d_point * r;
        if (jacobians[1] != nullptr) {
          Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> j(jacobians[1] + 6 * k);
          j = d_bead;
        }
        if (jacobians[2] != nullptr) {
          Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> j(jacobians[2] + 6 * k);
          j = b.distance_m * d_bead;
        }
      }
    }
    return true;
  }

 private:
  std::vector<Bead> beads_;
  bool free_wand_;
};

// Layout of a camera's time block in the continuous-time bundle: the clock offset in
// milliseconds and the line delay in microseconds per row (units that keep both near 1).
constexpr int kTimeBlockSize = 2;
constexpr double kTimeOffsetUnitS = 1e-3;
constexpr double kLineDelayUnitS = 1e-6;

// The string direction at tau seconds from the instant's reference time under the
// continuous-time model: normalize(d + w tau + alpha tau^2 / 2). `motion` holds w then alpha.
// Optionally d direction / d d (3x3) and d direction / d tau.
inline Eigen::Vector3d MovedDirection(const Eigen::Vector3d& d, const double* motion, double tau,
                                      Eigen::Matrix3d* d_direction, Eigen::Vector3d* d_tau) {
  const Eigen::Map<const Eigen::Vector3d> w(motion), alpha(motion + 3);
  const Eigen::Vector3d u = d + tau * w + (0.5 * tau * tau) * alpha;
  const double inv_norm = 1.0 / u.norm();
  Eigen::Vector3d n = u * inv_norm;
  if (d_direction != nullptr) {
    *d_direction = (Eigen::Matrix3d::Identity() - n * n.transpose()) * inv_norm;
    if (d_tau != nullptr) *d_tau = *d_direction * (w + tau * alpha);
  }
  return n;
}

// A free wand's origin at tau seconds from the instant's reference time under the
// continuous-time model: o + v tau + a tau^2 / 2. `motion` holds v then a. Optionally
// d origin / d tau.
inline Eigen::Vector3d MovedOrigin(const Eigen::Vector3d& o, const double* motion, double tau,
                                   Eigen::Vector3d* d_tau) {
  const Eigen::Map<const Eigen::Vector3d> v(motion), a(motion + 3);
  if (d_tau != nullptr) *d_tau = v + tau * a;
  return o + tau * v + (0.5 * tau * tau) * a;
}

// Numbers of an instant's motion under the continuous-time model: the direction's velocity and
// acceleration, then (a free wand only) its origin's velocity and acceleration.
constexpr int kMotionSize = 12;
constexpr int kMotionOrigin = 6;

// The beads of one camera at one instant under the continuous-time model: four parameter blocks
// (camera[17], fixed_point_in_world[3], direction[3] at the instant's reference time, and the
// camera's time block [kTimeBlockSize]), or for a free wand three (camera[17], instant[6] = the
// wand's origin then its direction at the reference time, time block). The instant's motion
// (kMotionSize numbers: the direction's velocity and acceleration, then the wand origin's) is
// read from `motion` at every evaluation and held constant by the solve (the bundle refits it
// between solves). Each bead carries its stamp's delay from the reference time, seconds, and its
// observed image row.
class NetworkTimedViewCost final : public ceres::CostFunction {
 public:
  struct Bead {
    double distance_m = 0.0;
    Eigen::Vector2d observed_px{0, 0};
    double stamp_delay_s = 0.0;  // Stamp minus the instant's reference time.
    bool timed = true;           // False: the camera has no stamp; the bead is at tau = 0.
    bool enabled = true;
  };

  // `motion`: 6 numbers (direction), kMotionSize for a free wand.
  NetworkTimedViewCost(std::vector<Bead> beads, const double* motion, bool free_wand = false)
      : beads_(std::move(beads)), motion_(motion), free_wand_(free_wand) {
    set_num_residuals(2 * static_cast<int>(beads_.size()));
    if (free_wand_) {
      mutable_parameter_block_sizes()->assign({kCameraBlockSize, 6, kTimeBlockSize});
    } else {
      mutable_parameter_block_sizes()->assign({kCameraBlockSize, 3, 3, kTimeBlockSize});
    }
  }

  int NumBeads() const { return static_cast<int>(beads_.size()); }
  void SetEnabled(int k, bool enabled) { beads_[k].enabled = enabled; }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* camera = parameters[0];
    const double* q = camera + kCameraBlockRotation;  // x y z w
    const double* t = camera + kCameraBlockTranslation;
    const Eigen::Map<const Eigen::Vector3d> origin(parameters[1]);
    const Eigen::Map<const Eigen::Vector3d> direction(free_wand_ ? parameters[1] + 3
                                                                 : parameters[2]);
    const int time_block = free_wand_ ? 2 : 3;
    const double* time = parameters[time_block];
    const Eigen::Matrix3d r = Eigen::Map<const Eigen::Quaterniond>(q).toRotationMatrix();
    const Eigen::Vector3d translation(t[0], t[1], t[2]), v(q[0], q[1], q[2]);
    const bool need = jacobians != nullptr;
    const std::vector<int32_t>& sizes = parameter_block_sizes();
    for (int k = 0; k < NumBeads(); ++k) {
      const Bead& b = beads_[k];
      double* res = residuals + 2 * k;
      if (!b.enabled) {
        res[0] = res[1] = 0.0;
        for (size_t blk = 0; need && blk < sizes.size(); ++blk) {
          if (jacobians[blk] == nullptr) continue;
          std::fill(jacobians[blk] + 2 * k * sizes[blk], jacobians[blk] + 2 * (k + 1) * sizes[blk],
                    0.0);
        }
        continue;
      }
      const double row = b.observed_px.y();
      const double tau =
          b.timed ? b.stamp_delay_s + kTimeOffsetUnitS * time[0] + kLineDelayUnitS * time[1] * row
                  : 0.0;
      Eigen::Matrix3d d_dir;
      Eigen::Vector3d d_tau, d_tau_origin = Eigen::Vector3d::Zero();
      const Eigen::Vector3d n =
          MovedDirection(direction, motion_, tau, need ? &d_dir : nullptr, need ? &d_tau : nullptr);
      const Eigen::Vector3d start =
          free_wand_ ? MovedOrigin(origin, motion_ + kMotionOrigin, tau, &d_tau_origin)
                     : Eigen::Vector3d(origin);
      const Eigen::Vector3d bead = start + b.distance_m * n;
      const Eigen::Vector3d point_in_cam = r * bead + translation;
      Eigen::Matrix<double, 2, 5, Eigen::RowMajor> d_intr, d_dist;
      Eigen::Matrix<double, 2, 3, Eigen::RowMajor> d_point;
      double pixel[2];
      if (!ProjectWithJacobians(camera + kCameraBlockIntrinsics, camera + kCameraBlockDistortion,
                                point_in_cam.data(), pixel, need ? &d_intr : nullptr,
                                need ? &d_dist : nullptr, need ? &d_point : nullptr)) {
        return false;  // Behind the camera: Ceres rejects the step.
      }
      res[0] = pixel[0] - b.observed_px[0];
      res[1] = pixel[1] - b.observed_px[1];
      if (!need) continue;
      if (jacobians[0] != nullptr) {
        CameraBlockJacobian(d_intr, d_dist, d_point, bead, v, q[3],
                            jacobians[0] + 2 * k * kCameraBlockSize);
      }
      const Eigen::Matrix<double, 2, 3, Eigen::RowMajor> d_bead = d_point * r;
      const Eigen::Matrix<double, 2, 3, Eigen::RowMajor> d_n = b.distance_m * d_bead * d_dir;
      if (free_wand_) {
        if (jacobians[1] != nullptr) {
          Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> j(jacobians[1] + 12 * k);
          j.leftCols<3>() = d_bead;
          j.rightCols<3>() = d_n;
        }
      } else {
        if (jacobians[1] != nullptr) {
          Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>(jacobians[1] + 6 * k) = d_bead;
        }
        if (jacobians[2] != nullptr) {
          Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>(jacobians[2] + 6 * k) = d_n;
        }
      }
      if (jacobians[time_block] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, 2, 2, Eigen::RowMajor>> j(jacobians[time_block] + 4 * k);
        const Eigen::Vector2d per_s =
            b.timed ? Eigen::Vector2d(d_bead * (b.distance_m * d_tau + d_tau_origin))
                    : Eigen::Vector2d::Zero();
        j.col(0) = kTimeOffsetUnitS * per_s;
        j.col(1) = (kLineDelayUnitS * row) * per_s;
      }
    }
    return true;
  }

 private:
  std::vector<Bead> beads_;
  const double* motion_;  // Not owned: the instant's motion (see the constructor).
  bool free_wand_;
};

}  // namespace plumb
