// SPDX-License-Identifier: Apache-2.0
// Conversion of camera frames (MONO8, MONO16, YUYV, RGB8, BGR8, BAYER_RGGB8) to the tracker's
// score plane.
#include "solver/tracker/score_image.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>

#include "solver/io/text_file.h"

namespace plumb::tracker {
namespace {

inline uint8_t Luma(int r, int g, int b) {
  return static_cast<uint8_t>((77 * r + 150 * g + 29 * b + 128) >> 8);
}

inline uint8_t Clamp8(double v) {
  return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 255.0)));
}

// Per-pixel colour score of the colour modes (r, g, b in 0..255).
class ColorScorer {
 public:
  explicit ColorScorer(const ScoreOptions& o) : o_(o) {
    inv_two_sigma2_ = 1.0 / (2.0 * o.color_sigma * o.color_sigma);
  }
  uint8_t operator()(int r, int g, int b) const {
    if (o_.color_mode == ColorMode::kRgb) {
      const double dr = r - o_.color_rgb[0];
      const double dg = g - o_.color_rgb[1];
      const double db = b - o_.color_rgb[2];
      const double d2 = dr * dr + dg * dg + db * db;
      return Clamp8(255.0 * std::exp(-d2 * inv_two_sigma2_));
    }
    // HSV.
    const int mx = std::max({r, g, b});
    const int mn = std::min({r, g, b});
    if (mx < o_.min_value || mx == 0) return 0;
    const double c = mx - mn;
    const double s = c / mx;
    if (s < o_.min_saturation || c <= 0) return 0;
    double h;
    if (mx == r) {
      h = 60.0 * std::fmod((g - b) / c + 6.0, 6.0);
    } else if (mx == g) {
      h = 60.0 * ((b - r) / c + 2.0);
    } else {
      h = 60.0 * ((r - g) / c + 4.0);
    }
    double dh = std::fabs(h - o_.hue_deg);
    dh = std::min(dh, 360.0 - dh);
    if (dh > o_.hue_tolerance_deg) return 0;
    return Clamp8(mx * (1.0 - 0.5 * dh / o_.hue_tolerance_deg));
  }

 private:
  const ScoreOptions& o_;
  double inv_two_sigma2_ = 0;
};

Plane OwnedPlane(std::vector<uint8_t>* buffer, int width, int height, int bytes_per_sample) {
  buffer->resize(static_cast<size_t>(width) * height * bytes_per_sample);
  Plane p;
  p.data = buffer->data();
  p.width = width;
  p.height = height;
  p.stride_bytes = width * bytes_per_sample;
  p.bytes_per_sample = bytes_per_sample;
  p.max_value = bytes_per_sample == 1 ? 255 : 65535;
  return p;
}

uint8_t* MutableRow(const Plane& p, int y) {
  return const_cast<uint8_t*>(p.Row(y));  // The plane points into the caller's buffer.
}

// (R + 2G + B)/4 luminance of an RGGB mosaic by the separable [1 2 1] x [1 2 1] / 16 filter.
// Borders are mirrored without repeating the edge (reflect-101), which keeps the mosaic's
// colour parity, so the result stays exact for locally constant colour.
void BayerLuminance(const ImageView& image, const Plane& out) {
  const int w = image.width;
  const int h = image.height;
  std::vector<uint16_t> vsum(static_cast<size_t>(w));
  for (int y = 0; y < h; ++y) {
    const int ya = y > 0 ? y - 1 : std::min(1, h - 1);
    const int yc = y + 1 < h ? y + 1 : std::max(h - 2, 0);
    const uint8_t* a = image.Row(ya);
    const uint8_t* b = image.Row(y);
    const uint8_t* c = image.Row(yc);
    for (int x = 0; x < w; ++x) vsum[x] = static_cast<uint16_t>(a[x] + 2 * b[x] + c[x]);
    uint8_t* o = MutableRow(out, y);
    if (w == 1) {
      o[0] = static_cast<uint8_t>((4 * vsum[0] + 8) >> 4);
      continue;
    }
    o[0] = static_cast<uint8_t>((2 * vsum[0] + 2 * vsum[1] + 8) >> 4);
    for (int x = 1; x + 1 < w; ++x) {
      o[x] = static_cast<uint8_t>((vsum[x - 1] + 2 * vsum[x] + vsum[x + 1] + 8) >> 4);
    }
    o[w - 1] = static_cast<uint8_t>((2 * vsum[w - 2] + 2 * vsum[w - 1] + 8) >> 4);
  }
}

// 255 - v for every sample of an 8-bit plane (dark beads made bright).
void InvertInPlace(const Plane& p) {
  for (int y = 0; y < p.height; ++y) {
    uint8_t* out = MutableRow(p, y);
    for (int x = 0; x < p.width; ++x) out[x] = static_cast<uint8_t>(255 - out[x]);
  }
}

// The samples of an 8-bit grey image into `p`, inverted when `dark`.
void CopyGrey8(const ImageView& image, bool dark, const Plane& p) {
  for (int y = 0; y < p.height; ++y) {
    const uint8_t* in = image.Row(y);
    uint8_t* out = MutableRow(p, y);
    if (dark) {
      for (int x = 0; x < p.width; ++x) out[x] = static_cast<uint8_t>(255 - in[x]);
    } else {
      std::memcpy(out, in, static_cast<size_t>(p.width));
    }
  }
}

// MONO8 / MONO16: the image itself (bright beads), or its inverse in `buffer` (dark beads).
StatusOr<Plane> MonoPlane(const ImageView& image, const ScoreOptions& options,
                          std::vector<uint8_t>* buffer) {
  const int bps = image.format == PixelFormat::kMono8 ? 1 : 2;
  if (options.color_mode != ColorMode::kLuminance) {
    return InvalidArgument(std::string("colour mode '") + ColorModeName(options.color_mode) +
                           "' needs a colour image, got " + PixelFormatName(image.format));
  }
  if (bps == 2 &&
      (reinterpret_cast<uintptr_t>(image.data) % 2 != 0 || image.stride_bytes % 2 != 0)) {
    return InvalidArgument("MONO16 image rows must be 2-byte aligned");
  }
  if (options.polarity == Polarity::kBright) {
    Plane p;
    p.data = image.data;
    p.width = image.width;
    p.height = image.height;
    p.stride_bytes = image.stride_bytes;
    p.bytes_per_sample = bps;
    p.max_value = bps == 1 ? 255 : 65535;
    return p;
  }
  Plane p = OwnedPlane(buffer, image.width, image.height, bps);
  if (bps == 1) {
    CopyGrey8(image, /*dark=*/true, p);
    return p;
  }
  for (int y = 0; y < p.height; ++y) {
    const uint16_t* in = reinterpret_cast<const uint16_t*>(image.Row(y));
    uint16_t* out = reinterpret_cast<uint16_t*>(MutableRow(p, y));
    for (int x = 0; x < p.width; ++x) out[x] = static_cast<uint16_t>(65535 - in[x]);
  }
  return p;
}

// YUYV: the Y samples (luminance), or the colour score of each pixel's RGB.
Plane YuyvPlane(const ImageView& image, const ScoreOptions& options, std::vector<uint8_t>* buffer) {
  const bool dark = options.polarity == Polarity::kDark;
  const bool luminance = options.color_mode == ColorMode::kLuminance;
  const ColorScorer scorer(options);
  const int w = image.width;
  Plane p = OwnedPlane(buffer, w, image.height, 1);
  for (int y = 0; y < p.height; ++y) {
    const uint8_t* in = image.Row(y);
    uint8_t* out = MutableRow(p, y);
    if (luminance) {
      // The Y plane directly: every other byte.
      if (dark) {
        for (int x = 0; x < w; ++x) out[x] = static_cast<uint8_t>(255 - in[2 * x]);
      } else {
        for (int x = 0; x < w; ++x) out[x] = in[2 * x];
      }
      continue;
    }
    for (int x = 0; x + 1 < w; x += 2) {
      const double u = in[2 * x + 1] - 128.0;
      const double v = in[2 * x + 3] - 128.0;
      for (int k = 0; k < 2; ++k) {
        const double yy = in[2 * (x + k)];
        const int r = Clamp8(yy + 1.402 * v);
        const int g = Clamp8(yy - 0.344136 * u - 0.714136 * v);
        const int b = Clamp8(yy + 1.772 * u);
        out[x + k] = scorer(r, g, b);
      }
    }
  }
  return p;
}

// RGB8 / BGR8: luma (polarity applies) or the colour score.
Plane RgbPlane(const ImageView& image, const ScoreOptions& options, std::vector<uint8_t>* buffer) {
  const bool dark = options.polarity == Polarity::kDark;
  const bool luminance = options.color_mode == ColorMode::kLuminance;
  const ColorScorer scorer(options);
  const int ri = image.format == PixelFormat::kRgb8 ? 0 : 2;
  const int bi = 2 - ri;
  const int w = image.width;
  Plane p = OwnedPlane(buffer, w, image.height, 1);
  for (int y = 0; y < p.height; ++y) {
    const uint8_t* in = image.Row(y);
    uint8_t* out = MutableRow(p, y);
    if (luminance) {
      for (int x = 0; x < w; ++x) {
        const uint8_t l = Luma(in[3 * x + ri], in[3 * x + 1], in[3 * x + bi]);
        out[x] = dark ? static_cast<uint8_t>(255 - l) : l;
      }
    } else {
      for (int x = 0; x < w; ++x) out[x] = scorer(in[3 * x + ri], in[3 * x + 1], in[3 * x + bi]);
    }
  }
  return p;
}

// BAYER_RGGB8: the filtered luminance or the raw mosaic (polarity applies), or the colour score
// of OpenCV's demosaicing.
StatusOr<Plane> BayerPlane(const ImageView& image, const ScoreOptions& options,
                           std::vector<uint8_t>* buffer) {
  const bool dark = options.polarity == Polarity::kDark;
  const int w = image.width;
  const int h = image.height;
  Plane p = OwnedPlane(buffer, w, h, 1);
  if (options.color_mode == ColorMode::kLuminance) {
    if (options.bayer_mode == BayerMode::kRaw) {
      CopyGrey8(image, dark, p);
    } else {
      BayerLuminance(image, p);
      if (dark) InvertInPlace(p);
    }
    return p;
  }
  if (w < 2 || h < 2) return InvalidArgument("Bayer image must be at least 2x2 to demosaic");
  const ColorScorer scorer(options);
  // OpenCV names a mosaic by its second row's 2nd/3rd pixels: an RGGB sensor (R at 0,0) is
  // its "BayerBG" pattern.
  const cv::Mat raw(h, w, CV_8UC1, const_cast<uint8_t*>(image.data),
                    static_cast<size_t>(image.stride_bytes));
  cv::Mat rgb;
  cv::cvtColor(raw, rgb, cv::COLOR_BayerBG2RGB);
  for (int y = 0; y < h; ++y) {
    const uint8_t* in = rgb.ptr<uint8_t>(y);
    uint8_t* out = MutableRow(p, y);
    for (int x = 0; x < w; ++x) out[x] = scorer(in[3 * x], in[3 * x + 1], in[3 * x + 2]);
  }
  return p;
}

}  // namespace

Status ScoreOptions::Check() const {
  for (double c : color_rgb) {
    if (!(c >= 0.0 && c <= 255.0)) {
      return InvalidArgument("tracker color_rgb entries must be in [0, 255]");
    }
  }
  if (!(color_sigma > 0.0) || !std::isfinite(color_sigma)) {
    return InvalidArgument("tracker color_sigma must be > 0");
  }
  if (!(hue_deg >= 0.0 && hue_deg < 360.0)) {
    return InvalidArgument("tracker hue_deg must be in [0, 360)");
  }
  if (!(hue_tolerance_deg > 0.0 && hue_tolerance_deg <= 180.0)) {
    return InvalidArgument("tracker hue_tolerance_deg must be in (0, 180]");
  }
  if (!(min_saturation >= 0.0 && min_saturation <= 1.0)) {
    return InvalidArgument("tracker min_saturation must be in [0, 1]");
  }
  if (!(min_value >= 0.0 && min_value <= 255.0)) {
    return InvalidArgument("tracker min_value must be in [0, 255]");
  }
  return Status::Ok();
}

const char* PolarityName(Polarity polarity) {
  return polarity == Polarity::kBright ? "bright" : "dark";
}

StatusOr<Polarity> ParsePolarity(const std::string& name) {
  const std::string n = io::AsciiLower(name);
  if (n == "bright" || n == "light" || n == "white") return Polarity::kBright;
  if (n == "dark" || n == "black") return Polarity::kDark;
  return InvalidArgument("unknown polarity '" + name + "' (expected bright or dark)");
}

const char* ColorModeName(ColorMode mode) {
  switch (mode) {
    case ColorMode::kLuminance:
      return "luminance";
    case ColorMode::kRgb:
      return "rgb";
    case ColorMode::kHsv:
      return "hsv";
  }
  return "?";
}

StatusOr<ColorMode> ParseColorMode(const std::string& name) {
  const std::string n = io::AsciiLower(name);
  if (n == "luminance" || n == "grey" || n == "gray" || n == "none") return ColorMode::kLuminance;
  if (n == "rgb") return ColorMode::kRgb;
  if (n == "hsv") return ColorMode::kHsv;
  return InvalidArgument("unknown color mode '" + name + "' (expected luminance, rgb or hsv)");
}

const char* BayerModeName(BayerMode mode) { return mode == BayerMode::kRaw ? "raw" : "filter"; }

StatusOr<BayerMode> ParseBayerMode(const std::string& name) {
  const std::string n = io::AsciiLower(name);
  if (n == "filter" || n == "luminance" || n == "demosaic") return BayerMode::kLuminanceFilter;
  if (n == "raw") return BayerMode::kRaw;
  return InvalidArgument("unknown bayer mode '" + name + "' (expected filter or raw)");
}

StatusOr<Plane> MakeScorePlane(const ImageView& image, const ScoreOptions& options,
                               std::vector<uint8_t>* buffer) {
  PLUMB_RETURN_IF_ERROR(image.Check());
  switch (image.format) {
    case PixelFormat::kMono8:
    case PixelFormat::kMono16:
      return MonoPlane(image, options, buffer);
    case PixelFormat::kYuyv:
      return YuyvPlane(image, options, buffer);
    case PixelFormat::kRgb8:
    case PixelFormat::kBgr8:
      return RgbPlane(image, options, buffer);
    case PixelFormat::kBayerRggb8:
      return BayerPlane(image, options, buffer);
  }
  return InvalidArgument(std::string("unsupported pixel format ") + PixelFormatName(image.format));
}

}  // namespace plumb::tracker
