// SPDX-License-Identifier: Apache-2.0
// The synthetic capture backend: simulated room cameras behind the FrameSource interface.
#include "capture/synthetic/synthetic_backend.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "solver/io/text_file.h"
#include "solver/io/yaml_options.h"
#include "solver/logging.h"
#include "solver/math/constants.h"
#include "solver/simulation/random.h"

namespace plumb::synthetic {
namespace {

constexpr char kLogCategory[] = "capture.synthetic";

int64_t WallNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// SyntheticWorld

StatusOr<std::shared_ptr<SyntheticWorld>> SyntheticWorld::Create(SyntheticRoom room, bool realtime,
                                                                 uint64_t max_frames,
                                                                 std::optional<PixelFormat> format,
                                                                 uint64_t prerender_frames) {
  std::shared_ptr<SyntheticWorld> world(new SyntheticWorld());
  PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(world->scene_, sim::BuildScene(room.scene), room.source);
  world->room_ = std::move(room);
  world->clocks_ = DrawCameraClocks(world->room_);
  for (int c = 0; c < world->scene_.NumCameras(); ++c) {
    world->scene_.cameras[c].timestamp_bias_ns += world->clocks_[c].latency_ns;
  }
  world->realtime_ = realtime;
  world->max_frames_ = max_frames;
  world->default_format_ = format.value_or(world->room_.render.pixel_format);
  world->prerender_frames_ = prerender_frames;
  if (prerender_frames > 0) {
    // Every camera may hold N images of the default format.
    double bytes = 0.0;
    for (const sim::SimCamera& c : world->scene_.cameras) {
      bytes +=
          static_cast<double>(c.info.width) * c.info.height * BytesPerPixel(world->default_format_);
    }
    bytes *= static_cast<double>(prerender_frames);
    if (bytes > static_cast<double>(kMaxPrerenderBytes)) {
      return InvalidArgument(
          "synthetic backend: option 'prerender_frames' = " + std::to_string(prerender_frames) +
          " would hold " + std::to_string(static_cast<uint64_t>(bytes / (1 << 20))) +
          " MiB of images (" + std::to_string(world->scene_.NumCameras()) + " cameras, " +
          PixelFormatName(world->default_format_) + "), more than the " +
          std::to_string(kMaxPrerenderBytes >> 20) + " MiB limit; use fewer frames");
    }
  }
  world->epoch_ns_ = realtime ? WallNowNs() : world->room_.scene.start_time_ns;
  return world;
}

double SyntheticWorld::SceneTimeNow() const { return (WallNowNs() - epoch_ns_) * 1e-9; }

bool SyntheticWorld::Claim(int camera) {
  std::lock_guard<std::mutex> lock(mutex_);
  return open_.insert(camera).second;
}

void SyntheticWorld::ReadFaultsLocked() {
  const auto now = std::chrono::steady_clock::now();
  if (now - fault_read_ < std::chrono::milliseconds(100)) return;
  fault_read_ = now;
  unplugged_.clear();
  bumps_.clear();
  std::ifstream in(fault_file_);
  int line_number = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    std::istringstream words(line);
    std::string first;
    if (!(words >> first)) continue;
    if (first != "bump") {
      unplugged_.insert(first);
      for (std::string id; words >> id;) unplugged_.insert(id);
      continue;
    }
    // bump <id> (<axis>_deg <angle>)+: yaw (y), pitch (x), roll (z) of the camera frame.
    std::string id, axis;
    Eigen::Quaterniond turn = Eigen::Quaterniond::Identity();
    bool ok = static_cast<bool>(words >> id);
    int terms = 0;
    for (double deg = 0; ok && words >> axis;) {
      ok = static_cast<bool>(words >> deg) && std::isfinite(deg) && std::fabs(deg) <= 180.0;
      const double rad = deg * kDegToRad;
      if (!ok) break;
      if (axis == "yaw_deg") {
        turn = turn * Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitY());
      } else if (axis == "pitch_deg") {
        turn = turn * Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitX());
      } else if (axis == "roll_deg") {
        turn = turn * Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitZ());
      } else {
        ok = false;
      }
      ++terms;
    }
    if (!ok || terms == 0) {
      const std::string key = fault_file_ + ":" + std::to_string(line_number) + ": " + line;
      if (warned_.insert(key).second) {
        PLUMB_LOG(kWarning, kLogCategory)
            << key
            << ": ignored (expected `bump <camera> yaw_deg|pitch_deg|roll_deg <angle in "
               "[-180, 180]> ...`)";
      }
      continue;
    }
    bumps_[id] = turn.normalized();
  }
}

bool SyntheticWorld::Unplugged(const std::string& camera_id) {
  if (fault_file_.empty()) return false;
  std::lock_guard<std::mutex> lock(mutex_);
  ReadFaultsLocked();
  return unplugged_.count(camera_id) > 0;
}

Eigen::Quaterniond SyntheticWorld::Bump(const std::string& camera_id) {
  if (fault_file_.empty()) return Eigen::Quaterniond::Identity();
  std::lock_guard<std::mutex> lock(mutex_);
  ReadFaultsLocked();
  const auto it = bumps_.find(camera_id);
  return it == bumps_.end() ? Eigen::Quaterniond::Identity() : it->second;
}

void SyntheticWorld::Release(int camera) {
  std::lock_guard<std::mutex> lock(mutex_);
  open_.erase(camera);
}

// ---------------------------------------------------------------------------------------------
// SyntheticFrameSource

SyntheticFrameSource::SyntheticFrameSource(std::shared_ptr<SyntheticWorld> world, int camera)
    : world_(std::move(world)), camera_(camera) {
  const sim::SimCamera& c = this->camera();
  info_.backend = "synthetic";
  info_.id = c.info.id;
  info_.model = "plumb synthetic camera " + std::to_string(c.info.width) + "x" +
                std::to_string(c.info.height);
  info_.serial = "SIM-" + std::to_string(world_->room().scene.seed) + "-" + std::to_string(camera);
  info_.address = world_->room().source + "#" + std::to_string(camera);
  format_ = world_->default_format();
  frame_rate_hz_ = c.frame_rate_hz;
  exposure_us_ = c.exposure_us;
}

SyntheticFrameSource::~SyntheticFrameSource() { world_->Release(camera_); }

const sim::SimCamera& SyntheticFrameSource::camera() const {
  return world_->scene().cameras[camera_];
}

Status SyntheticFrameSource::MakeRenderer() {
  RenderOptions options = world_->room().render;
  options.pixel_format = format_;
  if (gain_ != 1.0) {
    options.background_level = std::min(255.0, options.background_level * gain_);
    options.texture_amplitude = std::min(255.0, options.texture_amplitude * gain_);
    options.bead_level = std::min(255.0, options.bead_level * gain_);
    options.read_noise_dn = std::min(100.0, options.read_noise_dn * gain_);
  }
  sim::SimCamera turned = camera();
  turned.cam_from_world = Rigid3d(bump_, Eigen::Vector3d::Zero()) * turned.cam_from_world;
  PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(
      renderer_,
      CameraRenderer::Create(turned, world_->room().scene.string,
                             world_->room().scene.bead_radius_m, options, camera_),
      "camera '" + info_.id + "'");
  return Status::Ok();
}

Status SyntheticFrameSource::Configure(const StreamConfig& config) {
  const std::string who = "synthetic camera '" + info_.id + "'";
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (started_) return FailedPrecondition(who + ": Configure() while started; Stop() first");
  }
  const sim::SimCamera& c = camera();
  PixelFormat format = format_;
  if (!config.pixel_format.empty()) {
    PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(format, ParsePixelFormat(config.pixel_format), who);
  }
  if (format == PixelFormat::kYuyv && c.info.width % 2 != 0) {
    return InvalidArgument(who + ": YUYV needs an even width, the sensor is " +
                           std::to_string(c.info.width) + " wide");
  }
  if ((config.width != 0 && config.width != c.info.width) ||
      (config.height != 0 && config.height != c.info.height) || config.offset_x != 0 ||
      config.offset_y != 0) {
    return InvalidArgument(who + " has a fixed " + std::to_string(c.info.width) + "x" +
                           std::to_string(c.info.height) + " image (no ROI); asked for " +
                           std::to_string(config.width) + "x" + std::to_string(config.height) +
                           "+" + std::to_string(config.offset_x) + "+" +
                           std::to_string(config.offset_y));
  }
  double rate = frame_rate_hz_;
  if (config.frame_rate_hz != 0) {
    if (!(config.frame_rate_hz > 0.0) || config.frame_rate_hz > 10000.0) {
      return InvalidArgument(who + ": frame_rate_hz must be in (0, 10000], got " +
                             std::to_string(config.frame_rate_hz));
    }
    rate = config.frame_rate_hz;
  }
  double exposure = exposure_us_;
  if (config.exposure_us != 0) {
    if (!(config.exposure_us > 0.0)) {
      return InvalidArgument(who + ": exposure_us must be positive, got " +
                             std::to_string(config.exposure_us));
    }
    exposure = config.exposure_us;
  }
  if (exposure * 1e-6 > 1.0 / rate) {
    return InvalidArgument(who + ": exposure " + std::to_string(exposure) +
                           " us is longer than the frame period at " + std::to_string(rate) +
                           " Hz");
  }
  if (config.trigger == TriggerMode::kHardware) {
    return Unimplemented(who + " has no trigger lines; use free_run or software");
  }
  if (config.buffer_count < 1) {
    return InvalidArgument(who + ": buffer_count must be at least 1");
  }
  static const auto* no_options = new io::OptionTable<StreamConfig>("synthetic option");
  PLUMB_RETURN_IF_ERROR(no_options->ReadMap(config.options, who, nullptr));
  const uint64_t loop = world_->prerender_frames();
  if (loop > 0) {
    const double bytes = static_cast<double>(loop) * world_->scene().NumCameras() * c.info.width *
                         c.info.height * BytesPerPixel(format);
    if (bytes > static_cast<double>(kMaxPrerenderBytes)) {
      return InvalidArgument(who + ": " + PixelFormatName(format) + " with backend option " +
                             "'prerender_frames' = " + std::to_string(loop) + " would hold " +
                             std::to_string(static_cast<uint64_t>(bytes / (1 << 20))) +
                             " MiB of images for " + std::to_string(world_->scene().NumCameras()) +
                             " cameras, more than the " + std::to_string(kMaxPrerenderBytes >> 20) +
                             " MiB limit");
    }
  }
  const double gain = config.gain_db < 0.0 ? 1.0 : std::pow(10.0, config.gain_db / 20.0);
  const bool rebuild = format != format_ || gain != gain_ || !renderer_;
  format_ = format;
  gain_ = gain;
  frame_rate_hz_ = rate;
  exposure_us_ = exposure;
  trigger_ = config.trigger;
  buffer_count_ = config.buffer_count;
  loop_.clear();  // The images depend on the format, gain, exposure and timing.
  if (rebuild) PLUMB_RETURN_IF_ERROR(MakeRenderer());
  return Status::Ok();
}

Status SyntheticFrameSource::Start() {
  if (!renderer_) PLUMB_RETURN_IF_ERROR(MakeRenderer());
  std::lock_guard<std::mutex> lock(mutex_);
  if (started_) return FailedPrecondition("synthetic camera '" + info_.id + "' already started");
  started_ = true;
  stats_ = CaptureStats();
  triggers_.clear();
  trigger_count_ = 0;
  triggers_served_ = 0;
  if (world_->realtime()) {
    // A free-running camera joins the shared clock: its next frame is the next one due.
    next_index_ =
        static_cast<uint64_t>(std::max(0.0, std::ceil(world_->SceneTimeNow() * frame_rate_hz_)));
  }
  return Status::Ok();
}

Status SyntheticFrameSource::Stop() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!started_) return Status::Ok();
  started_ = false;
  trigger_cv_.notify_all();
  return Status::Ok();
}

Status SyntheticFrameSource::SoftwareTrigger() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!started_) return FailedPrecondition("synthetic camera '" + info_.id + "' is not started");
  if (trigger_ != TriggerMode::kSoftware) {
    return FailedPrecondition("synthetic camera '" + info_.id +
                              "' is free running; configure trigger = software first");
  }
  int64_t nominal_ns;
  if (world_->realtime()) {
    nominal_ns = static_cast<int64_t>(std::llround(world_->SceneTimeNow() * 1e9));
  } else {
    nominal_ns = static_cast<int64_t>(std::llround(trigger_count_ * 1e9 / frame_rate_hz_));
  }
  ++trigger_count_;
  triggers_.push_back(nominal_ns);
  trigger_cv_.notify_all();
  return Status::Ok();
}

CaptureStats SyntheticFrameSource::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

bool SyntheticFrameSource::Timing(uint64_t index, int64_t nominal_ns, int64_t* capture_ns,
                                  int64_t* stamp_ns) const {
  const sim::SimCamera& c = camera();
  // One generator per (camera, frame): the same frame has the same fate whatever was asked before.
  std::mt19937_64 rng =
      sim::MakeRng(world_->room().scene.seed, sim::RandomStream::kTiming,
                   (static_cast<uint64_t>(camera_ + 1) << 40) ^
                       (index * 2 + (trigger_ == TriggerMode::kSoftware ? 1 : 0)));
  const double drop = sim::Uniform(rng, 0.0, 1.0);
  const double capture_jitter = sim::Gaussian(rng, c.capture_jitter_ns);
  const double stamp_jitter = sim::Gaussian(rng, c.timestamp_jitter_ns);
  *capture_ns = nominal_ns + c.time_offset_ns + std::llround(capture_jitter);
  *stamp_ns = world_->epoch_ns() + *capture_ns + c.timestamp_bias_ns + std::llround(stamp_jitter);
  return !(drop < c.drop_probability);
}

Frame SyntheticFrameSource::RenderFrame(uint64_t sequence, int64_t capture_ns, int64_t stamp_ns) {
  const double t = capture_ns * 1e-9;
  RenderedFrame r = renderer_->Render(*world_->scene().motion, t, exposure_us_, sequence);
  r.frame.sequence = sequence;
  r.frame.timestamp_ns = stamp_ns;
  r.frame.device_timestamp_ns = capture_ns;  // The camera's own clock: ns since its start.
  r.frame.camera_id = info_.id;
  last_truth_.sequence = sequence;
  last_truth_.capture_time_s = t;
  last_truth_.pose = r.pose;
  last_truth_.beads = std::move(r.beads);
  return std::move(r.frame);
}

Frame SyntheticFrameSource::LoopFrame(uint64_t sequence, int64_t capture_ns, int64_t stamp_ns) {
  const uint64_t loop = world_->prerender_frames();
  if (loop_.size() != loop) loop_.assign(loop, LoopImage());
  const uint64_t slot = sequence % loop;
  LoopImage& image = loop_[slot];
  if (!image.ready) {
    // The image frame `slot` would have, at that frame's own exposure time.
    int64_t slot_capture_ns = 0, slot_stamp_ns = 0;
    Timing(slot, static_cast<int64_t>(std::llround(slot * 1e9 / frame_rate_hz_)), &slot_capture_ns,
           &slot_stamp_ns);
    image.frame = RenderFrame(slot, slot_capture_ns, slot_stamp_ns);
    image.truth = last_truth_;
    image.ready = true;
  }
  Frame frame = image.frame;  // Shares the pixels (immutable) with the loop.
  frame.sequence = sequence;
  frame.timestamp_ns = stamp_ns;
  frame.device_timestamp_ns = capture_ns;
  last_truth_ = image.truth;
  last_truth_.sequence = sequence;
  return frame;
}

StatusOr<Frame> SyntheticFrameSource::NextFrame(std::chrono::milliseconds timeout) {
  const std::string who = "synthetic camera '" + info_.id + "'";
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  const uint64_t max_frames = world_->max_frames();
  while (true) {
    if (world_->Unplugged(info_.id)) {
      return Unavailable(who + " is unplugged (listed in " + world_->fault_file() + ")");
    }
    uint64_t index = 0;
    int64_t nominal_ns = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      if (!started_) return FailedPrecondition(who + " is not started");
      if (trigger_ == TriggerMode::kSoftware) {
        if (!trigger_cv_.wait_until(lock, deadline,
                                    [&] { return !triggers_.empty() || !started_; })) {
          ++stats_.timeouts;
          return DeadlineExceeded(who + ": no software trigger within " +
                                  std::to_string(timeout.count()) + " ms");
        }
        if (!started_) return FailedPrecondition(who + " was stopped");
        nominal_ns = triggers_.front();
        triggers_.pop_front();
        index = triggers_served_++;
      } else {
        index = next_index_;
        nominal_ns = static_cast<int64_t>(std::llround(index * 1e9 / frame_rate_hz_));
      }
    }
    if (max_frames > 0 && index >= max_frames) {
      return OutOfRange(who + ": end of the synthetic recording (" + std::to_string(max_frames) +
                        " frames)");
    }
    int64_t capture_ns = 0, stamp_ns = 0;
    const bool delivered = Timing(index, nominal_ns, &capture_ns, &stamp_ns);
    if (world_->realtime() && trigger_ == TriggerMode::kFreeRun) {
      const double period_ns = 1e9 / frame_rate_hz_;
      // The frame is read out when its exposure ends.
      const int64_t ready_wall =
          world_->epoch_ns() + capture_ns + static_cast<int64_t>(exposure_us_ * 500.0);
      const int64_t now = WallNowNs();
      const double late = static_cast<double>(now - ready_wall);
      if (late > buffer_count_ * period_ns) {
        // The consumer fell behind: only the newest buffer_count frames are still queued.
        const uint64_t newest = static_cast<uint64_t>((now - world_->epoch_ns()) / period_ns);
        const uint64_t resume =
            newest + 1 > static_cast<uint64_t>(buffer_count_) ? newest + 1 - buffer_count_ : 0;
        if (resume > index) {
          std::lock_guard<std::mutex> lock(mutex_);
          stats_.frames_dropped += resume - index;
          next_index_ = resume;
          continue;
        }
      }
      if (ready_wall > now) {
        const auto wait = std::chrono::nanoseconds(ready_wall - now);
        if (std::chrono::steady_clock::now() + wait > deadline) {
          std::this_thread::sleep_until(deadline);
          std::lock_guard<std::mutex> lock(mutex_);
          ++stats_.timeouts;
          return DeadlineExceeded(who + ": no frame within " + std::to_string(timeout.count()) +
                                  " ms");
        }
        std::this_thread::sleep_for(wait);
      }
    }
    if (trigger_ == TriggerMode::kFreeRun) {
      std::lock_guard<std::mutex> lock(mutex_);
      next_index_ = index + 1;
    }
    if (!delivered) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.frames_dropped;  // Lost: a gap in the sequence numbers; wait for the next one.
      continue;
    }
    const Eigen::Quaterniond bump = world_->Bump(info_.id);
    if (bump.coeffs() != bump_.coeffs()) {
      // Turned (or turned back) by the fault file: rendered from the new pose from now on.
      bump_ = bump;
      loop_.clear();
      PLUMB_RETURN_IF_ERROR(MakeRenderer());
    }
    Frame frame = world_->prerender_frames() > 0 ? LoopFrame(index, capture_ns, stamp_ns)
                                                 : RenderFrame(index, capture_ns, stamp_ns);
    frame.sequence += world_->clocks()[camera_].counter_start;  // The camera's own counter.
    last_truth_.sequence = frame.sequence;
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.frames_delivered;
    stats_.last_sequence = frame.sequence;
    stats_.last_timestamp_ns = frame.timestamp_ns;
    return frame;
  }
}

// ---------------------------------------------------------------------------------------------
// SyntheticBackend

namespace {

// The backend-wide options (plumbd.yaml `backends.synthetic`).
struct SyntheticOptions {
  std::string room = "default";
  std::optional<uint64_t> seed;
  bool realtime = false;
  uint64_t frames = 0;
  std::optional<PixelFormat> pixel_format;
  uint64_t prerender_frames = 0;
  std::string fault_file;
};

const io::OptionTable<SyntheticOptions>& SyntheticOptionTable() {
  using O = SyntheticOptions;
  static const auto* table =
      &(*new io::OptionTable<O>("synthetic backend option"))
           .Text("room", &O::room, "the embedded room (default) or the path of a room YAML")
           .Int("seed", &O::seed, io::IntRange::AtLeast(0),
                "replaces the room's seeds (scene, render; observations + 1000)")
           .Bool("realtime", &O::realtime, "pace frames at the cameras' frame rate")
           .Int("frames", &O::frames, io::IntRange::AtLeast(0), "frames per camera (0 = endless)")
           .Parsed("pixel_format", &O::pixel_format, &ParsePixelFormat, &PixelFormatName,
                   "the frames' pixel format (default: the room's)")
           .Int("prerender_frames", &O::prerender_frames, io::IntRange::AtLeast(0),
                "render this many frames at start and loop over them (0 = render each)")
           .Text("fault_file", &O::fault_file,
                 "a file listing the ids of the cameras unplugged now (tests)");
  return *table;
}

}  // namespace

Status SyntheticBackend::Initialize(const std::map<std::string, std::string>& options) {
  SyntheticOptions o;
  PLUMB_RETURN_IF_ERROR(SyntheticOptionTable().ReadMap(options, "synthetic backend", &o));
  const std::string& room_path = o.room;
  const std::optional<uint64_t>& seed = o.seed;
  const bool realtime = o.realtime;
  const uint64_t max_frames = o.frames;
  const std::optional<PixelFormat>& format = o.pixel_format;
  const uint64_t prerender_frames = o.prerender_frames;
  PLUMB_ASSIGN_OR_RETURN(SyntheticRoom room, LoadRoom(room_path));
  if (seed) {
    room.scene.seed = *seed;
    room.render.seed = *seed;
    room.observations.seed = *seed + 1000;
  }
  PLUMB_ASSIGN_OR_RETURN(world_, SyntheticWorld::Create(std::move(room), realtime, max_frames,
                                                        format, prerender_frames));
  world_->SetFaultFile(o.fault_file);
  PLUMB_LOG(kInfo, kLogCategory) << "room " << world_->room().source << ": "
                                 << world_->scene().NumCameras() << " cameras, "
                                 << (realtime ? "realtime" : "simulated clock")
                                 << (prerender_frames > 0
                                         ? ", images loop over " +
                                               std::to_string(prerender_frames) + " frames"
                                         : std::string());
  return Status::Ok();
}

Status SyntheticBackend::EnsureInitialized() {
  if (world_) return Status::Ok();
  return Initialize({});
}

StatusOr<std::vector<DeviceInfo>> SyntheticBackend::Enumerate() {
  PLUMB_RETURN_IF_ERROR(EnsureInitialized());
  std::vector<DeviceInfo> devices;
  for (int c = 0; c < world_->scene().NumCameras(); ++c) {
    const sim::SimCamera& cam = world_->scene().cameras[c];
    DeviceInfo d;
    d.backend = "synthetic";
    d.id = cam.info.id;
    d.model = "plumb synthetic camera " + std::to_string(cam.info.width) + "x" +
              std::to_string(cam.info.height);
    d.serial = "SIM-" + std::to_string(world_->room().scene.seed) + "-" + std::to_string(c);
    d.address = world_->room().source + "#" + std::to_string(c);
    devices.push_back(d);
  }
  return devices;
}

StatusOr<std::unique_ptr<FrameSource>> SyntheticBackend::Open(const std::string& device_id) {
  PLUMB_RETURN_IF_ERROR(EnsureInitialized());
  int camera = -1;
  const std::vector<sim::SimCamera>& cameras = world_->scene().cameras;
  for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
    if (cameras[c].info.id == device_id) camera = c;
  }
  if (camera < 0) {
    std::string ids;
    for (const sim::SimCamera& c : cameras) ids += (ids.empty() ? "" : ", ") + c.info.id;
    return NotFound("synthetic backend: no camera '" + device_id + "' in room " +
                    world_->room().source + " (cameras: " + ids + ")");
  }
  if (world_->Unplugged(device_id)) {
    return Unavailable("synthetic camera '" + device_id + "' is unplugged (listed in " +
                       world_->fault_file() + ")");
  }
  if (!world_->Claim(camera)) {
    return FailedPrecondition("synthetic camera '" + device_id + "' is already open");
  }
  auto source = std::make_unique<SyntheticFrameSource>(world_, camera);
  return std::unique_ptr<FrameSource>(std::move(source));
}

}  // namespace plumb::synthetic

PLUMB_REGISTER_BACKEND(synthetic, synthetic::SyntheticBackend)
