// SPDX-License-Identifier: Apache-2.0
// plumb's plane and stereo calibrations against OpenCV's own (cv::calibrateCamera,
// cv::stereoCalibrate) on the same detected corners of OpenCV's sample chessboards, printed
// side by side with their times. Skipped with the reason when opencv-doc is not installed.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <opencv2/calib3d.hpp>

#include "solver/plane/chessboard_detector.h"
#include "solver/plane/opencv_samples_test_util.h"
#include "solver/plane/planar_calibration.h"
#include "solver/plane/stereo_calibration.h"

namespace plumb {
namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Samples {
  ChessboardSpec board;
  ChessboardImages left, right;
};

// Detected once for every test of this file.
const Samples* LoadSamples() {
  static Samples* samples = []() -> Samples* {
    const std::string dir = opencv_samples::SamplesDir();
    if (dir.empty()) return nullptr;
    auto* s = new Samples;
    ChessboardDetectorOptions options;
    auto left = DetectChessboardInFiles(opencv_samples::SampleFiles(dir, "left"), options);
    auto right = DetectChessboardInFiles(opencv_samples::SampleFiles(dir, "right"), options);
    if (!left.ok() || !right.ok()) return nullptr;
    s->board = options.board;
    s->left = std::move(*left);
    s->right = std::move(*right);
    return s;
  }();
  return samples;
}

PlanarCalibrationOptions FullModel() {
  PlanarCalibrationOptions o;
  o.estimate_distortion = {true, true, true, true, true};  // OpenCV's default model.
  return o;
}

PlanarInput Input(const Samples& s, const ChessboardImages& images, const std::string& id) {
  PlanarInput in;
  in.camera = CameraInfo{id, images.width, images.height};
  in.board_points = s.board.BoardPoints();
  for (const PlanarView& v : images.views) {
    if (!v.uv.empty()) in.views.push_back(v);
  }
  return in;
}

struct CvMono {
  cv::Mat k, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  double rms = 0.0;
  double ms = 0.0;
};

CvMono OpenCvCalibrate(const PlanarInput& in, const ChessboardSpec& board) {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  for (const PlanarView& v : in.views) {
    object.push_back(opencv_samples::ObjectPoints(board));
    image.push_back(opencv_samples::ImagePoints(v));
  }
  CvMono out;
  const auto t0 = Clock::now();
  out.rms = cv::calibrateCamera(object, image, cv::Size(in.camera.width, in.camera.height), out.k,
                                out.dist, out.rvecs, out.tvecs);
  out.ms = Ms(t0, Clock::now());
  return out;
}

TEST(OpenCvSamples, PlaneCalibrationAgreesWithCalibrateCamera) {
  const Samples* s = LoadSamples();
  if (s == nullptr) GTEST_SKIP() << "OpenCV's sample chessboards (package opencv-doc) not found";
  for (const auto* side : {&s->left, &s->right}) {
    const PlanarInput in = Input(*s, *side, side == &s->left ? "left" : "right");
    ASSERT_GE(in.views.size(), 10u);
    const auto t0 = Clock::now();
    auto r = CalibratePlanar(in, FullModel());
    const double plumb_ms = Ms(t0, Clock::now());
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ASSERT_TRUE(r->summary.success) << r->summary.message;
    const CvMono cv = OpenCvCalibrate(in, s->board);
    // OpenCV and plumb both report the RMS per point.
    const double plumb_rms = r->rms_px;
    const CameraIntrinsics& k = r->intrinsics;
    std::printf("%s, %zu views        plumb                OpenCV\n", in.camera.id.c_str(),
                in.views.size());
    std::printf("  fx               %12.3f +- %.3f %12.3f\n", k.fx,
                r->covariance.intrinsics_stddev[kFx], cv.k.at<double>(0, 0));
    std::printf("  fy               %12.3f +- %.3f %12.3f\n", k.fy,
                r->covariance.intrinsics_stddev[kFy], cv.k.at<double>(1, 1));
    std::printf("  cx               %12.3f +- %.3f %12.3f\n", k.cx,
                r->covariance.intrinsics_stddev[kCx], cv.k.at<double>(0, 2));
    std::printf("  cy               %12.3f +- %.3f %12.3f\n", k.cy,
                r->covariance.intrinsics_stddev[kCy], cv.k.at<double>(1, 2));
    for (int d = 0; d < 5; ++d) {
      static const char* names[] = {"k1", "k2", "p1", "p2", "k3"};
      std::printf("  %-16s %12.6f +- %.6f %12.6f\n", names[d], k.dist[d],
                  r->covariance.distortion_stddev[d], cv.dist.at<double>(d));
    }
    std::printf("  rms/point px     %12.5f          %12.5f\n", plumb_rms, cv.rms);
    std::printf("  time ms          %12.1f          %12.1f\n", plumb_ms, cv.ms);
    EXPECT_NEAR(plumb_rms / cv.rms, 1.0, 0.03);
    EXPECT_NEAR(k.fx / cv.k.at<double>(0, 0), 1.0, 0.002);
    EXPECT_NEAR(k.fy / cv.k.at<double>(1, 1), 1.0, 0.002);
    // Both are ML estimates of one model on the same corners: they agree within plumb's sd.
    EXPECT_NEAR(k.cx, cv.k.at<double>(0, 2), 3.0 * r->covariance.intrinsics_stddev[kCx]);
    EXPECT_NEAR(k.cy, cv.k.at<double>(1, 2), 3.0 * r->covariance.intrinsics_stddev[kCy]);
  }
}

TEST(OpenCvSamples, StereoCalibrationAgreesWithStereoCalibrate) {
  const Samples* s = LoadSamples();
  if (s == nullptr) GTEST_SKIP() << "OpenCV's sample chessboards (package opencv-doc) not found";
  StereoInput in;
  in.left = CameraInfo{"left", s->left.width, s->left.height};
  in.right = CameraInfo{"right", s->right.width, s->right.height};
  in.board_points = s->board.BoardPoints();
  in.left_views = s->left.views;
  in.right_views = s->right.views;
  StereoCalibrationOptions options;
  options.planar = FullModel();
  const auto t0 = Clock::now();
  auto r = CalibrateStereo(in, options);
  const double plumb_ms = Ms(t0, Clock::now());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->summary.success) << r->summary.message;

  // OpenCV on the pairs where both found the board, from its own mono calibrations.
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> il, ir;
  for (size_t i = 0; i < in.left_views.size(); ++i) {
    if (in.left_views[i].uv.empty() || in.right_views[i].uv.empty()) continue;
    object.push_back(opencv_samples::ObjectPoints(s->board));
    il.push_back(opencv_samples::ImagePoints(in.left_views[i]));
    ir.push_back(opencv_samples::ImagePoints(in.right_views[i]));
  }
  const cv::Size size(in.left.width, in.left.height);
  const auto t1 = Clock::now();
  cv::Mat kl, dl, kr, dr, rot, t, e, f;
  std::vector<cv::Mat> rv, tv;
  cv::calibrateCamera(object, il, size, kl, dl, rv, tv);
  cv::calibrateCamera(object, ir, size, kr, dr, rv, tv);
  const double cv_rms = cv::stereoCalibrate(object, il, ir, kl, dl, kr, dr, size, rot, t, e, f,
                                            cv::CALIB_USE_INTRINSIC_GUESS);
  const double cv_ms = Ms(t1, Clock::now());
  const double cv_baseline = cv::norm(t);
  std::printf("stereo, %d pairs       plumb                OpenCV\n", r->num_pairs_both);
  std::printf("  baseline m       %12.6f +- %.6f %12.6f\n", r->baseline_m, r->baseline_stddev_m,
              cv_baseline);
  std::printf("  t_s              [%.5f %.5f %.5f]   [%.5f %.5f %.5f]\n",
              r->right_from_left.translation.x(), r->right_from_left.translation.y(),
              r->right_from_left.translation.z(), t.at<double>(0), t.at<double>(1),
              t.at<double>(2));
  std::printf("  left fx, right fx %11.3f %9.3f   %11.3f %9.3f\n", r->left.fx, r->right.fx,
              kl.at<double>(0, 0), kr.at<double>(0, 0));
  std::printf("  rms/point px     %12.5f          %12.5f\n", r->rms_px, cv_rms);
  std::printf("  time ms          %12.1f          %12.1f\n", plumb_ms, cv_ms);
  EXPECT_NEAR(r->baseline_m / cv_baseline, 1.0, 0.005);
  cv::Mat rot_plumb(3, 3, CV_64F);
  const Eigen::Matrix3d rs = r->right_from_left.RotationMatrix();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) rot_plumb.at<double>(i, j) = rs(i, j);
  }
  const double angle = std::acos(std::min(1.0, (cv::trace(rot_plumb.t() * rot)[0] - 1.0) / 2.0));
  EXPECT_LT(angle, 0.002) << "relative rotations differ by " << angle << " rad";
}

}  // namespace
}  // namespace plumb
