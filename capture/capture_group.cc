// SPDX-License-Identifier: Apache-2.0
// Synchronized grabbing: grab threads, the trigger thread, the ready queue and the statistics.
#include "capture/capture_group.h"

#include <pthread.h>

#include <algorithm>
#include <set>
#include <thread>

#include "solver/logging.h"

namespace plumb {
namespace {
constexpr char kLogCategory[] = "capture";
constexpr size_t kRateWindow = 32;
}  // namespace

const char* CameraStateName(CameraStatus::State state) {
  switch (state) {
    case CameraStatus::State::kIdle:
      return "idle";
    case CameraStatus::State::kRunning:
      return "running";
    case CameraStatus::State::kFailed:
      return "failed";
    case CameraStatus::State::kEnded:
      return "ended";
  }
  return "?";
}

Status CaptureGroupOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(sync.Check());
  if (frame_timeout.count() <= 0) {
    return InvalidArgument("capture group frame_timeout must be > 0 ms");
  }
  if (!(trigger_rate_hz >= 0) || trigger_rate_hz > 10000) {
    return InvalidArgument("capture group trigger_rate_hz must be within 0..10000, got " +
                           std::to_string(trigger_rate_hz));
  }
  if (max_ready_instants < 1) {
    return InvalidArgument("capture group max_ready_instants must be >= 1");
  }
  return Status::Ok();
}

struct CaptureGroup::Camera {
  std::unique_ptr<FrameSource> source;
  StreamConfig config;
  std::string id;
  std::thread thread;
  std::thread trigger_worker;
  uint64_t trigger_seen = 0;  // Under pulse_mutex_.
  // Held to trigger `source` (trigger worker) and to replace it (grab thread, on reopen).
  std::mutex source_mutex;
  // Under CaptureGroup::mutex_:
  CameraStatus status;
  CaptureStats previous_sources;  // Counters of the sources replaced by reopening.
  std::deque<int64_t> recent_timestamps;
};

namespace {
int64_t WallNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}
}  // namespace

CaptureGroup::CaptureGroup(CaptureGroupOptions options) : options_(std::move(options)) {}

CaptureGroup::~CaptureGroup() { (void)Stop(); }

Status CaptureGroup::AddCamera(std::unique_ptr<FrameSource> source, const StreamConfig& config) {
  if (source == nullptr) return InvalidArgument("capture group: AddCamera() without a source");
  if (running_) {
    return FailedPrecondition("capture group: camera '" + source->info().id +
                              "' added after Start()");
  }
  const std::string id = source->info().id;
  for (const auto& c : cameras_) {
    if (c->id == id) return InvalidArgument("capture group: camera '" + id + "' added twice");
  }
  if (!options_.sync.camera_ids.empty()) {
    bool listed = false;
    for (const std::string& c : options_.sync.camera_ids) listed = listed || c == id;
    if (!listed) {
      return InvalidArgument("capture group: camera '" + id +
                             "' is not in the synchronizer's camera list");
    }
  }
  Status s = source->Configure(config);
  if (!s.ok()) return s;
  auto camera = std::make_unique<Camera>();
  camera->source = std::move(source);
  camera->config = config;
  camera->id = id;
  camera->status.camera_id = id;
  cameras_.push_back(std::move(camera));
  return Status::Ok();
}

Status CaptureGroup::Start() {
  if (running_) return FailedPrecondition("capture group already started");
  if (cameras_.empty()) return FailedPrecondition("capture group has no camera");
  SynchronizerOptions sync_options = options_.sync;
  if (sync_options.camera_ids.empty()) {
    for (const auto& c : cameras_) sync_options.camera_ids.push_back(c->id);
  }
  options_.sync = sync_options;
  PLUMB_RETURN_IF_ERROR(options_.Check());
  sync_ = std::make_unique<Synchronizer<Frame>>(sync_options);
  for (size_t i = 0; i < cameras_.size(); ++i) {
    Status s = cameras_[i]->source->Start();
    if (!s.ok()) {
      for (size_t j = 0; j < i; ++j) (void)cameras_[j]->source->Stop();
      return s;
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& c : cameras_) {
      c->status.state = CameraStatus::State::kRunning;
      c->status.last_error.clear();
    }
    active_cameras_ = static_cast<int>(cameras_.size());
    ready_.clear();
  }
  stopping_ = false;
  running_ = true;
  {
    std::lock_guard<std::mutex> lock(pulse_mutex_);
    num_trigger_workers_ = 0;
    for (auto& c : cameras_) {
      if (c->config.trigger == TriggerMode::kSoftware) ++num_trigger_workers_;
      c->trigger_seen = pulse_generation_;
    }
  }
  for (auto& c : cameras_) {
    Camera* camera = c.get();
    camera->thread = std::thread([this, camera] { GrabLoop(camera); });
    if (camera->config.trigger == TriggerMode::kSoftware) {
      camera->trigger_worker = std::thread([this, camera] { TriggerWorker(camera); });
    }
  }
  if (options_.trigger_rate_hz > 0) trigger_thread_ = std::thread([this] { TriggerLoop(); });
  return Status::Ok();
}

void CaptureGroup::PublishReadyLocked(std::vector<Instant> instants) {
  for (Instant& instant : instants) {
    instant.items.resize(cameras_.size());
    ready_.push_back(std::move(instant));
    while (ready_.size() > options_.max_ready_instants) {
      ready_.pop_front();
      ++overflowed_;
    }
  }
}

void CaptureGroup::FinishCamera(Camera* camera, CameraStatus::State state,
                                const std::string& error) {
  std::lock_guard<std::mutex> lock(mutex_);
  camera->status.state = state;
  camera->status.last_error = error;
  --active_cameras_;
  if (sync_ != nullptr) {
    sync_->SetCameraActive(camera->id, false);
    PublishReadyLocked(active_cameras_ == 0 ? sync_->Flush() : sync_->Pop());
  }
  ready_cv_.notify_all();
}

void CaptureGroup::GrabLoop(Camera* camera) {
  pthread_setname_np(pthread_self(), "plumb-grab");  // Shown by top -H, used by benchmarks.
  while (!stopping_) {
    StatusOr<Frame> frame = camera->source->NextFrame(options_.frame_timeout);
    if (frame.ok()) {
      if (options_.on_frame) options_.on_frame(*frame);
      std::lock_guard<std::mutex> lock(mutex_);
      auto& recent = camera->recent_timestamps;
      recent.push_back(frame->timestamp_ns);
      if (recent.size() > kRateWindow) recent.pop_front();
      if (recent.size() >= 2 && recent.back() > recent.front()) {
        camera->status.frame_rate_hz =
            (recent.size() - 1) * 1e9 / static_cast<double>(recent.back() - recent.front());
      }
      if (options_.synchronize) {
        Status s = sync_->Add(std::move(*frame));
        if (!s.ok()) {
          ++camera->status.bad_frames;
          camera->status.last_error = s.message();
        }
        PublishReadyLocked(sync_->Pop());
        ready_cv_.notify_all();
      }
      continue;
    }
    const Status& s = frame.status();
    switch (s.code()) {
      case StatusCode::kDeadlineExceeded:
        continue;
      case StatusCode::kOutOfRange:
        PLUMB_LOG(kInfo, kLogCategory) << "camera '" << camera->id << "' ended: " << s.message();
        FinishCamera(camera, CameraStatus::State::kEnded, s.message());
        return;
      case StatusCode::kUnavailable:
      case StatusCode::kFailedPrecondition:
      case StatusCode::kInternal:
      case StatusCode::kNotFound:
        PLUMB_LOG(kWarning, kLogCategory)
            << "camera '" << camera->id << "' failed: " << s.message();
        if (options_.reopen && Reopen(camera, s.message())) continue;
        FinishCamera(camera, CameraStatus::State::kFailed, s.message());
        return;
      default: {
        std::lock_guard<std::mutex> lock(mutex_);
        ++camera->status.bad_frames;
        camera->status.last_error = s.message();
        continue;
      }
    }
  }
}

bool CaptureGroup::Reopen(Camera* camera, const std::string& error) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    camera->status.state = CameraStatus::State::kFailed;
    camera->status.last_error = error;
    camera->status.lost_since_unix_ns = WallNowNs();
    camera->status.reopen_attempts = 0;
    camera->recent_timestamps.clear();
    if (sync_ != nullptr) {
      sync_->SetCameraActive(camera->id, false);  // The others' instants need not wait for it.
      PublishReadyLocked(sync_->Pop());
      ready_cv_.notify_all();
    }
  }
  auto backoff = options_.reopen_backoff;
  while (!stopping_) {
    // Sleep in short steps so that Stop() is not held up by a long backoff.
    const auto until = std::chrono::steady_clock::now() + backoff;
    while (!stopping_ && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::min<std::chrono::steady_clock::duration>(
          std::chrono::milliseconds(50), until - std::chrono::steady_clock::now()));
    }
    if (stopping_) break;
    const Status s = OpenAgain(camera);
    std::lock_guard<std::mutex> lock(mutex_);
    if (s.ok()) {
      PLUMB_LOG(kInfo, kLogCategory) << "camera '" << camera->id << "' is back (after "
                                     << camera->status.reopen_attempts + 1 << " attempts)";
      camera->status.state = CameraStatus::State::kRunning;
      camera->status.lost_since_unix_ns = 0;
      camera->status.last_error.clear();
      ++camera->status.reopens;
      if (sync_ != nullptr) sync_->SetCameraActive(camera->id, true);
      return true;
    }
    ++camera->status.reopen_attempts;
    camera->status.last_error = error + "; reopening failed: " + s.message();
    backoff = std::min(backoff * 2, options_.reopen_max_backoff);
  }
  return false;
}

Status CaptureGroup::OpenAgain(Camera* camera) {
  std::lock_guard<std::mutex> source_lock(camera->source_mutex);
  if (camera->source != nullptr) {
    (void)camera->source->Stop();
    const CaptureStats old = camera->source->stats();
    std::lock_guard<std::mutex> lock(mutex_);
    CaptureStats& p = camera->previous_sources;
    p.frames_delivered += old.frames_delivered;
    p.frames_dropped += old.frames_dropped;
    p.frames_incomplete += old.frames_incomplete;
    p.timeouts += old.timeouts;
    // Released before reopening: a device opens once at a time.
    camera->source.reset();
  }
  PLUMB_ASSIGN_OR_RETURN(std::unique_ptr<FrameSource> source, options_.reopen(camera->id));
  if (source == nullptr) return Internal("reopen gave no source");
  PLUMB_RETURN_IF_ERROR(source->Configure(camera->config));
  PLUMB_RETURN_IF_ERROR(source->Start());
  std::lock_guard<std::mutex> lock(mutex_);
  camera->source = std::move(source);
  return Status::Ok();
}

void CaptureGroup::TriggerLoop() {
  const auto period =
      std::chrono::nanoseconds(static_cast<int64_t>(1e9 / options_.trigger_rate_hz));
  auto next = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(trigger_mutex_);
  while (!stopping_) {
    next += period;
    if (trigger_cv_.wait_until(lock, next, [this] { return stopping_.load(); })) break;
    lock.unlock();
    (void)TriggerAll();
    lock.lock();
  }
}

void CaptureGroup::TriggerWorker(Camera* camera) {
  pthread_setname_np(pthread_self(), "plumb-trigger");
  std::unique_lock<std::mutex> pulse(pulse_mutex_);
  while (true) {
    pulse_cv_.wait(pulse, [&] { return stopping_ || pulse_generation_ != camera->trigger_seen; });
    if (stopping_) return;
    camera->trigger_seen = pulse_generation_;
    pulse.unlock();
    bool running = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      running = camera->status.state == CameraStatus::State::kRunning;
    }
    Status s = Status::Ok();
    if (running) {
      std::lock_guard<std::mutex> source_lock(camera->source_mutex);
      if (camera->source != nullptr) s = camera->source->SoftwareTrigger();
    }
    if (running) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (s.ok()) {
        ++camera->status.triggers_sent;
      } else {
        ++camera->status.trigger_failures;
        camera->status.last_error = s.message();
      }
    }
    pulse.lock();
    if (!s.ok() && pulse_first_error_.ok()) pulse_first_error_ = s;
    if (--pulse_pending_ == 0) pulse_done_cv_.notify_all();
  }
}

Status CaptureGroup::TriggerAll() {
  if (!running_) return FailedPrecondition("capture group: TriggerAll() before Start()");
  std::lock_guard<std::mutex> serial(trigger_all_mutex_);
  std::unique_lock<std::mutex> pulse(pulse_mutex_);
  if (num_trigger_workers_ == 0 || stopping_) return Status::Ok();
  pulse_first_error_ = Status::Ok();
  pulse_pending_ = num_trigger_workers_;
  ++pulse_generation_;
  pulse_cv_.notify_all();
  pulse_done_cv_.wait(pulse, [this] { return pulse_pending_ == 0 || stopping_; });
  return pulse_first_error_;
}

StatusOr<CaptureGroup::Instant> CaptureGroup::NextInstant(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  const bool has = ready_cv_.wait_for(lock, timeout, [this] {
    return !ready_.empty() || (sync_ != nullptr && active_cameras_ == 0) || (!running_ && sync_);
  });
  if (!ready_.empty()) {
    Instant instant = std::move(ready_.front());
    ready_.pop_front();
    return instant;
  }
  if (has && sync_ != nullptr) {
    std::string why;
    for (const auto& c : cameras_) {
      if (c->status.state == CameraStatus::State::kFailed) {
        why += (why.empty() ? "" : "; ") + c->status.last_error;
      }
    }
    return OutOfRange(why.empty() ? "capture group: every camera ended"
                                  : "capture group: no camera left running (" + why + ")");
  }
  return DeadlineExceeded("capture group: no synchronized instant within " +
                          std::to_string(timeout.count()) + " ms");
}

Status CaptureGroup::Stop() {
  if (!running_) return Status::Ok();
  stopping_ = true;
  {
    std::lock_guard<std::mutex> lock(trigger_mutex_);
    trigger_cv_.notify_all();
  }
  {
    std::lock_guard<std::mutex> lock(pulse_mutex_);
    pulse_cv_.notify_all();
    pulse_done_cv_.notify_all();
  }
  if (trigger_thread_.joinable()) trigger_thread_.join();
  for (auto& c : cameras_) {
    if (c->thread.joinable()) c->thread.join();
    if (c->trigger_worker.joinable()) c->trigger_worker.join();
  }
  Status first = Status::Ok();
  for (auto& c : cameras_) {
    if (c->source == nullptr) continue;  // Lost, and not reopened.
    Status s = c->source->Stop();
    if (!s.ok() && first.ok()) first = s;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& c : cameras_) {
    if (c->status.state == CameraStatus::State::kRunning) {
      c->status.state = CameraStatus::State::kIdle;
    }
  }
  if (sync_ != nullptr) PublishReadyLocked(sync_->Flush());
  running_ = false;
  ready_cv_.notify_all();
  return first;
}

std::vector<CameraStatus> CaptureGroup::CameraStatuses() const {
  std::vector<CameraStatus> out;
  std::lock_guard<std::mutex> lock(mutex_);
  for (size_t i = 0; i < cameras_.size(); ++i) {
    CameraStatus s = cameras_[i]->status;
    const CaptureStats& p = cameras_[i]->previous_sources;
    if (cameras_[i]->source != nullptr) s.source = cameras_[i]->source->stats();
    s.source.frames_delivered += p.frames_delivered;
    s.source.frames_dropped += p.frames_dropped;
    s.source.frames_incomplete += p.frames_incomplete;
    s.source.timeouts += p.timeouts;
    if (sync_ != nullptr) {
      for (const CameraSyncStats& cs : sync_->stats().cameras) {
        if (cs.camera_id == s.camera_id) s.sync = cs;
      }
    }
    out.push_back(std::move(s));
  }
  return out;
}

SyncStats CaptureGroup::sync_stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return sync_ != nullptr ? sync_->stats() : SyncStats();
}

uint64_t CaptureGroup::instants_overflowed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return overflowed_;
}

std::vector<std::string> CaptureGroup::camera_ids() const {
  std::vector<std::string> ids;
  for (const auto& c : cameras_) ids.push_back(c->id);
  return ids;
}

}  // namespace plumb
