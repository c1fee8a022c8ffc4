// SPDX-License-Identifier: Apache-2.0
// Tests of the collector: simulated observations of an 8-camera room become exactly the
// simulator's dataset; targets, coverage, thinning, unknown cameras, mixed hangings.
#include "daemon/collector.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "daemon/lcm_messages.h"
#include "tests/daemon_test_support.h"

namespace plumb::plumbd {
namespace {

using daemon_test::MakeSimulatedRoom;

CollectionConfig Targets(int per_camera) {
  CollectionConfig c;
  c.instants_per_camera = per_camera;
  c.max_instants = 100000;
  c.min_beads = 1;
  return c;
}

TEST(CollectorTest, RebuildsTheSimulatedDataset) {
  const auto room = MakeSimulatedRoom(200, 3, 0.2);
  ASSERT_FALSE(room.messages.empty());
  Collector collector(room.dataset.rig, Targets(1000000));
  for (const bead_observation_t& m : room.messages) {
    ASSERT_TRUE(collector.Add(ToBeadObservation(m), m.hanging).ok());
    collector.Update(false);
  }
  collector.Update(true);
  // Same points, same grouping into instants (ids are renumbered 0, 1, ... in time order).
  ASSERT_EQ(collector.dataset().points.size(), room.dataset.points.size());
  std::set<int64_t> instants_in;
  for (const BeadPoint& p : room.dataset.points) instants_in.insert(p.instant.value());
  EXPECT_EQ(collector.NumInstants(), static_cast<int64_t>(instants_in.size()));
  std::map<std::pair<int64_t, int>, std::set<int64_t>> by_time;  // time -> instants seen
  for (const BeadPoint& p : collector.dataset().points) {
    by_time[{p.time_ns, 0}].insert(p.instant.value());
  }
  for (const auto& [t, ids] : by_time) EXPECT_EQ(ids.size(), 1u) << "time " << t.first;
  Dataset d = collector.dataset();
  EXPECT_TRUE(d.Check().ok()) << d.Check().ToString();
  // Every simulated point is there with its pixel position.
  std::multiset<std::tuple<int, int64_t, int, double, double>> a, b;
  for (const BeadPoint& p : room.dataset.points) {
    a.insert({p.camera.value(), p.time_ns, p.bead, p.uv.x(), p.uv.y()});
  }
  for (const BeadPoint& p : d.points)
    b.insert({p.camera.value(), p.time_ns, p.bead, p.uv.x(), p.uv.y()});
  EXPECT_TRUE(a == b);
}

TEST(CollectorTest, SolveDatasetLeavesOutCamerasWithoutASize) {
  const auto room = MakeSimulatedRoom(30, 7, 0.2);
  Rig rig = room.dataset.rig;
  rig.cameras[0].width = rig.cameras[0].height = 0;  // Not known yet (no frame).
  Collector collector(rig, Targets(1000));
  for (const bead_observation_t& m : room.messages) {
    if (m.camera_id == rig.cameras[0].id) continue;
    ASSERT_TRUE(collector.Add(ToBeadObservation(m), m.hanging).ok());
  }
  collector.Update(true);
  std::vector<std::string> warnings;
  Dataset d = collector.SolveDataset(&warnings);
  EXPECT_EQ(d.rig.NumCameras(), rig.NumCameras() - 1);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find(rig.cameras[0].id), std::string::npos);
  EXPECT_TRUE(d.Check().ok()) << d.Check().ToString();
  EXPECT_EQ(d.points.size(), collector.dataset().points.size());
  collector.SetImageSize(rig.cameras[0].id, 1280, 1024);
  EXPECT_EQ(collector.SolveDataset(nullptr).rig.NumCameras(), rig.NumCameras());
}

TEST(CollectorTest, TargetsAndProgress) {
  const auto room = MakeSimulatedRoom(120, 4, 0.2);
  Collector collector(room.dataset.rig, Targets(50));
  EXPECT_FALSE(collector.TargetsReached());
  EXPECT_DOUBLE_EQ(collector.ProgressFraction(), 0.0);
  bool reached = false;
  size_t used = 0;
  for (const bead_observation_t& m : room.messages) {
    ASSERT_TRUE(collector.Add(ToBeadObservation(m), m.hanging).ok());
    collector.Update(false);
    ++used;
    if (collector.TargetsReached()) {
      reached = true;
      break;
    }
  }
  ASSERT_TRUE(reached);
  EXPECT_LT(used, room.messages.size());
  EXPECT_DOUBLE_EQ(collector.ProgressFraction(), 1.0);
  for (const CameraProgress& p : collector.Progress()) {
    EXPECT_GE(p.instants, 50) << p.camera_id;
    EXPECT_GT(p.coverage, 0.0);
    EXPECT_LE(p.coverage, 1.0);
    EXPECT_TRUE(p.size_known);
  }
  // A coverage target no swing of this room reaches keeps collecting.
  CollectionConfig strict = Targets(50);
  strict.min_coverage = 0.999;
  Collector strict_collector(room.dataset.rig, strict);
  for (const bead_observation_t& m : room.messages) {
    ASSERT_TRUE(strict_collector.Add(ToBeadObservation(m), m.hanging).ok());
  }
  strict_collector.Update(true);
  EXPECT_FALSE(strict_collector.TargetsReached());
  EXPECT_LT(strict_collector.ProgressFraction(), 1.0);
}

TEST(CollectorTest, MaxInstantsStopsAndThinningSkips) {
  const auto room = MakeSimulatedRoom(100, 5, 0.0);
  CollectionConfig c = Targets(100000);
  c.max_instants = 30;
  Collector capped(room.dataset.rig, c);
  for (const auto& m : room.messages) ASSERT_TRUE(capped.Add(ToBeadObservation(m), 0).ok());
  capped.Update(true);
  EXPECT_EQ(capped.NumInstants(), 30);
  EXPECT_TRUE(capped.TargetsReached());

  // Instants are 0.1 s apart in the simulated room: keep one per 0.25 s.
  CollectionConfig t = Targets(100000);
  t.min_instant_interval_s = 0.25;
  Collector thinned(room.dataset.rig, t);
  for (const auto& m : room.messages) ASSERT_TRUE(thinned.Add(ToBeadObservation(m), 0).ok());
  thinned.Update(true);
  EXPECT_NEAR(thinned.NumInstants(), 100 / 3.0, 2.0);
  EXPECT_GT(thinned.counters().thinned_instants, 50);
}

TEST(CollectorTest, UnknownCamerasFewBeadsAndMixedHangings) {
  const auto room = MakeSimulatedRoom(20, 6, 0.0);
  CollectionConfig c = Targets(100);
  c.min_beads = 3;
  Collector collector(room.dataset.rig, c);
  BeadObservation stranger = ToBeadObservation(room.messages[0]);
  stranger.camera_id = "camera-nobody-configured";
  const Status s = collector.Add(stranger, 0);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("camera-nobody-configured"), std::string::npos);
  EXPECT_EQ(collector.counters().unknown_camera, 1);

  // Two beads only: received, but not enough for the dataset.
  BeadObservation few = ToBeadObservation(room.messages[0]);
  few.beads.resize(2);
  ASSERT_TRUE(collector.Add(few, 0).ok());
  collector.Update(true);
  EXPECT_EQ(collector.counters().too_few_beads, 1);
  EXPECT_EQ(collector.NumInstants(), 0);

  // One instant whose cameras disagree on the hanging: the majority wins.
  collector.Clear();
  const int64_t t = room.messages[0].timestamp_ns;
  int n = 0;
  for (const auto& m : room.messages) {
    if (m.timestamp_ns != t) continue;
    ASSERT_TRUE(collector.Add(ToBeadObservation(m), n++ == 0 ? 1 : 0).ok());
  }
  ASSERT_GE(n, 3);
  collector.Update(true);
  EXPECT_EQ(collector.NumInstants(), 1);
  EXPECT_EQ(collector.counters().mixed_hanging, 1);
  for (const BeadPoint& p : collector.dataset().points) EXPECT_EQ(p.hanging.value(), 0);
}

}  // namespace
}  // namespace plumb::plumbd
