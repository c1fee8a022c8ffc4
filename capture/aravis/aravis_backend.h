// SPDX-License-Identifier: Apache-2.0
// The Aravis backend: GigE Vision and USB3 Vision cameras through libaravis 0.8.
//
// Device ids: Open() takes the Aravis device id ("Vendor-Model-Serial" or "Vendor-Serial", what
// Enumerate() lists), the serial number, the IP address (also of a camera that broadcast discovery
// does not reach), or the MAC / USB physical id.
//
// Timestamps: Frame::device_timestamp_ns is the camera's clock (GevTimestamp, converted to ns by
// Aravis from the tick frequency). Frame::timestamp_ns is host CLOCK_REALTIME: by default the
// device clock mapped onto the host clock by the lower envelope of the arrival times
// (DeviceClockMapper), so it carries the camera's own exposure timing, not the network jitter.
// With PTP (option ptp=1) the camera clock is already the network's PTP time (TAI): it is only
// shifted by the TAI-UTC offset. With clock=host it is the host arrival time of the frame.
// Mid-exposure: the time of a frame (both fields, device clock) is its mid-exposure: the device
// stamp plus half the exposure time (ExposureTime / ExposureTimeAbs, read at Configure()) for
// cameras that latch it at the exposure start (option timestamp_latch=exposure_start, the
// default), minus half for exposure_end, unchanged for as_is or without an exposure feature.
// DeviceInfo::shutter comes from GenICam SensorShutterMode where the camera has it.
//
// Drops: a gap in the GVSP block id (16-bit, unwrapped) counts as dropped frames (lost on the
// wire, or the stream had no free buffer); a frame Aravis received damaged (missing packets,
// timeout, size mismatch) is counted incomplete and never delivered.
//
// StreamConfig::options keys (all optional):
//   packet_size=BYTES|auto     GVSP packet size; auto negotiates the largest that passes.
//   packet_delay_ns=NS         inter-packet delay (GevSCPD), to spread the bandwidth of many
//   cameras. packet_resend=0|1          ask the camera to resend lost packets (default 1).
//   packet_timeout_us=US       wait for a missing packet before asking again (Aravis default 20
//   ms). initial_packet_timeout_us=US, frame_retention_us=US   Aravis stream timeouts.
//   socket_buffer_bytes=BYTES  receive socket buffer (default 4 frames, at least 4 MiB).
//   packet_socket=0|1          the raw packet socket (needs CAP_NET_RAW); default on except for
//                              loopback cameras, whose traffic a packet socket does not see.
//   clock=device|host          see above (default device).
//   ptp=0|1                    enable PTP (IEEE 1588) through PtpEnable or GevIEEE1588.
//   ptp_utc_offset_s=S         TAI-UTC offset subtracted from PTP time (default 37).
//   copy=0|1                   copy each frame and hand the buffer back at once (default 0:
//                              the frame holds the Aravis buffer until its last copy is gone).
//   timestamp_latch=exposure_start|exposure_end|as_is   where the camera's timestamp falls in
//                              the exposure (default exposure_start; see Mid-exposure above).
//   features=STRING            GenICam features set last, "Name=Value Name2=Value2".
//   probe_after_ms=MS          lost-camera detection: after this long without a frame (default
//                              500) the control channel is probed; a GigE camera gets a GVCP
//                              READREG from a socket of plumb's own, probe_timeout_ms=MS each
//                              (default 200), probe_retries=N times (default 3). A camera
//                              whose address refuses the probe (ICMP port unreachable) is
//                              reported lost at once; silence is confirmed through Aravis'
//                              control channel (5 x 500 ms retries: a camera in exclusive
//                              access may ignore other sockets, and is then probed that way
//                              from then on), so a loss is reported within about 0.5 s when
//                              refused and 3.6 s when silent, instead of the ~6 s of Aravis'
//                              own register retries and heartbeat.
// Trigger sources for TriggerMode::kHardware are the camera's TriggerSource entries (Line0, ...).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.h"

namespace plumb {

// Counters Aravis keeps for the stream of one camera (a superset of CaptureStats' causes).
struct AravisStreamStatistics {
  uint64_t completed_buffers = 0;
  uint64_t failures = 0;   // Buffers not completed (missing packets, timeout, ...).
  uint64_t underruns = 0;  // Frames that found no free buffer.
  uint64_t missing_packets = 0;
  uint64_t resend_requests = 0;
  uint64_t received_packets = 0;
};

class AravisBackend : public Backend {
 public:
  AravisBackend();
  ~AravisBackend() override;

  std::string name() const override { return "aravis"; }
  // Options: enable_fake_interface=1 also lists Aravis' in-process "Fake" (non-GigE) camera.
  Status Initialize(const std::map<std::string, std::string>& options) override;
  StatusOr<std::vector<DeviceInfo>> Enumerate() override;
  StatusOr<std::unique_ptr<FrameSource>> Open(const std::string& device_id) override;
};

// The FrameSource of an Aravis camera, for callers that want the stream statistics.
class AravisSource : public FrameSource {
 public:
  virtual AravisStreamStatistics stream_statistics() const = 0;
  // The GenICam name of the pixel format in use ("Mono8", ...).
  virtual std::string genicam_pixel_format() const = 0;
};

// Plumb's PixelFormat as GenICam PixelFormat entry names, most usual first.
std::vector<std::string> GenicamPixelFormatNames(PixelFormat format);

}  // namespace plumb
