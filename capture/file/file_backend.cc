// SPDX-License-Identifier: Apache-2.0
// The file backend: image folders and videos, sidecar timestamps, format conversion, pacing.
#include "capture/file/file_backend.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <thread>
#include <utility>

#include "capture/file/recording_io.h"
#include "solver/io/text_file.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;

bool IsImageFile(const fs::path& p) {
  constexpr const char* kExtensions[] = {".png",  ".jpg", ".jpeg", ".bmp", ".tif",
                                         ".tiff", ".pgm", ".ppm",  ".pnm", ".webp"};
  const std::string ext = io::AsciiLower(p.extension().string());
  for (const char* e : kExtensions) {
    if (ext == e) {
      return true;
    }
  }
  return false;
}

bool IsVideoFile(const fs::path& p) {
  constexpr const char* kExtensions[] = {".avi", ".mp4", ".mkv", ".mov", ".webm", ".m4v", ".mjpeg"};
  const std::string ext = io::AsciiLower(p.extension().string());
  for (const char* e : kExtensions) {
    if (ext == e) {
      return true;
    }
  }
  return false;
}

// The sidecar of a recording when the options name none: <folder>/timestamps.csv, or
// <video>.csv or <video-without-extension>.csv; "" when there is none.
std::string FindSidecar(const std::string& path, bool is_video) {
  std::vector<fs::path> candidates;
  if (is_video) {
    candidates = {fs::path(path + ".csv"), fs::path(path).replace_extension(".csv")};
  } else {
    candidates = {fs::path(path) / "timestamps.csv"};
  }
  for (const fs::path& p : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) {
      return p.string();
    }
  }
  return "";
}

// The images of a folder in the order of the sidecar's rows: the images the rows name (a row
// naming an image that is not in the folder is an error), or all of them, one row each.
StatusOr<std::vector<std::string>> FilesInRowOrder(const std::vector<TimestampRow>& rows,
                                                   const std::vector<std::string>& files,
                                                   const std::string& csv,
                                                   const std::string& folder) {
  if (rows.front().file.empty()) {
    if (rows.size() != files.size()) {
      return InvalidArgument(csv + " has " + std::to_string(rows.size()) + " rows for " +
                             std::to_string(files.size()) + " images in " + folder);
    }
    return files;
  }
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < files.size(); ++i) {
    index[fs::path(files[i]).filename().string()] = i;
  }
  std::vector<std::string> ordered;
  for (const TimestampRow& row : rows) {
    auto it = index.find(fs::path(row.file).filename().string());
    if (it == index.end()) {
      std::string message = csv;
      message.append(" names ").append(row.file).append(", which is not in ").append(folder);
      return NotFound(message);
    }
    ordered.push_back(files[it->second]);
  }
  return ordered;
}

class FileSource : public FrameSource {
 public:
  FileSource(DeviceInfo info, std::string path, bool is_video, std::vector<std::string> files)
      : info_(std::move(info)),
        path_(std::move(path)),
        is_video_(is_video),
        listed_files_(files),
        files_(std::move(files)) {}

  const DeviceInfo& info() const override { return info_; }

  Status Configure(const StreamConfig& config) override {
    if (running_) {
      return FailedPrecondition(Name() + ": Configure() while replaying; Stop() first");
    }
    Options o;
    for (const auto& option : config.options) {
      // Named references, not a structured binding: C++17 lambdas cannot capture those (clang).
      const std::string& key = option.first;
      const std::string& value = option.second;
      auto flag = [&](bool* out) -> Status {
        if (value != "0" && value != "1") {
          return InvalidArgument(Name() + ": file option " + key + "=" + value + " must be 0 or 1");
        }
        *out = value == "1";
        return Status::Ok();
      };
      if (key == "timestamps") {
        o.timestamps = value;
      } else if (key == "fps") {
        if (!io::ParseDouble(value, &o.fps) || !(o.fps > 0)) {
          return InvalidArgument(Name() + ": file option fps=" + value + " is not a positive rate");
        }
      } else if (key == "start_ns") {
        if (!io::ParseInt64(value, &o.start_ns)) {
          return InvalidArgument(Name() + ": file option start_ns=" + value + " is not an integer");
        }
      } else if (key == "pace") {
        PLUMB_RETURN_IF_ERROR(flag(&o.pace));
      } else if (key == "loop") {
        PLUMB_RETURN_IF_ERROR(flag(&o.loop));
      } else if (key == "untimed") {
        PLUMB_RETURN_IF_ERROR(flag(&o.untimed));
      } else {
        return InvalidArgument(Name() + ": unknown file option '" + key +
                               "' (known: timestamps, fps, start_ns, pace, loop, untimed)");
      }
    }
    if (config.frame_rate_hz > 0) {
      o.fps = config.frame_rate_hz;
    }
    if (config.trigger == TriggerMode::kHardware) {
      return Unimplemented(Name() + ": a recording has no hardware trigger");
    }
    if (!config.pixel_format.empty()) {
      PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(PixelFormat f, ParsePixelFormat(config.pixel_format),
                                          Name());
      if (f != PixelFormat::kMono8 && f != PixelFormat::kBgr8 && f != PixelFormat::kRgb8 &&
          f != PixelFormat::kMono16) {
        return InvalidArgument(Name() +
                               ": a recording can be delivered as MONO8, MONO16, BGR8 or "
                               "RGB8, not " +
                               config.pixel_format);
      }
      o.format = f;
      o.has_format = true;
    }
    // The sidecar: explicit, else next to the recording.
    const std::string csv = o.timestamps.empty() ? FindSidecar(path_, is_video_) : o.timestamps;
    std::vector<TimestampRow> stamps;
    if (!csv.empty()) {
      PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(stamps, ReadTimestampsCsv(csv), Name());
    }
    // Open the video now, to know its rate and size and to fail early on a bad file.
    std::unique_ptr<cv::VideoCapture> video;
    int frame_count = static_cast<int>(listed_files_.size());
    if (is_video_) {
      video = std::make_unique<cv::VideoCapture>(path_);
      if (!video->isOpened()) {
        return InvalidArgument(Name() + ": OpenCV cannot read the video " + path_);
      }
      if (o.fps <= 0 && stamps.empty()) {
        o.fps = video->get(cv::CAP_PROP_FPS);
      }
      frame_count = static_cast<int>(video->get(cv::CAP_PROP_FRAME_COUNT));
    }
    if (stamps.empty() && !(o.fps > 0) && !o.untimed) {
      return InvalidArgument(Name() + ": no timestamps: give a sidecar CSV (" +
                             (is_video_ ? path_ + ".csv" : path_ + "/timestamps.csv") +
                             "), option fps= or StreamConfig::frame_rate_hz");
    }
    std::vector<std::string> files = listed_files_;
    if (!stamps.empty() && !is_video_) {
      PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(files, FilesInRowOrder(stamps, files, csv, path_),
                                          Name());
    }
    if (!stamps.empty() && is_video_ && frame_count > 0 &&
        static_cast<int>(stamps.size()) < frame_count) {
      return InvalidArgument(Name() + ": " + csv + " has " + std::to_string(stamps.size()) +
                             " rows for " + std::to_string(frame_count) + " video frames");
    }
    files_ = std::move(files);
    options_ = o;
    stamps_ = std::move(stamps);
    video_ = std::move(video);
    config_ = config;
    configured_ = true;
    return Status::Ok();
  }

  Status Start() override {
    if (running_) {
      return FailedPrecondition(Name() + " is already replaying");
    }
    if (!configured_) {
      PLUMB_RETURN_IF_ERROR(Configure(config_));
    }
    if (is_video_ && (video_ == nullptr || !video_->set(cv::CAP_PROP_POS_FRAMES, 0))) {
      video_ = std::make_unique<cv::VideoCapture>(path_);
      if (!video_->isOpened()) {
        return InvalidArgument(Name() + ": cannot reopen " + path_);
      }
    }
    next_ = 0;
    loops_ = 0;
    width_ = height_ = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stats_ = CaptureStats();
      triggers_ = 0;
    }
    wall_start_ = std::chrono::steady_clock::now();
    running_ = true;
    return Status::Ok();
  }

  StatusOr<Frame> NextFrame(std::chrono::milliseconds timeout) override {
    if (!running_) {
      return FailedPrecondition(Name() + ": NextFrame() before Start()");
    }
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    if (config_.trigger == TriggerMode::kSoftware) {
      std::unique_lock<std::mutex> lock(mutex_);
      if (!cv_.wait_until(lock, deadline, [this] { return triggers_ > 0 || !running_; })) {
        ++stats_.timeouts;
        return DeadlineExceeded(Name() + ": no trigger within " + std::to_string(timeout.count()) +
                                " ms");
      }
      --triggers_;
    }
    const size_t count = is_video_ ? SIZE_MAX : files_.size();
    if (next_ >= count || (is_video_ && video_done_)) {
      if (!options_.loop || delivered_in_loop_ == 0) {
        return EndOfRecording();
      }
      PLUMB_RETURN_IF_ERROR(Rewind());
    }
    const size_t k = next_;
    if (!stamps_.empty() && k >= stamps_.size()) {
      return EndOfRecording();
    }
    const auto [t, sequence] = TimeOf(k);
    // Read it.
    const std::optional<PixelFormat> format =
        options_.has_format ? std::optional<PixelFormat>(options_.format) : std::nullopt;
    cv::Mat image;
    if (is_video_ && (!video_->read(image) || image.empty())) {
      video_done_ = true;
      loop_length_ = next_;
      if (config_.trigger == TriggerMode::kSoftware) {
        std::lock_guard<std::mutex> lock(mutex_);
        ++triggers_;  // The trigger was for a frame that does not exist: keep it.
      }
      return NextFrame(std::chrono::duration_cast<std::chrono::milliseconds>(std::max(
          deadline - std::chrono::steady_clock::now(), std::chrono::steady_clock::duration(0))));
    }
    const std::string what = is_video_ ? path_ + " frame " + std::to_string(k) : files_[k];
    StatusOr<Frame> frame =
        is_video_ ? ImageToFrame(image, format, what) : ReadImageFrame(files_[k], format);
    ++next_;
    Pace(t);
    if (!frame.ok()) {
      CountIncomplete();
      return frame.status().WithContext(Name());
    }
    PLUMB_RETURN_IF_ERROR(CheckSize(*frame, what));
    frame->camera_id = info_.id;
    frame->sequence = sequence;
    frame->timestamp_ns = t;
    ++delivered_in_loop_;
    std::lock_guard<std::mutex> lock(mutex_);
    if (stats_.frames_delivered > 0 && sequence > stats_.last_sequence + 1) {
      stats_.frames_dropped += sequence - stats_.last_sequence - 1;
    }
    ++stats_.frames_delivered;
    stats_.last_sequence = sequence;
    stats_.last_timestamp_ns = t;
    return frame;
  }

  Status Stop() override {
    running_ = false;
    std::lock_guard<std::mutex> lock(mutex_);
    cv_.notify_all();
    return Status::Ok();
  }

  bool SupportsSoftwareTrigger() const override { return true; }
  Status SoftwareTrigger() override {
    if (config_.trigger != TriggerMode::kSoftware) {
      return FailedPrecondition(Name() + " is not configured for software trigger");
    }
    std::lock_guard<std::mutex> lock(mutex_);
    ++triggers_;
    cv_.notify_all();
    return Status::Ok();
  }

  CaptureStats stats() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }

 private:
  struct Options {
    std::string timestamps;
    double fps = 0;
    int64_t start_ns = 0;
    bool pace = false;
    bool loop = false;
    bool untimed = false;
    bool has_format = false;
    PixelFormat format = PixelFormat::kMono8;
  };

  std::string Name() const { return "camera '" + info_.id + "'"; }

  Status EndOfRecording() {
    return OutOfRange(Name() + ": end of the recording " + path_ + " after " +
                      std::to_string(stats().frames_delivered) + " frames");
  }

  Status Rewind() {
    if (loop_length_ == 0) {
      loop_length_ = next_;
    }
    if (!stamps_.empty()) {
      const int64_t span = stamps_.back().timestamp_ns - stamps_.front().timestamp_ns;
      const int64_t step = stamps_.size() > 1 ? span / static_cast<int64_t>(stamps_.size() - 1) : 0;
      loop_duration_ns_ = span + step;
    }
    ++loops_;
    next_ = 0;
    delivered_in_loop_ = 0;
    video_done_ = false;
    if (is_video_) {
      video_ = std::make_unique<cv::VideoCapture>(path_);
      if (!video_->isOpened()) {
        return Unavailable(Name() + ": cannot reopen " + path_);
      }
    }
    return Status::Ok();
  }

  void CountIncomplete() {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.frames_incomplete;
  }

  // The timestamp (-1 when the recording has none) and sequence number of frame k of this loop.
  std::pair<int64_t, uint64_t> TimeOf(size_t k) const {
    const uint64_t loop_offset = static_cast<uint64_t>(loops_) * loop_length_;
    if (!stamps_.empty()) {
      const uint64_t counter = stamps_[k].frame >= 0 ? static_cast<uint64_t>(stamps_[k].frame) : k;
      return {stamps_[k].timestamp_ns + static_cast<int64_t>(loops_) * loop_duration_ns_,
              counter + loop_offset};
    }
    if (!(options_.fps > 0)) {
      return {-1, k + loop_offset};  // untimed=1.
    }
    const int64_t period = static_cast<int64_t>(std::llround(1e9 / options_.fps));
    return {options_.start_ns + static_cast<int64_t>(k + loop_offset) * period, k + loop_offset};
  }

  // pace=1: waits until the frame at `t` is due.
  void Pace(int64_t t) {
    if (!options_.pace || t < 0) {
      return;
    }
    if (!pace_started_) {
      pace_t0_ = t;
      pace_started_ = true;
    }
    std::this_thread::sleep_until(wall_start_ + std::chrono::nanoseconds(t - pace_t0_));
  }

  // The first frame fixes the recording's size (which must be the requested one); every later
  // frame must have it.
  Status CheckSize(const Frame& frame, const std::string& what) {
    const int w = frame.image.width;
    const int h = frame.image.height;
    if (width_ == 0) {
      width_ = w;
      height_ = h;
      if ((config_.width > 0 && config_.width != w) ||
          (config_.height > 0 && config_.height != h)) {
        CountIncomplete();
        return InvalidArgument(Name() + ": the recording is " + std::to_string(w) + "x" +
                               std::to_string(h) + ", not the requested " +
                               std::to_string(config_.width) + "x" +
                               std::to_string(config_.height));
      }
    } else if (w != width_ || h != height_) {
      CountIncomplete();
      return InvalidArgument(Name() + ": " + what + " is " + std::to_string(w) + "x" +
                             std::to_string(h) + ", the recording so far " +
                             std::to_string(width_) + "x" + std::to_string(height_));
    }
    return Status::Ok();
  }

  DeviceInfo info_;
  std::string path_;
  bool is_video_;
  std::vector<std::string> listed_files_;  // The folder's images in natural order.
  std::vector<std::string> files_;         // The images replayed, in the sidecar's order.
  StreamConfig config_;
  bool configured_ = false;
  Options options_;
  std::vector<TimestampRow> stamps_;
  std::unique_ptr<cv::VideoCapture> video_;
  bool video_done_ = false;
  size_t next_ = 0;
  int loops_ = 0;
  uint64_t loop_length_ = 0;
  int64_t loop_duration_ns_ = 0;
  uint64_t delivered_in_loop_ = 0;
  int width_ = 0;
  int height_ = 0;
  std::chrono::steady_clock::time_point wall_start_;
  bool pace_started_ = false;
  int64_t pace_t0_ = 0;
  std::atomic<bool> running_{false};
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  int triggers_ = 0;
  CaptureStats stats_;
};

}  // namespace

StatusOr<std::vector<std::string>> ListImageFiles(const std::string& folder) {
  std::error_code ec;
  std::vector<std::string> files;
  for (const fs::directory_entry& e : fs::directory_iterator(folder, ec)) {
    if (e.is_regular_file(ec) && IsImageFile(e.path())) {
      files.push_back(e.path().string());
    }
  }
  if (ec) {
    return NotFound("cannot list the folder " + folder + ": " + ec.message());
  }
  std::sort(files.begin(), files.end(), [](const std::string& x, const std::string& y) {
    return io::NaturalLess(fs::path(x).filename().string(), fs::path(y).filename().string());
  });
  return files;
}

Status FileBackend::Initialize(const std::map<std::string, std::string>& options) {
  for (const auto& [key, value] : options) {
    if (key != "root") {
      return InvalidArgument("unknown file backend option '" + key + "' (known: root)");
    }
    root_ = value;
  }
  return Status::Ok();
}

StatusOr<std::vector<DeviceInfo>> FileBackend::Enumerate() {
  std::vector<DeviceInfo> devices;
  if (root_.empty()) {
    return devices;
  }
  std::error_code ec;
  std::vector<fs::path> entries;
  for (const fs::directory_entry& e : fs::directory_iterator(root_, ec)) {
    entries.push_back(e.path());
  }
  if (ec) {
    return NotFound("file backend root " + root_ + ": " + ec.message());
  }
  std::sort(entries.begin(), entries.end(), [](const fs::path& a, const fs::path& b) {
    return io::NaturalLess(a.filename().string(), b.filename().string());
  });
  for (const fs::path& p : entries) {
    DeviceInfo d;
    d.backend = "file";
    d.id = p.string();
    if (fs::is_directory(p, ec)) {
      StatusOr<std::vector<std::string>> files = ListImageFiles(p.string());
      if (!files.ok() || files->empty()) {
        continue;
      }
      d.model = "image sequence (" + std::to_string(files->size()) + " frames)";
    } else if (IsVideoFile(p)) {
      d.model = "video";
    } else {
      continue;
    }
    d.serial = p.filename().string();
    devices.push_back(std::move(d));
  }
  return devices;
}

StatusOr<std::unique_ptr<FrameSource>> FileBackend::Open(const std::string& device_id) {
  std::string name = device_id;
  std::string path = device_id;
  const size_t eq = device_id.find('=');
  if (eq != std::string::npos && eq > 0 && device_id.find('/') > eq) {
    name = device_id.substr(0, eq);
    path = device_id.substr(eq + 1);
  }
  if (path.empty()) {
    return InvalidArgument("file: empty recording path for camera '" + name + "'");
  }
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    return NotFound("camera '" + name + "': the recording " + path + " does not exist");
  }
  DeviceInfo info;
  info.backend = "file";
  info.id = name;
  info.address = path;
  info.serial = fs::path(path).filename().string();
  if (fs::is_directory(path, ec)) {
    PLUMB_ASSIGN_OR_RETURN(std::vector<std::string> files, ListImageFiles(path));
    if (files.empty()) {
      return NotFound("camera '" + name + "': no image files in " + path +
                      " (no PNG, JPEG, BMP, TIFF, PNM or WebP file)");
    }
    info.model = "image sequence (" + std::to_string(files.size()) + " frames)";
    return std::unique_ptr<FrameSource>(new FileSource(info, path, false, std::move(files)));
  }
  info.model = "video";
  return std::unique_ptr<FrameSource>(new FileSource(info, path, true, {}));
}

}  // namespace plumb

PLUMB_REGISTER_BACKEND(file, FileBackend)
