// SPDX-License-Identifier: Apache-2.0
// plumbd's `solver.timing`: triggered cameras whose stamps are host arrival times are solved
// with the synchronized model (the arrival jitter is not taken for exposure times), free-running
// ones with the continuous-time model; `auto` picks from the cameras' trigger.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "daemon/config.h"
#include "daemon/daemon.h"
#include "tests/daemon_test_support.h"

namespace plumb::plumbd {
namespace {

// A triggered room: every camera exposes at the instant, but each frame is stamped on arrival at
// the host, `jitter_ms` (uniform) after the earliest camera's stamp of that instant.
Dataset TriggeredRoomWithArrivalStamps(double jitter_ms) {
  // 30 instants/s: close enough in time for the continuous-time model's motion fits.
  daemon_test::SimulatedRoom room =
      daemon_test::MakeSimulatedRoom(/*num_instants=*/150, /*seed=*/31, /*noise_px=*/0.3,
                                     /*num_cameras=*/3, /*instant_rate_hz=*/30.0);
  Dataset dataset = room.dataset;
  std::map<int64_t, int64_t> earliest;  // instant -> earliest stamp
  for (const BeadPoint& p : dataset.points) {
    auto [it, fresh] = earliest.emplace(p.instant.value(), p.time_ns);
    if (!fresh) it->second = std::min(it->second, p.time_ns);
  }
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> arrival(0.0, jitter_ms * 1e6);
  std::map<std::pair<int64_t, int>, int64_t> stamp;  // (instant, camera) -> arrival stamp
  for (BeadPoint& p : dataset.points) {
    auto [it, fresh] = stamp.emplace(std::make_pair(p.instant.value(), p.camera.value()), 0);
    if (fresh) it->second = earliest[p.instant.value()] + static_cast<int64_t>(arrival(rng));
    p.time_ns = it->second;
  }
  return dataset;
}

double MeanCameraRms(const Calibration& c) {
  double sum = 0.0;
  for (const CameraCalibration& cam : c.cameras) sum += cam.rms_px;
  return c.cameras.empty() ? 0.0 : sum / static_cast<double>(c.cameras.size());
}

TEST(DaemonTimingTest, TriggeredCamerasWithArrivalStampsSolveSynchronized) {
  const Dataset dataset = TriggeredRoomWithArrivalStamps(/*jitter_ms=*/4.0);
  ASSERT_FALSE(dataset.points.empty());
  const DaemonHooks hooks = DefaultHooks();
  SolverConfig synchronized;
  synchronized.timing = "synchronized";
  SolverConfig continuous;
  continuous.timing = "continuous";
  const StatusOr<Calibration> sync = hooks.solve(dataset, synchronized);
  const StatusOr<Calibration> cont = hooks.solve(dataset, continuous);
  ASSERT_TRUE(sync.ok()) << sync.status().ToString();
  ASSERT_TRUE(cont.ok()) << cont.status().ToString();
  ASSERT_TRUE(sync->success) << sync->message;
  // Synchronized: no clock offsets estimated from the stamps, and the residuals are the pixel
  // noise (0.3 px per coordinate: a per-point RMS near 0.3 sqrt(2) = 0.42 px).
  for (const CameraCalibration& cam : sync->cameras) {
    EXPECT_TRUE(std::isnan(cam.time_offset_ns)) << cam.camera.id << ": " << cam.time_offset_ns;
    EXPECT_LT(cam.rms_px, 0.5) << cam.camera.id;
  }
  // Continuous: the model fits offsets to the arrival stamps and takes their jitter for the
  // string's motion, which the residuals show.
  bool estimated = false;
  for (const CameraCalibration& cam : cont->cameras) {
    estimated = estimated || std::isfinite(cam.time_offset_ns);
  }
  EXPECT_TRUE(estimated) << cont->world_frame;
  std::printf("4 ms arrival jitter: mean camera rms %.3f px synchronized, %.3f px continuous\n",
              MeanCameraRms(*sync), MeanCameraRms(*cont));
  EXPECT_GT(MeanCameraRms(*cont), MeanCameraRms(*sync))
      << "synchronized " << MeanCameraRms(*sync) << " px, continuous " << MeanCameraRms(*cont);
}

}  // namespace
}  // namespace plumb::plumbd
