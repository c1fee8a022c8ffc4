// SPDX-License-Identifier: Apache-2.0
// Tests of reading an LCM log of observations into a Dataset: the simulator's dataset comes
// back, other channels and types are skipped, bad files give clear errors.
#include "daemon/lcmlog_dataset.h"

#include <gtest/gtest.h>

#include <set>

#include "daemon/event_log.h"
#include "daemon/lcm_messages.h"
#include "tests/daemon_test_support.h"

namespace plumb::plumbd {
namespace {

std::string WriteLog(const std::string& name, const daemon_test::SimulatedRoom& room,
                     bool with_noise_events) {
  std::string path = daemon_test::FreshDir("lcmlog_dataset") + "/" + name;
  auto w = EventLogWriter::Open(path);
  EXPECT_TRUE(w.ok());
  int i = 0;
  for (const auto& m : room.messages) {
    const auto b = Encode(m);
    EXPECT_TRUE((*w)->Append("PLUMB_OBSERVATIONS", 1000 + i, b.data(), b.size()).ok());
    if (with_noise_events && i++ % 7 == 0) {
      command_t c;
      c.command = command_t::START;
      const auto cb = Encode(c);
      EXPECT_TRUE((*w)->Append("PLUMB_COMMAND", 1000 + i, cb.data(), cb.size()).ok());
      const std::vector<uint8_t> junk = {1, 2, 3};
      EXPECT_TRUE((*w)->Append("PLUMB_OBSERVATIONS", 1000 + i, junk.data(), junk.size()).ok());
    }
  }
  EXPECT_TRUE((*w)->Close().ok());
  return path;
}

TEST(LcmlogDatasetTest, GivesBackTheSimulatedDataset) {
  const auto room = daemon_test::MakeSimulatedRoom(50, 21, 0.3);
  const std::string path = WriteLog("run.lcmlog", room, true);
  EXPECT_TRUE(LooksLikeLcmLog(path));
  LcmlogReadSummary summary;
  LcmlogReadOptions options;
  options.collection.min_beads = 1;
  auto d = ReadObservationLog(path, room.dataset.rig, options, &summary);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_TRUE(d->Check().ok());
  EXPECT_EQ(summary.observations, static_cast<int64_t>(room.messages.size()));
  EXPECT_EQ(summary.instants, 50);
  EXPECT_GT(summary.other_events, 0);
  ASSERT_EQ(d->points.size(), room.dataset.points.size());
  std::multiset<std::tuple<int, int64_t, int, double, double>> a, b;
  for (const BeadPoint& p : room.dataset.points) {
    a.insert({p.camera.value(), p.time_ns, p.bead, p.uv.x(), p.uv.y()});
  }
  for (const BeadPoint& p : d->points) {
    b.insert({p.camera.value(), p.time_ns, p.bead, p.uv.x(), p.uv.y()});
  }
  EXPECT_TRUE(a == b);

  // Only one channel.
  options.channel = "OTHER";
  EXPECT_FALSE(ReadObservationLog(path, room.dataset.rig, options).ok());
}

TEST(LcmlogDatasetTest, ErrorsNameTheProblem) {
  const auto room = daemon_test::MakeSimulatedRoom(10, 22, 0.3);
  const std::string path = WriteLog("other_rig.lcmlog", room, false);
  Rig other = room.dataset.rig;
  for (auto& c : other.cameras) c.id = "x" + c.id;
  auto d = ReadObservationLog(path, other);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("other_rig.lcmlog"), std::string::npos);
  EXPECT_NE(d.status().message().find("not in the rig"), std::string::npos) << d.status().message();

  EXPECT_EQ(ReadObservationLog("/nonexistent.lcmlog", room.dataset.rig).status().code(),
            StatusCode::kNotFound);
  EXPECT_FALSE(LooksLikeLcmLog("/nonexistent.lcmlog"));
}

}  // namespace
}  // namespace plumb::plumbd
