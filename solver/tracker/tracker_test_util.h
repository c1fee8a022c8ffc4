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

namespace plumb::tracker::testing {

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

  // A disk of radius `radius` and colour `color` (added to the background) with a Gaussian
  // edge of `edge_sigma` px, integrated over each pixel by 5x5 supersampling.
  void AddDisk(const Eigen::Vector2d& center, double radius, std::array<double, 3> color,
               double edge_sigma = 0.5) {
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
        for (int c = 0; c < 3; ++c)
          rgb_[3 * (static_cast<size_t>(y) * w_ + x) + c] += acc * color[c];
      }
    }
  }
  void AddDisk(const Eigen::Vector2d& center, double radius, double amplitude,
               double edge_sigma = 0.5) {
    AddDisk(center, radius, {amplitude, amplitude, amplitude}, edge_sigma);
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
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    std::vector<double> out(rgb_.size());
    for (size_t i = 0; i < rgb_.size(); ++i) out[i] = rgb_[i] + (noise > 0 ? noise * n(rng) : 0);
    return out;
  }

  // Frames in the tracker's pixel formats. Grey = mean of the three channels.
  Frame Mono8(double noise, uint32_t seed, int extra_stride = 0) const {
    const std::vector<double> v = Noisy(noise, seed);
    const int stride = w_ + extra_stride;
    std::vector<uint8_t> px(static_cast<size_t>(stride) * h_, 0);
    for (int y = 0; y < h_; ++y) {
      for (int x = 0; x < w_; ++x) {
        const size_t i = 3 * (static_cast<size_t>(y) * w_ + x);
        px[static_cast<size_t>(y) * stride + x] = Q8((v[i] + v[i + 1] + v[i + 2]) / 3.0);
      }
    }
    return Frame::FromPixels(std::move(px), w_, h_, PixelFormat::kMono8, stride);
  }
  Frame Mono16(double noise, uint32_t seed) const {
    const std::vector<double> v = Noisy(noise, seed);
    std::vector<uint8_t> px(static_cast<size_t>(w_) * h_ * 2);
    for (int y = 0; y < h_; ++y) {
      for (int x = 0; x < w_; ++x) {
        const size_t i = 3 * (static_cast<size_t>(y) * w_ + x);
        const double g = 257.0 * (v[i] + v[i + 1] + v[i + 2]) / 3.0;
        const uint16_t q = static_cast<uint16_t>(std::clamp(std::lround(g), 0l, 65535l));
        const size_t o = 2 * (static_cast<size_t>(y) * w_ + x);
        px[o] = static_cast<uint8_t>(q & 0xFF);
        px[o + 1] = static_cast<uint8_t>(q >> 8);
      }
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
  static uint8_t Q8(double v) { return static_cast<uint8_t>(std::clamp(std::lround(v), 0l, 255l)); }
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

}  // namespace plumb::tracker::testing
