// SPDX-License-Identifier: Apache-2.0
// The names of the network failure kinds and the classification of a plain Status.
#include "solver/network/network_failure.h"

namespace plumb {

const char* NetworkFailureKindName(NetworkFailureKind kind) {
  switch (kind) {
    case NetworkFailureKind::kNone:
      return "none";
    case NetworkFailureKind::kInvalidInput:
      return "invalid input";
    case NetworkFailureKind::kNoCameraStarted:
      return "no camera started";
    case NetworkFailureKind::kPlanarSwing:
      return "planar swing";
    case NetworkFailureKind::kCameraUndetermined:
      return "camera undetermined";
    case NetworkFailureKind::kUndetermined:
      return "undetermined";
    case NetworkFailureKind::kNotConverged:
      return "not converged";
    case NetworkFailureKind::kOther:
      return "other";
  }
  return "?";
}

NetworkFailure NetworkFailure::FromStatus(Status status, int camera) {
  NetworkFailureKind kind = NetworkFailureKind::kOther;
  switch (status.code()) {
    case StatusCode::kOk:
      kind = NetworkFailureKind::kNone;
      break;
    case StatusCode::kInvalidArgument:
    case StatusCode::kOutOfRange:
      kind = NetworkFailureKind::kInvalidInput;
      break;
    case StatusCode::kNotConverged:
      kind = NetworkFailureKind::kNotConverged;
      break;
    default:
      break;
  }
  return NetworkFailure{kind, camera, std::move(status)};
}

std::string QuotedCameraName(const std::vector<std::string>& names, int c) {
  return c >= 0 && c < static_cast<int>(names.size()) ? "'" + names[c] + "'" : std::to_string(c);
}

}  // namespace plumb
