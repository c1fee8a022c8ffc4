// SPDX-License-Identifier: Apache-2.0
// The room YAML of the synthetic capture room: cameras, bead string, hangings, motion, instant
// sampling, observation noise and rendering, in one file, strictly validated. The commented
// default room (kDefaultRoomYaml, also capture/synthetic/rooms/default.yaml) documents every key.
//
// Read through the tables of solver/io/yaml_options.h, with their one policy: an unknown key is
// refused naming the nearest valid key (or the valid keys), a key given twice and a missing
// required key are refused, a value of the wrong type or out of its range is refused with
// "<file>:<line>: <key.path> must be ..., got ..."; an absent or null key keeps its default.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "capture/synthetic/renderer.h"
#include "solver/simulation/observation_generator.h"
#include "solver/simulation/scene.h"
#include "solver/status.h"

namespace plumb::synthetic {

// Free-running cameras beyond the scene's clock options (cameras.timing): each camera's
// timestamps are late by its own latency, and it counts its frames from its own start.
struct CameraClockOptions {
  bool random_phase = false;          // phase: random (the scene's offset spread is half a period).
  int64_t latency_spread_ns = 0;      // Latency drawn uniformly in [-spread, +spread].
  bool own_counters = false;          // Counter starts drawn in [0, kMaxCounterStart).
  std::map<int, int64_t> latency_ns;  // Per-camera replacements (overrides), by index.
  std::map<int, uint64_t> counter_start;  // Per-camera replacements (overrides), by index.
};
inline constexpr uint64_t kMaxCounterStart = 1000000;

// One camera's clock as drawn from the room's seed.
struct CameraClock {
  int64_t latency_ns = 0;      // Added to the camera's timestamp_bias_ns.
  uint64_t counter_start = 0;  // The camera's frame counter at instant 0.
};

struct SyntheticRoom {
  sim::SceneOptions scene;
  CameraClockOptions clocks;
  sim::ObservationOptions observations;  // The "noisy" observations of `plumb simulate`.
  RenderOptions render;
  std::string source;  // The file it came from, or "<default room>".
};

// The embedded default room: 8 cameras of 1280x1024 on a 2 m ring, 4 beads, one hanging.
extern const char kDefaultRoomYaml[];
constexpr const char* kDefaultRoomSource = "<default room>";

// Every camera's latency and counter start (the same for the same room and seed).
std::vector<CameraClock> DrawCameraClocks(const SyntheticRoom& room);
// Adds each camera's latency to its timestamp_bias_ns and to the timestamps of its captures.
void ApplyCameraClocks(const std::vector<CameraClock>& clocks, sim::SimulatedScene* scene);

// Parses room YAML text; `source` names it in every message.
StatusOr<SyntheticRoom> ParseRoomYaml(const std::string& text, const std::string& source);
// Reads a room file; "" or "default" gives the embedded default room.
StatusOr<SyntheticRoom> LoadRoom(const std::string& path);

}  // namespace plumb::synthetic
