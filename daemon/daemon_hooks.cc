// SPDX-License-Identifier: Apache-2.0
// The default solve and file writers of plumbd: plumb's Calibrate() with the options of the
// config's `solver:` section, CALIB.json and the configured exports.
#include "daemon/daemon.h"
#include "solver/calibrate.h"
#include "solver/io/calibration_json.h"
#include "solver/io/export_calibration.h"

namespace plumb::plumbd {
namespace {

// The options of Calibrate() from the config's `solver:` section.
StatusOr<CalibrateOptions> ToCalibrateOptions(const SolverConfig& config) {
  CalibrateOptions o;
  Zhang1dOptions& z = o.zhang1d;
  PLUMB_RETURN_IF_ERROR(SetDistortionChoice(config.distortion, &o).WithContext("solver"));
  z.fix_skew = config.fix_skew;
  if (!ParseRobustLoss(config.robust_loss, &z.loss)) {
    return InvalidArgument("solver.robust_loss: unknown loss '" + config.robust_loss + "'");
  }
  z.loss_scale_px = config.robust_loss_scale_px;
  z.max_iterations = config.max_iterations;
  z.num_threads = config.num_threads;
  // The network path (several cameras): the same model choice for the joint bundle.
  NetworkCalibrationOptions& n = o.network;
  n.parameterization.estimate_skew = !config.fix_skew;
  n.bundle.loss = z.loss;
  n.bundle.loss_scale_px = config.robust_loss_scale_px;
  n.bundle.max_iterations = config.max_iterations;
  n.bundle.num_threads = config.num_threads;
  // "auto" reaches here only when the daemon did not resolve it (ResolveSolverTiming): the
  // solver's own rule (on when two cameras carry stamps).
  n.continuous_time = config.timing != "synchronized";
  PLUMB_RETURN_IF_ERROR(o.Check());
  return o;
}

}  // namespace

DaemonHooks DefaultHooks() {
  DaemonHooks hooks;
  hooks.solve = [](const Dataset& dataset, const SolverConfig& config) -> StatusOr<Calibration> {
    PLUMB_ASSIGN_OR_RETURN(auto options, ToCalibrateOptions(config));
    return Calibrate(dataset, options);
  };
  hooks.write_files = [](const Calibration& calibration, const PublishConfig& config,
                         const std::string& folder) -> Status {
    PLUMB_RETURN_IF_ERROR(WriteCalibrationJson(folder + "/calibration.json", calibration));
    for (const std::string& name : config.exports) {
      PLUMB_ASSIGN_OR_RETURN(auto format, io::ParseExportFormat(name));
      PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(
          auto report, io::ExportCalibration(calibration, format, folder + "/" + name),
          "export " + name);
    }
    return Status::Ok();
  };
  return hooks;
}

}  // namespace plumb::plumbd
