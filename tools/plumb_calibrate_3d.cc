// SPDX-License-Identifier: Apache-2.0
// `plumb calibrate-3d`: images of a surveyed 3D target (POINTS.csv) + RIG.yaml -> CALIB.json
// (seed section 2.3). Thin wiring over solver/object3d.
#include <glog/logging.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "solver/io/calibration_json.h"
#include "solver/io/rig_yaml.h"
#include "solver/object3d/object3d_calibration.h"
#include "solver/object3d/points_csv.h"
#include "tools/cli.h"
#include "tools/target_cli.h"

namespace plumb {
namespace {

void PrintHelp() {
  std::printf(
      "usage: plumb calibrate-3d --points POINTS.csv --rig RIG.yaml --out CALIB.json [options]\n\n"
      "Calibrates the cameras of RIG.yaml from images of a surveyed 3D target: the DLT of P per\n"
      "camera and view, its decomposition into A, R, t, then the maximum-likelihood refinement\n"
      "with distortion of every camera and target placement together.\n"
      "POINTS.csv: header camera,view,point,x,y,z,u,v (x y z metres in the target frame, u v\n"
      "pixels). A view is one placement of the target; the world frame is the target frame of\n"
      "the smallest view id. RIG.yaml needs `cameras` (id, image_size); `string` is optional.\n\n"
      "%s\n"
      "exit status: 0 calibrated, 1 bad input or cameras that cannot be calibrated, 2 usage\n",
      cli::kDistortionHelp);
}

int Fail(const std::string& message, int code = 1) {
  std::fprintf(stderr, "plumb calibrate-3d: %s\n", message.c_str());
  return code;
}

int RunCalibrate3d(const std::vector<std::string>& args) {
  cli::Flags flags(args, cli::TargetValueFlags({"points", "rig"}), cli::kTargetSwitches);
  if (int code = cli::CheckTargetUsage(
          "calibrate-3d", flags, {"points", "rig", "out"},
          "--points POINTS.csv, --rig RIG.yaml and --out CALIB.json are required", &PrintHelp);
      code >= 0) {
    return code;
  }
  Object3dOptions options;
  if (std::string e = cli::ApplyModelFlags(flags, &options); !e.empty()) return Fail(e, 2);
  if (Status s = options.Check(); !s.ok()) return Fail(s.message(), 2);
  FLAGS_minloglevel = google::GLOG_FATAL;

  const auto t0 = std::chrono::steady_clock::now();
  StatusOr<std::vector<CameraInfo>> cameras = ReadRigCamerasYaml(flags.Get("rig"));
  if (!cameras.ok()) return Fail(cameras.status().message());
  std::vector<std::string> warnings;
  StatusOr<Object3dInput> input = ReadPointsCsv(flags.Get("points"), *cameras, &warnings);
  if (!input.ok()) return Fail(input.status().message());
  for (const std::string& w : warnings) {
    std::fprintf(stderr, "plumb calibrate-3d: warning: %s\n", w.c_str());
  }
  StatusOr<Object3dResult> result = CalibrateObject3d(*input, options);
  if (!result.ok()) return Fail(result.status().message());
  const Calibration calib = MakeObject3dCalibration(*input, *result);
  if (Status s = WriteCalibrationJson(flags.Get("out"), calib); !s.ok()) return Fail(s.message());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!flags.Has("quiet")) {
    for (const CameraCalibration& c : calib.cameras) cli::PrintCameraSummary(c);
    std::printf("%zu view(s), rms %.3f px per coordinate; %.2f s\n", input->views.size(),
                result->rms_px, seconds);
  }
  if (!result->summary.success) return Fail("not calibrated: " + result->summary.message);
  return 0;
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("calibrate-3d", "calibrate cameras from a surveyed 3D target (POINTS.csv)",
                  plumb::RunCalibrate3d);
