// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: the observation log of the state directory (observations.lcmlog; any LCM
// log for `plumb solve --observations run.lcmlog`): the event reader, the dataset reader, and
// the writer's reopening of an existing log (cutting a torn tail, then appending), which plumbd
// does at every start.
#include <cstdint>
#include <string>

#include "daemon/event_log.h"
#include "daemon/lcm_messages.h"
#include "daemon/lcmlog_dataset.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

const plumb::Rig& FuzzRig() {
  static const plumb::Rig kRig = [] {
    plumb::Rig r;
    r.cameras = {{"cam0", 640, 480}, {"cam7", 1280, 1024}};
    r.string.bead_distances_m = {0.0, 0.25, 0.5, 0.75, 1.0};
    return r;
  }();
  return kRig;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace plumb::plumbd;
  plumb::fuzz::QuietLogs();
  const std::string path = plumb::fuzz::ScratchDir() + "/observations.lcmlog";
  plumb::fuzz::WriteFile(path, data, size);

  auto contents = ReadEventLog(path);
  PLUMB_FUZZ_CHECK(contents.ok());
  PLUMB_FUZZ_CHECK(contents->file_bytes == static_cast<int64_t>(size));
  PLUMB_FUZZ_CHECK(contents->valid_bytes >= 0 && contents->valid_bytes <= contents->file_bytes);
  PLUMB_FUZZ_CHECK(contents->skipped_bytes >= 0 && contents->skipped_bytes <= contents->file_bytes);
  PLUMB_FUZZ_CHECK(contents->verified_events + contents->unverified_events ==
                   static_cast<int64_t>(contents->events.size()));
  PLUMB_FUZZ_CHECK(contents->warnings.size() >= contents->dropped_events.size());

  // Every event tried as bead_observation_t (channel ""), as for a log lcm-logger recorded.
  LcmlogReadSummary summary;
  (void)ReadObservationLog(path, FuzzRig(), LcmlogReadOptions{}, &summary);

  // plumbd restarting on this log: reopen, append one observation, close. Without a corrupted
  // region in the middle (where a resynchronizing read may pair bytes differently once the file
  // grows), the log then holds the old events and the new one, and nothing torn.
  auto writer = EventLogWriter::Open(path);
  PLUMB_FUZZ_CHECK(writer.ok());
  PLUMB_FUZZ_CHECK((*writer)->bytes() == contents->valid_bytes);
  plumb::bead_observation_t m{};
  m.utime = 1;
  m.camera_id = "cam0";
  m.source = "fuzz";
  m.timestamp_ns = 1;
  const std::vector<uint8_t> bytes = Encode(m);
  PLUMB_FUZZ_CHECK((*writer)->Append("PLUMB_OBSERVATIONS", 2, bytes.data(), bytes.size()).ok());
  PLUMB_FUZZ_CHECK((*writer)->Close().ok());
  auto after = ReadEventLog(path);
  PLUMB_FUZZ_CHECK(after.ok());
  if (contents->skipped_bytes == 0) {
    PLUMB_FUZZ_CHECK(after->valid_bytes == after->file_bytes);
    PLUMB_FUZZ_CHECK(after->events.size() == contents->events.size() + 1);
    PLUMB_FUZZ_CHECK(after->events.back().data == bytes);
  }
  return 0;
}
