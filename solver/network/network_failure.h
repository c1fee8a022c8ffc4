// SPDX-License-Identifier: Apache-2.0
// Structured failures of the stages of the network calibration: what kind of failure it is and
// which camera it concerns, on which the pipeline decides (leave a camera uncalibrated, refuse
// the data), with the sentence for the user kept in a Status. NetworkStatusOr<T> is the StatusOr
// of these stages: it is a StatusOr<T> (callers that only report the message use it as one) that
// also carries the NetworkFailure.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "solver/status.h"

namespace plumb {

enum class NetworkFailureKind {
  kNone = 0,
  kInvalidInput,        // Options, dataset or bundle problem that fail validation.
  kNoCameraStarted,     // No camera could be calibrated alone: the network has no initial values.
  kPlanarSwing,         // The string swung in one plane, or did not swing: degenerate motion.
  kCameraUndetermined,  // The data do not determine parameters of one camera (`camera`).
  kUndetermined,        // The data do not determine parameters that belong to no single camera
                        // (a fixed point, the noise level), or give no parameter to estimate.
  kNotConverged,        // The optimizer failed.
  kOther,               // Anything else, as its Status says.
};

// "none", "invalid input", "no camera started", "planar swing", ...
const char* NetworkFailureKindName(NetworkFailureKind kind);

struct NetworkFailure {
  NetworkFailureKind kind = NetworkFailureKind::kNone;
  int camera = -1;  // Index of the camera concerned (rig and BundleProblem order); -1: none.
  Status status;    // Its code and the sentence for the user; ok when `kind` is kNone.

  bool ok() const { return kind == NetworkFailureKind::kNone; }
  // A failure known only by its Status, classified by the code alone: kInvalidInput,
  // kNotConverged or kOther (kNone for an ok status).
  static NetworkFailure FromStatus(Status status, int camera = -1);
};

// A value, or the NetworkFailure that explains why there is none. As a StatusOr<T> it reports
// the failure's Status; failure() is kNone when ok().
template <typename T>
class [[nodiscard]] NetworkStatusOr : public StatusOr<T> {
 public:
  NetworkStatusOr(T value) : StatusOr<T>(std::move(value)) {}  // NOLINT: implicit by design.
  NetworkStatusOr(NetworkFailure failure)                      // NOLINT: implicit by design.
      : StatusOr<T>(failure.status), failure_(std::move(failure)) {}
  // A plain Status (validation, a stage that reports no kind), classified by its code.
  NetworkStatusOr(Status status)  // NOLINT: implicit by design.
      : NetworkStatusOr(NetworkFailure::FromStatus(std::move(status))) {}

  const NetworkFailure& failure() const { return failure_; }

 private:
  NetworkFailure failure_;
};

// How the network's messages name camera `c`: "'<name>'" when `names` holds it, else its index.
std::string QuotedCameraName(const std::vector<std::string>& names, int c);

}  // namespace plumb
