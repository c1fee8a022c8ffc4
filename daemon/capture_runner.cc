// SPDX-License-Identifier: Apache-2.0
// Cameras + trackers of plumbd: a CaptureGroup (one grab thread per camera) whose per-frame hook
// runs that camera's BeadTracker and publishes what it identified.
#include "daemon/capture_runner.h"

#include <atomic>
#include <cmath>
#include <ctime>
#include <map>
#include <mutex>

#include "capture/capture_group.h"
#include "daemon/lcm_messages.h"
#include "solver/logging.h"
#include "solver/tracker/tracker.h"

namespace plumb::plumbd {

namespace {
constexpr char kLogCategory[] = "daemon";

// 2026-01-31T12:00:00Z
std::string UtcTime(int64_t unix_ns) {
  const std::time_t t = static_cast<std::time_t>(unix_ns / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}
}  // namespace

class CaptureRunner::Impl {
 public:
  struct Camera {
    CameraCaptureInfo info;                         // Guarded by mutex.
    std::unique_ptr<tracker::BeadTracker> tracker;  // Used on the camera's grab thread only.
    std::vector<BeadObservation> ready;             // Grab thread only.
    bool was_collecting = false;                    // Grab thread only.
    // Grab thread only, for the watch: the last watched interval, the previous frame's stamp
    // and counter, the frame period measured from them (ns, 0 = not yet).
    int64_t watch_slot = -1;
    int64_t last_stamp = -1;
    uint64_t last_sequence = 0;
    double period_ns = 0.0;
  };

  PublishFn publish;
  std::string source;
  // By the id its frames carry (the source's); fixed after Start.
  std::map<std::string, std::unique_ptr<Camera>> cameras;
  std::map<std::string, std::string> ids;  // Source id -> configured id.
  // Source id -> how to open it again (the backend outlives the group).
  std::map<std::string, std::pair<Backend*, std::string>> devices;
  std::vector<std::string> order;
  std::unique_ptr<CaptureGroup> group;
  std::vector<std::string> warnings;
  mutable std::mutex mutex;
  std::atomic<bool> collecting{false};
  std::atomic<int> hanging{0};
  std::atomic<int64_t> watch_interval_ns{0};

  // Not collecting: whether this frame is the first of a new watch interval, counted in frames
  // of the camera's counter (the interval over its frame period, measured from its frames'
  // stamps): cameras that count the same trigger pulses or frames pick the same instants
  // however their stamps jitter.
  bool Watched(Camera& cam, const Frame& frame) {
    const int64_t interval = watch_interval_ns.load();
    const bool advanced = cam.last_stamp >= 0 && frame.sequence > cam.last_sequence &&
                          frame.timestamp_ns > cam.last_stamp;
    if (advanced) {
      const double d = static_cast<double>(frame.timestamp_ns - cam.last_stamp) /
                       static_cast<double>(frame.sequence - cam.last_sequence);
      cam.period_ns = cam.period_ns > 0 ? 0.9 * cam.period_ns + 0.1 * d : d;
    }
    cam.last_stamp = frame.timestamp_ns;
    cam.last_sequence = frame.sequence;
    if (interval <= 0 || !(cam.period_ns > 0)) return false;
    const double frames = std::max(1.0, std::round(static_cast<double>(interval) / cam.period_ns));
    const auto slot = static_cast<int64_t>(frame.sequence / static_cast<uint64_t>(frames));
    if (slot == cam.watch_slot) return false;
    cam.watch_slot = slot;
    return true;
  }

  void OnFrame(const Frame& frame) {
    auto it = cameras.find(frame.camera_id);
    if (it == cameras.end()) return;
    Camera& cam = *it->second;
    {
      std::lock_guard<std::mutex> lock(mutex);
      cam.info.width = frame.image.width;
      cam.info.height = frame.image.height;
    }
    const bool now_collecting = collecting.load();
    if (!now_collecting) {
      if (cam.was_collecting) {
        cam.ready.clear();
        cam.tracker->Flush(&cam.ready);  // Release what the tracker still buffers.
        PublishReady(cam);
      }
      cam.was_collecting = false;
      if (!Watched(cam, frame)) return;
    } else {
      cam.was_collecting = true;
    }
    const Status s = cam.tracker->Process(frame, &cam.ready);
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++cam.info.frames_tracked;
      if (!s.ok()) ++cam.info.tracker_errors;
    }
    if (!s.ok()) {
      PLUMB_LOG(kWarning, kLogCategory)
          << "tracker of camera '" << frame.camera_id << "': " << s.message();
    }
    PublishReady(cam);
  }

  void PublishReady(Camera& cam) {
    const int h = hanging.load();
    int64_t published = 0;
    for (const BeadObservation& o : cam.ready) {
      int identified = 0;
      for (const DetectedBead& b : o.beads) identified += b.bead >= 0;
      if (identified == 0) continue;  // The string was not seen: nothing to publish.
      bead_observation_t m = ToLcm(o, source, h, NowMicros());
      m.camera_id = cam.info.id;
      publish(m);
      ++published;
    }
    cam.ready.clear();
    if (published > 0) {
      std::lock_guard<std::mutex> lock(mutex);
      cam.info.observations += published;
    }
  }
};

CaptureRunner::CaptureRunner(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CaptureRunner::~CaptureRunner() { Stop(); }

StatusOr<std::unique_ptr<CaptureRunner>> CaptureRunner::Start(const DaemonConfig& config,
                                                              PublishFn publish) {
  auto impl = std::make_unique<Impl>();
  impl->publish = std::move(publish);
  impl->source = config.name;

  tracker::TrackerOptions tracker_options;
  PLUMB_RETURN_IF_ERROR(
      ApplyTrackerOptions(config.tracker, &tracker_options).WithContext("tracker"));

  CaptureGroupOptions group_options;
  group_options.synchronize = false;  // Instants are formed by the solver, across hosts.
  Impl* raw = impl.get();
  group_options.on_frame = [raw](const Frame& frame) { raw->OnFrame(frame); };
  group_options.reopen =
      [raw](const std::string& frame_id) -> StatusOr<std::unique_ptr<FrameSource>> {
    const auto it = raw->devices.find(frame_id);
    if (it == raw->devices.end()) return NotFound("camera '" + frame_id + "' was never opened");
    return it->second.first->Open(it->second.second);
  };
  auto group = std::make_unique<CaptureGroup>(group_options);

  std::map<std::string, std::unique_ptr<Backend>> backends;
  std::vector<std::string> failures;
  auto backend_for = [&](const std::string& name) -> StatusOr<Backend*> {
    auto it = backends.find(name);
    if (it != backends.end()) return it->second.get();
    PLUMB_ASSIGN_OR_RETURN(auto created, BackendRegistry::Global().Create(name));
    std::map<std::string, std::string> options;
    if (auto o = config.backend_options.find(name); o != config.backend_options.end()) {
      options = o->second;
    }
    PLUMB_RETURN_IF_ERROR(created->Initialize(options).WithContext("backend " + name));
    Backend* b = created.get();
    backends[name] = std::move(created);
    return b;
  };

  for (const CameraConfig& cam : config.cameras) {
    auto backend = backend_for(cam.backend);
    if (!backend.ok()) {
      failures.push_back(backend.status().message());
      continue;
    }
    std::vector<std::pair<std::string, std::string>> to_open;  // (device, id)
    if (cam.device == "*") {
      auto devices = (*backend)->Enumerate();
      if (!devices.ok()) {
        failures.push_back("backend " + cam.backend + ": " + devices.status().message());
        continue;
      }
      if (devices->empty()) failures.push_back("backend " + cam.backend + ": no device found");
      for (const DeviceInfo& d : *devices) to_open.emplace_back(d.id, d.id);
    } else {
      to_open.emplace_back(cam.device, cam.id);
    }
    for (const auto& [device, id] : to_open) {
      bool taken = false;
      for (const auto& [frame, name] : impl->ids) taken |= name == id;
      if (taken) {
        failures.push_back("camera '" + id + "' is configured twice");
        continue;
      }
      auto source = (*backend)->Open(device);
      if (!source.ok()) {
        failures.push_back("camera '" + id + "' (" + cam.backend + " " + device +
                           "): " + source.status().message());
        continue;
      }
      // Frames carry the source's own id; the configured id is what the solver sees.
      const std::string frame_id = (*source)->info().id;
      PLUMB_ASSIGN_OR_RETURN(auto tracker,
                             tracker::BeadTracker::Create(config.string, tracker_options));
      const Status added = group->AddCamera(std::move(*source), cam.stream);
      if (!added.ok()) {
        failures.push_back(added.message());
        continue;
      }
      auto c = std::make_unique<Impl::Camera>();
      c->info.id = id;
      c->info.backend = cam.backend;
      c->info.width = cam.width;
      c->info.height = cam.height;
      c->tracker = std::move(tracker);
      impl->order.push_back(frame_id);
      impl->ids[frame_id] = id;
      impl->devices[frame_id] = {*backend, device};
      impl->cameras[frame_id] = std::move(c);
    }
  }
  if (impl->cameras.empty()) {
    std::string all;
    for (const auto& f : failures) all += (all.empty() ? "" : "; ") + f;
    return Unavailable("no camera could be opened: " + (all.empty() ? "none configured" : all));
  }
  PLUMB_RETURN_IF_ERROR(group->Start());
  for (const auto& f : failures) {
    PLUMB_LOG(kWarning, kLogCategory) << "left out: " << f;
    impl->warnings.push_back("left out: " + f);
  }
  impl->group = std::move(group);
  // Backends must outlive their sources: the runner keeps them until Stop().
  auto runner = std::unique_ptr<CaptureRunner>(new CaptureRunner(std::move(impl)));
  runner->backends_ = std::move(backends);
  return runner;
}

void CaptureRunner::SetCollecting(bool collecting, int hanging) {
  impl_->hanging = hanging;
  impl_->collecting = collecting;
}

void CaptureRunner::SetWatching(double interval_s) {
  impl_->watch_interval_ns =
      interval_s > 0 ? static_cast<int64_t>(std::llround(interval_s * 1e9)) : int64_t{0};
}

std::vector<CameraCaptureInfo> CaptureRunner::Cameras() const {
  std::vector<CameraStatus> statuses;
  if (impl_->group) statuses = impl_->group->CameraStatuses();
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<CameraCaptureInfo> out;
  for (const std::string& id : impl_->order) {
    CameraCaptureInfo info = impl_->cameras.at(id)->info;
    for (const CameraStatus& s : statuses) {
      if (s.camera_id != id) continue;
      info.stats = s.source;
      info.running = s.state != CameraStatus::State::kFailed;
      info.ended = s.state == CameraStatus::State::kEnded;
      info.frame_rate_hz = s.frame_rate_hz;
      info.error = s.last_error;
      info.lost_since_unix_ns = s.lost_since_unix_ns;
      info.reopens = s.reopens;
      if (s.lost_since_unix_ns > 0) {
        info.error = "lost since " + UtcTime(s.lost_since_unix_ns) + " (" + s.last_error +
                     "); reopening, " + std::to_string(s.reopen_attempts) + " attempts so far";
      }
    }
    out.push_back(info);
  }
  return out;
}

const std::vector<std::string>& CaptureRunner::warnings() const { return impl_->warnings; }

void CaptureRunner::Stop() {
  if (!impl_ || !impl_->group) return;
  const Status s = impl_->group->Stop();
  if (!s.ok()) {
    PLUMB_LOG(kWarning, kLogCategory) << "stopping the cameras: " << s.message();
  }
  impl_->group.reset();
  backends_.clear();
}

}  // namespace plumb::plumbd
