// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: plumbd.yaml (/etc/plumb/plumbd.yaml, `plumbd --config`, SIGHUP reloads),
// parsed and validated as plumbd does at start.
#include <cstdint>
#include <string>

#include "daemon/config.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  plumb::fuzz::QuietLogs();
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto config = plumb::plumbd::ParseConfig(text, "fuzz.yaml");
  if (!config.ok()) return 0;
  PLUMB_FUZZ_CHECK(config->source == "fuzz.yaml");
  return 0;
}
