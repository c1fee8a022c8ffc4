// SPDX-License-Identifier: Apache-2.0
// Tests of the blob detector: every row scanner finds the same runs, components agree with
// OpenCV's connectedComponentsWithStats, the filters and the background estimate work.
#include "solver/tracker/blob_detector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <random>

#include "solver/tracker/tracker_test_util.h"

namespace plumb::tracker {
namespace {

Plane PlaneOf(const std::vector<uint8_t>& px, int w, int h, int stride) {
  Plane p;
  p.data = px.data();
  p.width = w;
  p.height = h;
  p.stride_bytes = stride;
  return p;
}

// Random sparse blobs of random shapes on a noisy background, odd width (tails of every
// SIMD block size), a stride larger than the row.
std::vector<uint8_t> RandomImage(int w, int h, int stride, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> bg(0, 60);
  std::vector<uint8_t> px(static_cast<size_t>(stride) * h, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < stride; ++x) px[static_cast<size_t>(y) * stride + x] = bg(rng);
  }
  std::uniform_int_distribution<int> cx(0, w - 1), cy(0, h - 1), rr(0, 12), val(100, 255);
  for (int b = 0; b < 60; ++b) {
    const int x0 = cx(rng), y0 = cy(rng), r = rr(rng), v = val(rng);
    for (int y = std::max(0, y0 - r); y <= std::min(h - 1, y0 + r); ++y) {
      for (int x = std::max(0, x0 - 2 * r); x <= std::min(w - 1, x0 + 2 * r); ++x) {
        if ((x - x0) * (x - x0) / 4 + (y - y0) * (y - y0) <= r * r) {
          px[static_cast<size_t>(y) * stride + x] = static_cast<uint8_t>(v);
        }
      }
    }
  }
  // Long runs across many SIMD blocks and whole rows.
  for (int x = 0; x < w; ++x) px[static_cast<size_t>(h / 2) * stride + x] = 250;
  return px;
}

std::vector<Blob> DetectAll(const Plane& plane, int threshold) {
  DetectorOptions o;
  o.min_area_px = 1;
  o.max_area_px = 1 << 30;
  o.min_roundness = 0;
  o.reject_border_blobs = false;
  BlobDetector det(o);
  std::vector<Blob> blobs;
  EXPECT_TRUE(det.Detect(plane, Rect::Of(plane), threshold, &blobs).ok());
  std::sort(blobs.begin(), blobs.end(), [](const Blob& a, const Blob& b) {
    return std::make_pair(a.bbox.y0, a.bbox.x0) < std::make_pair(b.bbox.y0, b.bbox.x0);
  });
  return blobs;
}

TEST(BlobDetectorTest, EveryRowScannerAgreesWithOpenCvComponents) {
  const int w = 517, h = 203, stride = 544;
  const auto px = RandomImage(w, h, stride, 7);
  const Plane plane = PlaneOf(px, w, h, stride);
  const int threshold = 100;

  const cv::Mat img(h, w, CV_8UC1, const_cast<uint8_t*>(px.data()), stride);
  cv::Mat bin, labels, stats, centroids;
  cv::threshold(img, bin, threshold - 1, 255, cv::THRESH_BINARY);
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  std::vector<std::pair<int, Eigen::Vector2d>> cv_blobs;
  for (int i = 1; i < n; ++i) {
    cv_blobs.emplace_back(stats.at<int>(i, cv::CC_STAT_AREA),
                          Eigen::Vector2d(centroids.at<double>(i, 0), centroids.at<double>(i, 1)));
  }
  const std::string original = RowScannerName();
  for (const std::string scanner : {"scalar", "sse2", "avx2"}) {
    if (!SetRowScanner(scanner)) {
      std::printf("scanner %s not available on this CPU\n", scanner.c_str());
      continue;
    }
    const auto blobs = DetectAll(plane, threshold);
    ASSERT_EQ(blobs.size(), cv_blobs.size()) << scanner;
    // Match by centroid: every OpenCV component has one of ours with the same area.
    for (const auto& [area, c] : cv_blobs) {
      bool found = false;
      for (const Blob& b : blobs) {
        if ((b.centroid - c).norm() < 1e-9 && b.area == area) found = true;
      }
      EXPECT_TRUE(found) << scanner << ": component of area " << area << " at " << c.transpose();
    }
  }
  ASSERT_TRUE(SetRowScanner(original));
}

TEST(BlobDetectorTest, Mono16AgreesWithMono8) {
  const int w = 301, h = 97;
  const auto px8 = RandomImage(w, h, w, 11);
  std::vector<uint16_t> px16(px8.size());
  for (size_t i = 0; i < px8.size(); ++i) px16[i] = static_cast<uint16_t>(px8[i] * 257);
  Plane p16;
  p16.data = reinterpret_cast<const uint8_t*>(px16.data());
  p16.width = w;
  p16.height = h;
  p16.stride_bytes = 2 * w;
  p16.bytes_per_sample = 2;
  p16.max_value = 65535;
  const auto a = DetectAll(PlaneOf(px8, w, h, w), 120);
  const auto b = DetectAll(p16, 120 * 257);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].area, b[i].area);
    EXPECT_NEAR((a[i].centroid - b[i].centroid).norm(), 0.0, 1e-12);
  }
}

// Search squares of the tracker are short rows: every width from 1 to 100 (the SIMD scanners'
// overlapping tail loads) at several offsets gives the same blobs with every scanner.
TEST(BlobDetectorTest, EveryRowScannerAgreesOnNarrowRois) {
  const int w = 300, h = 60, stride = 320;
  const auto px = RandomImage(w, h, stride, 11);
  const Plane plane = PlaneOf(px, w, h, stride);
  DetectorOptions o;
  o.min_area_px = 1;
  o.max_area_px = 1 << 30;
  o.min_roundness = 0;
  o.reject_border_blobs = false;
  BlobDetector det(o);
  const std::string original = RowScannerName();
  int compared = 0;
  for (int width = 1; width <= 100; ++width) {
    for (const int x0 : {0, 7, 131, w - width}) {
      const Rect roi{x0, 3, x0 + width, h - 2};
      ASSERT_TRUE(SetRowScanner("scalar"));
      std::vector<Blob> ref;
      ASSERT_TRUE(det.Detect(plane, roi, 100, &ref).ok());
      for (const std::string scanner : {"sse2", "avx2"}) {
        if (!SetRowScanner(scanner)) continue;
        std::vector<Blob> got;
        ASSERT_TRUE(det.Detect(plane, roi, 100, &got).ok());
        ASSERT_EQ(got.size(), ref.size()) << scanner << " width " << width << " x0 " << x0;
        for (size_t i = 0; i < ref.size(); ++i) {
          EXPECT_EQ(got[i].area, ref[i].area) << scanner << " width " << width << " x0 " << x0;
          EXPECT_EQ(got[i].centroid, ref[i].centroid) << scanner << " width " << width;
        }
        compared += static_cast<int>(ref.size());
      }
    }
  }
  EXPECT_GT(compared, 1000);  // The squares held blobs to compare.
  ASSERT_TRUE(SetRowScanner(original));
}

TEST(BlobDetectorTest, RoiFindsOnlyWhatIsInside) {
  testing::Canvas canvas(200, 100, {10, 10, 10});
  canvas.AddDisk({50.3, 40.7}, 4, 200);
  canvas.AddDisk({150.2, 60.1}, 4, 200);
  const Frame f = canvas.Mono8(0, 1);
  Plane p;
  p.data = f.image.data;
  p.width = 200;
  p.height = 100;
  p.stride_bytes = f.image.stride_bytes;
  BlobDetector det;
  std::vector<Blob> blobs;
  ASSERT_TRUE(det.Detect(p, Rect{30, 20, 70, 60}, 100, &blobs).ok());
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].centroid.x(), 50.3, 0.3);
  EXPECT_FALSE(blobs[0].touches_roi);
  // A rectangle outside the image is empty, not an error.
  ASSERT_TRUE(det.Detect(p, Rect{-50, -50, -10, -10}, 100, &blobs).ok());
  EXPECT_TRUE(blobs.empty());
}

TEST(BlobDetectorTest, FiltersAreaRoundnessAndBorder) {
  testing::Canvas canvas(300, 120, {10, 10, 10});
  canvas.AddDisk({40, 60}, 4, 200);    // A bead.
  canvas.AddDisk({90, 60}, 0.6, 200);  // Too small.
  canvas.AddDisk({160, 60}, 25, 200);  // Too large.
  canvas.AddDisk({298, 60}, 4, 200);   // Cut by the border.
  for (int x = 200; x < 260; ++x) canvas.AddDisk({static_cast<double>(x), 30.0}, 1.0, 200);
  const Frame f = canvas.Mono8(0, 1);
  Plane p;
  p.data = f.image.data;
  p.width = 300;
  p.height = 120;
  p.stride_bytes = f.image.stride_bytes;
  DetectorOptions o;
  o.min_area_px = 5;
  o.max_area_px = 400;
  BlobDetector det(o);
  std::vector<Blob> blobs;
  ASSERT_TRUE(det.Detect(p, Rect::Of(p), 100, &blobs).ok());
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].centroid.x(), 40, 0.05);
  EXPECT_GT(blobs[0].roundness, 0.9);
  EXPECT_EQ(det.counts().too_small, 1);
  EXPECT_EQ(det.counts().too_large, 1);
  EXPECT_EQ(det.counts().on_border, 1);
  EXPECT_EQ(det.counts().not_round, 1);
}

TEST(BlobDetectorTest, ClutteredFrameIsRefusedNotCrashed) {
  std::vector<uint8_t> px(64 * 64);
  for (size_t i = 0; i < px.size(); ++i) px[i] = (i % 2) ? 255 : 0;  // One run per pixel pair.
  DetectorOptions o;
  o.max_runs = 100;
  BlobDetector det(o);
  std::vector<Blob> blobs;
  const Status s = det.Detect(PlaneOf(px, 64, 64, 64), Rect{0, 0, 64, 64}, 128, &blobs);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("cluttered"), std::string::npos);
}

TEST(BlobDetectorTest, BackgroundAndAutomaticThreshold) {
  testing::Canvas canvas(640, 480, {40, 40, 40});
  for (int i = 0; i < 10; ++i) canvas.AddDisk({50.0 + 50 * i, 200.0}, 4, 150);
  const Frame f = canvas.Mono8(3.0, 5);
  Plane p;
  p.data = f.image.data;
  p.width = 640;
  p.height = 480;
  p.stride_bytes = 640;
  const BackgroundStats bg = EstimateBackground(p);
  EXPECT_NEAR(bg.level, 40, 1.0);
  EXPECT_NEAR(bg.noise, 3.0, 0.6);
  DetectorOptions o;
  const int t = ThresholdFor(p, bg, o);
  EXPECT_GE(t, 40 + 18);
  EXPECT_LE(t, 40 + 30);
  o.threshold = 99;
  EXPECT_EQ(ThresholdFor(p, bg, o), 99);
}

TEST(BlobDetectorTest, OptionsCheck) {
  DetectorOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.max_area_px = 1;
  EXPECT_FALSE(o.Check().ok());
  o = DetectorOptions{};
  o.min_roundness = 1.5;
  EXPECT_FALSE(o.Check().ok());
}

}  // namespace
}  // namespace plumb::tracker
