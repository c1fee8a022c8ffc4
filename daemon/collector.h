// SPDX-License-Identifier: Apache-2.0
// The solver side's collection: validated bead observations (from any number of capture hosts)
// grouped into instants by the synchronizer, accumulated into a Dataset, with the per-camera
// progress (instants, image coverage) that decides when collection stops by itself.
//
// Grouping (CollectionConfig::grouping): "timestamp" for triggered or synchronized cameras;
// "nearest" for free-running ones (the synchronizer's nearest mode, with the frame period of the
// config or measured from the first observations), corrected by the per-camera clock offsets of
// the last calibration (SetTimeOffsets).
//
// Clock trouble is caught before grouping, per camera, and reported (TakeWarnings):
//  - a clock stepped back (NTP step of the host, a camera clock reset): timestamps that jump back
//    by more than kClockStepNs. The camera's later timestamps are shifted forward to continue
//    after its earlier ones; every camera caught in the same step gets the same shift, so the
//    cameras stay aligned with each other and instants never mix frames from before and after.
//  - a stalled clock: a timestamp that repeats the camera's previous one. Such observations are
//    kept out (a repeated stamp cannot be a new frame's time).
//  - a camera whose clock is seconds off the others' (a forward step of its own clock, a capture
//    host without time sync): from the arrival times, its timestamp minus arrival (the largest of
//    its last 16) differs from the median of the cameras by more than kClockOffsetNs (once three
//    cameras have been seen; the first observations wait for them, so that no camera seconds ahead
//    reaches the synchronizer). Its observations are kept out of instants until it agrees again.
//  - a clock stepped forward: a camera's timestamp jumps by more than kClockStepNs past its
//    previous one and lands more than kClockStepNs ahead of the newest timestamp of every other
//    camera (they keep time; a camera back after a loss lands among them). Counted and reported
//    with the step; a step beyond kClockOffsetNs is then kept out by the offset check above.
#pragma once

#include <climits>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <unordered_set>
#include <utility>
#include <vector>

#include "capture/synchronizer.h"
#include "daemon/config.h"
#include "solver/calibration.h"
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
  int64_t accepted = 0;             // Observations added.
  int64_t unknown_camera = 0;       // Refused: camera not in the rig.
  int64_t too_few_beads = 0;        // Kept out of the dataset: fewer than min_beads beads.
  int64_t thinned_instants = 0;     // Instants dropped by min_instant_interval_s.
  int64_t mixed_hanging = 0;        // Items dropped from an instant whose cameras disagreed.
  int64_t synchronizer_skips = 0;   // Items the synchronizer could not place.
  int64_t clock_steps = 0;          // Clock steps bridged (one per step, whatever the cameras).
  int64_t clock_stalled = 0;        // Kept out: the camera's timestamp repeated (stalled clock).
  int64_t clock_offset = 0;         // Kept out: the camera's clock is seconds off the others'.
  int64_t waiting_dropped = 0;      // Dropped (oldest first) while the frame period was measured.
  int64_t clock_forward_steps = 0;  // A camera's stamps jumped ahead of the others' (reported).
};

// A backwards jump of a camera's timestamps beyond this is a clock step (smaller ones are items
// out of order); a camera whose timestamp minus arrival time is this far from the cameras' median
// has a clock offset by seconds. The latter is well above the latency of a loaded capture host's
// tracking (up to ~1 s seen on a 2-core machine running 16 cameras), which also delays arrival.
inline constexpr int64_t kClockStepNs = 500'000'000;
inline constexpr int64_t kClockOffsetNs = 2'000'000'000;

// The per-camera clock offsets of a calibration (time_offset_ns; NaN where not estimated), for
// Collector::SetTimeOffsets.
std::map<std::string, double> TimeOffsets(const Calibration& calibration);

// Not thread-safe: the daemon's main loop owns it.
class Collector {
 public:
  // `rig.cameras` may have zero sizes (learned later with SetImageSize).
  Collector(Rig rig, CollectionConfig config);

  // Adds one validated observation. kNotFound (and counted) for a camera outside the rig.
  // `arrival_us`: when it was received (the observation log's event time, host clock), for the
  // clock-offset check; < 0 = unknown (the check is off for it).
  Status Add(const BeadObservation& observation, int hanging, int64_t arrival_us = -1);
  // Per-camera clock offsets (a calibration's time_offset_ns: the camera's frame at stamp t
  // happened at t + offset on the reference clock), applied to the grouping of every later
  // observation; NaN and unknown cameras are ignored. Kept by Clear().
  void SetTimeOffsets(const std::map<std::string, double>& offsets_ns);
  // Warnings since the last call (clock steps, stalls, offsets, the measured frame period).
  std::vector<std::string> TakeWarnings();
  // Nearest grouping: the frame period in use, ns (0 while it is measured).
  int64_t frame_period_ns() const { return frame_period_ns_; }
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
  // The clock checks' memory of one camera (raw timestamps, as the camera gave them).
  struct ClockState {
    bool seen = false;
    int64_t last_stamp = 0;    // Previous timestamp.
    int64_t max_stamp = 0;     // Newest timestamp since the last step.
    int64_t last_shifted = 0;  // Previous timestamp with shift_ns added.
    int64_t shift_ns = 0;      // Added to its timestamps: the steps bridged so far.
    int step = -1;             // Index of the last step it took part in.
    bool stalled = false;
    bool has_skew = false;
    // Largest (shifted timestamp - shifted arrival) of the last observations: the least delayed
    // arrival, so that queueing and tracking latency do not count.
    int64_t skew_ns = 0;
    std::deque<int64_t> recent_skews;
    bool off = false;  // Seconds off the others: kept out.
  };
  struct ClockStep {
    int64_t delta_ns = 0;  // How far back the clock went, as the first camera saw it.
    int64_t shift_ns = 0;  // What the cameras caught in it add to their timestamps.
  };
  SynchronizerOptions SyncOptions() const;
  // Starts the synchronizer once the grouping can (nearest: a known frame period).
  void StartSynchronizer();
  // Clock checks of one observation: false to keep it out (counted); may shift its timestamp;
  // with an arrival time, updates the camera's skew.
  bool CheckClock(int camera, int64_t arrival_us, BeadObservation* observation);
  // False (counted, reported) while the camera's skew is seconds off the median of 3+ cameras.
  bool ClockOffsetOk(int camera);
  // Reports (and counts) a forward step of the camera's (shifted) timestamp `stamp`, before its
  // clock state takes it.
  void CheckForwardStep(int camera, int64_t stamp, uint64_t frame_sequence);
  // The observations held until three cameras had skews, through ClockOffsetOk().
  void ReleaseHeld();
  // To the synchronizer, or to the frame-period measurement before it can start.
  Status Place(HangingObservation item);
  // Nearest grouping without a configured period: buffers until one camera gives a period.
  void MeasureFramePeriod(HangingObservation item, bool force);
  Status AddToSynchronizer(HangingObservation item);
  double Coverage(int camera) const;

  Rig rig_;
  CollectionConfig config_;
  std::optional<Synchronizer<HangingObservation>> sync_;
  int64_t frame_period_ns_ = 0;
  std::string reference_camera_;
  std::vector<HangingObservation> waiting_;  // Nearest grouping, while the period is measured.
  std::vector<std::pair<int, HangingObservation>> held_;  // (camera, item) until 3 skews known.
  bool offsets_settled_ = false;
  std::map<std::string, double> time_offsets_ns_;
  std::vector<ClockState> clocks_;
  std::vector<ClockStep> steps_;
  int64_t arrival_shift_ns_ = 0;  // The arrival clock's own steps back, bridged.
  int64_t max_arrival_ns_ = INT64_MIN;
  std::vector<std::string> warnings_;
  Dataset dataset_;
  std::vector<CameraState> cameras_;
  int64_t num_instants_ = 0;
  int64_t next_instant_ = 0;
  int64_t last_kept_time_ns_ = 0;
  bool kept_any_ = false;
  CollectorCounters counters_;
};

}  // namespace plumb::plumbd
