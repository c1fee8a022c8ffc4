// SPDX-License-Identifier: Apache-2.0
// Blob detection on the tracker's score plane: a threshold, SIMD row scanning that skips empty
// blocks, run-length connected components (8-connectivity) and per-blob area, bounding box,
// centroid and roundness, filtered by size, roundness and contact with the image border.
//
// Thread safety: a BlobDetector owns its scratch buffers; use one per thread (per camera).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "solver/status.h"
#include "solver/tracker/score_image.h"

namespace plumb::tracker {

// A rectangle of pixels, half-open: x in [x0, x1), y in [y0, y1).
struct Rect {
  int x0 = 0;
  int y0 = 0;
  int x1 = 0;
  int y1 = 0;

  int Width() const { return x1 - x0; }
  int Height() const { return y1 - y0; }
  bool Empty() const { return x1 <= x0 || y1 <= y0; }
  Rect Intersect(const Rect& o) const;
  static Rect Of(const Plane& plane) { return Rect{0, 0, plane.width, plane.height}; }
};

struct DetectorOptions {
  // Absolute threshold in score units (8-bit scale: 0..255; MONO16 planes scale it by 257).
  // 0 = automatic per full frame: background level + max(threshold_sigmas * noise,
  // min_contrast), from a sparse sample of the frame.
  int threshold = 0;
  double threshold_sigmas = 6.0;
  double min_contrast = 24.0;  // 8-bit score units.
  // Blob size in pixels at or above the threshold, inclusive.
  int min_area_px = 3;
  int max_area_px = 20000;
  // sqrt(smallest / largest eigenvalue) of the blob's second moments: 1 for a disk, 0 for a
  // line. Motion blur stretches beads, so the default is permissive.
  double min_roundness = 0.35;
  // Blobs touching the image border are cut: their centre is biased, so they are dropped.
  bool reject_border_blobs = true;
  // A frame with more runs than this (threshold far too low, a flash) is refused as cluttered.
  int max_runs = 200000;

  Status Check() const;
};

// Robust level and spread of the background of a plane (median, 1.4826 * MAD), in score units,
// from every `step`-th pixel of every `step`-th row.
struct BackgroundStats {
  double level = 0.0;
  double noise = 0.0;
  // Sensor noise alone: 1.4826 * median |I(x+1, y) - I(x, y)| / sqrt(2), which smooth texture
  // and vignetting do not inflate.
  double pixel_noise = 0.0;
  // 16-bit planes: the largest sample of the whole plane, which tells the bit depth of the data
  // (a 12-bit camera in a 16-bit container). 0 for 8-bit planes.
  int peak = 0;
};
BackgroundStats EstimateBackground(const Plane& plane, int step = 4);
// The threshold for a plane: options.threshold when set, else the automatic rule; in
// [1, plane.max_value]. 8-bit units scale to 16-bit planes by the data's bit depth (from
// background.peak): x257 for full 16-bit data, x16.06 for 12-bit data.
int ThresholdFor(const Plane& plane, const BackgroundStats& background,
                 const DetectorOptions& options);

struct Blob {
  int area = 0;                    // Pixels at or above the threshold.
  Eigen::Vector2d centroid{0, 0};  // Mean position of those pixels (OpenCV pixel convention).
  Rect bbox;                       // Bounding box of those pixels (half-open).
  double roundness = 0.0;          // See DetectorOptions::min_roundness.
  bool touches_border = false;     // Touches the image border.
  bool touches_roi = false;        // Touches the border of the searched rectangle.
};

// Why blobs were dropped in the last Detect() call.
struct DetectionCounts {
  int components = 0;
  int too_small = 0;
  int too_large = 0;
  int not_round = 0;
  int on_border = 0;
  int runs = 0;
};

// Which row scanner is in use: "avx2", "sse2" or "scalar" (chosen once at start-up from the CPU,
// overridable for benchmarks and tests).
const char* RowScannerName();
// Forces a scanner ("avx2", "sse2", "scalar"); false when the CPU lacks it.
bool SetRowScanner(const std::string& name);

class BlobDetector {
 public:
  explicit BlobDetector(DetectorOptions options = {}) : options_(options) {}

  const DetectorOptions& options() const { return options_; }
  void set_options(const DetectorOptions& options) { options_ = options; }

  // Finds the blobs of samples >= threshold inside `roi` (clipped to the plane), filtered by the
  // options. FailedPrecondition when the frame is too cluttered (max_runs).
  Status Detect(const Plane& plane, const Rect& roi, int threshold, std::vector<Blob>* blobs);

  const DetectionCounts& counts() const { return counts_; }

 private:
  struct Run {
    int y;
    int x0;
    int x1;  // Inclusive.
    int parent;
  };
  int Find(int i);
  // Pass 1: the runs of each row of `roi` (clipped) at `threshold`, linked to the overlapping
  // runs of the previous row (union-find in runs_). FailedPrecondition past max_runs.
  Status LabelRuns(const Plane& plane, const Rect& roi, int threshold);
  // Pass 2: the moments of each component of runs_ into moments_.
  void SumMoments();
  // Pass 3: moments_ -> the blobs that pass the options' filters (counting the others).
  void FilterBlobs(const Plane& plane, const Rect& roi, std::vector<Blob>* blobs);

  DetectorOptions options_;
  DetectionCounts counts_;
  std::vector<Run> runs_;
  std::vector<int32_t> row_scratch_;
  std::vector<int> blob_of_root_;
  struct Moments {
    double n, sx, sy, sxx, syy, sxy;
    int x0, y0, x1, y1;
  };
  std::vector<Moments> moments_;
};

}  // namespace plumb::tracker
