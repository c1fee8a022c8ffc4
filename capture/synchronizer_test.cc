// SPDX-License-Identifier: Apache-2.0
// Tests of the synchronizer: grouping by timestamp and by frame counter, drops, skips, partial
// instants, streaming emission and option checks.
#include "capture/synchronizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <set>

namespace plumb {
namespace {

constexpr int64_t kPeriod = 33'333'333;  // 30 Hz.
constexpr int64_t kStart = 1'700'000'000'000'000'000;

BeadObservation Obs(const std::string& camera, uint64_t sequence, int64_t t) {
  BeadObservation o;
  o.camera_id = camera;
  o.frame_sequence = sequence;
  o.timestamp_ns = t;
  DetectedBead b;
  b.bead = 0;
  b.uv = {static_cast<double>(sequence), 1.0};
  o.beads.push_back(b);
  return o;
}

SynchronizerOptions Options(std::vector<std::string> cameras = {}) {
  SynchronizerOptions o;
  o.frame_period_ns = kPeriod;
  o.tolerance_ns = 4'000'000;
  o.camera_ids = std::move(cameras);
  return o;
}

// Frames of `cameras` at 30 Hz with uniform jitter of +-jitter_ns; camera k drops each frame with
// probability drop[k]. Returns the items and the true instant index of each (via frame_sequence).
std::vector<BeadObservation> Simulate(const std::vector<std::string>& cameras, int frames,
                                      int64_t jitter_ns, const std::vector<double>& drop,
                                      uint32_t seed, std::vector<int>* dropped = nullptr) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int64_t> jitter(-jitter_ns, jitter_ns);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<BeadObservation> items;
  if (dropped) dropped->assign(cameras.size(), 0);
  for (int f = 0; f < frames; ++f) {
    for (size_t c = 0; c < cameras.size(); ++c) {
      const int64_t j = jitter(rng);
      if (u(rng) < drop[c]) {
        if (dropped) ++(*dropped)[c];
        continue;
      }
      items.push_back(Obs(cameras[c], static_cast<uint64_t>(f), kStart + f * kPeriod + j));
    }
  }
  return items;
}

TEST(SynchronizerTest, GroupsJitteredFramesIntoCompleteInstants) {
  const std::vector<std::string> cams = {"a", "b", "c"};
  auto items = Simulate(cams, 300, 1'500'000, {0, 0, 0}, 7);
  std::shuffle(items.begin(), items.end(), std::mt19937(11));  // Offline input in any order.
  auto result = SynchronizeAll(items, Options());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  ASSERT_EQ(result->instants.size(), 300u);
  EXPECT_EQ(result->stats.complete_instants, 300u);
  EXPECT_EQ(result->stats.partial_instants, 0u);
  for (size_t i = 0; i < result->instants.size(); ++i) {
    const auto& instant = result->instants[i];
    EXPECT_EQ(instant.id.value(), static_cast<int64_t>(i));
    ASSERT_EQ(instant.NumPresent(), 3);
    for (const auto& item : instant.items) EXPECT_EQ(item->frame_sequence, i);
    // The mean of three jittered stamps is within the jitter of the true time.
    EXPECT_LE(std::llabs(instant.time_ns - (kStart + static_cast<int64_t>(i) * kPeriod)),
              1'500'000);
  }
  for (const auto& cs : result->stats.cameras) {
    EXPECT_EQ(cs.grouped, 300u);
    EXPECT_EQ(cs.missed, 0u);
    EXPECT_EQ(cs.skipped, 0u);
  }
}

TEST(SynchronizerTest, KeepsPartialInstantsAndCountsDropsPerCamera) {
  const std::vector<std::string> cams = {"a", "b", "c"};
  std::vector<int> dropped;
  // Every camera delivers frame 0, so all three are known from the start.
  auto items = Simulate(cams, 1, 1'000'000, {0, 0, 0}, 1);
  auto rest = Simulate(cams, 500, 1'000'000, {0.0, 0.1, 0.3}, 3, &dropped);
  items.clear();
  for (auto& o : rest) items.push_back(o);
  auto result = SynchronizeAll(items, Options(cams));
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const SyncStats& s = result->stats;
  // Camera a never drops, so every frame index is an instant.
  EXPECT_EQ(s.instants, 500u);
  EXPECT_GT(s.partial_instants, 0u);
  for (size_t c = 0; c < cams.size(); ++c) {
    SCOPED_TRACE(cams[c]);
    const CameraSyncStats& cs = s.cameras[c];
    // A drop of frame 0 delays the camera's start; later drops are all seen as misses.
    EXPECT_LE(cs.missed, static_cast<uint64_t>(dropped[c]));
    EXPECT_GE(cs.missed + 2, static_cast<uint64_t>(dropped[c]));
    EXPECT_EQ(cs.grouped, cs.items);
    EXPECT_NEAR(cs.sequence_gaps, cs.missed, 2.0);
  }
  EXPECT_NEAR(s.cameras[1].drop_rate(), 0.1, 0.04);  // Binomial sd at n=500: 0.013.
  EXPECT_NEAR(s.cameras[2].drop_rate(), 0.3, 0.06);  // sd 0.02.
  for (const auto& instant : result->instants) {
    for (const auto& item : instant.items) {
      if (item) {
        EXPECT_EQ(item->frame_sequence, static_cast<uint64_t>(instant.id.value()));
      }
    }
  }
}

TEST(SynchronizerTest, NeverMergesFramesFurtherApartThanTheTolerance) {
  std::vector<BeadObservation> items;
  for (int f = 0; f < 50; ++f) {
    items.push_back(Obs("a", f, kStart + f * kPeriod));
    items.push_back(Obs("b", f, kStart + f * kPeriod + 10'000'000));  // 10 ms late, tolerance 4.
  }
  auto result = SynchronizeAll(items, Options());
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->instants.size(), 100u);
  for (const auto& instant : result->instants) EXPECT_EQ(instant.NumPresent(), 1);
  EXPECT_EQ(result->stats.complete_instants, 0u);
}

TEST(SynchronizerTest, SkipsTheSecondFrameOfACameraInOneInstant) {
  std::vector<BeadObservation> items;
  for (int f = 0; f < 40; ++f) {
    items.push_back(Obs("a", f, kStart + f * kPeriod));
    // Camera b repeats each frame 1 ms later (a double delivery): one of the two is skipped.
    items.push_back(Obs("b", 2 * f, kStart + f * kPeriod + 2'000'000));
    items.push_back(Obs("b", 2 * f + 1, kStart + f * kPeriod + 3'000'000));
  }
  auto result = SynchronizeAll(items, Options());
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->instants.size(), 40u);
  EXPECT_EQ(result->stats.complete_instants, 40u);
  EXPECT_EQ(result->stats.cameras[1].skipped, 40u);
  EXPECT_NEAR(result->stats.cameras[1].skip_rate(), 0.5, 1e-12);
  for (const auto& instant : result->instants) {
    // The nearer of the two (2 ms after a) is kept.
    EXPECT_EQ(instant.items[1]->frame_sequence % 2, 0u);
  }
}

TEST(SynchronizerTest, StreamingEmitsWhenCompleteAndWaitsForLateCameras) {
  Synchronizer<BeadObservation> sync(Options({"a", "b"}));
  ASSERT_TRUE(sync.Add(Obs("a", 0, kStart)).ok());
  EXPECT_TRUE(sync.Pop().empty());  // b has not been seen: a alone is not final...
  ASSERT_TRUE(sync.Add(Obs("b", 0, kStart + 1'000'000)).ok());
  auto ready = sync.Pop();
  ASSERT_EQ(ready.size(), 1u);  // ...until b arrives: complete.
  EXPECT_EQ(ready[0].NumPresent(), 2);
  EXPECT_EQ(ready[0].time_ns, kStart + 500'000);

  // Frame 1 of a; b is late. Not emitted while b could still deliver it.
  ASSERT_TRUE(sync.Add(Obs("a", 1, kStart + kPeriod)).ok());
  EXPECT_TRUE(sync.Pop().empty());
  // b delivers frame 2 (it dropped 1): instant 1 is final without b.
  ASSERT_TRUE(sync.Add(Obs("b", 2, kStart + 2 * kPeriod)).ok());
  ready = sync.Pop();
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].NumPresent(), 1);
  EXPECT_TRUE(ready[0].items[0].has_value());
  EXPECT_EQ(sync.stats().cameras[1].missed, 1u);
  EXPECT_EQ(sync.stats().cameras[1].sequence_gaps, 1u);

  // A frame older than an emitted instant is late: skipped, not an error.
  ASSERT_TRUE(sync.Add(Obs("a", 1, kStart + kPeriod - 100)).ok());
  EXPECT_EQ(sync.stats().cameras[0].skipped, 1u);
  EXPECT_EQ(sync.stats().cameras[0].out_of_order, 1u);
}

TEST(SynchronizerTest, StreamingEmitsAfterTheLatencyWhenACameraStops) {
  SynchronizerOptions options = Options({"a", "b"});
  options.max_latency_ns = 5 * kPeriod;
  Synchronizer<BeadObservation> sync(options);
  size_t emitted = 0;
  for (int f = 0; f < 10; ++f) {
    ASSERT_TRUE(sync.Add(Obs("a", f, kStart + f * kPeriod)).ok());
    ASSERT_TRUE(sync.Add(Obs("b", f, kStart + f * kPeriod + 1000)).ok());
    emitted += sync.Pop().size();
  }
  EXPECT_EQ(emitted, 10u);
  // b stops answering: a's instants wait for b up to the latency, then go out without it.
  for (int f = 10; f < 20; ++f) {
    ASSERT_TRUE(sync.Add(Obs("a", f, kStart + f * kPeriod)).ok());
    emitted += sync.Pop().size();
  }
  // Instants 10..13 are more than 5 periods older than frame 19.
  EXPECT_EQ(emitted, 14u);
  // Marking b inactive releases the rest at once.
  sync.SetCameraActive("b", false);
  emitted += sync.Pop().size();
  EXPECT_EQ(emitted, 20u);
  EXPECT_EQ(sync.stats().cameras[1].missed, 10u);
  EXPECT_EQ(sync.NumPending(), 0u);
}

TEST(SynchronizerTest, FrameCounterModeAlignsOffsetCountersDespiteTimestampJitter) {
  // Three cameras on one trigger line with counters that started at different values. Host
  // timestamps jitter by up to 12 ms (more than the tolerance): only the counter can group them.
  std::mt19937 rng(5);
  std::uniform_int_distribution<int64_t> jitter(-12'000'000, 12'000'000);
  std::uniform_real_distribution<double> u(0, 1);
  const std::vector<uint64_t> first = {100, 5000, 7};
  std::vector<BeadObservation> items;
  int dropped_b = 0;
  for (int f = 0; f < 200; ++f) {
    for (int c = 0; c < 3; ++c) {
      const int64_t j = f == 0 ? 0 : jitter(rng);
      if (c == 1 && f > 0 && u(rng) < 0.1) {
        ++dropped_b;
        continue;
      }
      items.push_back(
          Obs(std::string(1, static_cast<char>('a' + c)), first[c] + f, kStart + f * kPeriod + j));
    }
  }
  SynchronizerOptions options = Options();
  options.mode = SyncMode::kFrameCounter;
  Synchronizer<BeadObservation> sync(options);
  std::vector<SyncedInstant<BeadObservation>> instants;
  for (auto& o : items) {
    ASSERT_TRUE(sync.Add(o).ok());
    for (auto& i : sync.Pop()) instants.push_back(std::move(i));
  }
  for (auto& i : sync.Flush()) instants.push_back(std::move(i));
  ASSERT_EQ(instants.size(), 200u);
  for (size_t k = 0; k < instants.size(); ++k) {
    EXPECT_EQ(instants[k].counter, static_cast<int64_t>(100 + k));
    ASSERT_TRUE(instants[k].items[0].has_value());
    EXPECT_EQ(instants[k].items[0]->frame_sequence, 100 + k);
    if (instants[k].items[2]) {
      EXPECT_EQ(instants[k].items[2]->frame_sequence, 7 + k);
    }
    if (instants[k].items[1]) {
      EXPECT_EQ(instants[k].items[1]->frame_sequence, 5000 + k);
    }
  }
  EXPECT_EQ(sync.stats().cameras[1].missed, static_cast<uint64_t>(dropped_b));
  EXPECT_EQ(sync.stats().cameras[2].missed, 0u);

  // The same stream by timestamp cannot group the jittered frames.
  auto by_time = SynchronizeAll(items, Options());
  ASSERT_TRUE(by_time.ok());
  EXPECT_GT(by_time->instants.size(), 200u);
}

TEST(SynchronizerTest, FrameCounterModeWithAlignedCountersAndALateCamera) {
  SynchronizerOptions options = Options();
  options.mode = SyncMode::kFrameCounter;
  options.counters_aligned = true;
  std::vector<BeadObservation> items;
  for (int f = 0; f < 30; ++f) {
    items.push_back(Obs("a", f, kStart + f * kPeriod));
    if (f >= 10) items.push_back(Obs("b", f, kStart + f * kPeriod + 15'000'000));
  }
  auto result = SynchronizeAll(items, options);
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(result->instants.size(), 30u);
  for (int f = 0; f < 30; ++f) {
    EXPECT_EQ(result->instants[f].NumPresent(), f >= 10 ? 2 : 1) << f;
  }
  // b joined at frame 10: the earlier instants are not its misses.
  EXPECT_EQ(result->stats.cameras[1].missed, 0u);
}

TEST(SynchronizerTest, FrameCounterModeAlignsALateCameraByTheFramePeriod) {
  SynchronizerOptions options = Options();
  options.mode = SyncMode::kFrameCounter;
  Synchronizer<BeadObservation> sync(options);
  for (int f = 0; f < 5; ++f) ASSERT_TRUE(sync.Add(Obs("a", 50 + f, kStart + f * kPeriod)).ok());
  // b's first frame is 9 ms off the nearest instant (beyond the tolerance): it is placed by
  // counting periods from the newest instant.
  ASSERT_TRUE(sync.Add(Obs("b", 900, kStart + 4 * kPeriod + 9'000'000)).ok());
  ASSERT_TRUE(sync.Add(Obs("a", 55, kStart + 5 * kPeriod)).ok());
  ASSERT_TRUE(sync.Add(Obs("b", 901, kStart + 5 * kPeriod + 9'000'000)).ok());
  auto out = sync.Flush();
  ASSERT_EQ(out.size(), 6u);
  EXPECT_EQ(out[4].NumPresent(), 2);
  EXPECT_EQ(out[4].items[1]->frame_sequence, 900u);
  EXPECT_EQ(out[5].items[1]->frame_sequence, 901u);
}

TEST(SynchronizerTest, MinCamerasDiscardsSmallInstants) {
  SynchronizerOptions options = Options();
  options.min_cameras = 2;
  std::vector<BeadObservation> items;
  for (int f = 0; f < 20; ++f) {
    items.push_back(Obs("a", f, kStart + f * kPeriod));
    if (f % 2 == 0) items.push_back(Obs("b", f, kStart + f * kPeriod + 100));
  }
  auto result = SynchronizeAll(items, options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->instants.size(), 10u);
  EXPECT_EQ(result->stats.discarded_instants, 10u);
  EXPECT_EQ(result->stats.cameras[0].unmatched, 10u);
}

TEST(SynchronizerTest, WorksOnFrames) {
  Synchronizer<Frame> sync(Options({"left", "right"}));
  for (int f = 0; f < 3; ++f) {
    for (const char* cam : {"left", "right"}) {
      Frame frame = Frame::FromPixels(std::vector<uint8_t>(4, static_cast<uint8_t>(f)), 2, 2,
                                      PixelFormat::kMono8);
      frame.camera_id = cam;
      frame.sequence = f;
      frame.timestamp_ns = kStart + f * kPeriod;
      ASSERT_TRUE(sync.Add(std::move(frame)).ok());
    }
  }
  auto out = sync.Pop();
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[2].items[1]->image.data[0], 2);
  EXPECT_EQ(out[2].items[1]->camera_id, "right");
}

// Free-running cameras: each exposes at its own phase (relative to the reference, anywhere in
// the period but for a margin of the jitter), stamps with +-0.2 ms jitter and counts from its
// own random start. Frame f of every camera is nearest to the reference's frame f.
struct FreeRunning {
  std::vector<BeadObservation> items;  // In time order.
  std::vector<uint64_t> counter_start;
};
FreeRunning SimulateFreeRunning(const std::vector<std::string>& cameras, int frames,
                                const std::vector<int64_t>& stamp_offset_ns, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int64_t> phase(-kPeriod / 2 + 1'000'000, kPeriod / 2 - 1'000'000);
  std::uniform_int_distribution<int64_t> jitter(-200'000, 200'000);
  std::uniform_int_distribution<uint64_t> start(0, 1'000'000);
  FreeRunning run;
  std::vector<int64_t> phases;
  for (size_t c = 0; c < cameras.size(); ++c) {
    phases.push_back(c == 0 ? 0 : phase(rng));
    run.counter_start.push_back(start(rng));
  }
  for (int f = 0; f < frames; ++f) {
    for (size_t c = 0; c < cameras.size(); ++c) {
      const int64_t t = kStart + f * kPeriod + phases[c] + jitter(rng) + stamp_offset_ns[c];
      run.items.push_back(Obs(cameras[c], run.counter_start[c] + f, t));
    }
  }
  std::stable_sort(run.items.begin(), run.items.end(),
                   [](const BeadObservation& a, const BeadObservation& b) {
                     return a.timestamp_ns < b.timestamp_ns;
                   });
  return run;
}

// Streams `run` through a synchronizer; per instant, the frame indices (counter - start) of its
// items. Fails the test on an instant with one camera twice (impossible by construction).
std::vector<std::set<int64_t>> StreamFrames(Synchronizer<BeadObservation>* sync,
                                            const FreeRunning& run,
                                            const std::vector<std::string>& cameras) {
  std::vector<std::set<int64_t>> frames_of_instant;
  auto collect = [&](const std::vector<SyncedInstant<BeadObservation>>& instants) {
    for (const auto& instant : instants) {
      std::set<int64_t> frames;
      for (const auto& item : instant.items) {
        if (!item) continue;
        const size_t c =
            std::find(cameras.begin(), cameras.end(), item->camera_id) - cameras.begin();
        frames.insert(static_cast<int64_t>(item->frame_sequence - run.counter_start[c]));
      }
      frames_of_instant.push_back(frames);
    }
  };
  for (const BeadObservation& o : run.items) {
    EXPECT_TRUE(sync->Add(o).ok());
    collect(sync->Pop());
  }
  collect(sync->Flush());
  return frames_of_instant;
}

TEST(SynchronizerTest, NearestModeGroupsFreeRunningCamerasWithRandomPhases) {
  const std::vector<std::string> cameras = {"ref", "b", "c", "d", "e"};
  const int frames = 300;
  const FreeRunning run = SimulateFreeRunning(cameras, frames, {0, 0, 0, 0, 0}, 3);
  SynchronizerOptions options = Options(cameras);
  options.mode = SyncMode::kNearest;
  ASSERT_TRUE(options.Check().ok());
  Synchronizer<BeadObservation> sync(options);
  const std::vector<std::set<int64_t>> instants = StreamFrames(&sync, run, cameras);
  // No drop, no skip, no mis-grouping: every instant holds frame f of every camera.
  EXPECT_EQ(instants.size(), static_cast<size_t>(frames));
  for (const std::set<int64_t>& f : instants) EXPECT_EQ(f.size(), 1u);
  EXPECT_EQ(sync.stats().complete_instants, static_cast<uint64_t>(frames));
  for (const CameraSyncStats& c : sync.stats().cameras) {
    EXPECT_EQ(c.grouped, static_cast<uint64_t>(frames)) << c.camera_id;
    EXPECT_EQ(c.skipped, 0u) << c.camera_id;
    EXPECT_EQ(c.missed, 0u) << c.camera_id;
  }
  // The timestamp mode (a tolerance below half a period) splits these instants.
  Synchronizer<BeadObservation> by_time(Options(cameras));
  StreamFrames(&by_time, run, cameras);
  EXPECT_LT(by_time.stats().complete_instants, static_cast<uint64_t>(frames) / 10);
  std::printf(
      "5 free-running cameras, %d frames: nearest mode %llu complete instants, timestamp "
      "mode (4 ms tolerance) %llu\n",
      frames, static_cast<unsigned long long>(sync.stats().complete_instants),
      static_cast<unsigned long long>(by_time.stats().complete_instants));
}

TEST(SynchronizerTest, NearestModeWithDroppedReferenceFramesAndALateCamera) {
  const std::vector<std::string> cameras = {"ref", "b", "c"};
  const FreeRunning run = SimulateFreeRunning(cameras, 60, {0, 0, 0}, 5);
  std::vector<BeadObservation> items;
  for (const BeadObservation& o : run.items) {
    const int64_t f = static_cast<int64_t>(o.frame_sequence - run.counter_start[0]);
    if (o.camera_id == "ref" && (f == 10 || f == 11 || f == 30)) continue;             // Dropped.
    if (o.camera_id == "c" && o.frame_sequence - run.counter_start[2] < 20) continue;  // Late.
    items.push_back(o);
  }
  SynchronizerOptions options = Options();  // No camera list: "ref" is the first one seen...
  options.mode = SyncMode::kNearest;
  options.reference_camera = "ref";  // ...and named.
  FreeRunning dropped = run;
  dropped.items = items;
  Synchronizer<BeadObservation> sync(options);
  const std::vector<std::set<int64_t>> instants = StreamFrames(&sync, dropped, cameras);
  EXPECT_EQ(instants.size(), 60u);  // The slots of the dropped reference frames are kept.
  for (const std::set<int64_t>& f : instants) EXPECT_EQ(f.size(), 1u);
  for (const CameraSyncStats& c : sync.stats().cameras) EXPECT_EQ(c.skipped, 0u) << c.camera_id;
}

TEST(SynchronizerTest, TimeOffsetsCorrectLatenciesBeyondHalfAPeriod) {
  // Exposures in step, stamps late by 0.6 periods (opposite signs): the stamps of frame f of "b"
  // and "c" are nearer other frames of the reference until the latencies are corrected.
  const std::vector<std::string> cameras = {"ref", "b", "c"};
  const std::vector<int64_t> latency = {0, 20'000'000, -20'000'000};
  FreeRunning run = SimulateFreeRunning(cameras, 100, latency, 7);
  SynchronizerOptions options = Options(cameras);
  options.mode = SyncMode::kNearest;
  options.tolerance_ns = 1'000'000;
  auto mixed = [](const std::vector<std::set<int64_t>>& instants) {
    int n = 0;
    for (const std::set<int64_t>& f : instants) n += f.size() > 1;
    return n;
  };
  // Exposures in step: no phase, no jitter, only the latencies.
  for (BeadObservation& o : run.items) {
    const size_t c = std::find(cameras.begin(), cameras.end(), o.camera_id) - cameras.begin();
    o.timestamp_ns = kStart +
                     static_cast<int64_t>(o.frame_sequence - run.counter_start[c]) * kPeriod +
                     latency[c];
  }
  Synchronizer<BeadObservation> plain(options);
  EXPECT_GT(mixed(StreamFrames(&plain, run, cameras)), 90);
  Synchronizer<BeadObservation> corrected(options);
  for (size_t c = 0; c < cameras.size(); ++c) {
    ASSERT_TRUE(corrected.SetTimeOffset(cameras[c], -latency[c]).ok());
  }
  EXPECT_EQ(mixed(StreamFrames(&corrected, run, cameras)), 0);
  EXPECT_EQ(corrected.stats().complete_instants, 100u);
  EXPECT_EQ(corrected.SetTimeOffset("zz", 0).code(), StatusCode::kNotFound);
}

TEST(SynchronizerTest, RefusesBadOptionsAndItems) {
  SynchronizerOptions options = Options();
  options.tolerance_ns = kPeriod / 2 + 1;
  Status s = options.Check();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("half the frame period"), std::string::npos) << s.message();
  options = Options({"a", "a"});
  EXPECT_FALSE(options.Check().ok());
  options = Options();
  options.tolerance_ns = 0;
  EXPECT_FALSE(options.Check().ok());
  options = Options();
  options.min_cameras = 0;
  EXPECT_FALSE(options.Check().ok());
  EXPECT_TRUE(Options().Check().ok());
  EXPECT_FALSE(ParseSyncMode("sometimes").ok());
  EXPECT_EQ(*ParseSyncMode("frame_counter"), SyncMode::kFrameCounter);
  EXPECT_EQ(*ParseSyncMode("nearest"), SyncMode::kNearest);
  options = Options({"a", "b"});
  options.mode = SyncMode::kNearest;
  options.frame_period_ns = 0;
  s = options.Check();
  EXPECT_NE(s.message().find("frame_period_ns"), std::string::npos) << s.message();
  options.frame_period_ns = kPeriod;
  options.reference_camera = "q";
  s = options.Check();
  EXPECT_NE(s.message().find("'q' is not in camera_ids"), std::string::npos) << s.message();

  Synchronizer<BeadObservation> sync(Options({"a"}));
  Status unknown = sync.Add(Obs("zz", 0, kStart));
  EXPECT_EQ(unknown.code(), StatusCode::kNotFound);
  EXPECT_NE(unknown.message().find("'zz'"), std::string::npos);
  Status no_time = sync.Add(Obs("a", 3, -1));
  EXPECT_EQ(no_time.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(no_time.message().find("'a'"), std::string::npos);

  std::vector<BeadObservation> items = {Obs("a", 0, kStart), Obs("b", 0, -1)};
  EXPECT_FALSE(SynchronizeAll(items, Options()).ok());
}

}  // namespace
}  // namespace plumb
