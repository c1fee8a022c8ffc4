// SPDX-License-Identifier: Apache-2.0
// Validation of rigs, bead strings and datasets.
#include "solver/dataset.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <tuple>
#include <unordered_map>
#include <unordered_set>

namespace plumb {

const char* ShutterName(Shutter shutter) {
  return shutter == Shutter::kRolling ? "rolling" : "global";
}

const char* StringMotionName(StringMotion motion) {
  return motion == StringMotion::kFree ? "free" : "fixed_point";
}

StringMotion BeadString::MotionOf(int64_t hanging) const {
  if (hanging_motions.empty()) return motion;
  if (hanging < 0 || hanging >= static_cast<int64_t>(hanging_motions.size())) return motion;
  return hanging_motions[static_cast<size_t>(hanging)];
}

bool BeadString::AnyFree() const {
  if (hanging_motions.empty()) return motion == StringMotion::kFree;
  return std::find(hanging_motions.begin(), hanging_motions.end(), StringMotion::kFree) !=
         hanging_motions.end();
}

bool BeadString::AnyFixed() const {
  if (hanging_motions.empty()) return motion == StringMotion::kFixedPoint;
  return std::find(hanging_motions.begin(), hanging_motions.end(), StringMotion::kFixedPoint) !=
         hanging_motions.end();
}

Status BeadString::Check() const {
  if (bead_distances_m.empty()) return InvalidArgument("bead_distances_m is empty");
  for (size_t k = 0; k < bead_distances_m.size(); ++k) {
    const double d = bead_distances_m[k];
    if (!std::isfinite(d)) {
      return InvalidArgument("bead_distances_m[" + std::to_string(k) + "] is not finite");
    }
    if (d < 0.0) {
      return InvalidArgument("bead_distances_m[" + std::to_string(k) + "] = " + std::to_string(d) +
                             " is negative (distances are metres from the fixed point)");
    }
    if (k > 0 && !(d > bead_distances_m[k - 1])) {
      return InvalidArgument("bead_distances_m must be strictly increasing, but [" +
                             std::to_string(k) + "] = " + std::to_string(d) + " <= [" +
                             std::to_string(k - 1) +
                             "] = " + std::to_string(bead_distances_m[k - 1]));
    }
  }
  if (AnyFree() && NumBeads() < 2) {
    return InvalidArgument("a free wand needs at least two beads (has " +
                           std::to_string(NumBeads()) +
                           "): their known distance gives the scale of the room");
  }
  const int moving = NumBeads() - (FixedPointVisible() ? 1 : 0);
  if (AnyFixed() && moving < 2) {
    return InvalidArgument("the string needs at least two beads away from the fixed point (has " +
                           std::to_string(moving) +
                           "): one bead and the fixed point do not determine a camera");
  }
  return Status::Ok();
}

int Rig::FindCamera(const std::string& id) const {
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

Status Rig::Check() const {
  PLUMB_RETURN_IF_ERROR(string.Check().WithContext("string"));
  if (cameras.empty()) return InvalidArgument("cameras: the rig has no camera");
  std::set<std::string> ids;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const CameraInfo& c = cameras[i];
    const std::string where = "cameras[" + std::to_string(i) + "]";
    if (c.id.empty()) return InvalidArgument(where + ".id is empty");
    if (!ids.insert(c.id).second) {
      return InvalidArgument(where + ".id '" + c.id + "' appears twice");
    }
    if (c.width <= 0 || c.height <= 0) {
      return InvalidArgument(where + ".image_size must be two positive integers, got [" +
                             std::to_string(c.width) + ", " + std::to_string(c.height) + "]");
    }
    if (c.LineDelayGiven() && !(c.line_delay_ns >= 0.0 && std::isfinite(c.line_delay_ns))) {
      return InvalidArgument(where + ".line_delay_ns (camera '" + c.id +
                             "') must be a finite delay >= 0 ns, got " +
                             fmt::format("{}", c.line_delay_ns));
    }
    if (c.shutter == Shutter::kGlobal && c.LineDelayGiven() && c.line_delay_ns > 0.0) {
      return InvalidArgument(where + ".line_delay_ns (camera '" + c.id + "') is " +
                             fmt::format("{}", c.line_delay_ns) +
                             " ns but the camera has a global shutter: set shutter: rolling");
    }
  }
  return Status::Ok();
}

Status Dataset::Check() const {
  PLUMB_RETURN_IF_ERROR(rig.Check());
  const int num_cameras = rig.NumCameras();
  const int num_beads = rig.string.NumBeads();
  std::set<std::tuple<int, int64_t, int>> seen;
  std::unordered_map<int64_t, int> hanging_of_instant;
  for (size_t i = 0; i < points.size(); ++i) {
    const BeadPoint& p = points[i];
    const std::string where = "observation " + std::to_string(i);
    if (p.camera.value() < 0 || p.camera.value() >= num_cameras) {
      return OutOfRange(where + ": camera index " + std::to_string(p.camera.value()) +
                        " is not in the rig");
    }
    if (p.bead < 0 || p.bead >= num_beads) {
      return OutOfRange(where + ": bead index " + std::to_string(p.bead) + " is out of range 0.." +
                        std::to_string(num_beads - 1));
    }
    if (!p.uv.allFinite()) return InvalidArgument(where + ": pixel coordinates are not finite");
    if (!seen.insert({p.camera.value(), p.instant.value(), p.bead}).second) {
      return InvalidArgument(where + ": duplicate observation of bead " + std::to_string(p.bead) +
                             " by camera '" + rig.cameras[p.camera.value()].id + "' at instant " +
                             std::to_string(p.instant.value()));
    }
    const std::vector<StringMotion>& motions = rig.string.hanging_motions;
    if (!motions.empty() &&
        (p.hanging.value() < 0 || p.hanging.value() >= static_cast<int64_t>(motions.size()))) {
      return InvalidArgument(where + ": hanging " + std::to_string(p.hanging.value()) +
                             " has no entry in the rig's string.hangings (it lists " +
                             std::to_string(motions.size()) + ": hangings 0.." +
                             std::to_string(motions.size() - 1) + ")");
    }
    auto [it, inserted] = hanging_of_instant.emplace(p.instant.value(), p.hanging.value());
    if (!inserted && it->second != p.hanging.value()) {
      return InvalidArgument(where + ": instant " + std::to_string(p.instant.value()) +
                             " appears with two hangings (" + std::to_string(it->second) + " and " +
                             std::to_string(p.hanging.value()) + ")");
    }
  }
  return Status::Ok();
}

void Dataset::Sort() {
  std::sort(points.begin(), points.end(), [](const BeadPoint& a, const BeadPoint& b) {
    return std::make_tuple(a.hanging.value(), a.instant.value(), a.camera.value(), a.bead) <
           std::make_tuple(b.hanging.value(), b.instant.value(), b.camera.value(), b.bead);
  });
}

}  // namespace plumb
