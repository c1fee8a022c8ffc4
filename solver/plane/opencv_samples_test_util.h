// SPDX-License-Identifier: Apache-2.0
// Where the tests and benchmarks find OpenCV's sample chessboards (Debian's opencv-doc:
// left01.jpg ... right14.jpg, 9 x 6 inner corners; left10/right10 are missing in 4.6), and the
// calibration of their corners by OpenCV itself, the peer plumb is compared with.
#pragma once

#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <string>
#include <vector>

#include "solver/plane/chessboard_detector.h"

namespace plumb::opencv_samples {

// $PLUMB_OPENCV_SAMPLES, else Debian's opencv-doc folder; "" when it has no left01.jpg.
inline std::string SamplesDir() {
  namespace fs = std::filesystem;
  const char* env = std::getenv("PLUMB_OPENCV_SAMPLES");
  for (const std::string& dir :
       {std::string(env ? env : ""), std::string("/usr/share/doc/opencv-doc/examples/data")}) {
    if (!dir.empty() && fs::exists(fs::path(dir) / "left01.jpg")) return dir;
  }
  return "";
}

// The sample files of one side ("left" or "right") that exist, in name order.
inline std::vector<std::string> SampleFiles(const std::string& dir, const std::string& side) {
  std::vector<std::string> files;
  for (int i = 1; i <= 14; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%s%02d.jpg", side.c_str(), i);
    const std::string path = dir + "/" + name;
    if (std::filesystem::exists(path)) files.push_back(path);
  }
  return files;
}

inline std::vector<cv::Point3f> ObjectPoints(const ChessboardSpec& board) {
  std::vector<cv::Point3f> pts;
  for (const Eigen::Vector2d& p : board.BoardPoints()) {
    pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.0f);
  }
  return pts;
}

inline std::vector<cv::Point2f> ImagePoints(const PlanarView& view) {
  std::vector<cv::Point2f> pts;
  for (const Eigen::Vector2d& p : view.uv) {
    pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  return pts;
}

// RMS image distance per point (OpenCV's definition: sqrt(sum |r|^2 / points)) of a camera
// and its poses on the views.
inline double PerPointRms(const std::vector<std::vector<cv::Point3f>>& object,
                          const std::vector<std::vector<cv::Point2f>>& image, const cv::Mat& k,
                          const cv::Mat& dist, const std::vector<cv::Mat>& rvecs,
                          const std::vector<cv::Mat>& tvecs) {
  double sum = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < object.size(); ++i) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object[i], rvecs[i], tvecs[i], k, dist, projected);
    for (size_t j = 0; j < projected.size(); ++j) {
      const cv::Point2f d = projected[j] - image[i][j];
      sum += d.x * d.x + d.y * d.y;
      ++n;
    }
  }
  return std::sqrt(sum / n);
}

}  // namespace plumb::opencv_samples
