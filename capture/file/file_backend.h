// SPDX-License-Identifier: Apache-2.0
// The file backend: replays recordings as cameras. A camera is either a folder of images (one
// frame per file, in natural file-name order: frame2.png before frame10.png) or a video file read
// with OpenCV's VideoCapture. This is how users calibrate from recordings (`plumb track`).
//
// Device ids: the path, or "NAME=PATH" to give the camera the id NAME (what frames carry).
//
// Timestamps, in order of precedence:
//   1. a sidecar CSV: option timestamps=PATH, else <folder>/timestamps.csv for a folder,
//      <video>.csv or <video-without-extension>.csv for a video. Header row with `timestamp_ns`
//      (or `time_ns`), optionally `frame` (the camera's frame counter: gaps count as dropped
//      frames) and, for folders, `file` (the image the row is for; otherwise rows follow the
//      file order). '#' starts a comment line. Errors name the file and line.
//   2. the frame rate: StreamConfig::frame_rate_hz, option fps=HZ, or the video's own rate;
//      frame k is at start_ns + k / rate (option start_ns, default 0).
// Other options: pace=0|1 (default 0: frames come as fast as they are taken; 1: at the pace of
// their timestamps), loop=0|1 (start again at the end; sequence numbers go on).
// Formats: images come as they are stored (8-bit grey MONO8, 16-bit grey MONO16, colour BGR8);
// StreamConfig::pixel_format converts to MONO8, BGR8, RGB8 or MONO16 (from 16-bit grey). A
// width/height that differs from the recording is an error (no scaling).
// Trigger: kSoftware delivers one frame per SoftwareTrigger() (lock-step replay of many cameras).
// The end of the recording is NextFrame() returning kOutOfRange.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.h"

namespace plumb {

class FileBackend : public Backend {
 public:
  std::string name() const override { return "file"; }
  // Options: root=DIR, the folder Enumerate() lists (its image folders and video files).
  Status Initialize(const std::map<std::string, std::string>& options) override;
  StatusOr<std::vector<DeviceInfo>> Enumerate() override;
  StatusOr<std::unique_ptr<FrameSource>> Open(const std::string& device_id) override;

 private:
  std::string root_;
};

// The image files of a folder in natural order (io::NaturalLess of solver/io/text_file.h).
StatusOr<std::vector<std::string>> ListImageFiles(const std::string& folder);

}  // namespace plumb
