// SPDX-License-Identifier: Apache-2.0
// The default solve and file writers of plumbd: plumb's Calibrate() with the options of the
// config's `solver:` section, and CALIB.json.
#include "daemon/daemon.h"
#include "solver/calibrate.h"
#include "solver/io/calibration_json.h"

namespace plumb::plumbd {
namespace {

// The options of Calibrate() from the config's `solver:` section.
StatusOr<CalibrateOptions> ToCalibrateOptions(const SolverConfig& config) {
  CalibrateOptions o;
  Zhang1dOptions& z = o.zhang1d;
  if (!ParseDistortionModel(config.distortion, &z.estimate_distortion)) {
    return InvalidArgument("solver.distortion: unknown model '" + config.distortion + "'");
  }
  z.fix_skew = config.fix_skew;
  if (!ParseRobustLoss(config.robust_loss, &z.loss)) {
    return InvalidArgument("solver.robust_loss: unknown loss '" + config.robust_loss + "'");
  }
  z.loss_scale_px = config.robust_loss_scale_px;
  z.max_iterations = config.max_iterations;
  z.num_threads = config.num_threads;
  PLUMB_RETURN_IF_ERROR(o.Check());
  return o;
}

}  // namespace

DaemonHooks DefaultHooks() {
  DaemonHooks hooks;
  hooks.solve = [](const Dataset& dataset, const SolverConfig& config) -> StatusOr<Calibration> {
    auto options = ToCalibrateOptions(config);
    if (!options.ok()) return options.status();
    return Calibrate(dataset, *options);
  };
  hooks.write_files = [](const Calibration& calibration, const PublishConfig& config,
                         const std::string& folder) -> Status {
    return WriteCalibrationJson(folder + "/calibration.json", calibration);
  };
  return hooks;
}

}  // namespace plumb::plumbd
