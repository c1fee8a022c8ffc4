// SPDX-License-Identifier: Apache-2.0
// `plumb solve`: OBS.csv + RIG.yaml -> CALIB.json, the offline contract. Thin wiring over
// solver/io and solver/calibrate.
#include <glog/logging.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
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

void PrintHelp() {
  std::printf(
      "usage: plumb solve --observations OBS.csv --rig RIG.yaml --out CALIB.json [options]\n\n"
      "Calibrates the cameras of RIG.yaml from the bead observations of OBS.csv and writes\n"
      "CALIB.json. With one camera in the rig the world frame is that camera's frame.\n\n"
      "options:\n"
      "  --distortion MODEL     coefficients to estimate: auto (default), none, k1, k1k2,\n"
      "                         k1k2k3, k1k2p1p2, full, or a list such as k1,p1,p2. auto\n"
      "                         estimates the smallest of none < k1 < k1k2 < k1k2p1p2 that\n"
      "                         no larger one beats by a likelihood-ratio test; auto:MODEL\n"
      "                         selects within MODEL (auto = auto:k1k2p1p2)\n"
      "  --distortion-level A   false-selection probability of that test (default 0.001)\n"
      "  --robust-loss L        none (default), huber or cauchy\n"
      "  --robust-scale PX      threshold of the robust loss, pixels (default 2)\n"
      "  --outlier-sigmas S     remove beads beyond S estimated sigmas (default 5; 0 = keep all)\n"
      "  --fix-skew             hold the skew at 0\n"
      "  --fix-aspect-ratio     hold fy = R fx (R from --aspect-ratio, default 1)\n"
      "  --aspect-ratio R       the ratio for --fix-aspect-ratio\n"
      "  --max-iterations N     Levenberg-Marquardt iterations per solve (default 100)\n"
      "  --threads N            Ceres threads (default 1 for one camera, all cores for several)\n"
      "  --synchronized         take every camera as triggered at the instant (by default, with\n"
      "                         time_ns from two or more cameras, each observation is modelled\n"
      "                         at its own time: clock offsets and rolling-shutter line delays\n"
      "                         are estimated)\n"
      "  --verbose              solver progress and Ceres' own messages on stderr\n"
      "  --quiet                no summary on stdout\n\n"
      "exit status: 0 calibrated, 1 bad input or a camera that cannot be calibrated, 2 usage\n");
}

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
  cli::Flags flags(args,
                   {"observations", "rig", "out", "distortion", "distortion-level", "robust-loss",
                    "robust-scale", "outlier-sigmas", "aspect-ratio", "max-iterations", "threads"},
                   {"fix-skew", "fix-aspect-ratio", "synchronized", "verbose", "quiet", "help"});
  if (flags.Has("help")) {
    PrintHelp();
    return 0;
  }
  if (!flags.ok()) {
    std::fprintf(stderr, "plumb solve: %s (see plumb solve --help)\n", flags.error().c_str());
    return 2;
  }
  if (!flags.positional().empty()) {
    std::fprintf(stderr, "plumb solve: unexpected argument '%s'\n", flags.positional()[0].c_str());
    return 2;
  }
  if (!flags.Has("observations") || !flags.Has("rig") || !flags.Has("out")) {
    std::fprintf(stderr,
                 "plumb solve: --observations OBS.csv, --rig RIG.yaml and --out CALIB.json are "
                 "required (see plumb solve --help)\n");
    return 2;
  }

  CalibrateOptions options;
  Zhang1dOptions& z = options.zhang1d;
  // The default estimates what the data supports: no distortion on a pinhole camera, k1 k2 p1
  // p2 on a real lens (a fixed model could leave a lens' distortion in the principal point).
  std::string model = flags.Has("distortion") ? flags.Get("distortion") : "auto";
  z.select_distortion = model == "auto" || model.rfind("auto:", 0) == 0;
  if (model == "auto") model = "k1k2p1p2";
  if (z.select_distortion && model.rfind("auto:", 0) == 0) model = model.substr(5);
  if (!ParseDistortionModel(model, &z.estimate_distortion)) {
    std::fprintf(stderr,
                 "plumb solve: --distortion '%s': expected auto, auto:MODEL or a MODEL: %s or a "
                 "list of %s\n",
                 flags.Get("distortion").c_str(), io::Join(DistortionPresetNames(), ", ").c_str(),
                 io::Join(std::vector<std::string>(std::begin(kDistortionParamNames),
                                                   std::end(kDistortionParamNames)),
                          ",")
                     .c_str());
    return 2;
  }
  z.distortion_test_level = flags.GetDouble("distortion-level", z.distortion_test_level);
  if (flags.Has("robust-loss") && !ParseRobustLoss(flags.Get("robust-loss"), &z.loss)) {
    std::fprintf(stderr, "plumb solve: --robust-loss '%s': expected one of %s\n",
                 flags.Get("robust-loss").c_str(), io::Join(RobustLossNames(), ", ").c_str());
    return 2;
  }
  z.loss_scale_px = flags.GetDouble("robust-scale", z.loss_scale_px);
  z.outlier_threshold_sigmas = flags.GetDouble("outlier-sigmas", z.outlier_threshold_sigmas);
  z.fix_skew = flags.Has("fix-skew");
  z.fix_aspect_ratio = flags.Has("fix-aspect-ratio");
  z.aspect_ratio = flags.GetDouble("aspect-ratio", z.aspect_ratio);
  z.max_iterations = static_cast<int>(flags.GetInt("max-iterations", z.max_iterations));
  z.num_threads = static_cast<int>(flags.GetInt("threads", z.num_threads));
  // The network path (several cameras): the same model, iteration limit and threads reach the
  // joint bundle (auto there = k1 k2 p1 p2, estimated jointly without a selection test).
  NetworkCalibrationOptions& net = options.network;
  if (flags.Has("distortion")) net.parameterization.estimate_distortion = z.estimate_distortion;
  if (flags.Has("max-iterations")) net.bundle.max_iterations = z.max_iterations;
  if (flags.Has("threads")) net.bundle.num_threads = net.init.num_threads = z.num_threads;
  net.continuous_time = !flags.Has("synchronized");
  if (!flags.ok()) {
    std::fprintf(stderr, "plumb solve: %s\n", flags.error().c_str());
    return 2;
  }
  if (Status s = options.Check(); !s.ok()) {
    std::fprintf(stderr, "plumb solve: %s\n", s.message().c_str());
    return 2;
  }
  const bool verbose = flags.Has("verbose");
  if (verbose && GetLogLevel() > LogLevel::kInfo) SetLogLevel(LogLevel::kInfo);
  // Ceres reports through glog; its messages about rejected steps of a fallback start are noise
  // unless asked for.
  FLAGS_minloglevel = verbose ? google::GLOG_INFO : google::GLOG_FATAL;

  StatusOr<Rig> rig = ReadRigYaml(flags.Get("rig"));
  if (!rig.ok()) {
    std::fprintf(stderr, "plumb solve: %s\n", rig.status().message().c_str());
    return 1;
  }
  // An LCM log of bead_observation_t (plumbd's observations.lcmlog, lcm-logger) or OBS.csv.
  StatusOr<Dataset> dataset = plumbd::LooksLikeLcmLog(flags.Get("observations"))
                                  ? plumbd::ReadObservationLog(flags.Get("observations"), *rig)
                                  : ReadDataset(flags.Get("observations"), *rig);
  if (!dataset.ok()) {
    std::fprintf(stderr, "plumb solve: %s\n", dataset.status().message().c_str());
    return 1;
  }
  // Progress of long (network) solves on a terminal: one line, rewritten in place.
  bool progress_shown = false;
  if (isatty(fileno(stderr)) && !flags.Has("quiet")) {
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
  if (Status s = WriteCalibrationJson(flags.Get("out"), *calibration); !s.ok()) {
    std::fprintf(stderr, "plumb solve: %s\n", s.message().c_str());
    return 1;
  }
  for (const std::string& w : calibration->warnings) {
    std::fprintf(stderr, "plumb solve: warning: %s\n", w.c_str());
  }
  if (!flags.Has("quiet")) PrintSummary(*calibration);
  return calibration->success ? 0 : 1;
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("solve", "calibrate from OBS.csv + RIG.yaml and write CALIB.json",
                  plumb::RunSolve);
