// SPDX-License-Identifier: Apache-2.0
// Accuracy of the subpixel localisers on drawn beads with known centres, and the honesty of
// their uncertainty estimates.
#include "solver/tracker/subpixel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "solver/tracker/tracker_test_util.h"

namespace plumb::tracker {
namespace {

// The plane of a Mono8 canvas frame of width x height.
Plane Mono8Plane(const Frame& f, int width, int height) {
  Plane p;
  p.data = f.image.data;
  p.width = width;
  p.height = height;
  p.stride_bytes = width;
  return p;
}

struct Stats {
  double rms = 0;         // RMS of the centre error (per coordinate), px.
  double mean_sigma = 0;  // Mean reported sigma_px.
  int failures = 0;
};

// Beads of radius `radius` (soft disks or Gaussians) at random subpixel centres, on a 40-level
// background with `noise` grey levels of noise; 8-bit.
Stats Measure(LocalizationMethod method, double noise, bool gaussian_profile, double radius,
              double amplitude, int trials, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  LocalizerOptions lo;
  lo.method = method;
  DetectorOptions dop;
  dop.min_area_px = 1;
  BlobDetector det(dop);
  double se = 0, ss = 0;
  int n = 0;
  Stats st;
  for (int t = 0; t < trials; ++t) {
    testing::Canvas canvas(48, 48, {40, 40, 40});
    const Eigen::Vector2d c(24 + u(rng), 24 + u(rng));
    if (gaussian_profile) {
      canvas.AddGaussian(c, radius / 2.0, amplitude);
    } else {
      canvas.AddDisk(c, radius, amplitude);
    }
    const Frame f = canvas.Mono8(noise, seed * 1000 + t);
    const Plane p = Mono8Plane(f, 48, 48);
    std::vector<Blob> blobs;
    const int thr = static_cast<int>(40 + std::max(5 * noise, amplitude * 0.3));
    if (!det.Detect(p, Rect::Of(p), thr, &blobs).ok() || blobs.empty()) {
      ++st.failures;
      continue;
    }
    // The largest blob is the bead.
    const Blob* b = &blobs[0];
    for (const Blob& x : blobs) {
      if (x.area > b->area) b = &x;
    }
    BeadCandidate cand;
    if (!LocalizeBlob(p, *b, lo, &cand)) {
      ++st.failures;
      continue;
    }
    se += (cand.uv - c).squaredNorm();
    ss += cand.sigma_px;
    ++n;
  }
  st.rms = n ? std::sqrt(se / (2.0 * n)) : 1e9;
  st.mean_sigma = n ? ss / n : 0;
  return st;
}

// The requirement: <= 0.05 px RMS at typical noise (a bead of radius 4 px, contrast 150 grey
// levels, noise 2 levels), for the method the tracker uses by default.
TEST(SubpixelTest, DefaultMethodMeetsTheAccuracyGoalAtTypicalNoise) {
  const LocalizerOptions defaults;
  const Stats st = Measure(defaults.method, 2.0, false, 4.0, 150, 300, 1);
  EXPECT_EQ(st.failures, 0);
  EXPECT_LE(st.rms, 0.05);
}

// Both methods on both bead profiles at three noise levels, printed for the report. Each error
// must stay within a few times the noise-limited bound sigma * sqrt(sum r^2) / W of the profile
// (what the reported sigma_px estimates), and the reported sigma must be honest (within a factor
// 2 of the measured spread).
TEST(SubpixelTest, CentroidAndGaussianFitAccuracyAndUncertainty) {
  std::printf("%-9s %-8s %6s %10s %12s\n", "method", "profile", "noise", "rms_px", "mean_sigma");
  for (const bool gaussian_profile : {false, true}) {
    for (const double noise : {1.0, 3.0, 6.0}) {
      for (const LocalizationMethod m :
           {LocalizationMethod::kCentroid, LocalizationMethod::kGaussianFit}) {
        const Stats st = Measure(m, noise, gaussian_profile, 4.0, 150, 200, 2);
        std::printf("%-9s %-8s %6.1f %10.4f %12.4f\n", LocalizationMethodName(m),
                    gaussian_profile ? "gaussian" : "disk", noise, st.rms, st.mean_sigma);
        EXPECT_EQ(st.failures, 0);
        EXPECT_LT(st.rms, 0.02 + 0.03 * noise);
        EXPECT_GT(st.mean_sigma, 0.4 * st.rms - 0.003);
        EXPECT_LT(st.mean_sigma, 2.5 * st.rms + 0.01);
      }
    }
  }
}

// A bead on a sloped background (vignetting, a textured wall, a lamp's falloff: 1.5 and -1 grey
// levels per pixel here) is found where it is: the local background is the plane of the ring
// around the window, not its median, whose leftover slope would pull the centroid towards the
// brighter side (0.24 px here; a few hundredths on the renderer's textured background,
// where it did not average out for the slow beads near the fixed point). The mean error over
// 300 beads at random subpixel centres (the bias) stays under 0.005 px.
// A bead is in front of the background: on a sloped one (1.5 and -1 grey levels per pixel, a
// lamp's falloff or a texture's slope) its pixels read its own level, the pixels beside it the
// slope. Weights of v - background would carry the slope into the bead, towards its darker side
// by g r^2 / (4 contrast) = (-0.050, +0.033) px here; a level without the slope would weigh the
// brighter pixels beside it. The centre of the silhouette has neither.
TEST(SubpixelTest, SlopedBackgroundLeavesNoBias) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  LocalizerOptions lo;
  DetectorOptions dop;
  dop.min_area_px = 1;
  BlobDetector det(dop);
  Eigen::Vector2d bias(0, 0);
  int n = 0;
  for (int t = 0; t < 300; ++t) {
    testing::Canvas canvas(48, 48, {80, 80, 80});
    canvas.AddGradient(1.5, -1.0, 24, 24);
    const Eigen::Vector2d c(24 + u(rng), 24 + u(rng));
    canvas.PaintDisk(c, 4.0, 200);
    const Frame f = canvas.Mono8(1.0, 7000 + t);
    const Plane p = Mono8Plane(f, 48, 48);
    std::vector<Blob> blobs;
    ASSERT_TRUE(det.Detect(p, Rect::Of(p), 160, &blobs).ok());
    ASSERT_FALSE(blobs.empty());
    const Blob* b = &blobs[0];
    for (const Blob& x : blobs) {
      if (x.area > b->area) b = &x;
    }
    BeadCandidate cand;
    ASSERT_TRUE(LocalizeBlob(p, *b, lo, &cand));
    bias += cand.uv - c;
    ++n;
  }
  bias /= n;
  std::printf("bias on a sloped background: (%+.4f, %+.4f) px over %d beads\n", bias.x(), bias.y(),
              n);
  EXPECT_LT(bias.norm(), 0.005);
}

TEST(SubpixelTest, Mono16PlaneGivesTheSameCentre) {
  testing::Canvas canvas(40, 40, {20, 20, 20});
  canvas.AddDisk({19.37, 20.81}, 3.5, 180);
  const Frame f8 = canvas.Mono8(0, 1);
  const Frame f16 = canvas.Mono16(0, 1);
  Plane p8{f8.image.data, 40, 40, 40, 1, 255};
  Plane p16{f16.image.data, 40, 40, 80, 2, 65535};
  BlobDetector det;
  std::vector<Blob> b8, b16;
  ASSERT_TRUE(det.Detect(p8, Rect::Of(p8), 100, &b8).ok());
  ASSERT_TRUE(det.Detect(p16, Rect::Of(p16), 100 * 257, &b16).ok());
  ASSERT_EQ(b8.size(), 1u);
  ASSERT_EQ(b16.size(), 1u);
  BeadCandidate c8, c16;
  ASSERT_TRUE(LocalizeBlob(p8, b8[0], LocalizerOptions{}, &c8));
  ASSERT_TRUE(LocalizeBlob(p16, b16[0], LocalizerOptions{}, &c16));
  EXPECT_NEAR((c8.uv - Eigen::Vector2d(19.37, 20.81)).norm(), 0, 0.02);
  EXPECT_NEAR((c16.uv - Eigen::Vector2d(19.37, 20.81)).norm(), 0, 0.01);
}

// A bead partly behind a dark bar has a biased centre: the ring test refuses it, while a whole
// bead on a textured background passes.
TEST(SubpixelTest, BeadCutByAnEdgeIsRefused) {
  for (const bool cut : {false, true}) {
    testing::Canvas canvas(64, 64, {40, 40, 40});
    canvas.AddTexture(12, 3);
    canvas.AddDisk({30.3, 31.6}, 5, 170);
    if (cut) {
      // A bar (25 levels below the background) in front of the bead's left part.
      canvas.FillBox(0, 0, 28, 64, 15);
    }
    const Frame f = canvas.Mono8(2.0, 9);
    Plane p{f.image.data, 64, 64, 64, 1, 255};
    const BackgroundStats bg = EstimateBackground(p, 1);
    EXPECT_NEAR(bg.pixel_noise, 2.0, 0.5);
    BlobDetector det;
    std::vector<Blob> blobs;
    ASSERT_TRUE(det.Detect(p, Rect::Of(p), 100, &blobs).ok());
    ASSERT_EQ(blobs.size(), 1u);
    LocalizerOptions o;
    o.frame_noise = bg.pixel_noise;
    BeadCandidate c;
    EXPECT_EQ(LocalizeBlob(p, blobs[0], o, &c), !cut) << (cut ? "cut" : "whole");
    o.frame_noise = 0;  // Test off: the cut bead is localised, and visibly biased.
    ASSERT_TRUE(LocalizeBlob(p, blobs[0], o, &c));
    if (cut) {
      EXPECT_GT((c.uv - Eigen::Vector2d(30.3, 31.6)).norm(), 0.5);
    } else {
      EXPECT_LT((c.uv - Eigen::Vector2d(30.3, 31.6)).norm(), 0.05);
    }
  }
}

TEST(SubpixelTest, ParseAndCheck) {
  EXPECT_EQ(*ParseLocalizationMethod("Gaussian"), LocalizationMethod::kGaussianFit);
  EXPECT_FALSE(ParseLocalizationMethod("median").ok());
  LocalizerOptions o;
  o.ring_width_px = 0;
  EXPECT_FALSE(o.Check().ok());
}

}  // namespace
}  // namespace plumb::tracker
