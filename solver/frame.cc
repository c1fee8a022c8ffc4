// SPDX-License-Identifier: Apache-2.0
// Pixel-format names and image validation.
#include "solver/frame.h"

#include <algorithm>
#include <cctype>

namespace plumb {

const char* PixelFormatName(PixelFormat format) {
  switch (format) {
    case PixelFormat::kMono8:
      return "MONO8";
    case PixelFormat::kMono16:
      return "MONO16";
    case PixelFormat::kYuyv:
      return "YUYV";
    case PixelFormat::kRgb8:
      return "RGB8";
    case PixelFormat::kBgr8:
      return "BGR8";
    case PixelFormat::kBayerRggb8:
      return "BAYER_RGGB8";
  }
  return "?";
}

StatusOr<PixelFormat> ParsePixelFormat(const std::string& name) {
  std::string n;
  for (char c : name) {
    if (c != '_' && c != '-' && c != ' ') n += static_cast<char>(std::toupper(c));
  }
  if (n == "MONO8" || n == "GREY" || n == "GRAY" || n == "GRAY8" || n == "Y8") {
    return PixelFormat::kMono8;
  }
  if (n == "MONO16" || n == "Y16") return PixelFormat::kMono16;
  if (n == "YUYV" || n == "YUY2" || n == "YUV422" || n == "YUV422PACKED") return PixelFormat::kYuyv;
  if (n == "RGB8" || n == "RGB" || n == "RGB24" || n == "RGB8PACKED") return PixelFormat::kRgb8;
  if (n == "BGR8" || n == "BGR" || n == "BGR24" || n == "BGR8PACKED") return PixelFormat::kBgr8;
  if (n == "BAYERRGGB8" || n == "BAYERRG8" || n == "RGGB" || n == "SRGGB8") {
    return PixelFormat::kBayerRggb8;
  }
  return InvalidArgument("unknown pixel format '" + name +
                         "' (expected MONO8, MONO16, YUYV, RGB8, BGR8 or BAYER_RGGB8)");
}

int BytesPerPixel(PixelFormat format) {
  switch (format) {
    case PixelFormat::kMono8:
    case PixelFormat::kBayerRggb8:
      return 1;
    case PixelFormat::kMono16:
    case PixelFormat::kYuyv:
      return 2;
    case PixelFormat::kRgb8:
    case PixelFormat::kBgr8:
      return 3;
  }
  return 1;
}

Status ImageView::Check() const {
  if (width <= 0 || height <= 0) {
    return InvalidArgument("image has zero size (" + std::to_string(width) + "x" +
                           std::to_string(height) + ")");
  }
  if (data == nullptr) return InvalidArgument("image has no pixel data");
  const long row_bytes = static_cast<long>(width) * BytesPerPixel(format);
  if (stride_bytes < row_bytes) {
    return InvalidArgument("image stride " + std::to_string(stride_bytes) +
                           " bytes is smaller than a row of " + std::to_string(width) + " " +
                           PixelFormatName(format) + " pixels (" + std::to_string(row_bytes) +
                           " bytes)");
  }
  if (format == PixelFormat::kYuyv && width % 2 != 0) {
    return InvalidArgument("YUYV image width must be even, got " + std::to_string(width));
  }
  return Status::Ok();
}

Frame Frame::FromPixels(std::vector<uint8_t> pixels, int width, int height, PixelFormat format,
                        int stride_bytes) {
  Frame f;
  auto owned = std::make_shared<std::vector<uint8_t>>(std::move(pixels));
  f.image.data = owned->data();
  f.image.width = width;
  f.image.height = height;
  f.image.format = format;
  f.image.stride_bytes = stride_bytes > 0 ? stride_bytes : width * BytesPerPixel(format);
  f.storage = std::move(owned);
  return f;
}

}  // namespace plumb
