// SPDX-License-Identifier: Apache-2.0
// Test helper of the tracker's unit tests: draws beads (anti-aliased soft disks or Gaussians
// with exactly known centres) on a flat or textured background, adds seeded sensor noise, and
// writes the image in every pixel format the tracker reads. Header-only; used by *_test.cc and
// benchmarks only (solver/ tests cannot use the renderer of capture/).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "solver/frame.h"
#include "solver/math/constants.h"

namespace plumb::tracker::testing {

// Fast, seeded, approximately normal noise (the Irwin-Hall sum of four uniforms, unit variance,
// bounded at +-3.46): std::normal_distribution would dominate the run time of the tests.
class FastNormal {
 public:
  explicit FastNormal(uint64_t seed) : state_(seed * 0x9E3779B97F4A7C15ull + 1) {}
  double operator()() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    const double sum = static_cast<double>(z & 0xFFFF) + static_cast<double>((z >> 16) & 0xFFFF) +
                       static_cast<double>((z >> 32) & 0xFFFF) + static_cast<double>(z >> 48);
    return (sum / 65536.0 - 2.0) * 1.7320508075688772;
  }

 private:
  uint64_t state_;
};

// A float RGB canvas; pixel (x, y) covers [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5] (OpenCV
// convention: pixel centres at integers).
class Canvas {
 public:
  Canvas(int width, int height, std::array<double, 3> background = {30, 30, 30})
      : w_(width), h_(height), rgb_(static_cast<size_t>(width) * height * 3) {
    for (size_t i = 0; i < rgb_.size(); ++i) rgb_[i] = static_cast<float>(background[i % 3]);
  }
  int width() const { return w_; }
  int height() const { return h_; }

  // Smooth background texture (a few sinusoids), amplitude in grey levels.
  void AddTexture(double amplitude, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    const double fx = 0.01 + 0.03 * u(rng), fy = 0.01 + 0.03 * u(rng), ph = 6.28 * u(rng);
    for (int y = 0; y < h_; ++y) {
      for (int x = 0; x < w_; ++x) {
        const double t = amplitude * 0.5 * (std::sin(fx * x + ph) + std::sin(fy * y + 2 * ph));
        for (int c = 0; c < 3; ++c) rgb_[3 * (static_cast<size_t>(y) * w_ + x) + c] += t;
      }
    }
  }

  // A linear ramp added to the background: gx, gy grey levels per pixel, 0 at (x0, y0).
  void AddGradient(double gx, double gy, double x0, double y0) {
    for (int y = 0; y < h_; ++y) {
      for (int x = 0; x < w_; ++x) {
        const double t = gx * (x - x0) + gy * (y - y0);
        for (int c = 0; c < 3; ++c) rgb_[3 * (static_cast<size_t>(y) * w_ + x) + c] += t;
      }
    }
  }

  // A disk of radius `radius` and colour `color` (added to the background, or in front of it
  // when `opaque`: a pixel it covers by a fraction a becomes (1 - a) background + a colour) with
  // a Gaussian edge of `edge_sigma` px, integrated over each pixel by 5x5 supersampling.
  void AddDisk(const Eigen::Vector2d& center, double radius, std::array<double, 3> color,
               double edge_sigma = 0.5, bool opaque = false) {
    const double reach = radius + 4 * edge_sigma + 1;
    const int x0 = std::max(0, static_cast<int>(std::floor(center.x() - reach)));
    const int x1 = std::min(w_ - 1, static_cast<int>(std::ceil(center.x() + reach)));
    const int y0 = std::max(0, static_cast<int>(std::floor(center.y() - reach)));
    const int y1 = std::min(h_ - 1, static_cast<int>(std::ceil(center.y() + reach)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        double acc = 0;
        for (int sy = 0; sy < 5; ++sy) {
          for (int sx = 0; sx < 5; ++sx) {
            const double px = x - 0.4 + 0.2 * sx - center.x();
            const double py = y - 0.4 + 0.2 * sy - center.y();
            const double r = std::sqrt(px * px + py * py);
            acc += 0.5 * std::erfc((r - radius) / (std::sqrt(2.0) * edge_sigma));
          }
        }
        acc /= 25.0;
        for (int c = 0; c < 3; ++c) {
          double& value = rgb_[3 * (static_cast<size_t>(y) * w_ + x) + c];
          value = opaque ? (1 - acc) * value + acc * color[c] : value + acc * color[c];
        }
      }
    }
  }
  void AddDisk(const Eigen::Vector2d& center, double radius, double amplitude,
               double edge_sigma = 0.5) {
    AddDisk(center, radius, {amplitude, amplitude, amplitude}, edge_sigma);
  }
  // A bead in front of the background, of grey level `level`.
  void PaintDisk(const Eigen::Vector2d& center, double radius, double level,
                 double edge_sigma = 0.5) {
    AddDisk(center, radius, {level, level, level}, edge_sigma, /*opaque=*/true);
  }

  // Sets the pixels [x0, x1) x [y0, y1) to `level` (an occluder in front of everything).
  void FillBox(int x0, int y0, int x1, int y1, double level) {
    for (int y = std::max(0, y0); y < std::min(h_, y1); ++y) {
      for (int x = std::max(0, x0); x < std::min(w_, x1); ++x) {
        for (int c = 0; c < 3; ++c) rgb_[3 * (static_cast<size_t>(y) * w_ + x) + c] = level;
      }
    }
  }

  // An isotropic Gaussian spot (peak `amplitude`), pixel-integrated by 5x5 supersampling.
  void AddGaussian(const Eigen::Vector2d& center, double sigma, double amplitude) {
    const double reach = 4 * sigma + 1;
    const int x0 = std::max(0, static_cast<int>(std::floor(center.x() - reach)));
    const int x1 = std::min(w_ - 1, static_cast<int>(std::ceil(center.x() + reach)));
    const int y0 = std::max(0, static_cast<int>(std::floor(center.y() - reach)));
    const int y1 = std::min(h_ - 1, static_cast<int>(std::ceil(center.y() + reach)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        double acc = 0;
        for (int sy = 0; sy < 5; ++sy) {
          for (int sx = 0; sx < 5; ++sx) {
            const double px = x - 0.4 + 0.2 * sx - center.x();
            const double py = y - 0.4 + 0.2 * sy - center.y();
            acc += std::exp(-0.5 * (px * px + py * py) / (sigma * sigma));
          }
        }
        acc *= amplitude / 25.0;
        for (int c = 0; c < 3; ++c) rgb_[3 * (static_cast<size_t>(y) * w_ + x) + c] += acc;
      }
    }
  }

  // The canvas with Gaussian noise of `noise` grey levels (per channel), rounded and clamped to
  // [0, max_value] after scaling by `scale`.
  std::vector<double> Noisy(double noise, uint32_t seed) const {
    FastNormal n(seed);
    std::vector<double> out(rgb_.size());
    for (size_t i = 0; i < rgb_.size(); ++i) out[i] = rgb_[i] + (noise > 0 ? noise * n() : 0);
    return out;
  }

  // Frames in the tracker's pixel formats. Grey = mean of the three channels.
  // Grey frames: the mean of the three channels, plus `noise` grey levels of noise.
  std::vector<double> NoisyGrey(double noise, uint32_t seed) const {
    FastNormal n(seed);
    std::vector<double> out(static_cast<size_t>(w_) * h_);
    for (size_t i = 0; i < out.size(); ++i) {
      out[i] =
          (rgb_[3 * i] + rgb_[3 * i + 1] + rgb_[3 * i + 2]) / 3.0 + (noise > 0 ? noise * n() : 0.0);
    }
    return out;
  }
  Frame Mono8(double noise, uint32_t seed, int extra_stride = 0) const {
    const std::vector<double> v = NoisyGrey(noise, seed);
    const int stride = w_ + extra_stride;
    std::vector<uint8_t> px(static_cast<size_t>(stride) * h_, 0);
    for (int y = 0; y < h_; ++y) {
      for (int x = 0; x < w_; ++x) {
        px[static_cast<size_t>(y) * stride + x] = Q8(v[static_cast<size_t>(y) * w_ + x]);
      }
    }
    return Frame::FromPixels(std::move(px), w_, h_, PixelFormat::kMono8, stride);
  }
  // 16-bit grey: 257 x the 8-bit scale, so that the same noise in grey levels applies.
  Frame Mono16(double noise, uint32_t seed) const {
    const std::vector<double> v = NoisyGrey(noise, seed);
    std::vector<uint8_t> px(static_cast<size_t>(w_) * h_ * 2);
    for (size_t i = 0; i < v.size(); ++i) {
      const long q = std::clamp(std::lround(257.0 * v[i]), 0l, 65535l);
      px[2 * i] = static_cast<uint8_t>(q & 0xFF);
      px[2 * i + 1] = static_cast<uint8_t>(q >> 8);
    }
    return Frame::FromPixels(std::move(px), w_, h_, PixelFormat::kMono16);
  }
  Frame Rgb8(double noise, uint32_t seed, bool bgr = false) const {
    const std::vector<double> v = Noisy(noise, seed);
    std::vector<uint8_t> px(v.size());
    for (size_t p = 0; p < v.size() / 3; ++p) {
      for (int c = 0; c < 3; ++c) px[3 * p + (bgr ? 2 - c : c)] = Q8(v[3 * p + c]);
    }
    return Frame::FromPixels(std::move(px), w_, h_, bgr ? PixelFormat::kBgr8 : PixelFormat::kRgb8);
  }
  // BT.601 YUV 4:2:2 (full range), chroma averaged over each pixel pair. Width must be even.
  Frame Yuyv(double noise, uint32_t seed) const {
    const std::vector<double> v = Noisy(noise, seed);
    std::vector<uint8_t> px(static_cast<size_t>(w_) * h_ * 2);
    for (int y = 0; y < h_; ++y) {
      for (int x = 0; x + 1 < w_; x += 2) {
        double yy[2], uu = 0, vv = 0;
        for (int k = 0; k < 2; ++k) {
          const size_t i = 3 * (static_cast<size_t>(y) * w_ + x + k);
          const double r = v[i], g = v[i + 1], b = v[i + 2];
          yy[k] = 0.299 * r + 0.587 * g + 0.114 * b;
          uu += 0.5 * (0.564 * (b - yy[k]) + 128);
          vv += 0.5 * (0.713 * (r - yy[k]) + 128);
        }
        const size_t o = 2 * (static_cast<size_t>(y) * w_ + x);
        px[o] = Q8(yy[0]);
        px[o + 1] = Q8(uu);
        px[o + 2] = Q8(yy[1]);
        px[o + 3] = Q8(vv);
      }
    }
    return Frame::FromPixels(std::move(px), w_, h_, PixelFormat::kYuyv);
  }
  // RGGB mosaic: R at (even x, even y), B at (odd, odd), G elsewhere.
  Frame BayerRggb8(double noise, uint32_t seed) const {
    const std::vector<double> v = Noisy(noise, seed);
    std::vector<uint8_t> px(static_cast<size_t>(w_) * h_);
    for (int y = 0; y < h_; ++y) {
      for (int x = 0; x < w_; ++x) {
        const int c = (y % 2 == 0) ? (x % 2 == 0 ? 0 : 1) : (x % 2 == 0 ? 1 : 2);
        px[static_cast<size_t>(y) * w_ + x] = Q8(v[3 * (static_cast<size_t>(y) * w_ + x) + c]);
      }
    }
    return Frame::FromPixels(std::move(px), w_, h_, PixelFormat::kBayerRggb8);
  }

 private:
  static uint8_t Q8(double v) {
    return static_cast<uint8_t>(v <= 0 ? 0 : v >= 255 ? 255 : v + 0.5);
  }
  int w_;
  int h_;
  std::vector<double> rgb_;
};

// A straight string in the image: the fixed point's image, a direction and a 1D projective map
// s = (a d + b) / (c d + 1) (pixels along the direction from the fixed point's image).
struct ImageString {
  Eigen::Vector2d fixed_point{320, 40};
  double angle_rad = 0.0;  // 0 = straight down the image (+v).
  double pixels_per_m = 300.0;
  double perspective = 0.0;  // c of the map (foreshortening).

  Eigen::Vector2d Dir() const { return Eigen::Vector2d(-std::sin(angle_rad), std::cos(angle_rad)); }
  Eigen::Vector2d Bead(double d_m) const {
    return fixed_point + (pixels_per_m * d_m / (perspective * d_m + 1.0)) * Dir();
  }
};

// A swinging string seen by one camera, frame by frame: the angle of the image line swings
// about the fixed point's image, the image length and the foreshortening breathe (the swing goes
// out of the image plane too). Deterministic.
struct SwingScene {
  int width = 640;
  int height = 480;
  std::vector<double> distances_m = {0.25, 0.45, 0.65, 0.85, 1.05};
  Eigen::Vector2d fixed_point{320, 30};
  double pixels_per_m = 380.0;
  double amplitude_rad = 0.55;
  double period_frames = 45.0;
  double bead_radius_px = 3.5;
  double bead_amplitude = 170.0;
  double background = 35.0;
  double texture = 0.0;
  double noise = 2.0;
  // Distractors: a lamp (large disk) and a reflective marker (bead-sized), fixed in the image.
  bool distractors = false;
  // Frames [occlude_from, occlude_to) lose bead occluded_bead.
  int occluded_bead = -1;
  int occlude_from = 0;
  int occlude_to = 0;
  std::array<double, 3> bead_color{1.0, 1.0, 1.0};  // Multiplies bead_amplitude per channel.
  std::array<double, 3> background_color{1.0, 1.0, 1.0};

  ImageString StringAt(int frame) const {
    const double t = frame / period_frames * 2.0 * kPi;
    ImageString s;
    s.fixed_point = fixed_point;
    s.angle_rad = amplitude_rad * std::sin(t) + 0.1 * std::sin(0.37 * t);
    s.pixels_per_m = pixels_per_m * (1.0 - 0.15 * std::sin(0.5 * t) * std::sin(0.5 * t));
    s.perspective = 0.12 * std::cos(0.5 * t);
    return s;
  }
  bool Visible(int frame, int bead, const Eigen::Vector2d& uv) const {
    if (bead == occluded_bead && frame >= occlude_from && frame < occlude_to) return false;
    const double m = bead_radius_px + 2.0;  // Beads cut by the border are not expected.
    return uv.x() >= m && uv.y() >= m && uv.x() <= width - 1 - m && uv.y() <= height - 1 - m;
  }
  // Ground truth of a frame: position of every bead, and whether it is expected to be seen.
  std::vector<std::pair<Eigen::Vector2d, bool>> Truth(int frame) const {
    std::vector<std::pair<Eigen::Vector2d, bool>> out;
    const ImageString s = StringAt(frame);
    for (int k = 0; k < static_cast<int>(distances_m.size()); ++k) {
      const Eigen::Vector2d uv = s.Bead(distances_m[k]);
      out.emplace_back(uv, Visible(frame, k, uv));
    }
    return out;
  }
  Canvas Draw(int frame) const {
    std::array<double, 3> bg;
    for (int c = 0; c < 3; ++c) bg[c] = background * background_color[c];
    Canvas canvas(width, height, bg);
    if (texture > 0) canvas.AddTexture(texture, 99);
    const ImageString s = StringAt(frame);
    std::array<double, 3> col;
    for (int c = 0; c < 3; ++c) col[c] = bead_amplitude * bead_color[c];
    for (int k = 0; k < static_cast<int>(distances_m.size()); ++k) {
      if (bead_occluded(frame, k)) continue;
      canvas.AddDisk(s.Bead(distances_m[k]), bead_radius_px, col);
    }
    if (distractors) {
      canvas.AddDisk({0.12 * width, 0.75 * height}, 14.0, 200.0);
      canvas.AddDisk({0.85 * width, 0.6 * height}, bead_radius_px, 190.0);
      canvas.AddDisk({0.9 * width, 0.15 * height}, bead_radius_px * 0.8, 150.0);
    }
    return canvas;
  }
  bool bead_occluded(int frame, int bead) const {
    return bead == occluded_bead && frame >= occlude_from && frame < occlude_to;
  }
};

}  // namespace plumb::tracker::testing
