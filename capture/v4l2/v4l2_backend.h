// SPDX-License-Identifier: Apache-2.0
// The V4L2 backend: UVC webcams and other Video4Linux2 capture devices, streaming with mmap
// buffers (REQBUFS, QUERYBUF, QBUF/DQBUF, STREAMON/OFF, poll).
//
// Device ids: a node path ("/dev/video0"), its number ("0"), or the card name / bus info that
// Enumerate() lists.
//
// Formats: MONO8 (GREY), MONO16 (Y16), YUYV, RGB8 (RGB3), BGR8 (BGR3), BAYER_RGGB8 (RGGB), taken
// natively when the device offers them; otherwise MONO8 is extracted from YUYV, and MJPEG is
// decoded (OpenCV) into MONO8, BGR8 or RGB8. The default is the first of GREY, YUYV, MJPEG (as
// BGR8), RGB3, BGR3 the device offers. A size the device does not offer is an error (not
// silently rounded), as is a frame rate it cannot run at (S_PARM reads back another interval).
//
// Timestamps: the time of a frame is its mid-exposure. V4L2 stamps buffers with CLOCK_MONOTONIC
// (V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) at the start of the exposure (V4L2_BUF_FLAG_TSTAMP_SRC_SOE)
// or at the end of the frame (TSTAMP_SRC_EOF, also what drivers without the flag mean); half the
// exposure time (V4L2_CID_EXPOSURE_ABSOLUTE, 100 us units, read at Start(); under auto exposure
// the value of that moment) is added or taken off. Without the exposure control the stamp is
// kept as it is (a constant error per camera, which a calibration's clock offset absorbs).
// Frame::device_timestamp_ns is that mid-exposure time on the monotonic clock and
// Frame::timestamp_ns maps it to CLOCK_REALTIME with the offset read at dequeue time. Buffers
// without a monotonic stamp get the host realtime of the dequeue.
//
// Drops: gaps in the buffer sequence numbers (the driver had no free buffer, or lost the frame);
// buffers flagged V4L2_BUF_FLAG_ERROR or holding fewer bytes than the format needs are counted
// incomplete. A device that is unplugged (ENODEV) makes NextFrame() return kUnavailable.
//
// StreamConfig::options keys: copy=0|1 (default 0: a native-format frame holds its driver buffer
// until its last copy is gone; 1: frames are copied and buffers requeued at once);
// shutter=global|rolling (V4L2 does not tell: DeviceInfo::shutter is rolling unless set).
// Exposure is set in microseconds (V4L2_CID_EXPOSURE_ABSOLUTE, 100 us units, auto exposure off);
// gain_db is written to V4L2_CID_GAIN in the device's units. V4L2 has no trigger control: only
// TriggerMode::kFreeRun is accepted.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.h"
#include "capture/v4l2/v4l2_io.h"

namespace plumb {

class V4l2Backend : public Backend {
 public:
  // The system's devices (libv4l2).
  V4l2Backend();
  // Another implementation of the system calls (a fake device in tests).
  explicit V4l2Backend(std::shared_ptr<V4l2Io> io);

  std::string name() const override { return "v4l2"; }
  // Options: libv4l=0|1 (default 1) chooses libv4l2 or the raw system calls; only before use.
  Status Initialize(const std::map<std::string, std::string>& options) override;
  StatusOr<std::vector<DeviceInfo>> Enumerate() override;
  StatusOr<std::unique_ptr<FrameSource>> Open(const std::string& device_id) override;

 private:
  std::shared_ptr<V4l2Io> io_;
  bool system_io_;
};

}  // namespace plumb
