// SPDX-License-Identifier: Apache-2.0
// Coarse clock offsets and the regrouping by time (solver/network/coarse_offsets.h) on simulated
// free-running rooms: offsets far beyond a frame period and each camera's own instant numbers,
// counters that already follow the times (left alone), and a camera whose times are not its
// frames' (refused, naming it).
#include "solver/network/coarse_offsets.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

#include "solver/math/statistics.h"
#include "solver/network/network_test_util.h"

namespace plumb {
namespace {

testing::RoomSpec LargeOffsetRoom() {
  testing::RoomSpec spec;
  spec.num_cameras = 5;
  spec.num_instants = 300;
  spec.instant_rate_hz = 60.0;
  spec.noise_px = 0.3;
  spec.free_running = true;
  spec.latency_spread_ns = 150'000'000;  // Offsets between cameras of up to 300 ms.
  spec.seed = 11;
  return spec;
}

// Every camera's instants renumbered from its own start, as free-running cameras count.
void OwnCounters(uint64_t seed, Dataset* d) {
  std::mt19937_64 rng(seed);
  std::vector<int64_t> start(d->rig.cameras.size());
  for (int64_t& s : start) s = static_cast<int64_t>(rng() % 1'000'000);
  for (BeadPoint& p : d->points) p.instant = InstantId(p.instant.value() + start[p.camera.value()]);
}

// A smooth signal sampled irregularly and the same signal 0.1234 s later: the correlation peaks
// at that lag.
TEST(LaggedCorrelation, PeaksAtTheShift) {
  std::vector<double> ta, a, tb, b;
  auto f = [](double t) { return std::sin(2.0 * t) + 0.5 * std::sin(5.3 * t + 1.0); };
  for (int k = 0; k < 600; ++k) {
    const double t = k / 60.0 + 0.003 * std::sin(k);
    ta.push_back(t);
    a.push_back(f(t));
    tb.push_back(t + 0.004);
    b.push_back(f(t + 0.004 - 0.1234));
  }
  std::vector<double> lags;
  for (int k = -250; k <= 250; ++k) lags.push_back(0.002 * k);
  const std::vector<double> rho = LaggedCorrelation(ta, a, tb, b, lags, 0.05, 20);
  int best = 0;
  for (size_t k = 0; k < rho.size(); ++k) {
    if (rho[k] > rho[best]) best = static_cast<int>(k);
  }
  EXPECT_NEAR(lags[best], 0.1234, 0.002);
  EXPECT_GT(rho[best], 0.999);
  EXPECT_LT(rho[250], 0.99);  // Lag 0 is clearly worse.
}

// A correlation curve of a swing: one broad hill, and on its flank (beyond distinct_lag_s) a
// wobble of 0.01 (what gaps in a camera's frames leave): no rival. A second hill of its own,
// 0.95 high behind a dip to 0.5, is one; a lower one (0.85) is a rival that leaves the margin.
TEST(FindCorrelationPeaks, AWobbleOnTheFlankIsNoRivalAHillIs) {
  const CoarseOffsetOptions options;
  std::vector<double> lags, rho;
  for (int k = -250; k <= 250; ++k) {
    const double lag = 0.002 * k;
    lags.push_back(lag);
    rho.push_back(std::cos(2.0 * M_PI * (lag - 0.01) / 1.1) +
                  0.01 * std::sin(2.0 * M_PI * lag / 0.02));
  }
  CorrelationPeaks peaks = FindCorrelationPeaks(lags, rho, options);
  ASSERT_GE(peaks.best, 0);
  EXPECT_NEAR(lags[peaks.best], 0.01, 0.004);
  EXPECT_FALSE(peaks.at_edge);
  EXPECT_EQ(peaks.rival, -1) << "rival at " << lags[peaks.rival] << ": " << peaks.rival_correlation;

  std::vector<double> two = rho;
  for (size_t k = 0; k < lags.size(); ++k) {
    const double hill = std::exp(-0.5 * std::pow((lags[k] - 0.35) / 0.03, 2));
    two[k] = std::max(two[k], 0.5 + (0.95 - 0.5) * hill);
  }
  peaks = FindCorrelationPeaks(lags, two, options);
  ASSERT_GE(peaks.rival, 0);
  EXPECT_NEAR(lags[peaks.rival], 0.35, 0.004);
  EXPECT_NEAR(peaks.rival_correlation, 0.95, 0.01);

  for (size_t k = 0; k < lags.size(); ++k) {
    const double hill = std::exp(-0.5 * std::pow((lags[k] + 0.4) / 0.03, 2));
    two[k] = std::max(rho[k], 0.5 + (0.85 - 0.5) * hill);
  }
  peaks = FindCorrelationPeaks(lags, two, options);
  ASSERT_GE(peaks.rival, 0);
  EXPECT_NEAR(lags[peaks.rival], -0.4, 0.004);
  EXPECT_LT(peaks.rival_correlation, two[peaks.best] - options.min_peak_margin);

  // A best at the end of the lags is no interior peak.
  std::vector<double> rising(lags.size());
  for (size_t k = 0; k < lags.size(); ++k) rising[k] = lags[k];
  EXPECT_TRUE(FindCorrelationPeaks(lags, rising, options).at_edge);
}

// Offsets of up to 300 ms and own counters: the coarse offsets are within 3 ms of the truth (the
// bundle refines them; its start must be well inside half a frame period, 8.3 ms; measured 0.2 to
// 1.9 ms: the single-camera starts' directions are not exact), and every regrouped instant holds
// frames whose true times are within half a frame period (plus those 3 ms) of the reference
// camera's frame.
TEST(AlignCameraClocks, LargeOffsetsAndOwnCountersAreRegroupedByTime) {
  auto room = testing::SimulateRoom(LargeOffsetRoom());
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  Dataset d = room->observations.dataset;
  OwnCounters(7, &d);
  StatusOr<CoarseOffsets> r = AlignCameraClocks(CoarseOffsetOptions(), &d);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->applied) << r->reason;
  ASSERT_TRUE(d.Check().ok()) << d.Check().ToString();
  const std::vector<double> truth = testing::TrueTimeOffsetsNs(*room, r->reference);
  double worst = 0.0;
  for (size_t c = 0; c < truth.size(); ++c) {
    worst = std::max(worst, std::abs(r->offset_ns[c] - truth[c]));
    EXPECT_LT(std::abs(r->offset_ns[c] - truth[c]), 3e6)
        << "camera " << c << ": " << r->offset_ns[c] << " ns, truth " << truth[c];
    EXPECT_GT(r->peak[c], 0.9) << c;
  }
  std::printf("coarse offsets: worst error %.1f us\n", 1e-3 * worst);
  std::map<int64_t, double> ref_time;  // Instant -> the reference camera's true time.
  for (const BeadPoint& p : d.points) {
    if (p.camera.value() == r->reference) ref_time[p.instant.value()] = p.time_ns;
  }
  int shared = 0;
  for (const BeadPoint& p : d.points) {
    auto it = ref_time.find(p.instant.value());
    if (it == ref_time.end()) continue;
    ++shared;
    const double t = static_cast<double>(p.time_ns) + truth[p.camera.value()];
    ASSERT_LT(std::abs(t - it->second), 0.5 * r->period_ns + 3e6) << "instant " << it->first;
  }
  EXPECT_GT(shared, 0.95 * static_cast<double>(d.points.size()));
  EXPECT_LE(r->num_instants, 310);
}

// LargeOffsetRoom with webcam latencies (+-8 ms) and `instants` frames at 60 fps.
testing::RoomSpec WebcamRoom(int instants) {
  testing::RoomSpec spec = LargeOffsetRoom();
  spec.num_instants = instants;
  spec.latency_spread_ns = 8'000'000;
  return spec;
}

// Keeps camera c's points whose time is within one of `keep` (seconds from the first point).
void KeepTimes(int c, const std::vector<std::pair<double, double>>& keep, Dataset* d) {
  int64_t first = INT64_MAX;
  for (const BeadPoint& p : d->points) first = std::min(first, p.time_ns);
  std::vector<BeadPoint> kept;
  for (const BeadPoint& p : d->points) {
    const double t = 1e-9 * static_cast<double>(p.time_ns - first);
    bool in = p.camera.value() != c;
    for (const auto& [from, to] : keep) in = in || (t >= from && t < to);
    if (in) kept.push_back(p);
  }
  d->points = std::move(kept);
}

// A 20 s recording in which every camera lost a third of its frames in pieces (cameras kept out
// for a while, dropped frames): the samples each lag correlates change with the lag, yet the
// peak is found and the offsets are right.
TEST(AlignCameraClocks, ACameraWithGapsInItsFramesIsAligned) {
  const testing::RoomSpec spec = WebcamRoom(1200);
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  Dataset d = room->observations.dataset;
  OwnCounters(3, &d);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int c = 0; c < spec.num_cameras; ++c) {
    std::vector<std::pair<double, double>> keep;
    for (double t = 0.0; t < 20.0;) {
      const double on = 0.2 + 1.5 * u(rng);
      keep.emplace_back(t, t + on);
      t += on + 0.1 + 0.6 * u(rng);
    }
    KeepTimes(c, keep, &d);
  }
  StatusOr<CoarseOffsets> r = AlignCameraClocks(CoarseOffsetOptions(), &d);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->applied) << r->reason;
  const std::vector<double> truth = testing::TrueTimeOffsetsNs(*room, r->reference);
  for (size_t c = 0; c < truth.size(); ++c) {
    EXPECT_LT(std::abs(r->offset_ns[c] - truth[c]), 3e6)
        << "camera " << c << ": " << r->offset_ns[c] << " ns, truth " << truth[c];
  }
}

// A camera whose frames share no time with the reference's (it was filmed before the others
// started): refused, saying when each camera's frames are.
TEST(AlignCameraClocks, FramesThatShareNoTimeAreRefusedSayingWhen) {
  auto room = testing::SimulateRoom(WebcamRoom(600));
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  Dataset d = room->observations.dataset;
  OwnCounters(5, &d);
  KeepTimes(2, {{0.0, 2.0}}, &d);
  for (int c : {0, 1, 3, 4}) KeepTimes(c, {{4.0, 10.0}}, &d);
  StatusOr<CoarseOffsets> r = AlignCameraClocks(CoarseOffsetOptions(), &d);
  ASSERT_FALSE(r.ok());
  const std::string& m = r.status().message();
  EXPECT_NE(m.find("camera '" + d.rig.cameras[2].id + "'"), std::string::npos) << m;
  EXPECT_NE(m.find("its frames span 0.0"), std::string::npos) << m;
  EXPECT_NE(m.find("the cameras need a common clock or trigger"), std::string::npos) << m;
}

// Synchronized cameras: the instants follow the times and are left as they are.
TEST(AlignCameraClocks, CountersThatFollowTheTimesAreKept) {
  testing::RoomSpec spec = LargeOffsetRoom();
  spec.free_running = false;
  spec.num_instants = 120;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  Dataset d = room->observations.dataset;
  StatusOr<CoarseOffsets> r = AlignCameraClocks(CoarseOffsetOptions(), &d);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_FALSE(r->applied);
  for (size_t k = 0; k < d.points.size(); ++k) {
    ASSERT_EQ(d.points[k].instant, room->observations.dataset.points[k].instant);
  }
}

// A camera whose times are shuffled over its frames: no distinct correlation peak, refused with
// the camera's name and what the cameras need.
TEST(AlignCameraClocks, ShuffledTimesAreRefusedNamingTheCamera) {
  auto room = testing::SimulateRoom(LargeOffsetRoom());
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  Dataset d = room->observations.dataset;
  std::map<int64_t, int64_t> time_of;  // Camera 2: instant -> time.
  for (const BeadPoint& p : d.points) {
    if (p.camera.value() == 2) time_of[p.instant.value()] = p.time_ns;
  }
  std::vector<int64_t> times;
  times.reserve(time_of.size());
  for (const auto& [instant, t] : time_of) times.push_back(t);
  std::shuffle(times.begin(), times.end(), std::mt19937_64(5));
  size_t k = 0;
  for (auto& [instant, t] : time_of) t = times[k++];
  for (BeadPoint& p : d.points) {
    if (p.camera.value() == 2) p.time_ns = time_of[p.instant.value()];
  }
  StatusOr<CoarseOffsets> r = AlignCameraClocks(CoarseOffsetOptions(), &d);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("camera '" + d.rig.cameras[2].id + "'"), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find("the cameras need a common clock or trigger"),
            std::string::npos)
      << r.status().message();
}

}  // namespace
}  // namespace plumb
