// SPDX-License-Identifier: Apache-2.0
// Chessboard corner detection for the plane-based calibrations, with OpenCV's detectors
// (cv::findChessboardCorners + cv::cornerSubPix, or cv::findChessboardCornersSB), as the tracker
// detects beads. Corners are in OpenCV's pixel convention (the centre of the top-left pixel is
// (0, 0)), which is plumb's. Point k of the board is corner (k % columns, k / columns) at
// (X, Y) = square * (k % columns, k / columns) on the board's Z = 0 plane, the order in which
// OpenCV reports the corners.
#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "solver/plane/planar_calibration.h"
#include "solver/status.h"

namespace plumb {

struct ChessboardSpec {
  int columns = 9;  // Inner corners per row (OpenCV's pattern width).
  int rows = 6;     // Inner corners per column.
  double square_m = 0.025;

  Status Check() const;
  int NumCorners() const { return columns * rows; }
  std::vector<Eigen::Vector2d> BoardPoints() const;
};

// "9x6" (inner corners, columns x rows) and the square side in metres. InvalidArgument with the
// text when it is malformed.
StatusOr<ChessboardSpec> ParseChessboardSpec(const std::string& size, double square_m);

enum class ChessboardMethod {
  kClassic,      // cv::findChessboardCorners (adaptive threshold) + cv::cornerSubPix.
  kSectorBased,  // cv::findChessboardCornersSB (sub-pixel by itself).
};

struct ChessboardDetectorOptions {
  ChessboardSpec board;
  ChessboardMethod method = ChessboardMethod::kClassic;
  int subpixel_half_window = 11;  // cornerSubPix window (2 n + 1 pixels), kClassic only.
  int subpixel_iterations = 30;
  double subpixel_epsilon = 1e-3;  // Pixels.

  Status Check() const;
};

struct ChessboardDetection {
  bool found = false;
  std::vector<Eigen::Vector2d> corners;  // NumCorners() when found, board order.
};

// Detects the board in an 8-bit grey or BGR image.
StatusOr<ChessboardDetection> DetectChessboard(const cv::Mat& image,
                                               const ChessboardDetectorOptions& options);

struct ChessboardImagesSummary {
  bool success = false;     // The board was found in at least one image.
  int iterations = 0;       // Images read.
  double final_cost = 0.0;  // Unused: 0.
  std::string message;
};

struct ChessboardImages {
  int width = 0;  // Every image has this size.
  int height = 0;
  std::vector<std::string> files;  // In the order given.
  std::vector<bool> found;         // Per file.
  // One view per file, named by the file (no point where the board was not found).
  std::vector<PlanarView> views;
  std::vector<std::string> not_found;  // Files where the board was not found.
  ChessboardImagesSummary summary;
};

// Reads and detects every file. Errors: an unreadable image (IoError naming it), images of
// different sizes (InvalidArgument naming the file and both sizes), no file.
StatusOr<ChessboardImages> DetectChessboardInFiles(const std::vector<std::string>& files,
                                                   const ChessboardDetectorOptions& options);

// The files matching a shell pattern ('DIR/*.jpg'), sorted by name; NotFound when none does.
StatusOr<std::vector<std::string>> ExpandFilePattern(const std::string& pattern);

}  // namespace plumb
