// SPDX-License-Identifier: Apache-2.0
// Flags and printing shared by the target-based commands (calibrate-plane, calibrate-stereo,
// calibrate-3d): the distortion model (the `plumb solve` syntax), the skew, the summary lines.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "solver/calibrate.h"
#include "solver/calibration.h"
#include "solver/plane/chessboard_detector.h"
#include "solver/plane/target_bundle.h"
#include "tools/cli.h"

namespace plumb::cli {

// The flags every target-based command takes: --out, the model (--distortion auto (default:
// select within k1k2p1p2, as `plumb solve`), auto:MODEL or MODEL; --distortion-level,
// --estimate-skew, --max-iterations) and --quiet.
struct TargetFlags {
  std::string out;
  std::string distortion = "auto";
  double distortion_level = 0.0;
  bool estimate_skew = false;
  int max_iterations = 0;
  bool quiet = false;

  // Adds the flags to `app`, their defaults those of `defaults` (PlanarCalibrationOptions,
  // Object3dOptions: the fields distortion_test_level, bundle.max_iterations).
  template <typename ModelOptions>
  void Add(CLI::App& app, const ModelOptions& defaults) {
    distortion_level = defaults.distortion_test_level;
    max_iterations = defaults.bundle.max_iterations;
    app.add_option("--out", out, "CALIB.json to write")->required();
    app.add_option("--distortion", distortion,
                   "coefficients to estimate: auto, none, k1, k1k2, k1k2k3, k1k2p1p2, full, or a "
                   "list such as k1,p1,p2. auto estimates the smallest of none < k1 < k1k2 < "
                   "k1k2p1p2 that no larger one beats by a likelihood-ratio test (as plumb "
                   "solve); auto:MODEL selects within MODEL");
    app.add_option("--distortion-level", distortion_level,
                   "false-selection probability of that test");
    app.add_flag("--estimate-skew", estimate_skew,
                 "estimate the skew (otherwise held at 0: rectangular pixels)");
    app.add_option("--max-iterations", max_iterations, "Levenberg-Marquardt iterations per solve");
    app.add_flag("--quiet", quiet, "no summary on stdout");
  }

  // Applies the model flags to `options` (the fields estimate_distortion, select_distortion,
  // distortion_test_level, fix_skew, bundle.max_iterations). Returns the usage error, or "".
  template <typename ModelOptions>
  std::string Apply(ModelOptions* options) const {
    std::string model = distortion;
    const bool select = model == "auto" || model.rfind("auto:", 0) == 0;
    if (model == "auto") model = "k1k2p1p2";
    if (select && model.rfind("auto:", 0) == 0) model = model.substr(5);
    if (!ParseDistortionModel(model, &options->estimate_distortion)) {
      return "--distortion '" + distortion + "': expected auto, auto:MODEL or a MODEL";
    }
    options->select_distortion = select;
    options->distortion_test_level = distortion_level;
    options->fix_skew = !estimate_skew;
    options->bundle.max_iterations = max_iterations;
    return "";
  }
};

// --board WxH, --square M and --detector classic|sb.
struct DetectorFlags {
  std::string board;
  double square = 0.0;
  std::string detector = "classic";

  void Add(CLI::App& app) {
    app.add_option("--board", board,
                   "inner corners per row x per column (OpenCV's pattern size), e.g. 9x6")
        ->required();
    app.add_option("--square", square, "side of a square, metres")->required();
    app.add_option("--detector", detector,
                   "classic (findChessboardCorners + cornerSubPix) or sb "
                   "(findChessboardCornersSB)")
        ->check(CLI::IsMember({"classic", "sb"}));
  }

  StatusOr<ChessboardDetectorOptions> Read() const {
    ChessboardDetectorOptions options;
    PLUMB_ASSIGN_OR_RETURN(options.board, ParseChessboardSpec(board, square));
    options.method = detector == "sb" ? ChessboardMethod::kSectorBased : ChessboardMethod::kClassic;
    return options;
  }
};

inline void PrintCameraSummary(const CameraCalibration& cam) {
  const CameraIntrinsics& k = cam.intrinsics;
  const auto& s = cam.intrinsics_stddev;
  const auto& d = cam.distortion_stddev;
  std::printf("camera %s (%dx%d): %s\n", cam.camera.id.c_str(), cam.camera.width, cam.camera.height,
              cam.calibrated ? "calibrated" : "NOT calibrated");
  std::printf("  fx %.3f +- %.3f  fy %.3f +- %.3f  cx %.3f +- %.3f  cy %.3f +- %.3f  skew %.3f\n",
              k.fx, s[kFx], k.fy, s[kFy], k.cx, s[kCx], k.cy, s[kCy], k.skew);
  std::printf("  dist k1 %.6g +- %.2g  k2 %.6g +- %.2g  p1 %.6g  p2 %.6g  k3 %.6g (model %s)\n",
              k.dist[0], d[0], k.dist[1], d[1], k.dist[2], k.dist[3], k.dist[4],
              cam.distortion_model.c_str());
  std::printf("  rms %.3f px per point, %d points in %d views, coverage %.0f %%\n", cam.rms_px,
              cam.num_observations, cam.num_instants, 100.0 * cam.coverage);
}

}  // namespace plumb::cli
