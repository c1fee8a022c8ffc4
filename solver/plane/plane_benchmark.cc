// SPDX-License-Identifier: Apache-2.0
// Time of plumb's plane and stereo calibrations against OpenCV's cv::calibrateCamera and
// cv::stereoCalibrate on the same corners of OpenCV's sample chessboards (opencv-doc), with the
// distortion model k1 k2 p1 p2 k3 of OpenCV's default. Corner detection is timed apart.
// Run: build/solver/plane_benchmark (it says so and does nothing without opencv-doc).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <opencv2/calib3d.hpp>

#include "solver/plane/chessboard_detector.h"
#include "solver/plane/opencv_samples_test_util.h"
#include "solver/plane/planar_calibration.h"
#include "solver/plane/stereo_calibration.h"

namespace plumb {
namespace {

struct Data {
  ChessboardSpec board;
  ChessboardImages left, right;
  std::vector<std::string> left_files;
};

const Data* Samples() {
  static const Data* data = []() -> const Data* {
    const std::string dir = opencv_samples::SamplesDir();
    if (dir.empty()) return nullptr;
    auto* d = new Data;
    d->left_files = opencv_samples::SampleFiles(dir, "left");
    auto l = DetectChessboardInFiles(d->left_files, {});
    auto r = DetectChessboardInFiles(opencv_samples::SampleFiles(dir, "right"), {});
    if (!l.ok() || !r.ok()) return nullptr;
    d->left = *l;
    d->right = *r;
    return d;
  }();
  return data;
}

PlanarInput LeftInput(const Data& d) {
  PlanarInput in;
  in.camera = CameraInfo{"left", d.left.width, d.left.height};
  in.board_points = d.board.BoardPoints();
  for (const PlanarView& v : d.left.views) {
    if (!v.uv.empty()) in.views.push_back(v);
  }
  return in;
}

void BM_DetectCorners(benchmark::State& state) {
  const Data* d = Samples();
  if (d == nullptr) return state.SkipWithError("opencv-doc samples not found");
  for (auto _ : state) benchmark::DoNotOptimize(DetectChessboardInFiles(d->left_files, {}));
  state.SetLabel(std::to_string(d->left_files.size()) + " images");
}

void BM_PlumbCalibratePlane(benchmark::State& state) {
  const Data* d = Samples();
  if (d == nullptr) return state.SkipWithError("opencv-doc samples not found");
  const PlanarInput in = LeftInput(*d);
  PlanarCalibrationOptions options;
  options.estimate_distortion = {true, true, true, true, true};
  for (auto _ : state) benchmark::DoNotOptimize(CalibratePlanar(in, options));
}

void BM_PlumbCalibratePlaneAutoModel(benchmark::State& state) {
  const Data* d = Samples();
  if (d == nullptr) return state.SkipWithError("opencv-doc samples not found");
  const PlanarInput in = LeftInput(*d);
  PlanarCalibrationOptions options;
  options.estimate_distortion = {true, true, true, true, false};
  options.select_distortion = true;
  for (auto _ : state) benchmark::DoNotOptimize(CalibratePlanar(in, options));
}

void BM_OpenCvCalibrateCamera(benchmark::State& state) {
  const Data* d = Samples();
  if (d == nullptr) return state.SkipWithError("opencv-doc samples not found");
  const PlanarInput in = LeftInput(*d);
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  for (const PlanarView& v : in.views) {
    object.push_back(opencv_samples::ObjectPoints(d->board));
    image.push_back(opencv_samples::ImagePoints(v));
  }
  for (auto _ : state) {
    cv::Mat k, dist;
    std::vector<cv::Mat> rv, tv;
    benchmark::DoNotOptimize(cv::calibrateCamera(
        object, image, cv::Size(in.camera.width, in.camera.height), k, dist, rv, tv));
  }
}

void BM_PlumbCalibrateStereo(benchmark::State& state) {
  const Data* d = Samples();
  if (d == nullptr) return state.SkipWithError("opencv-doc samples not found");
  StereoInput in;
  in.left = CameraInfo{"left", d->left.width, d->left.height};
  in.right = CameraInfo{"right", d->right.width, d->right.height};
  in.board_points = d->board.BoardPoints();
  in.left_views = d->left.views;
  in.right_views = d->right.views;
  StereoCalibrationOptions options;
  options.planar.estimate_distortion = {true, true, true, true, true};
  for (auto _ : state) benchmark::DoNotOptimize(CalibrateStereo(in, options));
}

void BM_OpenCvStereoCalibrate(benchmark::State& state) {
  const Data* d = Samples();
  if (d == nullptr) return state.SkipWithError("opencv-doc samples not found");
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> il, ir;
  for (size_t i = 0; i < d->left.views.size(); ++i) {
    if (d->left.views[i].uv.empty() || d->right.views[i].uv.empty()) continue;
    object.push_back(opencv_samples::ObjectPoints(d->board));
    il.push_back(opencv_samples::ImagePoints(d->left.views[i]));
    ir.push_back(opencv_samples::ImagePoints(d->right.views[i]));
  }
  const cv::Size size(d->left.width, d->left.height);
  for (auto _ : state) {
    // Both mono calibrations and the joint refinement, as plumb does.
    cv::Mat kl, dl, kr, dr, r, t, e, f;
    std::vector<cv::Mat> rv, tv;
    cv::calibrateCamera(object, il, size, kl, dl, rv, tv);
    cv::calibrateCamera(object, ir, size, kr, dr, rv, tv);
    benchmark::DoNotOptimize(cv::stereoCalibrate(object, il, ir, kl, dl, kr, dr, size, r, t, e, f,
                                                 cv::CALIB_USE_INTRINSIC_GUESS));
  }
}

BENCHMARK(BM_DetectCorners)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlumbCalibratePlane)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlumbCalibratePlaneAutoModel)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenCvCalibrateCamera)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlumbCalibrateStereo)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenCvStereoCalibrate)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace plumb

BENCHMARK_MAIN();
