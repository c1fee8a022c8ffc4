// SPDX-License-Identifier: Apache-2.0
// Tests of the collector: simulated observations of an 8-camera room become exactly the
// simulator's dataset; targets, coverage, thinning, unknown cameras, mixed hangings; free-running
// cameras grouped by the nearest mode (period given or measured, clock offsets of a calibration);
// clock steps, a stalled clock and a camera seconds off, detected and never grouped wrong.
#include "daemon/collector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <climits>
#include <map>
#include <random>
#include <set>
#include <tuple>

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
  for (const BeadPoint& p : d.points) {
    b.insert({p.camera.value(), p.time_ns, p.bead, p.uv.x(), p.uv.y()});
  }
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

// Identifies a dataset point with the simulated instant it came from: the camera, the bead and
// its (noisy, so unique) pixel position.
using PointKey = std::tuple<int, int, double>;
std::map<PointKey, int64_t> TrueInstants(const Dataset& truth) {
  std::map<PointKey, int64_t> out;
  for (const BeadPoint& p : truth.points) {
    out[{p.camera.value(), p.bead, p.uv.x()}] = p.instant.value();
  }
  return out;
}

struct Grouping {
  int64_t instants = 0;      // Instants of the collector.
  int64_t mixed = 0;         // Instants holding points of two true instants.
  int64_t split = 0;         // True instants spread over two collector instants.
  std::set<int> cameras_in;  // Cameras with points in the dataset.
  bool times_increase = true;
};
Grouping Compare(const Collector& collector, const Dataset& truth) {
  const auto true_instant = TrueInstants(truth);
  std::map<int64_t, std::set<int64_t>> by_collected;
  std::map<int64_t, std::set<int64_t>> by_true;
  std::map<int64_t, int64_t> time_of;
  Grouping g;
  for (const BeadPoint& p : collector.dataset().points) {
    const int64_t t = true_instant.at({p.camera.value(), p.bead, p.uv.x()});
    by_collected[p.instant.value()].insert(t);
    by_true[t].insert(p.instant.value());
    time_of[p.instant.value()] = std::max(time_of[p.instant.value()], p.time_ns);
    g.cameras_in.insert(p.camera.value());
  }
  g.instants = static_cast<int64_t>(by_collected.size());
  for (const auto& [id, t] : by_collected) g.mixed += t.size() > 1;
  for (const auto& [t, ids] : by_true) g.split += ids.size() > 1;
  int64_t last = INT64_MIN;
  for (const auto& [id, t] : time_of) {
    g.times_increase = g.times_increase && t > last;
    last = t;
  }
  return g;
}

bool AnyWarning(const std::vector<std::string>& warnings, const std::string& a,
                const std::string& b) {
  return std::any_of(warnings.begin(), warnings.end(), [&](const std::string& w) {
    return w.find(a) != std::string::npos && w.find(b) != std::string::npos;
  });
}

constexpr int64_t kInstantPeriodNs = 100'000'000;  // The simulated room's 10 instants/s.

// Free-running cameras: each stamps its frames at its own phase, up to +-0.2 period (20 ms) from
// the true instant, so up to 0.4 period apart from each other (no tolerance below half a period
// groups them by timestamp). Nearest grouping, with the period given or measured (whichever
// camera is the reference), rebuilds exactly the true instants; timestamp grouping splits them.
TEST(CollectorTest, NearestGroupingOfFreeRunningCameras) {
  const auto room = MakeSimulatedRoom(150, 8, 0.2);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> phase(-0.2, 0.2);
  std::map<std::string, int64_t> phase_ns;
  for (const CameraInfo& c : room.dataset.rig.cameras) {
    phase_ns[c.id] = static_cast<int64_t>(phase(rng) * kInstantPeriodNs);
  }
  std::vector<BeadObservation> items;
  for (const bead_observation_t& m : room.messages) {
    BeadObservation o = ToBeadObservation(m);
    o.timestamp_ns += phase_ns[o.camera_id];
    items.push_back(o);
  }
  std::sort(items.begin(), items.end(), [](const BeadObservation& a, const BeadObservation& b) {
    return a.timestamp_ns < b.timestamp_ns;
  });
  const int64_t true_instants = [&] {
    std::set<int64_t> ids;
    for (const BeadPoint& p : room.dataset.points) ids.insert(p.instant.value());
    return static_cast<int64_t>(ids.size());
  }();
  auto run = [&](CollectionConfig c, std::vector<std::string>* warnings) {
    Collector collector(room.dataset.rig, std::move(c));
    for (const BeadObservation& o : items) {
      EXPECT_TRUE(collector.Add(o, 0).ok());
      collector.Update(false);
    }
    collector.Update(true);
    if (warnings) *warnings = collector.TakeWarnings();
    return Compare(collector, room.dataset);
  };
  CollectionConfig nearest = Targets(100000);
  nearest.grouping = "nearest";
  nearest.frame_period_s = 0.1;
  const Grouping given = run(nearest, nullptr);
  EXPECT_EQ(given.instants, true_instants);
  EXPECT_EQ(given.mixed, 0);
  EXPECT_EQ(given.split, 0);

  nearest.frame_period_s = 0;  // Measured.
  std::vector<std::string> warnings;
  const Grouping measured = run(nearest, &warnings);
  EXPECT_EQ(measured.instants, true_instants);
  EXPECT_EQ(measured.mixed, 0);
  EXPECT_EQ(measured.split, 0);
  EXPECT_TRUE(AnyWarning(warnings, "frame period 100.000 ms", "measured")) << warnings.size();

  const Grouping by_time = run(Targets(100000), nullptr);  // 4 ms tolerance.
  EXPECT_GT(by_time.split, true_instants / 2);
}

// Stamp latencies beyond half a period (a free-running camera's timestamps late by 60 ms, another
// early by 60 ms): nearest grouping puts their frames into the neighbouring instants until the
// offsets a calibration estimated (time_offset_ns) are applied.
TEST(CollectorTest, CalibratedTimeOffsetsCorrectTheGrouping) {
  const auto room = MakeSimulatedRoom(80, 9, 0.2);
  const std::string late = room.dataset.rig.cameras[2].id;
  const std::string early = room.dataset.rig.cameras[5].id;
  std::vector<BeadObservation> items;
  for (const bead_observation_t& m : room.messages) {
    BeadObservation o = ToBeadObservation(m);
    if (o.camera_id == late) o.timestamp_ns += 60'000'000;
    if (o.camera_id == early) o.timestamp_ns -= 60'000'000;
    items.push_back(o);
  }
  std::sort(items.begin(), items.end(), [](const BeadObservation& a, const BeadObservation& b) {
    return a.timestamp_ns < b.timestamp_ns;
  });
  CollectionConfig c = Targets(100000);
  c.grouping = "nearest";
  c.frame_period_s = 0.1;
  Calibration calibration;
  for (const CameraInfo& info : room.dataset.rig.cameras) {
    CameraCalibration cam;
    cam.camera = info;
    cam.calibrated = true;
    cam.time_offset_ns = info.id == late ? -60e6 : info.id == early ? 60e6 : 0.0;
    calibration.cameras.push_back(cam);
  }
  auto run = [&](bool corrected) {
    Collector collector(room.dataset.rig, c);
    if (corrected) collector.SetTimeOffsets(TimeOffsets(calibration));
    for (const BeadObservation& o : items) EXPECT_TRUE(collector.Add(o, 0).ok());
    collector.Update(true);
    return Compare(collector, room.dataset);
  };
  EXPECT_GT(run(false).split, 40);
  const Grouping g = run(true);
  EXPECT_EQ(g.mixed, 0);
  EXPECT_EQ(g.split, 0);
}

// The host clock steps back by 10 s in the middle of a collection (an NTP step): every camera's
// timestamps jump back. The step is reported, later timestamps are shifted (the same for every
// camera) so that they continue after the earlier ones, and every true instant is kept, whole.
TEST(CollectorTest, ClockStepBackIsBridged) {
  const auto room = MakeSimulatedRoom(100, 10, 0.2);
  const int64_t step_at = room.messages[room.messages.size() / 2].timestamp_ns;
  Collector collector(room.dataset.rig, Targets(100000));
  for (const bead_observation_t& m : room.messages) {
    BeadObservation o = ToBeadObservation(m);
    const bool after = o.timestamp_ns >= step_at;
    if (after) o.timestamp_ns -= 10'000'000'000;
    // Received 2 ms after the exposure, on the same (stepped) host clock.
    ASSERT_TRUE(collector.Add(o, 0, (o.timestamp_ns + 2'000'000) / 1000).ok());
    collector.Update(false);
  }
  collector.Update(true);
  const Grouping g = Compare(collector, room.dataset);
  const Grouping truth = [&] {
    Collector plain(room.dataset.rig, Targets(100000));
    for (const bead_observation_t& m : room.messages) (void)plain.Add(ToBeadObservation(m), 0);
    plain.Update(true);
    return Compare(plain, room.dataset);
  }();
  EXPECT_EQ(g.instants, truth.instants);
  EXPECT_EQ(g.mixed, 0);
  EXPECT_EQ(g.split, 0);
  EXPECT_TRUE(g.times_increase);
  EXPECT_EQ(collector.counters().clock_steps, 1);
  EXPECT_EQ(collector.counters().clock_offset, 0);  // The arrival clock stepped with them.
  EXPECT_EQ(collector.counters().clock_forward_steps, 0);
  const auto warnings = collector.TakeWarnings();
  EXPECT_TRUE(AnyWarning(warnings, "stepped back by 9.", "s")) << warnings.size();
}

// A camera's clock stalls (its timestamps stop advancing) and another camera's clock is 5 s
// ahead of the others': both are reported by name, their observations with wrong stamps are kept
// out, and no instant mixes frames of different true instants.
TEST(CollectorTest, StalledAndOffsetClocksAreKeptOut) {
  const auto room = MakeSimulatedRoom(100, 11, 0.2);
  const std::string stalled = room.dataset.rig.cameras[1].id;
  const std::string ahead = room.dataset.rig.cameras[4].id;
  const int64_t stall_at = room.messages[room.messages.size() / 3].timestamp_ns;
  int64_t frozen = -1;
  Collector collector(room.dataset.rig, Targets(100000));
  for (const bead_observation_t& m : room.messages) {
    BeadObservation o = ToBeadObservation(m);
    const int64_t arrival_us = (o.timestamp_ns + 2'000'000) / 1000;
    if (o.camera_id == stalled && o.timestamp_ns >= stall_at) {
      if (frozen < 0) frozen = o.timestamp_ns;
      o.timestamp_ns = frozen;
    }
    if (o.camera_id == ahead) o.timestamp_ns += 5'000'000'000;
    ASSERT_TRUE(collector.Add(o, 0, arrival_us).ok());
    collector.Update(false);
  }
  collector.Update(true);
  const Grouping g = Compare(collector, room.dataset);
  EXPECT_EQ(g.mixed, 0);
  EXPECT_GT(collector.counters().clock_stalled, 10);
  EXPECT_GT(collector.counters().clock_offset, 50);
  // The camera ahead is never in an instant with another camera.
  const int ahead_index = room.dataset.rig.FindCamera(ahead);
  std::map<int64_t, std::set<int>> cameras_of;
  for (const BeadPoint& p : collector.dataset().points) {
    cameras_of[p.instant.value()].insert(p.camera.value());
  }
  for (const auto& [id, cams] : cameras_of) {
    if (cams.count(ahead_index)) {
      EXPECT_EQ(cams.size(), 1u) << "instant " << id;
    }
  }
  const auto warnings = collector.TakeWarnings();
  EXPECT_TRUE(AnyWarning(warnings, "'" + stalled + "'", "stalled"));
  EXPECT_TRUE(AnyWarning(warnings, "'" + ahead + "'", "5.0"));
}

// One camera's clock jumps 1.2 s forward (below the seconds of the offset check), another one
// delivers nothing for 1.5 s and comes back: the first is a forward step, counted and reported
// by name; the gap of the second is not.
TEST(CollectorTest, ForwardClockStepIsDetectedAndAGapIsNot) {
  const auto room = MakeSimulatedRoom(200, 12, 0.2);
  const std::string jumper = room.dataset.rig.cameras[2].id;
  const std::string gapped = room.dataset.rig.cameras[5].id;
  const int64_t t0 = room.messages.front().timestamp_ns;
  const int64_t t1 = room.messages.back().timestamp_ns;
  ASSERT_GT(t1 - t0, 4'000'000'000) << "the simulated run is too short for the gap";
  const int64_t step_at = t0 + (t1 - t0) / 3;
  const int64_t gap_from = t0 + (t1 - t0) / 2;
  Collector collector(room.dataset.rig, Targets(100000));
  for (const bead_observation_t& m : room.messages) {
    BeadObservation o = ToBeadObservation(m);
    const int64_t arrival_us = (o.timestamp_ns + 2'000'000) / 1000;
    if (o.camera_id == gapped && o.timestamp_ns >= gap_from &&
        o.timestamp_ns < gap_from + 1'500'000'000) {
      continue;
    }
    if (o.camera_id == jumper && o.timestamp_ns >= step_at) o.timestamp_ns += 1'200'000'000;
    ASSERT_TRUE(collector.Add(o, 0, arrival_us).ok());
    collector.Update(false);
  }
  collector.Update(true);
  EXPECT_EQ(collector.counters().clock_forward_steps, 1);
  EXPECT_EQ(collector.counters().clock_steps, 0);
  const auto warnings = collector.TakeWarnings();
  EXPECT_TRUE(AnyWarning(warnings, "'" + jumper + "'", "clock stepped forward"));
  EXPECT_FALSE(AnyWarning(warnings, "'" + gapped + "'", "forward"));
}

}  // namespace
}  // namespace plumb::plumbd
