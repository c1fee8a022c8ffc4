// SPDX-License-Identifier: Apache-2.0
// The data of plumbd's live page: per camera a coverage map of the image (beads per cell of a
// coarse grid), the cameras' co-visibility (instants shared by each pair), both kept up to date
// incrementally from the collection's dataset, and the JSON of /api/status built from the
// status, the collection targets, the last calibration and the bumped-camera watch.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "daemon/config.h"
#include "daemon/lcm_messages.h"
#include "solver/calibration.h"
#include "solver/dataset.h"

namespace plumb::plumbd {

// The live page's HTML (daemon/live_page.html, compiled in): self-contained, no external asset.
const std::string& LivePageHtml();

struct LiveViewOptions {
  int grid_cols = 16;  // The coverage map of each camera is grid_cols x grid_rows cells.
  int grid_rows = 12;
  Status Check() const;
};

// Not thread-safe: the daemon's main loop owns it.
class LiveView {
 public:
  explicit LiveView(LiveViewOptions options = {});

  // Takes the points added to `dataset` since the last call (a dataset that got smaller was
  // cleared: everything is counted again). Points of a camera whose image size is not yet
  // known are counted in the co-visibility but not in the coverage map.
  void Update(const Dataset& dataset);

  const LiveViewOptions& options() const { return options_; }
  // Beads per cell of camera `camera` (rig index), row-major, grid_rows x grid_cols; empty for
  // an unknown camera.
  std::vector<int64_t> Cells(int camera) const;
  // Instants seen by both cameras (rig indices); the diagonal holds each camera's instants.
  int64_t Shared(int a, int b) const;
  int NumCameras() const { return static_cast<int>(cells_.size()); }

 private:
  void Reset(const Rig& rig);

  LiveViewOptions options_;
  size_t consumed_ = 0;                       // Points of the dataset already counted.
  std::vector<std::vector<int64_t>> cells_;   // Per camera.
  std::vector<std::vector<int64_t>> shared_;  // Camera x camera.
  // Per instant, its cameras so far (each bit a rig index; rigs of up to 64 cameras are shown
  // in the matrix, larger ones without it).
  std::unordered_map<int64_t, uint64_t> instant_cameras_;
};

// The last calibration as the page shows it.
struct LiveVerdict {
  const Calibration* calibration = nullptr;  // nullptr before the first solve.
  double solve_seconds = 0.0;
  bool report_available = false;
  std::string report_error;  // Why there is no report, when it failed.
  std::string reason;        // Why it was published (a pose repair), "" for a solve.
};

// One camera's bumped-camera watch, by camera id.
struct LiveWatch {
  bool active = false;                           // A calibration is being watched.
  int64_t instants = 0;                          // Instants checked so far.
  std::map<std::string, std::string> flagged;    // Camera id -> why it is flagged.
  std::map<std::string, int64_t> beads_checked;  // Camera id -> residuals in its window.
};

// The /api/status document (see README.md, "The live page").
std::string LiveStatusJson(const status_v2_t& status, const CollectionConfig& targets,
                           const LiveView& view, const Rig& rig, const LiveVerdict& verdict,
                           const LiveWatch& watch);

}  // namespace plumb::plumbd
