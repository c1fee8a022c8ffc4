// SPDX-License-Identifier: Apache-2.0
// The calibration input: the rig (cameras, bead string) and every bead observation, grouped by
// instant and hanging. This is what `plumb solve` reads (OBS.csv + RIG.yaml), what the daemon
// accumulates, and what every solver stage takes.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "solver/ids.h"
#include "solver/status.h"

namespace plumb {

// How a camera exposes its rows (RIG.yaml `cameras[].shutter`).
enum class Shutter {
  kGlobal,   // Every row at once.
  kRolling,  // Row r is exposed r * line_delay_ns after row 0.
};
const char* ShutterName(Shutter shutter);  // "global", "rolling"

struct CameraInfo {
  std::string id;  // User-facing name, as in RIG.yaml `cameras[].id` and OBS.csv `camera`.
  int width = 0;   // Image size, pixels.
  int height = 0;
  Shutter shutter = Shutter::kGlobal;
  // Row delay of a rolling shutter, ns (RIG.yaml `cameras[].line_delay_ns`); NaN = not given:
  // the network bundle estimates it. A given delay is held fixed.
  double line_delay_ns = std::nan("");

  bool LineDelayGiven() const { return !std::isnan(line_delay_ns); }
};

// How the 1D object moves during one hanging (RIG.yaml `string.motion`, `string.hangings`).
enum class StringMotion {
  kFixedPoint,  // A string swinging about a fixed point (distances from the fixed point).
  kFree,        // A hand-held wand (distances from bead 0's point along the wand; no fixed point).
};
const char* StringMotionName(StringMotion motion);  // "fixed_point", "free"

// The 1D object. Bead k lies at bead_distances_m[k] metres from the fixed point along the
// string; a bead at distance 0 *is* the fixed point (then the fixed point is visible). For a free
// wand the distances are measured from the wand's point at distance 0 (normally bead 0).
struct BeadString {
  std::vector<double> bead_distances_m;
  // The motion of every hanging (RIG.yaml `string.motion`), unless `hanging_motions` is given:
  // the motion of hanging h (OBS.csv `hanging` h) is hanging_motions[h] (`string.hangings`).
  StringMotion motion = StringMotion::kFixedPoint;
  std::vector<StringMotion> hanging_motions;

  int NumBeads() const { return static_cast<int>(bead_distances_m.size()); }
  bool FixedPointVisible() const {
    return !bead_distances_m.empty() && bead_distances_m.front() == 0.0;
  }
  StringMotion MotionOf(int64_t hanging) const;
  bool AnyFree() const;   // Some hanging is a free wand.
  bool AnyFixed() const;  // Some hanging swings from a fixed point.
  // Non-empty, finite, >= 0, strictly increasing; at least two beads away from the fixed point
  // when a hanging has one, at least two beads for a free wand.
  Status Check() const;
};

struct Rig {
  std::vector<CameraInfo> cameras;
  BeadString string;

  int NumCameras() const { return static_cast<int>(cameras.size()); }
  // Index of the camera with this id, or -1.
  int FindCamera(const std::string& id) const;
  Status Check() const;
};

// One detected bead of one camera at one instant.
struct BeadPoint {
  CameraIndex camera{0};
  InstantId instant{0};
  HangingId hanging{0};
  int bead = 0;              // Index into BeadString::bead_distances_m.
  Eigen::Vector2d uv{0, 0};  // Pixels, OpenCV convention.
  int64_t time_ns = -1;      // Optional timestamp of the frame, -1 when unknown.
};

struct Dataset {
  Rig rig;
  std::vector<BeadPoint> points;

  // Finite coordinates, camera and bead indices in range, no duplicate (camera, instant, bead),
  // one hanging per instant. Messages name the offending row when `points` came from a file.
  Status Check() const;
  // Sorts points by (hanging, instant, camera, bead).
  void Sort();
};

}  // namespace plumb
