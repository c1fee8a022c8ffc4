// SPDX-License-Identifier: Apache-2.0
// Reading an LCM log of bead observations (plumbd's state-directory observations.lcmlog, or any
// log lcm-logger recorded of PLUMB_OBSERVATIONS) into a Dataset, grouped into instants exactly as
// plumbd groups them live. This is what `plumb solve --observations run.lcmlog` uses.
#pragma once

#include <cstdint>
#include <string>

#include "daemon/config.h"
#include "solver/dataset.h"
#include "solver/status.h"

namespace plumb::plumbd {

struct LcmlogReadOptions {
  // Only events of this channel; "" = every event whose bytes decode as bead_observation_t
  // (a log of several channels, recorded with lcm-logger).
  std::string channel;
  // Grouping and filtering (sync_tolerance_s, min_beads, min_instant_interval_s); the targets
  // are not used.
  CollectionConfig collection;
};

struct LcmlogReadSummary {
  int64_t events = 0;          // Events in the log (checksum events and dropped ones aside).
  int64_t dropped_events = 0;  // Events that failed their checksum (a warning names each).
  int64_t observations = 0;    // bead_observation_t accepted.
  int64_t other_events = 0;    // Events of other channels or types.
  int64_t invalid = 0;         // bead_observation_t refused by the validation (named in warnings).
  int64_t unknown_camera = 0;
  int64_t instants = 0;
  std::string first_problem;  // The first refused observation or unknown camera, for messages.
};

// The dataset of the rig's cameras and string from the log at `path`. Errors: the file cannot be
// read (kNotFound / kIoError), or it holds no usable observation of the rig's cameras
// (kInvalidArgument naming the log and what was found instead).
StatusOr<Dataset> ReadObservationLog(const std::string& path, const Rig& rig,
                                     const LcmlogReadOptions& options = {},
                                     LcmlogReadSummary* summary = nullptr);

// True when the file starts like an LCM log (its first four bytes are the sync word).
bool LooksLikeLcmLog(const std::string& path);

}  // namespace plumb::plumbd
