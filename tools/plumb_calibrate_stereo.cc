// SPDX-License-Identifier: Apache-2.0
// `plumb calibrate-stereo`: chessboard images of a stereo pair -> CALIB.json with cameras `left`
// and `right` (seed eq. 2.30). Thin wiring over solver/plane.
#include <glog/logging.h>

#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "solver/io/calibration_json.h"
#include "solver/plane/chessboard_detector.h"
#include "solver/plane/stereo_calibration.h"
#include "tools/cli.h"
#include "tools/target_cli.h"

namespace plumb {
namespace {

constexpr char kDescription[] =
    "plumb calibrate-stereo --left 'L/*.jpg' --right 'R/*.jpg' --board 9x6 --square 0.025\n"
    "                       --out CALIB.json [options]\n\n"
    "Calibrates a stereo pair from chessboard images: each camera alone, then both cameras,\n"
    "the shared board poses and the relative pose together. Left and right images are\n"
    "paired by file order (both patterns must match as many files). CALIB.json has cameras\n"
    "left and right; the world frame is the left camera's frame.";

int Fail(const std::string& message, int code = 1) {
  std::fprintf(stderr, "plumb calibrate-stereo: %s\n", message.c_str());
  return code;
}

StatusOr<ChessboardImages> Detect(const std::string& side, const std::string& pattern,
                                  const ChessboardDetectorOptions& detector) {
  StatusOr<std::vector<std::string>> files = ExpandFilePattern(pattern);
  if (!files.ok()) return files.status().WithContext("--" + side);
  StatusOr<ChessboardImages> images = DetectChessboardInFiles(*files, detector);
  if (!images.ok()) return images.status();
  for (const std::string& f : images->not_found) {
    std::fprintf(stderr, "plumb calibrate-stereo: %s: board not found, skipped: %s\n", side.c_str(),
                 f.c_str());
  }
  std::fprintf(stderr, "plumb calibrate-stereo: %s: %s (%zu skipped)\n", side.c_str(),
               images->summary.message.c_str(), images->not_found.size());
  return images;
}

int RunCalibrateStereo(const std::vector<std::string>& args) {
  cli::Parser parser(
      "calibrate-stereo", kDescription,
      "exit status: 0 calibrated, 1 bad input or a pair that cannot be calibrated, 2 usage");
  StereoCalibrationOptions options;
  std::string left_pattern;
  std::string right_pattern;
  cli::DetectorFlags board;
  cli::TargetFlags target;
  parser.app()
      .add_option("--left", left_pattern, "the left camera's images (quote the pattern)")
      ->required();
  parser.app()
      .add_option("--right", right_pattern, "the right camera's images (quote the pattern)")
      ->required();
  board.Add(parser.app());
  target.Add(parser.app(), options.planar);
  if (std::optional<int> code = parser.Parse(args)) return *code;
  if (std::string e = target.Apply(&options.planar); !e.empty()) return parser.UsageError(e);
  options.bundle.max_iterations = options.planar.bundle.max_iterations;
  StatusOr<ChessboardDetectorOptions> detector = board.Read();
  if (!detector.ok()) return parser.UsageError(detector.status().message());
  if (Status s = options.Check(); !s.ok()) return Fail(s.message(), 2);
  FLAGS_minloglevel = google::GLOG_FATAL;

  const auto t0 = std::chrono::steady_clock::now();
  StatusOr<ChessboardImages> left = Detect("left", left_pattern, *detector);
  if (!left.ok()) return Fail(left.status().message());
  StatusOr<ChessboardImages> right = Detect("right", right_pattern, *detector);
  if (!right.ok()) return Fail(right.status().message());
  if (left->files.size() != right->files.size()) {
    return Fail(std::to_string(left->files.size()) + " left images but " +
                std::to_string(right->files.size()) +
                " right images: the pairs are matched by file order, so both need as many");
  }
  for (const auto* side : {&*left, &*right}) {
    if (side->not_found.size() == side->files.size()) {
      return Fail("the " + board.board + " board was not found in any " +
                  (side == &*left ? std::string("left") : std::string("right")) +
                  " image: check --board (inner corners, columns x rows, e.g. 9x6)");
    }
  }
  StereoInput input;
  input.left = CameraInfo{"left", left->width, left->height};
  input.right = CameraInfo{"right", right->width, right->height};
  input.board_points = detector->board.BoardPoints();
  input.left_views = left->views;
  input.right_views = right->views;
  StatusOr<StereoCalibrationResult> result = CalibrateStereo(input, options);
  if (!result.ok()) return Fail(result.status().message());
  Calibration calib = MakeStereoCalibration(input, *result);
  if (Status s = WriteCalibrationJson(target.out, calib); !s.ok()) return Fail(s.message());
  for (const std::string& w : result->warnings) {
    std::fprintf(stderr, "plumb calibrate-stereo: warning: %s\n", w.c_str());
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!target.quiet) {
    for (const CameraCalibration& c : calib.cameras) cli::PrintCameraSummary(c);
    const Eigen::Vector3d t = result->right_from_left.translation;
    std::printf("right_from_left t [%.6f, %.6f, %.6f] m, baseline %.6f +- %.6f m\n", t.x(), t.y(),
                t.z(), result->baseline_m, result->baseline_stddev_m);
    std::printf("%d pairs seen by both, rms %.3f px per point; %.2f s\n", result->num_pairs_both,
                result->rms_px, seconds);
  }
  if (!result->summary.success) return Fail("not calibrated: " + result->summary.message);
  return 0;
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("calibrate-stereo", "calibrate a stereo pair from chessboard images",
                  plumb::RunCalibrateStereo);
