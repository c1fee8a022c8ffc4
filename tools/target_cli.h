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

// --distortion auto (default: select within k1k2p1p2, as `plumb solve`), auto:MODEL, or MODEL.
inline bool ParseDistortionFlag(const Flags& flags, DistortionSet* largest, bool* select) {
  std::string model = flags.Has("distortion") ? flags.Get("distortion") : "auto";
  *select = model == "auto" || model.rfind("auto:", 0) == 0;
  if (model == "auto") model = "k1k2p1p2";
  if (*select && model.rfind("auto:", 0) == 0) model = model.substr(5);
  return ParseDistortionModel(model, largest);
}

// The flags every target-based command takes besides its own `value_flags`.
inline std::vector<std::string> TargetValueFlags(std::vector<std::string> value_flags) {
  for (const char* f : {"out", "distortion", "distortion-level", "max-iterations"}) {
    value_flags.push_back(f);
  }
  return value_flags;
}
inline const std::vector<std::string> kTargetSwitches = {"estimate-skew", "quiet", "help"};

// The usage checks before a target-based command runs: --help (printed), unknown or malformed
// flags, positional arguments, the `required` flags (`missing` is the message when one lacks).
// Returns the exit status to end with, or -1 to go on.
inline int CheckTargetUsage(const std::string& command, const Flags& flags,
                            const std::vector<std::string>& required, const std::string& missing,
                            void (*print_help)()) {
  if (flags.Has("help")) {
    print_help();
    return 0;
  }
  auto fail = [&](const std::string& message) {
    std::fprintf(stderr, "plumb %s: %s\n", command.c_str(), message.c_str());
    return 2;
  };
  if (!flags.ok()) return fail(flags.error() + " (see plumb " + command + " --help)");
  if (!flags.positional().empty()) {
    return fail("unexpected argument '" + flags.positional()[0] + "'");
  }
  for (const std::string& r : required) {
    if (!flags.Has(r)) return fail(missing);
  }
  return -1;
}

// Applies --distortion, --distortion-level, --estimate-skew and --max-iterations to the model
// options of a target calibration (PlanarCalibrationOptions, Object3dOptions: the fields
// estimate_distortion, select_distortion, distortion_test_level, fix_skew, bundle). Returns the
// usage error, or "".
template <typename ModelOptions>
std::string ApplyModelFlags(Flags& flags, ModelOptions* options) {
  bool select = false;
  if (!ParseDistortionFlag(flags, &options->estimate_distortion, &select)) {
    return "--distortion '" + flags.Get("distortion") + "': expected auto, auto:MODEL or a MODEL";
  }
  options->select_distortion = select;
  options->distortion_test_level =
      flags.GetDouble("distortion-level", options->distortion_test_level);
  options->fix_skew = !flags.Has("estimate-skew");
  options->bundle.max_iterations =
      static_cast<int>(flags.GetInt("max-iterations", options->bundle.max_iterations));
  return flags.ok() ? "" : flags.error();
}

// --board WxH, --square M and --detector classic|sb into the detector's options.
inline StatusOr<ChessboardDetectorOptions> ReadDetectorFlags(Flags& flags) {
  const double square = flags.GetDouble("square", 0.0);
  if (!flags.ok()) return InvalidArgument(flags.error());
  ChessboardDetectorOptions detector;
  PLUMB_ASSIGN_OR_RETURN(detector.board, ParseChessboardSpec(flags.Get("board"), square));
  const std::string method = flags.Get("detector", "classic");
  if (method != "classic" && method != "sb") {
    return InvalidArgument("--detector: expected classic or sb");
  }
  detector.method = method == "sb" ? ChessboardMethod::kSectorBased : ChessboardMethod::kClassic;
  return detector;
}

inline constexpr const char* kDistortionHelp =
    "  --distortion MODEL     coefficients to estimate: auto (default), none, k1, k1k2,\n"
    "                         k1k2k3, k1k2p1p2, full, or a list such as k1,p1,p2. auto\n"
    "                         estimates the smallest of none < k1 < k1k2 < k1k2p1p2 that no\n"
    "                         larger one beats by a likelihood-ratio test (as plumb solve);\n"
    "                         auto:MODEL selects within MODEL\n"
    "  --distortion-level A   false-selection probability of that test (default 0.001)\n"
    "  --estimate-skew        estimate the skew (default: held at 0, rectangular pixels)\n"
    "  --max-iterations N     Levenberg-Marquardt iterations per solve (default 100)\n"
    "  --quiet                no summary on stdout\n";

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
  std::printf("  rms %.3f px per coordinate, %d points in %d views, coverage %.0f %%\n", cam.rms_px,
              cam.num_observations, cam.num_instants, 100.0 * cam.coverage);
}

}  // namespace plumb::cli
