// SPDX-License-Identifier: Apache-2.0
// Frame: one image from one camera with its sequence number and timestamps. Produced by the
// capture backends, consumed by the bead tracker.
//
// Timestamps: `timestamp_ns` is on the host clock CLOCK_REALTIME (nanoseconds since the Unix
// epoch), the clock that several capture hosts share through NTP/PTP; every backend maps its
// device time onto it. `device_timestamp_ns` is the camera's own clock, when it has one (else -1).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "solver/status.h"

namespace plumb {

enum class PixelFormat {
  kMono8,       // 8-bit grey, 1 byte per pixel.
  kMono16,      // 16-bit grey, little endian, 2 bytes per pixel.
  kYuyv,        // YUV 4:2:2 packed Y0 U Y1 V, 2 bytes per pixel (width must be even).
  kRgb8,        // 3 bytes per pixel, R G B.
  kBgr8,        // 3 bytes per pixel, B G R (OpenCV's order).
  kBayerRggb8,  // Raw Bayer mosaic, RGGB, 1 byte per pixel.
};

const char* PixelFormatName(PixelFormat format);
// Accepts the names above ("MONO8", "YUYV", "RGB8", "BGR8", "BAYER_RGGB8", "MONO16"),
// case-insensitively, and common aliases (GREY, Mono8, BayerRG8, RGB, BGR).
StatusOr<PixelFormat> ParsePixelFormat(const std::string& name);
// Bytes per pixel of the format (YUYV: 2).
int BytesPerPixel(PixelFormat format);

// A non-owning view of pixels. Row r starts at data + r * stride_bytes.
struct ImageView {
  const uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int stride_bytes = 0;
  PixelFormat format = PixelFormat::kMono8;

  // Ok when the view is non-empty and its stride holds a whole row of its format.
  Status Check() const;
  const uint8_t* Row(int r) const { return data + static_cast<std::ptrdiff_t>(r) * stride_bytes; }
};

// An owned or shared image with its capture metadata. `storage` keeps `image.data` alive: a
// vector owned by the frame, or a driver buffer that is handed back when the last copy goes.
struct Frame {
  ImageView image;
  std::shared_ptr<const void> storage;
  uint64_t sequence = 0;             // Frame counter of the source (gaps = drops).
  int64_t timestamp_ns = -1;         // Host CLOCK_REALTIME, ns.
  int64_t device_timestamp_ns = -1;  // Camera clock, ns, or -1.
  std::string camera_id;

  // A frame owning a copy of `pixels` (tight rows unless `stride_bytes` says otherwise).
  static Frame FromPixels(std::vector<uint8_t> pixels, int width, int height, PixelFormat format,
                          int stride_bytes = 0);
};

}  // namespace plumb
