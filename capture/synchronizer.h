// SPDX-License-Identifier: Apache-2.0
// The synchronizer: groups per-camera items (frames or bead observations) into instants, by
// timestamp or by a hardware frame counter, and counts per camera what it had to drop or skip.
//
// It works on streams (the daemon adds observations as they arrive and pops finished instants)
// and offline (SynchronizeAll() over a whole recording). No LCM, no threads: the caller owns the
// locking (CaptureGroup does it for live cameras).
//
// Timestamp mode: an item joins the open instant whose mean time is nearest to its own, when the
// two are at most `tolerance_ns` apart and the instant has no item of that camera yet; otherwise it
// opens a new instant. The tolerance must stay below half a frame period, or two consecutive frames
// of one camera could fall into one instant.
//
// Frame-counter mode: cameras on one hardware trigger share the trigger count; the instant key is
// the item's frame counter plus a per-camera offset. The offset is 0 when the counters are reset
// together (`counters_aligned`), otherwise it is fixed by the camera's first item: the instant
// nearest in time (within the tolerance) or, with a known frame period, the count of periods from
// the newest instant.
//
// Nearest mode (free-running cameras: own phases, own counters): the frames of a reference
// camera are the instants, one frame period apart (a dropped frame keeps its slot); every other
// camera's item goes to the slot nearest its time, whatever its phase (within half a period of
// it by construction), counted in periods from the reference's newest item. Items that come
// before the reference's first one wait for it (for at most max_latency_ns; then, or at Flush(),
// the earliest of them anchors the grid). Counters play no part. A second item of
// one camera for one slot keeps the nearer one (the other is skipped). The instant key is the
// slot.
//
// Time offsets: SetTimeOffset(camera, ns) adds ns to every later item's timestamp of that camera
// before it is placed (every mode): a calibration's per-camera clock offsets (stamp latency)
// make the grouping exact where the latencies differ by more than half a period.
//
// Streaming emission: an instant is emitted once every active camera has it, or once the stream has
// moved past it (a newer item beyond the tolerance) and every active camera that misses it has
// already delivered a later item (per-camera order is assumed), or once the newest item seen is
// `max_latency_ns` later than the instant. Active cameras are those listed in the options and those
// seen so far, minus those marked inactive. Without a camera list, a complete instant also waits
// for the stream to move past it (a camera not seen yet could still belong to it): list the cameras
// for the lowest latency. Instants are emitted in time order.
#pragma once

#include <algorithm>
#include <climits>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "solver/frame.h"
#include "solver/ids.h"
#include "solver/observation.h"
#include "solver/status.h"

namespace plumb {

enum class SyncMode {
  kTimestamp,     // Group by host timestamp within a tolerance.
  kFrameCounter,  // Group by a hardware frame counter shared by the cameras (hardware trigger).
  kNearest,       // Each item to the nearest frame time of a reference camera (free-running).
};
const char* SyncModeName(SyncMode mode);
// "timestamp" | "frame_counter" | "nearest"
StatusOr<SyncMode> ParseSyncMode(const std::string& name);

struct SynchronizerOptions {
  SyncMode mode = SyncMode::kTimestamp;
  // Nominal frame period of the cameras, ns; 0 = unknown. When given, `tolerance_ns` must be below
  // half of it, and in frame-counter mode it aligns the counter of a camera that joins late.
  // Required (> 0) in nearest mode: the spacing of the reference's slots.
  int64_t frame_period_ns = 0;
  // Nearest mode: the camera whose frames are the instants; "" = the first of camera_ids, else
  // the first camera seen.
  std::string reference_camera;
  // Largest difference between an item's timestamp and its instant's mean time, ns (timestamp
  // mode); in frame-counter mode, how close a camera's first item must be to an instant to align
  // its counter. The default suits rates up to 100 Hz.
  int64_t tolerance_ns = 4'000'000;
  // Frame-counter mode: the counters of all cameras count the same trigger pulses from the same
  // start, so they are compared as they are.
  bool counters_aligned = false;
  // Streaming: an instant still missing cameras is emitted once an item this much newer has been
  // seen; a camera that would deliver later than that is counted as having dropped the instant.
  int64_t max_latency_ns = 500'000'000;
  // The expected cameras, in the order of SyncedInstant::items. Empty: cameras are appended in the
  // order they first appear. When given, an item of any other camera is refused (kNotFound).
  std::vector<std::string> camera_ids;
  // Instants with fewer cameras are discarded (and counted); 1 keeps every partial group.
  int min_cameras = 1;

  Status Check() const;
};

// Per-camera counters. An item is either grouped (it is in an emitted instant), skipped (refused:
// a second item of the camera for one instant, an item later than its instant's emission, an item
// before its camera's counter could be aligned) or unmatched (its instant was discarded because
// it had fewer than min_cameras cameras).
struct CameraSyncStats {
  std::string camera_id;
  uint64_t items = 0;
  uint64_t grouped = 0;
  uint64_t skipped = 0;
  uint64_t unmatched = 0;
  // Emitted instants after the camera's first item that lack the camera.
  uint64_t missed = 0;
  // Frames missing according to the camera's own frame counter (drops at the source).
  uint64_t sequence_gaps = 0;
  // Items whose timestamp went backwards for this camera.
  uint64_t out_of_order = 0;

  // missed / (grouped + missed): how often the camera was absent from an instant it should be in.
  double drop_rate() const;
  // skipped / items.
  double skip_rate() const;
};

struct SyncStats {
  std::vector<CameraSyncStats> cameras;  // In camera order.
  uint64_t instants = 0;                 // Emitted.
  uint64_t complete_instants = 0;        // Emitted with every known camera.
  uint64_t partial_instants = 0;         // Emitted without some camera.
  uint64_t discarded_instants = 0;       // Dropped for having fewer than min_cameras cameras.
};

// How the synchronizer reads an item type: the camera, the host timestamp, the frame counter.
template <typename Item>
struct SyncItemTraits;

template <>
struct SyncItemTraits<BeadObservation> {
  static const std::string& CameraId(const BeadObservation& o) { return o.camera_id; }
  static int64_t TimestampNs(const BeadObservation& o) { return o.timestamp_ns; }
  static uint64_t Counter(const BeadObservation& o) { return o.frame_sequence; }
};

template <>
struct SyncItemTraits<Frame> {
  static const std::string& CameraId(const Frame& f) { return f.camera_id; }
  static int64_t TimestampNs(const Frame& f) { return f.timestamp_ns; }
  static uint64_t Counter(const Frame& f) { return f.sequence; }
};

template <typename Item>
struct SyncedInstant {
  InstantId id{0};       // 0, 1, 2, ... in emission (time) order.
  int64_t time_ns = -1;  // Mean timestamp of its items.
  int64_t counter = 0;   // The instant key in frame-counter mode (first camera's counter scale).
  // One slot per camera, in Synchronizer::camera_ids() order at emission time (cameras that
  // appear later are missing from earlier instants' vectors: test with index < size()).
  std::vector<std::optional<Item>> items;

  int NumPresent() const {
    int n = 0;
    for (const auto& i : items) n += i.has_value() ? 1 : 0;
    return n;
  }
};

namespace internal {

// The type-independent grouping logic; items are named by handles the typed wrapper owns.
class InstantGrouper {
 public:
  struct Group {
    int64_t key = 0;  // Counter key (frame-counter mode).
    int64_t time_sum = 0;
    int64_t time_ref = 0;  // Time of the first item; time_sum holds offsets from it.
    int count = 0;
    std::vector<int64_t> handles;  // Per camera, -1 when absent.
    std::vector<int64_t> times;    // Per camera item time.
    int64_t MeanTime() const { return time_ref + (count > 0 ? time_sum / count : 0); }
  };
  struct Emitted {
    int64_t time_ns = 0;
    int64_t key = 0;
    std::vector<int64_t> handles;  // Per camera, -1 when absent.
  };

  explicit InstantGrouper(SynchronizerOptions options);

  // The index of the camera, adding it when the options allow; kNotFound otherwise.
  StatusOr<int> CameraIndex(const std::string& camera_id);
  // Places item `handle`. Handles of items that are no longer needed (the item itself when it is
  // skipped, or a replaced duplicate) are appended to `released`.
  void Add(int camera, int64_t time_ns, uint64_t counter, int64_t handle,
           std::vector<int64_t>* released);
  // Instants ready for emission (all when `flush`), in order; handles of discarded instants'
  // items are appended to `released`.
  std::vector<Emitted> PopReady(bool flush, std::vector<int64_t>* released);
  // An inactive camera (failed, finished) is no longer waited for.
  void SetCameraActive(int camera, bool active);
  // Added to the camera's later timestamps before they are placed.
  void SetTimeOffset(int camera, int64_t offset_ns);

  const std::vector<std::string>& camera_ids() const { return camera_ids_; }
  const SyncStats& stats() const { return stats_; }
  size_t NumOpen() const { return open_.size(); }

 private:
  struct CameraState {
    bool seen = false;
    bool listed = false;  // In SynchronizerOptions::camera_ids: waited for before its first item.
    bool active = true;
    int64_t first_time = 0;
    int64_t max_time = INT64_MIN;
    bool has_counter = false;
    uint64_t last_counter = 0;
    bool aligned = false;
    int64_t offset = 0;  // Counter-mode key offset.
    int64_t max_key = INT64_MIN;
    int64_t time_offset_ns = 0;  // SetTimeOffset().
  };
  int AddCamera(const std::string& camera_id);
  bool Ready(const Group& g) const;
  void PlaceByTime(int camera, int64_t time_ns, int64_t handle, std::vector<int64_t>* released);
  void PlaceByKey(int camera, int64_t key, int64_t time_ns, int64_t handle,
                  std::vector<int64_t>* released);
  void Attach(Group* g, int camera, int64_t time_ns, int64_t handle,
              std::vector<int64_t>* released);
  Group NewGroup(int camera, int64_t key, int64_t time_ns, int64_t handle) const;
  // Nearest mode: the slot of an item at time_ns of `camera` (re-anchors on the reference).
  int64_t NearestSlot(int camera, int64_t time_ns);
  // Nearest mode: places the item, or defers it until the reference has anchored the grid.
  void PlaceNearest(int camera, int64_t time_ns, int64_t handle, std::vector<int64_t>* released);
  // Places the deferred items (earliest first; the first anchors the grid if nothing has).
  void PlaceDeferred(std::vector<int64_t>* released);

  SynchronizerOptions options_;
  std::vector<std::string> camera_ids_;
  std::unordered_map<std::string, int> index_;
  std::vector<CameraState> cameras_;
  std::deque<Group> open_;  // Sorted by mean time (timestamp mode) or key (counter mode).
  bool emitted_any_ = false;
  int64_t last_emitted_time_ = 0;
  int64_t last_emitted_key_ = 0;
  int64_t newest_time_ = INT64_MIN;
  // Nearest mode: the slot grid, anchored at the reference's newest item (or a deferred one).
  bool anchored_ = false;
  bool anchored_on_reference_ = false;
  int64_t anchor_slot_ = 0;
  int64_t anchor_time_ = 0;
  struct Deferred {
    int camera = 0;
    int64_t time_ns = 0;
    int64_t handle = 0;
  };
  std::vector<Deferred> deferred_;  // Before the reference's first item.
  SyncStats stats_;
};

}  // namespace internal

// Groups items of type Item (Frame, BeadObservation, or any type with SyncItemTraits) into
// instants. Not thread-safe: one thread at a time (the caller locks).
template <typename Item>
class Synchronizer {
 public:
  using Traits = SyncItemTraits<Item>;
  using Instant = SyncedInstant<Item>;

  // The options must pass Check() (see MakeSynchronizer... or check them first).
  explicit Synchronizer(SynchronizerOptions options) : grouper_(std::move(options)) {}

  // Adds one item. kNotFound for a camera outside SynchronizerOptions::camera_ids, kInvalidArgument
  // for an item without a timestamp in timestamp mode. An item that cannot be placed is counted as
  // skipped (not an error).
  Status Add(Item item) {
    PLUMB_ASSIGN_OR_RETURN(int camera, grouper_.CameraIndex(Traits::CameraId(item)));
    const int64_t t = Traits::TimestampNs(item);
    if (t < 0) {
      return InvalidArgument("item of camera '" + Traits::CameraId(item) + "' (frame " +
                             std::to_string(Traits::Counter(item)) + ") has no timestamp");
    }
    const uint64_t counter = Traits::Counter(item);
    const int64_t handle = next_handle_++;
    pending_.emplace(handle, std::move(item));
    released_.clear();
    grouper_.Add(camera, t, counter, handle, &released_);
    Release();
    return Status::Ok();
  }

  // Instants ready for emission, oldest first.
  std::vector<Instant> Pop() { return Collect(false); }
  // Every remaining instant (the end of a recording, or shutdown).
  std::vector<Instant> Flush() { return Collect(true); }

  // A camera that failed or finished is no longer waited for; unknown ids are ignored.
  void SetCameraActive(const std::string& camera_id, bool active) {
    StatusOr<int> camera = grouper_.CameraIndex(camera_id);
    if (camera.ok()) grouper_.SetCameraActive(*camera, active);
  }

  // Adds `offset_ns` to every later timestamp of the camera (e.g. minus its stamp latency from a
  // calibration) before it is placed. kNotFound for a camera outside camera_ids.
  Status SetTimeOffset(const std::string& camera_id, int64_t offset_ns) {
    PLUMB_ASSIGN_OR_RETURN(int camera, grouper_.CameraIndex(camera_id));
    grouper_.SetTimeOffset(camera, offset_ns);
    return Status::Ok();
  }

  const std::vector<std::string>& camera_ids() const { return grouper_.camera_ids(); }
  const SyncStats& stats() const { return grouper_.stats(); }
  // Items waiting in open instants.
  size_t NumPending() const { return pending_.size(); }

 private:
  void Release() {
    for (int64_t h : released_) pending_.erase(h);
    released_.clear();
  }
  std::vector<Instant> Collect(bool flush) {
    released_.clear();
    std::vector<internal::InstantGrouper::Emitted> ready = grouper_.PopReady(flush, &released_);
    Release();
    std::vector<Instant> out;
    out.reserve(ready.size());
    for (auto& e : ready) {
      Instant instant;
      instant.id = InstantId(next_instant_++);
      instant.time_ns = e.time_ns;
      instant.counter = e.key;
      instant.items.resize(e.handles.size());
      for (size_t c = 0; c < e.handles.size(); ++c) {
        if (e.handles[c] < 0) continue;
        auto it = pending_.find(e.handles[c]);
        if (it == pending_.end()) continue;
        instant.items[c] = std::move(it->second);
        pending_.erase(it);
      }
      out.push_back(std::move(instant));
    }
    return out;
  }

  internal::InstantGrouper grouper_;
  std::map<int64_t, Item> pending_;
  std::vector<int64_t> released_;
  int64_t next_handle_ = 0;
  int64_t next_instant_ = 0;
};

template <typename Item>
struct SyncResult {
  std::vector<SyncedInstant<Item>> instants;
  std::vector<std::string> camera_ids;
  SyncStats stats;
};

// Offline: sorts the items by time (stably, so each camera keeps its order) and groups them all.
// Fails on the first item the synchronizer refuses, naming it.
template <typename Item>
StatusOr<SyncResult<Item>> SynchronizeAll(std::vector<Item> items,
                                          const SynchronizerOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  using Traits = SyncItemTraits<Item>;
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    return Traits::TimestampNs(a) < Traits::TimestampNs(b);
  });
  Synchronizer<Item> sync(options);
  SyncResult<Item> result;
  for (Item& item : items) {
    PLUMB_RETURN_IF_ERROR(sync.Add(std::move(item)));
    for (auto& instant : sync.Pop()) result.instants.push_back(std::move(instant));
  }
  for (auto& instant : sync.Flush()) result.instants.push_back(std::move(instant));
  const size_t n = sync.camera_ids().size();
  for (auto& instant : result.instants) instant.items.resize(n);
  result.camera_ids = sync.camera_ids();
  result.stats = sync.stats();
  return result;
}

}  // namespace plumb
