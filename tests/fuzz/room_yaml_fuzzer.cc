// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: the synthetic room YAML (`plumb simulate --room`, the synthetic backend's
// `room` option); what it accepts is a room whose scene, observation and render options pass
// their own checks (what SimulateScene and the renderer need), wand hangings included.
#include <cstdint>
#include <string>

#include "capture/synthetic/room_config.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  plumb::fuzz::QuietLogs();
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto room = plumb::synthetic::ParseRoomYaml(text, "fuzz.yaml");
  if (!room.ok()) return 0;
  PLUMB_FUZZ_CHECK(room->scene.Check().ok());
  PLUMB_FUZZ_CHECK(room->observations.Check().ok());
  PLUMB_FUZZ_CHECK(room->render.Check().ok());
  PLUMB_FUZZ_CHECK(room->scene.string.hanging_motions.empty() ||
                   room->scene.string.hanging_motions.size() == room->scene.hangings.size());
  return 0;
}
