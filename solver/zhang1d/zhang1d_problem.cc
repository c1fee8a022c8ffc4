// SPDX-License-Identifier: Apache-2.0
// Validation and grouping of the 1D observations, the free parameters of the
// camera and the reprojection cost (see zhang1d_problem.h).
#include "solver/zhang1d/zhang1d_problem.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <string>

namespace plumb {

StatusOr<Zhang1dInput> Zhang1dInput::FromDataset(const Dataset& dataset, CameraIndex camera) {
  if (camera.value() < 0 || camera.value() >= dataset.rig.NumCameras()) {
    return OutOfRange("camera index " + std::to_string(camera.value()) + " is not in the rig");
  }
  Zhang1dInput input;
  input.string = dataset.rig.string;
  input.image_width = dataset.rig.cameras[camera.value()].width;
  input.image_height = dataset.rig.cameras[camera.value()].height;
  std::map<int64_t, StringObservation> by_instant;
  for (const BeadPoint& p : dataset.points) {
    if (p.camera != camera) continue;
    StringObservation& o = by_instant[p.instant.value()];
    if (o.beads.empty()) {
      o.instant = p.instant;
      o.hanging = p.hanging;
    } else if (o.hanging != p.hanging) {
      return InvalidArgument("instant " + std::to_string(p.instant.value()) +
                             " appears with two hangings");
    }
    o.beads.push_back(p.bead);
    o.uv.push_back(p.uv);
  }
  for (auto& [instant, o] : by_instant) input.observations.push_back(std::move(o));
  PLUMB_RETURN_IF_ERROR(input.Check());
  return input;
}

Status Zhang1dInput::Check() const {
  PLUMB_RETURN_IF_ERROR(string.Check().WithContext("string"));
  std::set<int64_t> instants;
  for (size_t i = 0; i < observations.size(); ++i) {
    const StringObservation& o = observations[i];
    const std::string where = "instant " + std::to_string(o.instant.value());
    if (!instants.insert(o.instant.value()).second) {
      return InvalidArgument(where + " appears twice");
    }
    if (o.beads.size() != o.uv.size()) {
      return InvalidArgument(where + ": " + std::to_string(o.beads.size()) + " bead indices but " +
                             std::to_string(o.uv.size()) + " pixel positions");
    }
    std::set<int> seen;
    for (size_t k = 0; k < o.beads.size(); ++k) {
      if (o.beads[k] < 0 || o.beads[k] >= string.NumBeads()) {
        return OutOfRange(where + ": bead index " + std::to_string(o.beads[k]) + " is outside 0.." +
                          std::to_string(string.NumBeads() - 1));
      }
      if (!seen.insert(o.beads[k]).second) {
        return InvalidArgument(where + ": bead " + std::to_string(o.beads[k]) + " observed twice");
      }
      if (!o.uv[k].allFinite()) {
        return InvalidArgument(where + ": bead " + std::to_string(o.beads[k]) +
                               " has non-finite pixel coordinates");
      }
    }
  }
  if (image_width < 0 || image_height < 0) return InvalidArgument("negative image size");
  return Status::Ok();
}

Zhang1dProblem Zhang1dProblem::FromInput(const Zhang1dInput& input) {
  Zhang1dProblem p;
  std::set<int> hangs;
  for (const auto& o : input.observations) hangs.insert(o.hanging.value());
  for (int h : hangs) p.hangings.push_back(HangingId(h));
  const size_t n = input.observations.size();
  p.hanging_index.resize(n);
  p.usable.resize(n);
  p.moving.resize(n);
  p.fixed_bead.assign(n, -1);
  for (size_t i = 0; i < n; ++i) {
    const StringObservation& o = input.observations[i];
    p.hanging_index[i] = static_cast<int>(
        std::lower_bound(p.hangings.begin(), p.hangings.end(), o.hanging) - p.hangings.begin());
    for (size_t k = 0; k < o.beads.size(); ++k) {
      if (input.string.bead_distances_m[o.beads[k]] > 0.0) {
        p.moving[i].push_back(static_cast<int>(k));
      } else {
        p.fixed_bead[i] = static_cast<int>(k);
      }
    }
    p.usable[i] = p.moving[i].size() >= 2;
  }
  return p;
}

Status Zhang1dParameterization::Check() const {
  if (fix_aspect_ratio && !(aspect_ratio > 0.0 && std::isfinite(aspect_ratio))) {
    return InvalidArgument("aspect_ratio must be a positive number");
  }
  return Status::Ok();
}

bool Zhang1dParameterization::AnyDistortion() const {
  for (bool b : estimate_distortion) {
    if (b) return true;
  }
  return false;
}

Eigen::MatrixXd Zhang1dParameterization::IntrinsicsBasis() const {
  std::vector<Eigen::Matrix<double, 5, 1>> cols;
  Eigen::Matrix<double, 5, 1> e;
  if (fix_aspect_ratio) {
    e.setZero();
    e[kFx] = 1.0;
    e[kFy] = aspect_ratio;
    cols.push_back(e);
  } else {
    for (int i : {kFx, kFy}) {
      e.setZero();
      e[i] = 1.0;
      cols.push_back(e);
    }
  }
  for (int i : {kCx, kCy}) {
    e.setZero();
    e[i] = 1.0;
    cols.push_back(e);
  }
  if (!fix_skew) {
    e.setZero();
    e[kSkew] = 1.0;
    cols.push_back(e);
  }
  Eigen::MatrixXd basis(5, cols.size());
  for (size_t c = 0; c < cols.size(); ++c) basis.col(c) = cols[c];
  return basis;
}

Eigen::MatrixXd Zhang1dParameterization::DistortionBasis() const {
  std::vector<int> free;
  for (int i = 0; i < kNumDistortionParams; ++i) {
    if (estimate_distortion[i]) free.push_back(i);
  }
  Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(kNumDistortionParams, free.size());
  for (size_t c = 0; c < free.size(); ++c) basis(free[c], c) = 1.0;
  return basis;
}

int Zhang1dParameterization::NumFreeCameraParameters() const {
  return static_cast<int>(IntrinsicsBasis().cols() + DistortionBasis().cols());
}

void Zhang1dParameterization::Apply(CameraIntrinsics* intrinsics) const {
  if (fix_skew) intrinsics->skew = 0.0;
  if (fix_aspect_ratio) intrinsics->fy = aspect_ratio * intrinsics->fx;
  for (int d = 0; d < kNumDistortionParams; ++d) {
    if (!estimate_distortion[d]) intrinsics->dist[d] = 0.0;
  }
}

double InstantCost(const Zhang1dInput& input, size_t i, const CameraIntrinsics& camera,
                   const Eigen::Vector3d& fixed_point, const Eigen::Vector3d& n,
                   const std::vector<bool>* inlier) {
  const StringObservation& o = input.observations[i];
  const bool pinhole = !camera.HasDistortion();
  double cost = 0.0;
  for (size_t k = 0; k < o.beads.size(); ++k) {
    if (inlier != nullptr && !(*inlier)[k]) continue;
    const Eigen::Vector3d p = fixed_point + input.string.bead_distances_m[o.beads[k]] * n;
    if (!(p.z() > 0.0)) return std::numeric_limits<double>::infinity();
    Eigen::Vector2d px;
    if (pinhole) {  // The common case, without the distortion polynomial.
      const double x = p.x() / p.z(), y = p.y() / p.z();
      px = Eigen::Vector2d(camera.fx * x + camera.skew * y + camera.cx, camera.fy * y + camera.cy);
    } else if (!camera.Project(p, &px)) {
      return std::numeric_limits<double>::infinity();
    }
    cost += (px - o.uv[k]).squaredNorm();
  }
  return cost;
}

std::string DescribeIntrinsics(const CameraIntrinsics& c) {
  return "fx " + fmt::format("{:.6g}", c.fx) + " fy " + fmt::format("{:.6g}", c.fy) + " cx " +
         fmt::format("{:.6g}", c.cx) + " cy " + fmt::format("{:.6g}", c.cy) + " skew " +
         fmt::format("{:.3g}", c.skew);
}

double Zhang1dCost(const Zhang1dInput& input, const std::vector<HangingId>& hangings,
                   const Zhang1dState& state, const std::vector<bool>& use) {
  const Zhang1dProblem problem = Zhang1dProblem::FromInput(input);
  if (hangings != problem.hangings) return std::numeric_limits<double>::quiet_NaN();
  double cost = 0.0;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!problem.Takes(use, i)) continue;
    cost +=
        InstantCost(input, i, state.intrinsics, state.fixed_points_in_cam[problem.hanging_index[i]],
                    state.directions_in_cam[i]);
  }
  return 0.5 * cost;
}

}  // namespace plumb
