// SPDX-License-Identifier: Apache-2.0
// The "score image" of the bead tracker: one plane (8 or 16 bits per pixel) in which beads are
// bright on a darker background, made from a camera frame of any supported pixel format, bead
// polarity and bead colour.
//
// MONO8 / MONO16 with bright beads are used in place (no copy). Every other case writes the plane
// into a caller-owned buffer that is reused across frames (no allocation once warm).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "solver/frame.h"
#include "solver/status.h"

namespace plumb::tracker {

// A read-only plane of samples, 1 byte (max_value 255) or 2 bytes (max_value 65535) each.
struct Plane {
  const uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int stride_bytes = 0;
  int bytes_per_sample = 1;  // 1 or 2.
  int max_value = 255;       // 255 or 65535.

  const uint8_t* Row(int r) const { return data + static_cast<std::ptrdiff_t>(r) * stride_bytes; }
  // Sample at (x, y) as an int; no bounds check.
  int At(int x, int y) const {
    const uint8_t* row = Row(y);
    if (bytes_per_sample == 1) return row[x];
    return reinterpret_cast<const uint16_t*>(row)[x];
  }
};

enum class Polarity {
  kBright,  // Beads brighter than the background (retro-reflective, LED): the default.
  kDark,    // Beads darker than the background.
};

// How a colour frame becomes a score.
enum class ColorMode {
  kLuminance,  // Grey level (Rec. 601 luma), polarity applies. The default.
  kRgb,  // A Gaussian blob in RGB space (as in the experiment of Zhang (2004), §2.5.7): score =
         // 255 exp(-|rgb - color_rgb|^2 / (2 color_sigma^2)).
  kHsv,  // Hue within hue_tolerance_deg of the bead's hue, saturation and value above
         // min_saturation / min_value: score = value, falling off linearly with hue distance.
};

// How a raw Bayer RGGB mosaic becomes luminance (ColorMode::kLuminance only; colour modes
// always demosaic).
enum class BayerMode {
  kLuminanceFilter,  // 3x3 [1 2 1; 2 4 2; 1 2 1]/16 on the mosaic: (R + 2G + B)/4 at every
                     // pixel for locally constant colour. The default (measured best).
  kRaw,              // The mosaic itself as grey (no filtering; channel gains show as texture).
};

struct ScoreOptions {
  Polarity polarity = Polarity::kBright;
  ColorMode color_mode = ColorMode::kLuminance;
  BayerMode bayer_mode = BayerMode::kLuminanceFilter;
  // kRgb: the bead's colour (0..255 per channel) and the spread of the Gaussian (RGB units).
  std::array<double, 3> color_rgb{255.0, 255.0, 255.0};
  double color_sigma = 60.0;
  // kHsv: the bead's hue in degrees [0, 360), the accepted distance in degrees, and the minimum
  // saturation (0..1) and value (0..255).
  double hue_deg = 0.0;
  double hue_tolerance_deg = 20.0;
  double min_saturation = 0.35;
  double min_value = 40.0;

  Status Check() const;
};

const char* PolarityName(Polarity polarity);
StatusOr<Polarity> ParsePolarity(const std::string& name);  // bright|dark
const char* ColorModeName(ColorMode mode);
StatusOr<ColorMode> ParseColorMode(const std::string& name);  // luminance|rgb|hsv
const char* BayerModeName(BayerMode mode);
StatusOr<BayerMode> ParseBayerMode(const std::string& name);  // filter|raw

// Makes the score plane of `image`. Validates the image (zero size, null data, short stride,
// odd YUYV width) and returns InvalidArgument naming the problem. `buffer` receives the converted
// plane when one is needed; the returned Plane may point into `image` or into `buffer`, and stays
// valid while both do.
StatusOr<Plane> MakeScorePlane(const ImageView& image, const ScoreOptions& options,
                               std::vector<uint8_t>* buffer);

}  // namespace plumb::tracker
