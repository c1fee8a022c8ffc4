// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: RIG.yaml (`plumb solve --rig`, `plumb track --rig`); what it accepts is a
// valid rig whose YAML text reads back to the same rig, distances bit-exact.
#include <cstdint>
#include <string>
#include <vector>

#include "solver/io/rig_yaml.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  plumb::fuzz::QuietLogs();
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto rig = plumb::ParseRigYaml(text, "fuzz.yaml");
  if (!rig.ok()) return 0;
  PLUMB_FUZZ_CHECK(rig->Check().ok());
  auto again = plumb::ParseRigYaml(plumb::RigToYaml(*rig), "written.yaml");
  PLUMB_FUZZ_CHECK(again.ok());
  PLUMB_FUZZ_CHECK(again->string.bead_distances_m == rig->string.bead_distances_m);
  PLUMB_FUZZ_CHECK(again->cameras.size() == rig->cameras.size());
  for (size_t i = 0; i < rig->cameras.size(); ++i) {
    PLUMB_FUZZ_CHECK(again->cameras[i].id == rig->cameras[i].id &&
                     again->cameras[i].width == rig->cameras[i].width &&
                     again->cameras[i].height == rig->cameras[i].height);
  }
  return 0;
}
