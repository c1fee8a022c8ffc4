// SPDX-License-Identifier: Apache-2.0
// `plumb calibrate-plane`: chessboard images of one camera -> CALIB.json (seed section 2.4).
// Thin wiring over solver/plane.
#include <glog/logging.h>

#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "solver/io/calibration_json.h"
#include "solver/plane/chessboard_detector.h"
#include "solver/plane/planar_calibration.h"
#include "tools/cli.h"
#include "tools/target_cli.h"

namespace plumb {
namespace {

constexpr char kDescription[] =
    "plumb calibrate-plane --images 'DIR/*.jpg' --board 9x6 --square 0.025 --out CALIB.json\n\n"
    "Calibrates one camera from images of a chessboard (Zhang's plane-based method): corners\n"
    "by OpenCV, a homography per image, the closed form, the maximum-likelihood refinement\n"
    "with distortion, the covariance. Images where the board is not found are listed and\n"
    "skipped. CALIB.json has one camera; the world frame is that camera's frame.";

int Fail(const std::string& message, int code = 1) {
  std::fprintf(stderr, "plumb calibrate-plane: %s\n", message.c_str());
  return code;
}

int RunCalibratePlane(const std::vector<std::string>& args) {
  cli::Parser parser(
      "calibrate-plane", kDescription,
      "exit status: 0 calibrated, 1 bad input or a camera that cannot be calibrated, 2 usage");
  PlanarCalibrationOptions options;
  std::string images_pattern;
  std::string camera_id = "cam0";
  cli::DetectorFlags board;
  cli::TargetFlags target;
  parser.app()
      .add_option("--images", images_pattern, "the images (quote the pattern); all of one size")
      ->required();
  board.Add(parser.app());
  parser.app().add_option("--camera-id", camera_id, "the camera's id in CALIB.json");
  target.Add(parser.app(), options);
  if (std::optional<int> code = parser.Parse(args)) return *code;
  if (std::string e = target.Apply(&options); !e.empty()) return parser.UsageError(e);
  StatusOr<ChessboardDetectorOptions> detector = board.Read();
  if (!detector.ok()) return parser.UsageError(detector.status().message());
  if (Status s = options.Check(); !s.ok()) return Fail(s.message(), 2);
  FLAGS_minloglevel = google::GLOG_FATAL;

  const auto t0 = std::chrono::steady_clock::now();
  StatusOr<std::vector<std::string>> files = ExpandFilePattern(images_pattern);
  if (!files.ok()) return Fail("--images: " + files.status().message());
  StatusOr<ChessboardImages> images = DetectChessboardInFiles(*files, *detector);
  if (!images.ok()) return Fail(images.status().message());
  for (const std::string& f : images->not_found) {
    std::fprintf(stderr, "plumb calibrate-plane: board not found, skipped: %s\n", f.c_str());
  }
  std::fprintf(stderr, "plumb calibrate-plane: %s (%zu skipped)\n", images->summary.message.c_str(),
               images->not_found.size());
  if (images->not_found.size() == images->files.size()) {
    return Fail("the " + board.board + " board was not found in any of the " +
                std::to_string(images->files.size()) +
                " images: check --board (inner corners, columns x rows, e.g. 9x6)");
  }
  PlanarInput input;
  input.camera = CameraInfo{camera_id, images->width, images->height};
  input.board_points = detector->board.BoardPoints();
  for (const PlanarView& v : images->views) {
    if (!v.uv.empty()) input.views.push_back(v);
  }
  StatusOr<PlanarCalibrationResult> result = CalibratePlanar(input, options);
  if (!result.ok()) return Fail(result.status().message());
  Calibration calib = MakePlanarCalibration(input, *result);
  for (const std::string& f : images->not_found) {
    calib.warnings.push_back("board not found, image skipped: " + f);
  }
  if (Status s = WriteCalibrationJson(target.out, calib); !s.ok()) return Fail(s.message());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!target.quiet) {
    cli::PrintCameraSummary(calib.cameras[0]);
    std::printf("%zu images, %zu used, %zu skipped; %.2f s\n", images->files.size(),
                input.views.size(), images->not_found.size(), seconds);
  }
  if (!result->summary.success) return Fail("not calibrated: " + result->summary.message);
  return 0;
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("calibrate-plane", "calibrate one camera from chessboard images",
                  plumb::RunCalibratePlane);
