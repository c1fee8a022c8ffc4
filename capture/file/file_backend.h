// SPDX-License-Identifier: Apache-2.0
// The file backend: replays recordings as cameras. A camera is either a folder of images (one
// frame per file, in natural file-name order: frame2.png before frame10.png) or a video file read
// with OpenCV's VideoCapture. This is how users calibrate from recordings (`plumb track`).
//
// Device ids: the path, or "NAME=PATH" to give the camera the id NAME (what frames carry).
//
// Timestamps, in order of precedence:
//   1. a sidecar CSV (format and rules: capture/file/recording_io.h): option timestamps=PATH,
//      else <folder>/timestamps.csv for a folder, <video>.csv or <video-without-extension>.csv
//      for a video. Its `frame` column is the camera's own counter (gaps count as dropped
//      frames); rows with a `file` column name the image they are for (and only those images
//      are replayed, in the rows' order), otherwise rows follow the file order one to one.
//   2. the frame rate: StreamConfig::frame_rate_hz, option fps=HZ, or the video's own rate;
//      frame k is at start_ns + k / rate (option start_ns, default 0).
//   3. option untimed=1 (offline tracking, `plumb track`): frames without either carry no time
//      (timestamp_ns -1) and their index as sequence. Without it, Configure() fails.
// Other options: pace=0|1 (default 0: frames come as fast as they are taken; 1: at the pace of
// their timestamps), loop=0|1 (start again at the end; sequence numbers go on).
// Formats: images come as they are stored (8-bit grey MONO8, 16-bit grey or colour MONO16, colour
// BGR8; alpha dropped: ImageToFrame() of recording_io.h); StreamConfig::pixel_format converts to
// MONO8, BGR8, RGB8 or MONO16 (from 16-bit images). A width/height that differs from the
// recording is an error (no scaling), and so is a frame whose size differs from the first's.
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
