// SPDX-License-Identifier: Apache-2.0
// Chessboard corners with OpenCV (see chessboard_detector.h).
#include "solver/plane/chessboard_detector.h"

#include <glob.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace plumb {

Status ChessboardSpec::Check() const {
  if (columns < 2 || rows < 2) {
    return InvalidArgument("the board needs at least 2 x 2 inner corners, got " +
                           std::to_string(columns) + "x" + std::to_string(rows));
  }
  if (!(square_m > 0.0) || !std::isfinite(square_m)) {
    return InvalidArgument("the square size must be a positive number of metres");
  }
  return Status::Ok();
}

std::vector<Eigen::Vector2d> ChessboardSpec::BoardPoints() const {
  std::vector<Eigen::Vector2d> points;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) points.emplace_back(c * square_m, r * square_m);
  }
  return points;
}

StatusOr<ChessboardSpec> ParseChessboardSpec(const std::string& size, double square_m) {
  ChessboardSpec spec;
  const size_t x = size.find_first_of("xX");
  auto parse = [](const std::string& s, int* v) {
    if (s.empty() || s.size() > 6) return false;
    for (char ch : s) {
      if (ch < '0' || ch > '9') return false;
    }
    *v = std::atoi(s.c_str());
    return true;
  };
  if (x == std::string::npos || !parse(size.substr(0, x), &spec.columns) ||
      !parse(size.substr(x + 1), &spec.rows)) {
    return InvalidArgument("board size '" + size +
                           "': expected COLUMNSxROWS of inner corners, e.g. 9x6");
  }
  spec.square_m = square_m;
  PLUMB_RETURN_IF_ERROR(spec.Check().WithContext("board size '" + size + "'"));
  return spec;
}

Status ChessboardDetectorOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(board.Check());
  if (subpixel_half_window < 1) return InvalidArgument("subpixel_half_window must be >= 1");
  if (subpixel_iterations < 1) return InvalidArgument("subpixel_iterations must be >= 1");
  if (!(subpixel_epsilon > 0.0)) return InvalidArgument("subpixel_epsilon must be > 0");
  return Status::Ok();
}

StatusOr<ChessboardDetection> DetectChessboard(const cv::Mat& image,
                                               const ChessboardDetectorOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    return InvalidArgument("chessboard detection needs an 8-bit grey or BGR image");
  }
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  const cv::Size pattern(options.board.columns, options.board.rows);
  std::vector<cv::Point2f> corners;
  ChessboardDetection out;
  if (options.method == ChessboardMethod::kSectorBased) {
    out.found = cv::findChessboardCornersSB(
        grey, pattern, corners,
        cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
  } else {
    out.found = cv::findChessboardCorners(
        grey, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (out.found) {
      const int w = options.subpixel_half_window;
      cv::cornerSubPix(grey, corners, cv::Size(w, w), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS,
                                        options.subpixel_iterations, options.subpixel_epsilon));
    }
  }
  if (!out.found || static_cast<int>(corners.size()) != options.board.NumCorners()) {
    out.found = false;
    return out;
  }
  for (const cv::Point2f& p : corners) out.corners.emplace_back(p.x, p.y);
  return out;
}

StatusOr<ChessboardImages> DetectChessboardInFiles(const std::vector<std::string>& files,
                                                   const ChessboardDetectorOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  if (files.empty()) return InvalidArgument("no image to detect the chessboard in");
  ChessboardImages out;
  std::string first;
  for (const std::string& file : files) {
    const cv::Mat image = cv::imread(file, cv::IMREAD_GRAYSCALE);
    if (image.empty()) return IoError(file + ": cannot be read as an image");
    if (out.files.empty()) {
      out.width = image.cols;
      out.height = image.rows;
      first = file;
    } else if (image.cols != out.width || image.rows != out.height) {
      return InvalidArgument(file + ": the image is " + std::to_string(image.cols) + "x" +
                             std::to_string(image.rows) + " but " + first + " is " +
                             std::to_string(out.width) + "x" + std::to_string(out.height) +
                             ": one camera's images must all have the same size");
    }
    StatusOr<ChessboardDetection> d = DetectChessboard(image, options);
    if (!d.ok()) return d.status().WithContext(file);
    out.files.push_back(file);
    out.found.push_back(d->found);
    PlanarView view;
    view.name = file;
    if (d->found) {
      for (int k = 0; k < options.board.NumCorners(); ++k) view.point_ids.push_back(k);
      view.uv = d->corners;
    } else {
      out.not_found.push_back(file);
    }
    out.views.push_back(std::move(view));
    ++out.summary.iterations;
  }
  const int found = static_cast<int>(files.size() - out.not_found.size());
  out.summary.success = found > 0;
  out.summary.message = "board " + std::to_string(options.board.columns) + "x" +
                        std::to_string(options.board.rows) + " found in " + std::to_string(found) +
                        " of " + std::to_string(files.size()) + " images";
  return out;
}

StatusOr<std::vector<std::string>> ExpandFilePattern(const std::string& pattern) {
  glob_t g{};
  const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
  std::vector<std::string> files;
  if (rc == 0) {
    for (size_t i = 0; i < g.gl_pathc; ++i) files.emplace_back(g.gl_pathv[i]);
  }
  ::globfree(&g);
  if (rc == GLOB_NOMATCH || files.empty()) {
    return NotFound("no file matches '" + pattern + "'");
  }
  if (rc != 0) return IoError("cannot expand '" + pattern + "'");
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace plumb
