// SPDX-License-Identifier: Apache-2.0
// The room YAML of the synthetic capture room: cameras, bead string, hangings, motion, instant
// sampling, observation noise and rendering, in one file, strictly validated. The commented
// default room (kDefaultRoomYaml, also capture/synthetic/rooms/default.yaml) documents every key.
//
// Strictness: an unknown key, a missing required key, a value of the wrong type or out of its
// range is refused with "<file>:<line>: <key.path>: <problem>"; nothing is silently ignored.
#pragma once

#include <string>

#include "capture/synthetic/renderer.h"
#include "solver/simulation/observation_generator.h"
#include "solver/simulation/scene.h"
#include "solver/status.h"

namespace plumb::synthetic {

struct SyntheticRoom {
  sim::SceneOptions scene;
  sim::ObservationOptions observations;  // The "noisy" observations of `plumb simulate`.
  RenderOptions render;
  std::string source;  // The file it came from, or "<default room>".
};

// The embedded default room: 8 cameras of 1280x1024 on a 2 m ring, 4 beads, one hanging.
extern const char kDefaultRoomYaml[];
constexpr const char* kDefaultRoomSource = "<default room>";

// Parses room YAML text; `source` names it in every message.
StatusOr<SyntheticRoom> ParseRoomYaml(const std::string& text, const std::string& source);
// Reads a room file; "" or "default" gives the embedded default room.
StatusOr<SyntheticRoom> LoadRoom(const std::string& path);

}  // namespace plumb::synthetic
