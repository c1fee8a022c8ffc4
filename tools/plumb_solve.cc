// SPDX-License-Identifier: Apache-2.0
// `plumb solve`: OBS.csv + RIG.yaml -> CALIB.json, the offline contract. Thin wiring over
// solver/io and solver/calibrate.
#include <glog/logging.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "daemon/lcmlog_dataset.h"
#include "solver/calibrate.h"
#include "solver/io/calibration_json.h"
#include "solver/io/observations_csv.h"
#include "solver/io/rig_yaml.h"
#include "solver/io/text_file.h"
#include "solver/logging.h"
#include "tools/cli.h"

namespace plumb {
namespace {

constexpr char kDescription[] =
    "plumb solve --observations OBS.csv --rig RIG.yaml --out CALIB.json [options]\n\n"
    "Calibrates the cameras of RIG.yaml from the bead observations of OBS.csv (or an LCM log\n"
    "of bead_observation_t: plumbd's observations.lcmlog) and writes CALIB.json. With one\n"
    "camera in the rig the world frame is that camera's frame.\n\n"
    "Frames of different cameras are related through time_ns, not through the instant column:\n"
    "when the instants of a camera with times do not follow them (free-running cameras counting\n"
    "from their own start, or clock offsets beyond a frame period), each camera's offset is\n"
    "estimated from the swing (up to +-0.5 s) and the frames are regrouped by time (said in a\n"
    "warning); a camera whose offset the motion cannot resolve is refused by name. A free wand\n"
    "gives no swing: its frames are regrouped at their stamped times, which must then agree\n"
    "within about half a frame period (the bundle estimates offsets that small).";

// The model and solver flags of `plumb solve`, bound to the options they set.
struct SolveFlags {
  std::string distortion = "auto";
  std::string robust_loss = "none";
  bool synchronized = false;
  int threads = 0;
  CLI::Option* max_iterations_flag = nullptr;

  void Add(CLI::App& app, Zhang1dOptions& z) {
    app.add_option(
        "--distortion", distortion,
        "coefficients to estimate: auto, none, k1, k1k2, k1k2k3, k1k2p1p2, full, or a list such "
        "as k1,p1,p2. auto estimates the smallest of none < k1 < k1k2 < k1k2p1p2 that no larger "
        "one beats by a likelihood-ratio test (several cameras: k1 k2 p1 p2 jointly); auto:MODEL "
        "selects within MODEL (auto = auto:k1k2p1p2)");
    app.add_option("--distortion-level", z.distortion_test_level,
                   "false-selection probability of that test");
    app.add_option("--robust-loss", robust_loss, "none, huber or cauchy");
    app.add_option("--robust-scale", z.loss_scale_px, "threshold of the robust loss, pixels");
    app.add_option("--outlier-sigmas", z.outlier_threshold_sigmas,
                   "remove beads beyond this many estimated sigmas (0 = keep all)");
    app.add_flag("--fix-skew", z.fix_skew, "hold the skew at 0");
    app.add_flag("--fix-aspect-ratio", z.fix_aspect_ratio, "hold fy = R fx (R: --aspect-ratio)");
    app.add_option("--aspect-ratio", z.aspect_ratio, "the ratio R of --fix-aspect-ratio");
    max_iterations_flag = app.add_option("--max-iterations", z.max_iterations,
                                         "Levenberg-Marquardt iterations per solve");
    app.add_option("--threads", threads,
                   "Ceres threads (0: 1 for one camera, all cores for several)")
        ->check(CLI::NonNegativeNumber);
    app.add_flag("--synchronized", synchronized,
                 "take every camera as triggered at the instant (by default, with time_ns from "
                 "two or more cameras, each observation is modelled at its own time: clock "
                 "offsets and rolling-shutter line delays are estimated)");
  }

  // The parsed flags into `options` (the network path gets the same model, iteration limit and
  // threads; auto there = k1 k2 p1 p2, estimated jointly without a selection test). Returns the
  // usage error, or "".
  std::string Apply(CalibrateOptions* options) const {
    Zhang1dOptions& z = options->zhang1d;
    // The default estimates what the data supports: no distortion on a pinhole camera, k1 k2
    // p1 p2 on a real lens (a fixed model could leave a lens' distortion in the principal point).
    if (const Status s = SetDistortionChoice(distortion, options); !s.ok()) {
      return "--distortion " + s.message();
    }
    if (!ParseRobustLoss(robust_loss, &z.loss)) {
      return "--robust-loss '" + robust_loss + "': expected one of " +
             io::Join(RobustLossNames(), ", ");
    }
    NetworkCalibrationOptions& net = options->network;
    if (max_iterations_flag->count() > 0) net.bundle.max_iterations = z.max_iterations;
    if (threads > 0) net.bundle.num_threads = net.init.num_threads = z.num_threads = threads;
    net.continuous_time = !synchronized;
    return "";
  }
};

void PrintSummary(const Calibration& c) {
  for (const CameraCalibration& cam : c.cameras) {
    const CameraIntrinsics& k = cam.intrinsics;
    const auto& s = cam.intrinsics_stddev;
    std::printf("camera %s (%dx%d): %s\n", cam.camera.id.c_str(), cam.camera.width,
                cam.camera.height, cam.calibrated ? "calibrated" : "NOT calibrated");
    std::printf(
        "  fx %.3f +- %.3f  fy %.3f +- %.3f  cx %.3f +- %.3f  cy %.3f +- %.3f  skew %.3f +- %.3f\n",
        k.fx, s[kFx], k.fy, s[kFy], k.cx, s[kCx], k.cy, s[kCy], k.skew, s[kSkew]);
    if (k.HasDistortion()) {
      std::printf("  dist k1 %.6g k2 %.6g p1 %.6g p2 %.6g k3 %.6g\n", k.dist[0], k.dist[1],
                  k.dist[2], k.dist[3], k.dist[4]);
    }
    if (!cam.distortion_model.empty()) {
      std::printf("  distortion model %s\n", cam.distortion_model.c_str());
    }
    if (!std::isnan(cam.time_offset_ns)) {
      std::printf("  time offset %.1f +- %.1f us", 1e-3 * cam.time_offset_ns,
                  1e-3 * cam.time_offset_stddev_ns);
      if (cam.camera.shutter == Shutter::kRolling && !std::isnan(cam.line_delay_ns)) {
        std::printf(", line delay %.3f +- %.3f us/row", 1e-3 * cam.line_delay_ns,
                    1e-3 * cam.line_delay_stddev_ns);
      }
      std::printf("\n");
    }
    std::printf("  rms %.3f px, %d beads (%d outliers), %d instants, coverage %.0f %%\n",
                cam.rms_px, cam.num_observations, cam.num_outliers, cam.num_instants,
                100.0 * cam.coverage);
  }
  for (size_t h = 0; h < c.fixed_points_world.size(); ++h) {
    const Eigen::Vector3d& p = c.fixed_points_world[h];
    std::printf("fixed point %zu: [%.4f, %.4f, %.4f] m\n", h, p.x(), p.y(), p.z());
  }
  std::printf("rms %.3f px", c.rms_px);
  if (std::isfinite(c.bead_spacing_error_mm)) {
    std::printf(", bead spacing error %.3f mm (%.3f %%)", c.bead_spacing_error_mm,
                c.bead_spacing_error_pct);
  }
  std::printf("\n");
}

int RunSolve(const std::vector<std::string>& args) {
  cli::Parser parser(
      "solve", kDescription,
      "exit status: 0 calibrated, 1 bad input or a camera that cannot be calibrated, 2 usage");
  CalibrateOptions options;
  std::string observations_path;
  std::string rig_path;
  std::string out;
  bool verbose = false;
  bool quiet = false;
  SolveFlags solve_flags;
  CLI::App& app = parser.app();
  app.add_option("--observations", observations_path, "OBS.csv or an LCM log of observations")
      ->required();
  app.add_option("--rig", rig_path, "RIG.yaml")->required();
  app.add_option("--out", out, "CALIB.json to write")->required();
  solve_flags.Add(app, options.zhang1d);
  app.add_flag("--verbose", verbose, "solver progress and Ceres' own messages on stderr");
  app.add_flag("--quiet", quiet, "no summary on stdout");
  if (std::optional<int> code = parser.Parse(args)) return *code;
  if (std::string e = solve_flags.Apply(&options); !e.empty()) return parser.UsageError(e);
  if (Status s = options.Check(); !s.ok()) {
    std::fprintf(stderr, "plumb solve: %s\n", s.message().c_str());
    return 2;
  }
  if (verbose && GetLogLevel() > LogLevel::kInfo) SetLogLevel(LogLevel::kInfo);
  // Ceres reports through glog; its messages about rejected steps of a fallback start are noise
  // unless asked for.
  FLAGS_minloglevel = verbose ? google::GLOG_INFO : google::GLOG_FATAL;

  StatusOr<Rig> rig = ReadRigYaml(rig_path);
  if (!rig.ok()) {
    std::fprintf(stderr, "plumb solve: %s\n", rig.status().message().c_str());
    return 1;
  }
  // An LCM log of bead_observation_t (plumbd's observations.lcmlog, lcm-logger) or OBS.csv.
  StatusOr<Dataset> dataset = plumbd::LooksLikeLcmLog(observations_path)
                                  ? plumbd::ReadObservationLog(observations_path, *rig)
                                  : ReadDataset(observations_path, *rig);
  if (!dataset.ok()) {
    std::fprintf(stderr, "plumb solve: %s\n", dataset.status().message().c_str());
    return 1;
  }
  // Progress of long (network) solves on a terminal: one line, rewritten in place.
  bool progress_shown = false;
  if (isatty(fileno(stderr)) && !quiet) {
    options.network.progress = [&progress_shown](const std::string& line) {
      std::fprintf(stderr, "\r\033[K%s", line.substr(0, 150).c_str());
      std::fflush(stderr);
      progress_shown = true;
    };
  }
  StatusOr<Calibration> calibration = Calibrate(*dataset, options);
  if (progress_shown) std::fprintf(stderr, "\n");
  if (!calibration.ok()) {
    std::fprintf(stderr, "plumb solve: %s\n", calibration.status().message().c_str());
    return 1;
  }
  if (Status s = WriteCalibrationJson(out, *calibration); !s.ok()) {
    std::fprintf(stderr, "plumb solve: %s\n", s.message().c_str());
    return 1;
  }
  for (const std::string& w : calibration->warnings) {
    std::fprintf(stderr, "plumb solve: warning: %s\n", w.c_str());
  }
  if (!quiet) PrintSummary(*calibration);
  return calibration->success ? 0 : 1;
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("solve", "calibrate from OBS.csv + RIG.yaml and write CALIB.json",
                  plumb::RunSolve);
