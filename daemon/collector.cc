// SPDX-License-Identifier: Apache-2.0
// Collection of observations into a Dataset, with progress towards the targets.
#include "daemon/collector.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "solver/math/statistics.h"

namespace plumb::plumbd {

namespace {

// A stepped-back clock's later timestamps land this much after its earlier ones (the backwards
// jump seen undercounts the step by the time between the two frames).
constexpr int64_t kStepGapNs = 100'000'000;
// Stamps, shifts and arrival times beyond 2^61 ns (2043) are corrupt: refused before any sum
// of them could overflow int64.
constexpr int64_t kMaxPlausibleNs = int64_t{1} << 61;
// Nearest grouping: observations of one camera that measure its frame period, and the most that
// wait meanwhile.
constexpr size_t kPeriodSamples = 16;
constexpr size_t kMaxWaiting = 4096;

// `ns` in seconds (or milliseconds), 3 decimals.
std::string Fixed3(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}
std::string Seconds(int64_t ns) { return Fixed3(static_cast<double>(ns) * 1e-9); }

// The frame period from a camera's timestamps (with gaps where frames lacked the string): the
// smallest spacing, refined as the median of the spacings divided by their whole periods.
int64_t EstimatePeriod(std::vector<int64_t> stamps) {
  std::sort(stamps.begin(), stamps.end());
  std::vector<int64_t> d;
  for (size_t i = 1; i < stamps.size(); ++i) {
    if (stamps[i] > stamps[i - 1]) d.push_back(stamps[i] - stamps[i - 1]);
  }
  if (d.empty()) return 0;
  const int64_t smallest = *std::min_element(d.begin(), d.end());
  std::vector<double> per_period;
  for (int64_t x : d) {
    const int64_t k = std::llround(static_cast<double>(x) / static_cast<double>(smallest));
    if (k >= 1 && k <= 8) per_period.push_back(static_cast<double>(x) / static_cast<double>(k));
  }
  return static_cast<int64_t>(std::llround(Median(per_period)));
}

}  // namespace

Collector::Collector(Rig rig, CollectionConfig config)
    : rig_(std::move(rig)), config_(std::move(config)) {
  dataset_.rig = rig_;
  cameras_.resize(rig_.cameras.size());
  clocks_.resize(rig_.cameras.size());
  if (config_.grouping == "nearest") {
    frame_period_ns_ = static_cast<int64_t>(std::llround(config_.frame_period_s * 1e9));
  }
  if (config_.grouping != "nearest" || frame_period_ns_ > 0) StartSynchronizer();
}

SynchronizerOptions Collector::SyncOptions() const {
  SynchronizerOptions o;
  o.mode = SyncMode::kTimestamp;
  o.tolerance_ns = static_cast<int64_t>(config_.sync_tolerance_s * 1e9);
  for (const CameraInfo& c : rig_.cameras) o.camera_ids.push_back(c.id);
  o.min_cameras = 1;
  if (config_.grouping == "nearest" && frame_period_ns_ > 0) {
    o.mode = SyncMode::kNearest;
    o.frame_period_ns = frame_period_ns_;
    o.reference_camera = reference_camera_;
    o.tolerance_ns = std::max<int64_t>(1, std::min(o.tolerance_ns, (frame_period_ns_ - 1) / 2));
  }
  return o;
}

void Collector::StartSynchronizer() {
  sync_.emplace(SyncOptions());
  for (const auto& [id, offset] : time_offsets_ns_) {
    (void)sync_->SetTimeOffset(id, static_cast<int64_t>(std::llround(offset)));
  }
}

std::map<std::string, double> TimeOffsets(const Calibration& calibration) {
  std::map<std::string, double> out;
  for (const CameraCalibration& c : calibration.cameras) {
    if (c.calibrated) out[c.camera.id] = c.time_offset_ns;
  }
  return out;
}

void Collector::SetTimeOffsets(const std::map<std::string, double>& offsets_ns) {
  for (const auto& [id, offset] : offsets_ns) {
    if (std::isnan(offset) || rig_.FindCamera(id) < 0) continue;
    time_offsets_ns_[id] = offset;
    if (sync_) (void)sync_->SetTimeOffset(id, static_cast<int64_t>(std::llround(offset)));
  }
}

std::vector<std::string> Collector::TakeWarnings() {
  std::vector<std::string> out;
  out.swap(warnings_);
  return out;
}

bool Collector::CheckClock(int camera, int64_t arrival_us, BeadObservation* o) {
  ClockState& c = clocks_[static_cast<size_t>(camera)];
  const int64_t stamp = o->timestamp_ns;
  const std::string& id = o->camera_id;
  if (stamp >
      kMaxPlausibleNs) {  // Past the year 2043: a corrupt stamp (its shifts would overflow).
    warnings_.push_back("camera '" + id + "': timestamp " + std::to_string(stamp) +
                        " ns is implausible: the observation is kept out");
    return false;
  }
  if (c.seen && stamp < c.max_stamp - kClockStepNs) {
    // Stepped back. A step of the same size seen by another camera is the same step (the host
    // clock): the same shift keeps the cameras aligned.
    const int64_t delta = c.max_stamp - stamp;
    int step = -1;
    for (size_t k = 0; k < steps_.size(); ++k) {
      if (static_cast<int>(k) > c.step && std::llabs(steps_[k].delta_ns - delta) < kClockStepNs) {
        step = static_cast<int>(k);
      }
    }
    if (step < 0) {
      if (c.shift_ns + delta + kStepGapNs > kMaxPlausibleNs) {
        warnings_.push_back("camera '" + id + "': clock stepped back beyond any plausible time: " +
                            "the observation is kept out");
        return false;
      }
      steps_.push_back({delta, c.shift_ns + delta + kStepGapNs});
      step = static_cast<int>(steps_.size()) - 1;
      ++counters_.clock_steps;
      warnings_.push_back("clock stepped back by " + Seconds(delta) + " s (camera '" + id +
                          "', frame " + std::to_string(o->frame_sequence) +
                          "): later timestamps are shifted by +" +
                          Seconds(steps_.back().shift_ns - c.shift_ns) +
                          " s so that instants never mix frames from before and after");
    }
    c.shift_ns = steps_[static_cast<size_t>(step)].shift_ns;
    c.step = step;
    c.max_stamp = stamp;
  } else if (c.seen && stamp == c.last_stamp) {
    if (!c.stalled) {
      warnings_.push_back("camera '" + id + "': clock stalled (frame " +
                          std::to_string(o->frame_sequence) + " repeats the timestamp " +
                          std::to_string(stamp) + " ns): its observations are kept out until " +
                          "its clock runs again");
    }
    c.stalled = true;
    ++counters_.clock_stalled;
    return false;
  }
  if (c.stalled) warnings_.push_back("camera '" + id + "': clock runs again");
  c.stalled = false;
  o->timestamp_ns = stamp + c.shift_ns;
  CheckForwardStep(camera, o->timestamp_ns, o->frame_sequence);
  c.seen = true;
  c.last_stamp = stamp;
  c.last_shifted = o->timestamp_ns;
  c.max_stamp = std::max(c.max_stamp, stamp);
  if (arrival_us < 0 || arrival_us > kMaxPlausibleNs / 1000) return true;  // Unknown arrival.
  int64_t arrival = arrival_us * 1000;
  if (max_arrival_ns_ != INT64_MIN && arrival < max_arrival_ns_ - kClockStepNs) {
    arrival_shift_ns_ += max_arrival_ns_ - arrival + kStepGapNs;  // The host clock stepped back.
    max_arrival_ns_ = arrival;
  }
  max_arrival_ns_ = std::max(max_arrival_ns_, arrival);
  c.recent_skews.push_back(o->timestamp_ns - (arrival + arrival_shift_ns_));
  if (c.recent_skews.size() > 16) c.recent_skews.pop_front();
  c.skew_ns = *std::max_element(c.recent_skews.begin(), c.recent_skews.end());
  c.has_skew = true;
  return true;
}

void Collector::CheckForwardStep(int camera, int64_t stamp, uint64_t frame_sequence) {
  const ClockState& c = clocks_[static_cast<size_t>(camera)];
  if (!c.seen || stamp - c.last_shifted <= kClockStepNs) return;
  int64_t others_newest = INT64_MIN;
  for (size_t k = 0; k < clocks_.size(); ++k) {
    if (static_cast<int>(k) != camera && clocks_[k].seen) {
      others_newest = std::max(others_newest, clocks_[k].max_stamp + clocks_[k].shift_ns);
    }
  }
  // Alone, a camera's jump is a gap in its frames as likely as a step of its clock.
  if (others_newest == INT64_MIN || stamp - others_newest <= kClockStepNs) return;
  ++counters_.clock_forward_steps;
  warnings_.push_back("camera '" + rig_.cameras[static_cast<size_t>(camera)].id +
                      "': clock stepped forward (frame " + std::to_string(frame_sequence) + " is " +
                      Seconds(stamp - c.last_shifted) + " s after its previous one, " +
                      Seconds(stamp - others_newest) +
                      " s ahead of the other cameras): its frames cannot match theirs");
}

bool Collector::ClockOffsetOk(int camera) {
  ClockState& c = clocks_[static_cast<size_t>(camera)];
  if (!c.has_skew) return true;
  std::vector<double> skews;
  for (const ClockState& other : clocks_) {
    if (other.has_skew) skews.push_back(static_cast<double>(other.skew_ns));
  }
  if (skews.size() < 3) return true;  // Two clocks that disagree cannot tell which one is wrong.
  const double median = UpperMedian(skews);
  const double off_by = static_cast<double>(c.skew_ns) - median;
  const std::string& id = rig_.cameras[static_cast<size_t>(camera)].id;
  // Hysteresis: back in once within half the limit.
  const double limit = c.off ? 0.5 * kClockOffsetNs : static_cast<double>(kClockOffsetNs);
  const bool off = std::abs(off_by) > limit;
  if (off && !c.off) {
    warnings_.push_back("camera '" + id + "': its timestamps are " +
                        Seconds(static_cast<int64_t>(off_by)) +
                        " s off the other cameras' (clock offset by seconds, or stepped): its " +
                        "observations are kept out of instants until it agrees again");
  } else if (!off && c.off) {
    warnings_.push_back("camera '" + id + "': clock agrees with the others again");
  }
  c.off = off;
  if (off) ++counters_.clock_offset;
  return !off;
}

Status Collector::Add(const BeadObservation& observation, int hanging, int64_t arrival_us) {
  const int camera = rig_.FindCamera(observation.camera_id);
  if (camera < 0) {
    ++counters_.unknown_camera;
    return NotFound("observation of camera '" + observation.camera_id +
                    "', which is not in the rig");
  }
  ++counters_.accepted;
  ++cameras_[static_cast<size_t>(camera)].observations;
  HangingObservation item{observation, hanging};
  if (!CheckClock(camera, arrival_us, &item.observation)) return Status::Ok();
  if (arrival_us >= 0 && !offsets_settled_) {
    // The first observations wait until three cameras tell which clocks agree: one camera
    // seconds ahead must not reach the synchronizer (its stamp would end every open instant).
    held_.emplace_back(camera, std::move(item));
    int with_skew = 0;
    for (const ClockState& c : clocks_) with_skew += c.has_skew;
    const int needed = std::min<int>(3, static_cast<int>(clocks_.size()));
    if (with_skew >= needed || held_.size() >= kMaxWaiting) ReleaseHeld();
    return Status::Ok();
  }
  if (arrival_us >= 0 && !ClockOffsetOk(camera)) return Status::Ok();
  return Place(std::move(item));
}

void Collector::ReleaseHeld() {
  offsets_settled_ = true;
  std::vector<std::pair<int, HangingObservation>> held = std::move(held_);
  held_.clear();
  for (auto& [camera, item] : held) {
    if (ClockOffsetOk(camera)) (void)Place(std::move(item));
  }
}

Status Collector::Place(HangingObservation item) {
  if (!sync_) {
    MeasureFramePeriod(std::move(item), /*force=*/false);
    return Status::Ok();
  }
  return AddToSynchronizer(std::move(item));
}

Status Collector::AddToSynchronizer(HangingObservation item) {
  auto skipped = [&] {
    uint64_t n = 0;
    for (const auto& c : sync_->stats().cameras) n += c.skipped;
    return n;
  };
  const uint64_t skipped_before = skipped();
  PLUMB_RETURN_IF_ERROR(sync_->Add(std::move(item)));
  counters_.synchronizer_skips += static_cast<int64_t>(skipped() - skipped_before);
  return Status::Ok();
}

void Collector::MeasureFramePeriod(HangingObservation item, bool force) {
  if (!force) {
    if (waiting_.size() >= kMaxWaiting) {
      waiting_.erase(waiting_.begin());
      ++counters_.waiting_dropped;
    }
    waiting_.push_back(std::move(item));
  }
  // The first camera with enough observations gives the period and is the reference.
  std::map<std::string, std::vector<int64_t>> stamps;
  std::string best;
  for (const HangingObservation& h : waiting_) {
    auto& v = stamps[h.observation.camera_id];
    v.push_back(h.observation.timestamp_ns);
    if (best.empty() || v.size() > stamps[best].size()) best = h.observation.camera_id;
  }
  if (best.empty() || (!force && stamps[best].size() < kPeriodSamples)) return;
  frame_period_ns_ = EstimatePeriod(stamps[best]);
  if (frame_period_ns_ <= 0) {
    if (!force) return;
    // Nothing to measure it from (one frame per camera): these are grouped by timestamp.
    frame_period_ns_ = 0;
  } else {
    reference_camera_ = best;
    warnings_.push_back("nearest grouping: frame period " +
                        Fixed3(static_cast<double>(frame_period_ns_) * 1e-6) +
                        " ms, measured on camera '" + best + "' (its frames are the instants)");
  }
  StartSynchronizer();
  std::vector<HangingObservation> waiting = std::move(waiting_);
  waiting_.clear();
  for (HangingObservation& h : waiting) (void)AddToSynchronizer(std::move(h));
}

void Collector::Update(bool flush) {
  if (flush && !held_.empty()) ReleaseHeld();
  if (!sync_) {
    if (!flush || waiting_.empty()) return;
    MeasureFramePeriod(HangingObservation{}, /*force=*/true);
  }
  auto instants = flush ? sync_->Flush() : sync_->Pop();
  const auto& ids = sync_->camera_ids();
  const int64_t interval_ns = static_cast<int64_t>(config_.min_instant_interval_s * 1e9);
  for (auto& instant : instants) {
    if (num_instants_ >= config_.max_instants) break;
    if (kept_any_ && interval_ns > 0 && instant.time_ns - last_kept_time_ns_ < interval_ns) {
      ++counters_.thinned_instants;
      continue;
    }
    // One hanging per instant: the most common among its items.
    std::map<int, int> votes;
    for (const auto& item : instant.items) {
      if (item) ++votes[item->hanging];
    }
    if (votes.empty()) continue;
    const int hanging =
        std::max_element(votes.begin(), votes.end(), [](const auto& a, const auto& b) {
          return a.second < b.second;
        })->first;
    const InstantId id(next_instant_);
    bool used = false;
    for (size_t c = 0; c < instant.items.size() && c < ids.size(); ++c) {
      if (!instant.items[c]) continue;
      const HangingObservation& h = *instant.items[c];
      if (h.hanging != hanging) {
        ++counters_.mixed_hanging;
        continue;
      }
      int beads = 0;
      for (const DetectedBead& b : h.observation.beads) beads += b.bead >= 0;
      if (beads < config_.min_beads) {
        ++counters_.too_few_beads;
        continue;
      }
      const int cam = rig_.FindCamera(ids[c]);
      CameraState& state = cameras_[static_cast<size_t>(cam)];
      for (const DetectedBead& b : h.observation.beads) {
        if (b.bead < 0) continue;
        BeadPoint p;
        p.camera = CameraIndex(cam);
        p.instant = id;
        p.hanging = HangingId(hanging);
        p.bead = b.bead;
        p.uv = b.uv;
        p.time_ns = h.observation.timestamp_ns;
        dataset_.points.push_back(p);
        const int32_t cu = static_cast<int32_t>(std::clamp(std::floor(b.uv.x() / 8), 0.0, 65535.0));
        const int32_t cv = static_cast<int32_t>(std::clamp(std::floor(b.uv.y() / 8), 0.0, 32767.0));
        state.cells.insert((cv << 16) | cu);
      }
      ++state.instants;
      used = true;
    }
    if (used) {
      ++next_instant_;
      ++num_instants_;
      last_kept_time_ns_ = instant.time_ns;
      kept_any_ = true;
    }
  }
}

Dataset Collector::SolveDataset(std::vector<std::string>* warnings) const {
  Dataset d;
  d.rig.string = dataset_.rig.string;
  std::vector<int> remap(dataset_.rig.cameras.size(), -1);
  for (size_t i = 0; i < dataset_.rig.cameras.size(); ++i) {
    const CameraInfo& c = dataset_.rig.cameras[i];
    if (c.width <= 0 || c.height <= 0) {
      if (warnings) warnings->push_back("camera '" + c.id + "' delivered no frame: left out");
      continue;
    }
    remap[i] = d.rig.NumCameras();
    d.rig.cameras.push_back(c);
  }
  d.points.reserve(dataset_.points.size());
  for (const BeadPoint& p : dataset_.points) {
    const int c = remap[static_cast<size_t>(p.camera.value())];
    if (c < 0) continue;
    BeadPoint q = p;
    q.camera = CameraIndex(c);
    d.points.push_back(q);
  }
  return d;
}

void Collector::SetImageSize(const std::string& camera_id, int width, int height) {
  const int i = rig_.FindCamera(camera_id);
  if (i < 0 || width <= 0 || height <= 0) return;
  rig_.cameras[static_cast<size_t>(i)].width = width;
  rig_.cameras[static_cast<size_t>(i)].height = height;
  dataset_.rig.cameras[static_cast<size_t>(i)] = rig_.cameras[static_cast<size_t>(i)];
}

void Collector::Clear() {
  sync_.reset();
  waiting_.clear();
  held_.clear();
  offsets_settled_ = false;
  if (config_.grouping != "nearest" || frame_period_ns_ > 0) StartSynchronizer();
  for (ClockState& c : clocks_) c = ClockState{};
  steps_.clear();
  arrival_shift_ns_ = 0;
  max_arrival_ns_ = INT64_MIN;
  dataset_.points.clear();
  for (CameraState& c : cameras_) c = CameraState{};
  num_instants_ = 0;
  next_instant_ = 0;
  kept_any_ = false;
  last_kept_time_ns_ = 0;
  counters_ = CollectorCounters{};
}

double Collector::Coverage(int camera) const {
  const CameraInfo& info = rig_.cameras[static_cast<size_t>(camera)];
  if (info.width <= 0 || info.height <= 0) return 0.0;
  const int g = config_.coverage_grid;
  std::vector<char> hit(static_cast<size_t>(g * g), 0);
  for (int32_t key : cameras_[static_cast<size_t>(camera)].cells) {
    const double u = ((key & 0xffff) + 0.5) * 8;
    const double v = ((key >> 16) + 0.5) * 8;
    const int gx = static_cast<int>(u * g / info.width);
    const int gy = static_cast<int>(v * g / info.height);
    if (gx >= 0 && gx < g && gy >= 0 && gy < g) {
      hit[static_cast<size_t>(gy) * static_cast<size_t>(g) + static_cast<size_t>(gx)] = 1;
    }
  }
  int n = 0;
  for (char h : hit) n += h;
  return static_cast<double>(n) / (g * g);
}

std::vector<CameraProgress> Collector::Progress() const {
  std::vector<CameraProgress> out;
  for (size_t i = 0; i < rig_.cameras.size(); ++i) {
    CameraProgress p;
    p.camera_id = rig_.cameras[i].id;
    p.observations = cameras_[i].observations;
    p.instants = cameras_[i].instants;
    p.coverage = Coverage(static_cast<int>(i));
    p.size_known = rig_.cameras[i].width > 0;
    out.push_back(p);
  }
  return out;
}

double Collector::ProgressFraction() const {
  if (num_instants_ >= config_.max_instants) return 1.0;
  double least = 1.0;
  for (const CameraProgress& p : Progress()) {
    double f = std::min(1.0, static_cast<double>(p.instants) / config_.instants_per_camera);
    if (config_.min_coverage > 0) f = std::min(f, std::min(1.0, p.coverage / config_.min_coverage));
    least = std::min(least, f);
  }
  return rig_.cameras.empty() ? 0.0 : least;
}

bool Collector::TargetsReached() const {
  if (num_instants_ >= config_.max_instants) return true;
  if (rig_.cameras.empty()) return false;
  for (const CameraProgress& p : Progress()) {
    if (p.instants < config_.instants_per_camera) return false;
    if (config_.min_coverage > 0 && p.coverage < config_.min_coverage) return false;
  }
  return true;
}

}  // namespace plumb::plumbd
