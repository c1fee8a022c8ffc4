// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: command_t packets as plumbd receives them on PLUMB_COMMAND (safe decoding,
// validation, the command's name).
#include <algorithm>
#include <climits>
#include <cstdint>
#include <string>

#include "daemon/lcm_messages.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > INT_MAX) return 0;
  using namespace plumb::plumbd;
  auto m = DecodeCommand(data, static_cast<int>(size));
  if (!m.ok()) return 0;
  const std::vector<uint8_t> again = Encode(*m);
  PLUMB_FUZZ_CHECK(again.size() == size && std::equal(again.begin(), again.end(), data));
  if (CheckCommand(*m).ok()) {
    const std::string name = CommandName(m->command);
    PLUMB_FUZZ_CHECK(name != "unknown" && ParseCommandName(name) == m->command);
  }
  return 0;
}
