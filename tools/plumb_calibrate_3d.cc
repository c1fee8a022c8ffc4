// SPDX-License-Identifier: Apache-2.0
// `plumb calibrate-3d`: images of a surveyed 3D target (POINTS.csv) + RIG.yaml -> CALIB.json
// (seed section 2.3). Thin wiring over solver/object3d.
#include <glog/logging.h>

#include <chrono>
#include <cstdio>
#include <optional>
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

constexpr char kDescription[] =
    "plumb calibrate-3d --points POINTS.csv --rig RIG.yaml --out CALIB.json [options]\n\n"
    "Calibrates the cameras of RIG.yaml from images of a surveyed 3D target: the DLT of P per\n"
    "camera and view, its decomposition into A, R, t, then the maximum-likelihood refinement\n"
    "with distortion of every camera and target placement together.\n"
    "POINTS.csv: header camera,view,point,x,y,z,u,v (x y z metres in the target frame, u v\n"
    "pixels). A view is one placement of the target; the world frame is the target frame of\n"
    "the smallest view id. RIG.yaml needs `cameras` (id, image_size); `string` is optional.";

int Fail(const std::string& message, int code = 1) {
  std::fprintf(stderr, "plumb calibrate-3d: %s\n", message.c_str());
  return code;
}

int RunCalibrate3d(const std::vector<std::string>& args) {
  cli::Parser parser(
      "calibrate-3d", kDescription,
      "exit status: 0 calibrated, 1 bad input or cameras that cannot be calibrated, 2 usage");
  Object3dOptions options;
  std::string points_path;
  std::string rig_path;
  cli::TargetFlags target;
  parser.app().add_option("--points", points_path, "POINTS.csv")->required();
  parser.app().add_option("--rig", rig_path, "RIG.yaml")->required();
  target.Add(parser.app(), options);
  if (std::optional<int> code = parser.Parse(args)) return *code;
  if (std::string e = target.Apply(&options); !e.empty()) return parser.UsageError(e);
  if (Status s = options.Check(); !s.ok()) return Fail(s.message(), 2);
  FLAGS_minloglevel = google::GLOG_FATAL;

  const auto t0 = std::chrono::steady_clock::now();
  StatusOr<std::vector<CameraInfo>> cameras = ReadRigCamerasYaml(rig_path);
  if (!cameras.ok()) return Fail(cameras.status().message());
  std::vector<std::string> warnings;
  StatusOr<Object3dInput> input = ReadPointsCsv(points_path, *cameras, &warnings);
  if (!input.ok()) return Fail(input.status().message());
  for (const std::string& w : warnings) {
    std::fprintf(stderr, "plumb calibrate-3d: warning: %s\n", w.c_str());
  }
  StatusOr<Object3dResult> result = CalibrateObject3d(*input, options);
  if (!result.ok()) return Fail(result.status().message());
  const Calibration calib = MakeObject3dCalibration(*input, *result);
  if (Status s = WriteCalibrationJson(target.out, calib); !s.ok()) return Fail(s.message());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!target.quiet) {
    for (const CameraCalibration& c : calib.cameras) cli::PrintCameraSummary(c);
    std::printf("%zu view(s), rms %.3f px per point; %.2f s\n", input->views.size(), result->rms_px,
                seconds);
  }
  if (!result->summary.success) return Fail("not calibrated: " + result->summary.message);
  return 0;
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("calibrate-3d", "calibrate cameras from a surveyed 3D target (POINTS.csv)",
                  plumb::RunCalibrate3d);
