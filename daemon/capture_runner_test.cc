// SPDX-License-Identifier: Apache-2.0
// Tests of the capture runner's watch tracking (role all, after a calibration): while not
// collecting it tracks one frame per camera and interval of frame time, and nothing when the
// watch is off.
#include "daemon/capture_runner.h"

#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <mutex>
#include <set>
#include <thread>

namespace plumb::plumbd {
namespace {

// Two cameras of the synthetic room on its simulated clock (30 fps from a whole second), 45
// frames each: 1.5 s of frame time (images rendered once and repeated: the test is the pacing).
DaemonConfig TwoSyntheticCameras() {
  StatusOr<DaemonConfig> c = LoadConfig(
      "",
      {{"backends.synthetic.realtime", "false"},
       {"backends.synthetic.frames", "45"},
       {"backends.synthetic.prerender_frames", "8"},
       {"cameras", "[{backend: synthetic, device: cam0}, {backend: synthetic, device: cam1}]"}});
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return c.ok() ? *c : DaemonConfig{};
}

struct IdleRun {
  std::vector<CameraCaptureInfo> cameras;
  std::map<std::string, std::vector<int64_t>> stamps;  // Published observations, per camera.
};

IdleRun RunIdle(double watch_interval_s) {
  IdleRun run;
  std::mutex mutex;
  auto runner = CaptureRunner::Start(TwoSyntheticCameras(), [&](const bead_observation_t& m) {
    std::lock_guard<std::mutex> lock(mutex);
    run.stamps[m.camera_id].push_back(m.timestamp_ns);
  });
  EXPECT_TRUE(runner.ok()) << runner.status().ToString();
  if (!runner.ok()) return run;
  (*runner)->SetWatching(watch_interval_s);
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < end) {
    run.cameras = (*runner)->Cameras();
    bool all_ended = !run.cameras.empty();
    for (const CameraCaptureInfo& c : run.cameras) all_ended = all_ended && c.ended;
    if (all_ended) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  (*runner)->Stop();
  return run;
}

TEST(CaptureRunnerTest, IdleTrackingForTheWatchIsOneFramePerInterval) {
  const IdleRun off = RunIdle(0.0);
  ASSERT_EQ(off.cameras.size(), 2u);
  for (const CameraCaptureInfo& c : off.cameras) {
    EXPECT_TRUE(c.ended) << c.id;
    EXPECT_EQ(c.frames_tracked, 0) << c.id;
  }
  EXPECT_TRUE(off.stamps.empty());

  const IdleRun on = RunIdle(0.5);
  ASSERT_EQ(on.cameras.size(), 2u);
  for (const CameraCaptureInfo& c : on.cameras) {
    EXPECT_EQ(c.stats.frames_delivered, 45u) << c.id;
    // One frame of each of the 3 half seconds (the first may have passed before SetWatching).
    EXPECT_GE(c.frames_tracked, 2) << c.id;
    EXPECT_LE(c.frames_tracked, 3) << c.id;
  }
  // What was published while idle: at most one observation per camera and half second of
  // frame time (15 frames of its counter), near the start of it.
  for (const auto& [id, stamps] : on.stamps) {
    std::set<int64_t> slots;
    for (int64_t t : stamps) {
      EXPECT_TRUE(slots.insert(t / 500'000'000).second) << id << " twice in one interval";
      EXPECT_LT(t % 500'000'000, 100'000'000) << id << ": not the first frame of its interval";
    }
  }
}

}  // namespace
}  // namespace plumb::plumbd
