// SPDX-License-Identifier: Apache-2.0
// Collection of observations into a Dataset, with progress towards the targets.
#include "daemon/collector.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace plumb::plumbd {

Collector::Collector(Rig rig, CollectionConfig config)
    : rig_(std::move(rig)), config_(config), sync_(SyncOptions()) {
  dataset_.rig = rig_;
  cameras_.resize(rig_.cameras.size());
}

SynchronizerOptions Collector::SyncOptions() const {
  SynchronizerOptions o;
  o.mode = SyncMode::kTimestamp;
  o.tolerance_ns = static_cast<int64_t>(config_.sync_tolerance_s * 1e9);
  for (const CameraInfo& c : rig_.cameras) o.camera_ids.push_back(c.id);
  o.min_cameras = 1;
  return o;
}

Status Collector::Add(const BeadObservation& observation, int hanging) {
  if (rig_.FindCamera(observation.camera_id) < 0) {
    ++counters_.unknown_camera;
    return NotFound("observation of camera '" + observation.camera_id +
                    "', which is not in the rig");
  }
  HangingObservation item{observation, hanging};
  const uint64_t skipped_before = [&] {
    uint64_t n = 0;
    for (const auto& c : sync_.stats().cameras) n += c.skipped;
    return n;
  }();
  PLUMB_RETURN_IF_ERROR(sync_.Add(std::move(item)));
  uint64_t skipped_after = 0;
  for (const auto& c : sync_.stats().cameras) skipped_after += c.skipped;
  counters_.synchronizer_skips += static_cast<int64_t>(skipped_after - skipped_before);
  ++counters_.accepted;
  ++cameras_[static_cast<size_t>(rig_.FindCamera(observation.camera_id))].observations;
  return Status::Ok();
}

void Collector::Update(bool flush) {
  auto instants = flush ? sync_.Flush() : sync_.Pop();
  const auto& ids = sync_.camera_ids();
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
  sync_ = Synchronizer<HangingObservation>(SyncOptions());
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
    if (gx >= 0 && gx < g && gy >= 0 && gy < g) hit[static_cast<size_t>(gy * g + gx)] = 1;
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
