// SPDX-License-Identifier: Apache-2.0
// Synthetic views of a planar board (exact projections with optional Gaussian pixel noise) for
// the tests and benchmarks of the plane-based calibrations.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "solver/camera_model.h"
#include "solver/math/constants.h"
#include "solver/plane/planar_calibration.h"
#include "solver/rigid3.h"

namespace plumb::plane_test {

// A 640x480 camera with distinct fx, fy, an off-centre principal point and radial distortion.
inline CameraIntrinsics TestCamera(bool with_distortion = true) {
  CameraIntrinsics k;
  k.fx = 810.0;
  k.fy = 790.0;
  k.cx = 331.5;
  k.cy = 236.25;
  k.skew = 0.0;
  if (with_distortion) k.dist = {-0.21, 0.08, 0.0, 0.0, 0.0};
  return k;
}

// A 9 x 6 board of 3 cm squares: 54 points.
inline std::vector<Eigen::Vector2d> TestBoard(int columns = 9, int rows = 6, double square = 0.03) {
  std::vector<Eigen::Vector2d> points;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) points.emplace_back(c * square, r * square);
  }
  return points;
}

// Board poses: the board centre 0.45-0.65 m in front of the camera, tilted 20-45 degrees about
// a random axis in its plane, turned up to 30 degrees about its normal.
inline std::vector<Rigid3d> TestPoses(int n, uint64_t seed,
                                      const std::vector<Eigen::Vector2d>& board) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& p : board) centre += p;
  centre /= static_cast<double>(board.size());
  std::vector<Rigid3d> poses;
  for (int i = 0; i < n; ++i) {
    const double az = 2.0 * kPi * (i + 0.3 * u(rng)) / n;
    const double tilt = (20.0 + 25.0 * u(rng)) * kPi / 180.0;
    const double spin = (u(rng) - 0.5) * 60.0 * kPi / 180.0;
    const Eigen::Vector3d axis(std::cos(az), std::sin(az), 0.0);
    const Eigen::Matrix3d r =
        (Eigen::AngleAxisd(tilt, axis) * Eigen::AngleAxisd(spin, Eigen::Vector3d::UnitZ()))
            .toRotationMatrix();
    const Eigen::Vector3d centre_in_cam(0.04 * (u(rng) - 0.5), 0.03 * (u(rng) - 0.5),
                                        0.45 + 0.2 * u(rng));
    const Eigen::Vector3d t = centre_in_cam - r * Eigen::Vector3d(centre.x(), centre.y(), 0.0);
    poses.emplace_back(Eigen::Quaterniond(r), t);
  }
  return poses;
}

// The views of `board` at `poses` through `camera`, with N(0, sigma) pixel noise.
inline std::vector<PlanarView> RenderViews(const CameraIntrinsics& camera,
                                           const std::vector<Eigen::Vector2d>& board,
                                           const std::vector<Rigid3d>& poses, double sigma_px,
                                           uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_px > 0.0 ? sigma_px : 1.0);
  std::vector<PlanarView> views;
  for (size_t i = 0; i < poses.size(); ++i) {
    PlanarView v;
    v.name = "view" + std::to_string(i);
    for (size_t k = 0; k < board.size(); ++k) {
      Eigen::Vector2d px;
      if (!camera.Project(poses[i] * Eigen::Vector3d(board[k].x(), board[k].y(), 0.0), &px)) {
        continue;
      }
      if (sigma_px > 0.0) px += Eigen::Vector2d(noise(rng), noise(rng));
      v.point_ids.push_back(static_cast<int>(k));
      v.uv.push_back(px);
    }
    views.push_back(std::move(v));
  }
  return views;
}

inline PlanarInput TestInput(const CameraIntrinsics& camera, int num_views, double sigma_px,
                             uint64_t seed) {
  PlanarInput input;
  input.camera = CameraInfo{"cam", 640, 480};
  input.board_points = TestBoard();
  input.views = RenderViews(camera, input.board_points,
                            TestPoses(num_views, seed, input.board_points), sigma_px, seed + 1);
  return input;
}

}  // namespace plumb::plane_test
