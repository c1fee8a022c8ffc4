// SPDX-License-Identifier: Apache-2.0
// The type-independent half of the synchronizer: placing items into instants and deciding when an
// instant is final.
#include "capture/synchronizer.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <set>

#include "solver/io/text_file.h"

namespace plumb {

const char* SyncModeName(SyncMode mode) {
  switch (mode) {
    case SyncMode::kTimestamp:
      return "timestamp";
    case SyncMode::kFrameCounter:
      return "frame_counter";
    case SyncMode::kNearest:
      return "nearest";
  }
  return "?";
}

StatusOr<SyncMode> ParseSyncMode(const std::string& name) {
  if (name == "timestamp" || name == "time") return SyncMode::kTimestamp;
  if (name == "frame_counter" || name == "counter" || name == "hardware") {
    return SyncMode::kFrameCounter;
  }
  if (name == "nearest") return SyncMode::kNearest;
  return InvalidArgument("unknown synchronizer mode '" + name +
                         "' (expected timestamp, frame_counter or nearest)");
}

Status SynchronizerOptions::Check() const {
  if (tolerance_ns <= 0) {
    return InvalidArgument("synchronizer tolerance_ns must be > 0, got " +
                           std::to_string(tolerance_ns));
  }
  if (frame_period_ns < 0) {
    return InvalidArgument("synchronizer frame_period_ns must be >= 0, got " +
                           std::to_string(frame_period_ns));
  }
  if (frame_period_ns > 0 && 2 * tolerance_ns >= frame_period_ns) {
    return InvalidArgument("synchronizer tolerance " + std::to_string(tolerance_ns) +
                           " ns is not below half the frame period " +
                           std::to_string(frame_period_ns) +
                           " ns: consecutive frames of one camera could share an instant");
  }
  if (mode == SyncMode::kNearest && frame_period_ns <= 0) {
    return InvalidArgument(
        "synchronizer mode nearest needs frame_period_ns (the reference camera's frame period)");
  }
  if (!reference_camera.empty() && !camera_ids.empty() &&
      std::find(camera_ids.begin(), camera_ids.end(), reference_camera) == camera_ids.end()) {
    return InvalidArgument("synchronizer reference_camera '" + reference_camera +
                           "' is not in camera_ids");
  }
  if (max_latency_ns < tolerance_ns) {
    return InvalidArgument("synchronizer max_latency_ns (" + std::to_string(max_latency_ns) +
                           ") must be at least the tolerance (" + std::to_string(tolerance_ns) +
                           ")");
  }
  if (min_cameras < 1) {
    return InvalidArgument("synchronizer min_cameras must be >= 1, got " +
                           std::to_string(min_cameras));
  }
  std::set<std::string> seen;
  for (const std::string& id : camera_ids) {
    if (id.empty()) return InvalidArgument("synchronizer camera_ids holds an empty camera id");
    if (!seen.insert(id).second) {
      return InvalidArgument("synchronizer camera_ids lists camera '" + id + "' twice");
    }
  }
  return Status::Ok();
}

double CameraSyncStats::drop_rate() const {
  const uint64_t expected = grouped + missed;
  return expected == 0 ? 0.0 : static_cast<double>(missed) / static_cast<double>(expected);
}

double CameraSyncStats::skip_rate() const {
  return items == 0 ? 0.0 : static_cast<double>(skipped) / static_cast<double>(items);
}

namespace internal {

InstantGrouper::InstantGrouper(SynchronizerOptions options) : options_(std::move(options)) {
  for (const std::string& id : options_.camera_ids) cameras_[AddCamera(id)].listed = true;
}

int InstantGrouper::AddCamera(const std::string& camera_id) {
  const int index = static_cast<int>(camera_ids_.size());
  camera_ids_.push_back(camera_id);
  index_.emplace(camera_id, index);
  cameras_.emplace_back();
  CameraSyncStats s;
  s.camera_id = camera_id;
  stats_.cameras.push_back(s);
  return index;
}

StatusOr<int> InstantGrouper::CameraIndex(const std::string& camera_id) {
  auto it = index_.find(camera_id);
  if (it != index_.end()) return it->second;
  if (!options_.camera_ids.empty()) {
    return NotFound("synchronizer: unknown camera '" + camera_id +
                    "' (expected one of: " + io::Join(camera_ids_, ", ") + ")");
  }
  if (camera_id.empty()) return InvalidArgument("synchronizer: item without a camera id");
  return AddCamera(camera_id);
}

void InstantGrouper::SetCameraActive(int camera, bool active) {
  if (camera >= 0 && camera < static_cast<int>(cameras_.size())) cameras_[camera].active = active;
}

void InstantGrouper::SetTimeOffset(int camera, int64_t offset_ns) {
  if (camera >= 0 && camera < static_cast<int>(cameras_.size())) {
    cameras_[camera].time_offset_ns = offset_ns;
  }
}

void InstantGrouper::PlaceNearest(int camera, int64_t time_ns, int64_t handle,
                                  std::vector<int64_t>* released) {
  const std::string& reference =
      options_.reference_camera.empty() ? camera_ids_.front() : options_.reference_camera;
  if (!anchored_ && camera_ids_[camera] != reference) {
    deferred_.push_back({camera, time_ns, handle});
    int64_t earliest = time_ns;
    for (const Deferred& d : deferred_) earliest = std::min(earliest, d.time_ns);
    if (newest_time_ - earliest > options_.max_latency_ns) PlaceDeferred(released);
    return;
  }
  CameraState& cs = cameras_[camera];
  cs.aligned = true;
  const int64_t key = NearestSlot(camera, time_ns);
  cs.max_key = std::max(cs.max_key, key);
  PlaceByKey(camera, key, time_ns, handle, released);
  if (!deferred_.empty()) PlaceDeferred(released);
}

void InstantGrouper::PlaceDeferred(std::vector<int64_t>* released) {
  std::vector<Deferred> deferred = std::move(deferred_);
  deferred_.clear();
  std::stable_sort(deferred.begin(), deferred.end(),
                   [](const Deferred& a, const Deferred& b) { return a.time_ns < b.time_ns; });
  for (const Deferred& d : deferred) {
    CameraState& cs = cameras_[d.camera];
    cs.aligned = true;
    const int64_t key = NearestSlot(d.camera, d.time_ns);
    cs.max_key = std::max(cs.max_key, key);
    PlaceByKey(d.camera, key, d.time_ns, d.handle, released);
  }
}

int64_t InstantGrouper::NearestSlot(int camera, int64_t time_ns) {
  const std::string& reference =
      options_.reference_camera.empty() ? camera_ids_.front() : options_.reference_camera;
  const bool is_reference = camera_ids_[camera] == reference;
  if (!anchored_) {
    anchored_ = true;
    anchored_on_reference_ = is_reference;
    anchor_slot_ = 0;
    anchor_time_ = time_ns;
    return 0;
  }
  const double periods =
      static_cast<double>(time_ns - anchor_time_) / static_cast<double>(options_.frame_period_ns);
  int64_t slot = anchor_slot_ + std::llround(periods);
  if (is_reference) {
    // The reference's frames are the slots: never two in one (a frame late by more than half a
    // period still gets the next slot), a dropped frame keeps its slot empty.
    if (anchored_on_reference_ && slot <= anchor_slot_ && time_ns > anchor_time_) {
      slot = anchor_slot_ + 1;
    }
    anchored_on_reference_ = true;
    anchor_slot_ = slot;
    anchor_time_ = time_ns;
  }
  return slot;
}

InstantGrouper::Group InstantGrouper::NewGroup(int camera, int64_t key, int64_t time_ns,
                                               int64_t handle) const {
  Group g;
  g.key = key;
  g.time_ref = time_ns;
  g.handles.assign(camera_ids_.size(), -1);
  g.times.assign(camera_ids_.size(), 0);
  g.handles[camera] = handle;
  g.times[camera] = time_ns;
  g.count = 1;
  return g;
}

void InstantGrouper::Attach(Group* g, int camera, int64_t time_ns, int64_t handle,
                            std::vector<int64_t>* released) {
  if (g->handles.size() < camera_ids_.size()) {
    g->handles.resize(camera_ids_.size(), -1);
    g->times.resize(camera_ids_.size(), 0);
  }
  CameraSyncStats& st = stats_.cameras[camera];
  if (g->handles[camera] >= 0) {
    // A second item of one camera for one instant: keep the one nearer the instant's time.
    const int64_t mean = g->MeanTime();
    const bool new_is_nearer = std::llabs(time_ns - mean) < std::llabs(g->times[camera] - mean) &&
                               options_.mode != SyncMode::kFrameCounter;
    ++st.skipped;
    if (!new_is_nearer) {
      released->push_back(handle);
      return;
    }
    released->push_back(g->handles[camera]);
    g->time_sum -= g->times[camera] - g->time_ref;
    g->handles[camera] = handle;
    g->times[camera] = time_ns;
    g->time_sum += time_ns - g->time_ref;
    return;
  }
  g->handles[camera] = handle;
  g->times[camera] = time_ns;
  g->time_sum += time_ns - g->time_ref;
  ++g->count;
}

void InstantGrouper::PlaceByTime(int camera, int64_t time_ns, int64_t handle,
                                 std::vector<int64_t>* released) {
  const int64_t tol = options_.tolerance_ns;
  if (emitted_any_ && time_ns <= last_emitted_time_ + tol) {
    ++stats_.cameras[camera].skipped;  // Its instant has been emitted already.
    released->push_back(handle);
    return;
  }
  Group* best = nullptr;
  int64_t best_d = 0;
  // Open instants are few (the latency window); new items usually match the newest ones.
  for (auto it = open_.rbegin(); it != open_.rend(); ++it) {
    const int64_t d = std::llabs(time_ns - it->MeanTime());
    if (d <= tol && (best == nullptr || d < best_d)) {
      best = &*it;
      best_d = d;
    }
    if (it->MeanTime() < time_ns - tol) break;
  }
  if (best != nullptr) {
    Attach(best, camera, time_ns, handle, released);
    return;
  }
  Group g = NewGroup(camera, 0, time_ns, handle);
  auto pos = open_.end();
  while (pos != open_.begin() && std::prev(pos)->MeanTime() > time_ns) --pos;
  open_.insert(pos, std::move(g));
}

void InstantGrouper::PlaceByKey(int camera, int64_t key, int64_t time_ns, int64_t handle,
                                std::vector<int64_t>* released) {
  if (emitted_any_ && key <= last_emitted_key_) {
    ++stats_.cameras[camera].skipped;
    released->push_back(handle);
    return;
  }
  auto pos = open_.end();
  while (pos != open_.begin() && std::prev(pos)->key > key) --pos;
  if (pos != open_.begin() && std::prev(pos)->key == key) {
    Attach(&*std::prev(pos), camera, time_ns, handle, released);
    return;
  }
  open_.insert(pos, NewGroup(camera, key, time_ns, handle));
}

void InstantGrouper::Add(int camera, int64_t time_ns, uint64_t counter, int64_t handle,
                         std::vector<int64_t>* released) {
  CameraState& cs = cameras_[camera];
  CameraSyncStats& st = stats_.cameras[camera];
  time_ns += cs.time_offset_ns;
  ++st.items;
  if (cs.has_counter && counter > cs.last_counter + 1) {
    st.sequence_gaps += counter - cs.last_counter - 1;
  }
  if (!cs.has_counter || counter > cs.last_counter) {
    cs.last_counter = counter;
    cs.has_counter = true;
  }
  if (cs.seen && time_ns < cs.max_time) ++st.out_of_order;
  if (!cs.seen) {
    cs.seen = true;
    cs.first_time = time_ns;
  }
  cs.max_time = std::max(cs.max_time, time_ns);
  newest_time_ = std::max(newest_time_, time_ns);

  if (options_.mode == SyncMode::kTimestamp) {
    PlaceByTime(camera, time_ns, handle, released);
    return;
  }
  if (options_.mode == SyncMode::kNearest) {
    PlaceNearest(camera, time_ns, handle, released);
    return;
  }

  if (!cs.aligned) {
    bool any_aligned = false;
    for (const CameraState& other : cameras_) any_aligned = any_aligned || other.aligned;
    const int64_t c = static_cast<int64_t>(counter);
    if (options_.counters_aligned || !any_aligned) {
      cs.offset = 0;
      cs.aligned = true;
    } else {
      // The instant nearest in time, open or the last emitted one.
      const Group* nearest = nullptr;
      int64_t nearest_d = 0;
      for (const Group& g : open_) {
        const int64_t d = std::llabs(time_ns - g.MeanTime());
        if (nearest == nullptr || d < nearest_d) {
          nearest = &g;
          nearest_d = d;
        }
      }
      int64_t ref_key = 0;
      int64_t ref_time = 0;
      bool have_ref = false;
      if (nearest != nullptr) {
        ref_key = nearest->key;
        ref_time = nearest->MeanTime();
        have_ref = true;
      }
      if (emitted_any_ && (!have_ref || std::llabs(time_ns - last_emitted_time_) < nearest_d)) {
        ref_key = last_emitted_key_;
        ref_time = last_emitted_time_;
        have_ref = true;
      }
      if (have_ref && std::llabs(time_ns - ref_time) <= options_.tolerance_ns) {
        cs.offset = ref_key - c;
        cs.aligned = true;
      } else if (have_ref && options_.frame_period_ns > 0) {
        const double periods =
            static_cast<double>(time_ns - ref_time) / static_cast<double>(options_.frame_period_ns);
        cs.offset = ref_key + std::llround(periods) - c;
        cs.aligned = true;
      }
    }
    if (!cs.aligned) {
      ++st.skipped;  // Cannot tell which instant this frame belongs to yet.
      released->push_back(handle);
      return;
    }
  }
  const int64_t key = static_cast<int64_t>(counter) + cs.offset;
  cs.max_key = std::max(cs.max_key, key);
  PlaceByKey(camera, key, time_ns, handle, released);
}

bool InstantGrouper::Ready(const Group& g) const {
  const int64_t mean = g.MeanTime();
  const bool by_time = options_.mode == SyncMode::kTimestamp;
  bool complete = true;
  bool waiting = false;
  bool stream_moved_on = by_time && newest_time_ > mean + options_.tolerance_ns;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    const CameraState& cs = cameras_[c];
    if (!by_time && cs.aligned && cs.max_key > g.key) stream_moved_on = true;
    if (!(cs.seen || cs.listed) || !cs.active) continue;
    if (c < g.handles.size() && g.handles[c] >= 0) continue;
    complete = false;
    const bool passed = by_time ? (cs.seen && cs.max_time > mean + options_.tolerance_ns)
                                : (cs.aligned && cs.max_key > g.key);
    if (!passed) waiting = true;
  }
  // Without a camera list, a camera not seen yet may still belong here: wait for the stream to move
  // past the instant even when every known camera is in it.
  if (complete && (!options_.camera_ids.empty() || stream_moved_on)) return true;
  if (stream_moved_on && !waiting) return true;
  return newest_time_ - mean > options_.max_latency_ns;
}

std::vector<InstantGrouper::Emitted> InstantGrouper::PopReady(bool flush,
                                                              std::vector<int64_t>* released) {
  if (flush && !deferred_.empty()) PlaceDeferred(released);
  std::vector<Emitted> out;
  while (!open_.empty() && (flush || Ready(open_.front()))) {
    Group g = std::move(open_.front());
    open_.pop_front();
    g.handles.resize(camera_ids_.size(), -1);
    const int64_t mean = g.MeanTime();
    emitted_any_ = true;
    last_emitted_time_ = std::max(last_emitted_time_, mean);
    last_emitted_key_ = std::max(last_emitted_key_, g.key);
    if (g.count < options_.min_cameras) {
      ++stats_.discarded_instants;
      for (size_t c = 0; c < g.handles.size(); ++c) {
        if (g.handles[c] < 0) continue;
        ++stats_.cameras[c].unmatched;
        released->push_back(g.handles[c]);
      }
      continue;
    }
    int seen = 0;
    for (size_t c = 0; c < cameras_.size(); ++c) {
      const CameraState& cs = cameras_[c];
      if (cs.seen) ++seen;
      if (g.handles[c] >= 0) {
        ++stats_.cameras[c].grouped;
      } else if (cs.seen && cs.first_time <= mean) {
        ++stats_.cameras[c].missed;
      }
    }
    ++stats_.instants;
    if (g.count >= seen) {
      ++stats_.complete_instants;
    } else {
      ++stats_.partial_instants;
    }
    Emitted e;
    e.time_ns = mean;
    e.key = g.key;
    e.handles = std::move(g.handles);
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace internal
}  // namespace plumb
