// SPDX-License-Identifier: Apache-2.0
// The libcamera backend: cameras of the libcamera stack (Raspberry Pi, MIPI sensors on SoCs, UVC
// through its pipeline), as libcamera 0.0.3 exposes them: CameraManager enumeration, one stream
// of a chosen role, buffers from FrameBufferAllocator, one Request per buffer, requeued as frames
// are released.
//
// Device ids: the libcamera camera id (what Enumerate() lists), its index ("0"), or its model.
//
// Formats: MONO8 (R8), YUYV, RGB8 (libcamera BGR888, bytes R G B), BGR8 (RGB888, bytes B G R),
// BAYER_RGGB8 (SRGGB8) natively; MONO8 from YUYV (luma) and MJPEG decoded when that is what the
// camera offers. validate() adjusting the format or the size is an error naming the camera.
//
// Rate, exposure, gain: controls::FrameDurationLimits {1/rate, 1/rate}, ExposureTime (us, with
// AeEnable off), AnalogueGain (linear, from StreamConfig::gain_db), checked against the camera's
// ControlInfoMap, sent with start() and every request.
//
// Timestamps: the time of a frame is its mid-exposure (of the first row, for a rolling shutter):
// controls::SensorTimestamp (start of exposure of the first line) plus half the metadata's
// controls::ExposureTime, in Frame::device_timestamp_ns, mapped to CLOCK_REALTIME; libcamera's
// pipeline handlers stamp with CLOCK_MONOTONIC (the V4L2 buffer clock), option
// sensor_clock=boottime for CLOCK_BOOTTIME. Without SensorTimestamp the buffer's completion stamp
// (FrameMetadata::timestamp) is kept as it is.
// Drops are sequence gaps; FrameError buffers and short buffers are counted incomplete; a
// disconnected camera makes NextFrame() return kUnavailable.
//
// StreamConfig::options: role=video|viewfinder|still|raw (default video), copy=0|1,
// sensor_clock=monotonic|boottime, shutter=global|rolling (libcamera does not tell:
// DeviceInfo::shutter is rolling unless set).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.h"
#include "capture/libcamera/libcamera_seam.h"

namespace plumb {

class LibcameraBackend : public Backend {
 public:
  LibcameraBackend();  // The process's real CameraManager.
  explicit LibcameraBackend(std::shared_ptr<LcManager> manager);

  std::string name() const override { return "libcamera"; }
  StatusOr<std::vector<DeviceInfo>> Enumerate() override;
  StatusOr<std::unique_ptr<FrameSource>> Open(const std::string& device_id) override;

 private:
  Status StartManager();
  std::shared_ptr<LcManager> manager_;
};

}  // namespace plumb
