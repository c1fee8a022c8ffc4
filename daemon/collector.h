// SPDX-License-Identifier: Apache-2.0
// The solver side's collection: validated bead observations (from any number of capture hosts)
// grouped into instants by the synchronizer, accumulated into a Dataset, with the per-camera
// progress (instants, image coverage) that decides when collection stops by itself.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_set>
#include <vector>

#include "capture/synchronizer.h"
#include "daemon/config.h"
#include "solver/dataset.h"
#include "solver/observation.h"
#include "solver/status.h"

namespace plumb::plumbd {

// An observation with the hanging of the string it was made in (bead_observation_t.hanging).
struct HangingObservation {
  BeadObservation observation;
  int hanging = 0;
};

}  // namespace plumb::plumbd

namespace plumb {
template <>
struct SyncItemTraits<plumbd::HangingObservation> {
  static const std::string& CameraId(const plumbd::HangingObservation& o) {
    return o.observation.camera_id;
  }
  static int64_t TimestampNs(const plumbd::HangingObservation& o) {
    return o.observation.timestamp_ns;
  }
  static uint64_t Counter(const plumbd::HangingObservation& o) {
    return o.observation.frame_sequence;
  }
};
}  // namespace plumb

namespace plumb::plumbd {

struct CameraProgress {
  std::string camera_id;
  int64_t observations = 0;  // Observations received (accepted) for this camera.
  int64_t instants = 0;      // Instants of the dataset in which it saw >= min_beads beads.
  double coverage = 0.0;     // Fraction of the coverage grid's cells hit by its beads.
  bool size_known = false;   // Image size known (needed for coverage and for solving).
};

struct CollectorCounters {
  int64_t accepted = 0;            // Observations added.
  int64_t unknown_camera = 0;      // Refused: camera not in the rig.
  int64_t too_few_beads = 0;       // Kept out of the dataset: fewer than min_beads beads.
  int64_t thinned_instants = 0;    // Instants dropped by min_instant_interval_s.
  int64_t mixed_hanging = 0;       // Items dropped from an instant whose cameras disagreed.
  int64_t synchronizer_skips = 0;  // Items the synchronizer could not place.
};

// Not thread-safe: the daemon's main loop owns it.
class Collector {
 public:
  // `rig.cameras` may have zero sizes (learned later with SetImageSize).
  Collector(Rig rig, CollectionConfig config);

  // Adds one validated observation. kNotFound (and counted) for a camera outside the rig.
  Status Add(const BeadObservation& observation, int hanging);
  // Moves the instants the synchronizer has completed into the dataset; `flush` = all of them
  // (before a solve).
  void Update(bool flush);
  // Sets the image size of a camera once known (from its first frame, for role all).
  void SetImageSize(const std::string& camera_id, int width, int height);
  // Discards everything collected.
  void Clear();

  const Dataset& dataset() const { return dataset_; }
  // The dataset to solve: cameras whose image size is still unknown (they never delivered a
  // frame, so they hold no point) are left out, each named in `warnings`.
  Dataset SolveDataset(std::vector<std::string>* warnings) const;
  int64_t NumInstants() const { return num_instants_; }
  std::vector<CameraProgress> Progress() const;
  // 0..1 towards the targets: the least advanced camera's share of instants and coverage.
  double ProgressFraction() const;
  // Every camera has its instants and coverage, or max_instants was reached.
  bool TargetsReached() const;
  const CollectorCounters& counters() const { return counters_; }
  const CollectionConfig& config() const { return config_; }

 private:
  struct CameraState {
    int64_t observations = 0;
    int64_t instants = 0;
    std::unordered_set<int32_t> cells;  // 8x8-pixel cells hit, key (v/8) << 16 | (u/8).
  };
  SynchronizerOptions SyncOptions() const;
  double Coverage(int camera) const;

  Rig rig_;
  CollectionConfig config_;
  Synchronizer<HangingObservation> sync_;
  Dataset dataset_;
  std::vector<CameraState> cameras_;
  int64_t num_instants_ = 0;
  int64_t next_instant_ = 0;
  int64_t last_kept_time_ns_ = 0;
  bool kept_any_ = false;
  CollectorCounters counters_;
};

}  // namespace plumb::plumbd
