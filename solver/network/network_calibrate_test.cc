// SPDX-License-Identifier: Apache-2.0
// CalibrateNetwork on simulated rooms: a camera the 1D method cannot start (too few instants)
// (one image line of a hanging) is posed by resection and then held to the model (zero skew)
// like every other camera.
#include "solver/network/network_calibrate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <set>

#include "solver/network/network_test_util.h"
#include "solver/simulation/wand.h"

namespace plumb {
namespace {

using testing::RoomSpec;

// The pipeline's default options on two threads (this machine's cores).
NetworkCalibrationOptions TwoThreads() {
  NetworkCalibrationOptions options;
  options.bundle.num_threads = 2;
  options.init.num_threads = 2;
  return options;
}

// Camera c keeps its beads of its first `n` instants (in the order of the points) only.
void KeepFirstInstantsOf(int c, size_t n, Dataset* d) {
  std::set<int64_t> seen;
  std::vector<BeadPoint> kept;
  for (const BeadPoint& p : d->points) {
    if (p.camera.value() == c) {
      if (seen.count(p.instant.value()) == 0 && seen.size() >= n) continue;
      seen.insert(p.instant.value());
    }
    kept.push_back(p);
  }
  d->points = std::move(kept);
}

// Every camera's instants renumbered from its own start, as free-running cameras count.
void OwnCounters(Dataset* d) {
  for (BeadPoint& p : d->points) {
    p.instant = InstantId(p.instant.value() + 100'003 * (p.camera.value() + 1));
  }
}

// Regression: the DLT of the resection estimates a skew, and the bundle holds a skew it does not
// estimate at its start; a resected camera kept the DLT's skew (a few px), which biased its
// distortion, principal point and pose by up to 25 standard deviations (4-hanging rooms of
// network_bundle_benchmark, seeds 105, 107, 108, 113).
TEST(NetworkCalibrate, ResectedCameraIsHeldToZeroSkewAndMeetsItsUncertainty) {
  // The benchmark's 4-hanging room, seed 107: camera 2 sees hanging 2 on one image line only, so
  // its 1D start fails ("a hidden fixed point needs at least 2 image lines") and it is resected.
  RoomSpec spec;
  spec.num_cameras = 8;
  spec.num_instants = 1500;
  spec.num_hangings = 4;
  spec.noise_px = 0.3;
  spec.seed = 107;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  constexpr int kSparse = 2;
  const Dataset& dataset = room->observations.dataset;
  NetworkCalibrationOptions options = TwoThreads();
  auto r = CalibrateNetwork(dataset, options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  bool resected = false;
  for (const std::string& w : r->calibration.warnings) {
    resected |= w.find("posed by resection") != std::string::npos;
  }
  ASSERT_TRUE(resected) << "the sparse camera was not resected; the test no longer covers it: "
                        << r->calibration.message;
  ASSERT_TRUE(r->has_covariance);
  for (size_t c = 0; c < r->problem.cameras.size(); ++c) {
    ASSERT_TRUE(r->problem.cameras[c].active) << "camera " << c;
    EXPECT_EQ(r->problem.cameras[c].intrinsics.skew, 0.0) << "camera " << c;
  }
  // The resected camera's errors within 4.5 reported standard deviations (16 parameters; about
  // one in 10^4 Gaussian draws exceeds it).
  const int gauge = r->gauge_camera;
  const BundleProblem truth_g = testing::InGaugeFrame(testing::TruthProblem(*room), gauge);
  const BundleProblem est_g = testing::InGaugeFrame(r->problem, gauge);
  const auto e = testing::CameraErrors(est_g.cameras[kSparse], truth_g.cameras[kSparse]);
  for (int k = 0; k < kNumCameraParams; ++k) {
    const double sd = r->covariance.StdDev(kSparse, k);
    if (sd <= 0.0) continue;
    EXPECT_LT(std::abs(e[k]) / sd, 4.5) << CameraParamName(k) << " error " << e[k] << " sd " << sd;
  }
}

// A planar swing is refused as such, whichever stage sees it first (the single-camera starts or
// the initial directions), with the reason for the user.
TEST(NetworkCalibrate, PlanarSwingIsRefusedAsAPlanarSwing) {
  RoomSpec spec;
  spec.num_cameras = 3;
  spec.num_instants = 120;
  spec.planar = true;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  NetworkCalibrationOptions options = TwoThreads();
  auto r = CalibrateNetwork(room->observations.dataset, options);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(r.failure().kind, NetworkFailureKind::kPlanarSwing)
      << NetworkFailureKindName(r.failure().kind) << ": " << r.status().message();
  EXPECT_NE(r.status().message().find("one plane"), std::string::npos) << r.status().message();
}

// A bundle that stops at its iteration limit is no minimum: refused as not converged, naming
// the limit, where the same room with the default limit calibrates.
TEST(NetworkCalibrate, ABundleAtItsIterationLimitIsRefused) {
  RoomSpec spec;
  spec.num_cameras = 3;
  spec.num_instants = 120;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  NetworkCalibrationOptions options = TwoThreads();
  auto good = CalibrateNetwork(room->observations.dataset, options);
  ASSERT_TRUE(good.ok()) << good.status().ToString();
  EXPECT_TRUE(good->bundle.converged);
  options.bundle.max_iterations = 1;
  auto r = CalibrateNetwork(room->observations.dataset, options);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotConverged);
  EXPECT_EQ(r.failure().kind, NetworkFailureKind::kNotConverged)
      << NetworkFailureKindName(r.failure().kind) << ": " << r.status().message();
  EXPECT_NE(r.status().message().find("iteration limit (1 iterations per solve"), std::string::npos)
      << r.status().message();
}

// --- The continuous-time model (free-running and rolling-shutter cameras, issue 11).

struct TimedSolve {
  testing::SimulatedRoom room;
  NetworkCalibrationResult result;
};

// Simulates `spec` and calibrates it (the continuous-time model on or off); with `own_counters`
// every camera's instants are renumbered from its own start, as free-running cameras count.
std::optional<TimedSolve> SolveRoom(const RoomSpec& spec, bool continuous_time,
                                    bool own_counters = false) {
  auto room = testing::SimulateRoom(spec);
  EXPECT_TRUE(room.ok()) << room.status().ToString();
  if (!room.ok()) return std::nullopt;
  NetworkCalibrationOptions options = TwoThreads();
  options.continuous_time = continuous_time;
  Dataset d = room->observations.dataset;
  if (own_counters) OwnCounters(&d);
  auto r = CalibrateNetwork(d, options);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok()) return std::nullopt;
  return TimedSolve{std::move(*room), std::move(*r)};
}

// Mean (error / reported sd)^2 over the intrinsics and poses of every calibrated camera.
double MeanZ2(const TimedSolve& s) {
  const int gauge = s.result.gauge_camera;
  const BundleProblem truth_g = testing::InGaugeFrame(testing::TruthProblem(s.room), gauge);
  const BundleProblem est_g = testing::InGaugeFrame(s.result.problem, gauge);
  const std::vector<double> z = testing::NormalizedErrors(est_g, truth_g, s.result.covariance);
  double sum = 0.0;
  for (double v : z) sum += v * v;
  return z.empty() ? std::numeric_limits<double>::infinity() : sum / z.size();
}

RoomSpec FreeRunningRoom() { return testing::TimedRoom(true, 11); }

// Five free-running cameras at 60 fps, random phases over a frame period and +-8 ms latencies:
// the offsets are recovered within 0.2 ms and within 3 reported standard deviations, and the
// intrinsics and poses meet their reported uncertainty as a synchronized room does (mean z^2 of
// about 1 for an efficient estimate; 2 leaves room for the sampling of 5 x 16 parameters).
void ExpectOffsetsRecovered(const std::optional<TimedSolve>& s) {
  ASSERT_TRUE(s.has_value());
  const BundleProblem& p = s->result.problem;
  ASSERT_TRUE(p.continuous_time) << s->result.calibration.message;
  const int reference = p.time_reference_camera;
  ASSERT_GE(reference, 0);
  const std::vector<double> truth = testing::TrueTimeOffsetsNs(s->room, reference);
  for (size_t c = 0; c < truth.size(); ++c) {
    const CameraCalibration& cc = s->result.calibration.cameras[c];
    ASSERT_TRUE(cc.calibrated) << c;
    const double error = cc.time_offset_ns - truth[c];
    EXPECT_LT(std::abs(error), 0.2e6) << "camera " << c << " offset " << cc.time_offset_ns;
    if (static_cast<int>(c) == reference) {
      EXPECT_EQ(cc.time_offset_ns, 0.0);
      EXPECT_EQ(cc.time_offset_stddev_ns, 0.0);
      continue;
    }
    ASSERT_GT(cc.time_offset_stddev_ns, 0.0) << c;
    EXPECT_LT(std::abs(error), 3.0 * cc.time_offset_stddev_ns)
        << "camera " << c << " error " << error << " ns, sd " << cc.time_offset_stddev_ns;
    EXPECT_EQ(cc.line_delay_ns, 0.0);  // Global shutters.
  }
  EXPECT_LE(MeanZ2(*s), 2.0) << s->result.calibration.message;
  EXPECT_NE(s->result.calibration.world_frame.find("clock of camera"), std::string::npos);
}

TEST(NetworkCalibrateTime, FreeRunningOffsetsAreRecovered) {
  ExpectOffsetsRecovered(SolveRoom(FreeRunningRoom(), true));
}

constexpr size_t kSparseInstants = 25;

// A free-running camera that saw the string at only a few instants: the 1D method cannot start
// it, so it is posed by resection from the other cameras' reconstruction, and it keeps its own
// clock: its offset is estimated and recovered within ExpectOffsetsRecovered's bounds, like the
// others'. (It used to take the timing of the resection's camera: offset 0, nothing estimated,
// and in the continuous-time model it was posed from beads milliseconds off its own time.)
TEST(NetworkCalibrateTime, AResectedFreeRunningCameraKeepsItsClock) {
  auto room = testing::SimulateRoom(FreeRunningRoom());
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  constexpr int kSparse = 3;
  Dataset d = room->observations.dataset;
  KeepFirstInstantsOf(kSparse, kSparseInstants, &d);
  NetworkCalibrationOptions options = TwoThreads();
  auto r = CalibrateNetwork(d, options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  bool resected = false;
  for (const std::string& w : r->calibration.warnings) {
    resected |= w.find("'" + d.rig.cameras[kSparse].id + "'") != std::string::npos &&
                w.find("posed by resection") != std::string::npos;
  }
  ASSERT_TRUE(resected) << "the sparse camera was not resected; the test no longer covers it: "
                        << r->calibration.message;
  ExpectOffsetsRecovered(TimedSolve{std::move(*room), std::move(*r)});
}

// The same room with own counters, where camera 2 saw the string at 4 instants only (plumbd
// kept it out while its clock looked seconds off): too little to calibrate it alone, so it gets
// no clock offset and no partner frames. It is left uncalibrated, named in a warning, and the
// other four are calibrated with their offsets (it used to refuse the whole room).
TEST(NetworkCalibrateTime, ACameraTooSparseForItsClockIsLeftOutNotTheRoom) {
  auto room = testing::SimulateRoom(FreeRunningRoom());
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  constexpr int kSparse = 2;
  Dataset d = room->observations.dataset;
  KeepFirstInstantsOf(kSparse, 4, &d);
  OwnCounters(&d);
  NetworkCalibrationOptions options = TwoThreads();
  auto r = CalibrateNetwork(d, options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const std::string& id = d.rig.cameras[kSparse].id;
  bool said = false;
  for (const std::string& w : r->calibration.warnings) {
    said |= w.find("camera '" + id + "'") != std::string::npos &&
            w.find("kept apart") != std::string::npos;
  }
  EXPECT_TRUE(said) << r->calibration.message;
  const int reference = r->problem.time_reference_camera;
  ASSERT_GE(reference, 0);
  ASSERT_NE(reference, kSparse);
  const std::vector<double> truth = testing::TrueTimeOffsetsNs(*room, reference);
  for (size_t c = 0; c < truth.size(); ++c) {
    const CameraCalibration& cc = r->calibration.cameras[c];
    if (static_cast<int>(c) == kSparse) {
      EXPECT_FALSE(cc.calibrated);
      continue;
    }
    ASSERT_TRUE(cc.calibrated) << c;
    EXPECT_LT(std::abs(cc.time_offset_ns - truth[c]), 0.2e6) << "camera " << c;
  }
}

// The same room with stamp latencies of +-150 ms (offsets of up to 300 ms, beyond what the
// bundle's time model refines from zero) and every camera counting its frames from its own
// start: the instants are regrouped by time, the coarse offsets from the swing start the bundle,
// and the result meets the same bounds (offsets within 0.2 ms and 3 sd, mean z^2 <= 2).
TEST(NetworkCalibrateTime, LargeOffsetsAndOwnCountersAreRecovered) {
  RoomSpec spec = FreeRunningRoom();
  spec.latency_spread_ns = 150'000'000;
  const std::optional<TimedSolve> s = SolveRoom(spec, true, true);
  ExpectOffsetsRecovered(s);
  ASSERT_TRUE(s.has_value());
  bool said = false;
  for (const std::string& w : s->result.calibration.warnings) {
    said = said || w.find("regrouped by time") != std::string::npos;
  }
  EXPECT_TRUE(said);
}

// The same data solved as if the cameras were synchronized is far off its reported uncertainty:
// the test above can fail.
TEST(NetworkCalibrateTime, SynchronizedModelFailsOnFreeRunningCameras) {
  const std::optional<TimedSolve> s = SolveRoom(FreeRunningRoom(), false);
  ASSERT_TRUE(s.has_value());
  EXPECT_FALSE(s->result.problem.continuous_time);
  EXPECT_GT(MeanZ2(*s), 20.0);
  EXPECT_TRUE(std::isnan(s->result.calibration.cameras[0].time_offset_ns));
}

// A synchronized room at 60 fps: the continuous-time model finds offsets consistent with 0 and
// the same accuracy as the synchronized model.
TEST(NetworkCalibrateTime, SynchronizedRoomIsUnchanged) {
  RoomSpec spec = FreeRunningRoom();
  spec.free_running = false;
  const std::optional<TimedSolve> timed = SolveRoom(spec, true);
  const std::optional<TimedSolve> sync = SolveRoom(spec, false);
  ASSERT_TRUE(timed.has_value() && sync.has_value());
  ASSERT_TRUE(timed->result.problem.continuous_time);
  for (const CameraCalibration& cc : timed->result.calibration.cameras) {
    EXPECT_LT(std::abs(cc.time_offset_ns), 3.0 * std::max(cc.time_offset_stddev_ns, 1.0))
        << cc.camera.id << " offset " << cc.time_offset_ns << " sd " << cc.time_offset_stddev_ns;
  }
  const double z_timed = MeanZ2(*timed), z_sync = MeanZ2(*sync);
  EXPECT_LE(z_timed, 2.0);
  EXPECT_LE(z_sync, 2.0);
}

// Rolling shutters of 25 us per row (30 fps: the readout of 1024 rows fits in a frame), free
// running: the line delays are estimated within 3 %.
TEST(NetworkCalibrateTime, RollingShutterLineDelayIsEstimated) {
  RoomSpec spec = FreeRunningRoom();
  spec.instant_rate_hz = 30.0;
  spec.line_delay_ns = 25'000.0;
  const std::optional<TimedSolve> s = SolveRoom(spec, true);
  ASSERT_TRUE(s.has_value());
  ASSERT_TRUE(s->result.problem.continuous_time);
  for (const CameraCalibration& cc : s->result.calibration.cameras) {
    ASSERT_EQ(cc.camera.shutter, Shutter::kRolling);
    EXPECT_NEAR(cc.line_delay_ns, 25'000.0, 0.03 * 25'000.0)
        << cc.camera.id << " sd " << cc.line_delay_stddev_ns;
    EXPECT_GT(cc.line_delay_stddev_ns, 0.0);
  }
  EXPECT_LE(MeanZ2(*s), 2.0) << s->result.calibration.message;
}

// A rolling shutter whose line delay RIG.yaml gives: the delay is held (sd 0), the offsets are
// still estimated within 3 sd.
TEST(NetworkCalibrateTime, GivenLineDelayIsHeld) {
  RoomSpec spec = FreeRunningRoom();
  spec.instant_rate_hz = 30.0;
  spec.line_delay_ns = 25'000.0;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  Dataset d = room->observations.dataset;
  for (CameraInfo& c : d.rig.cameras) c.line_delay_ns = 25'000.0;
  NetworkCalibrationOptions options = TwoThreads();
  auto r = CalibrateNetwork(d, options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->problem.continuous_time);
  const std::vector<double> truth =
      testing::TrueTimeOffsetsNs(*room, r->problem.time_reference_camera);
  for (size_t c = 0; c < truth.size(); ++c) {
    const CameraCalibration& cc = r->calibration.cameras[c];
    EXPECT_EQ(cc.line_delay_ns, 25'000.0) << cc.camera.id;
    EXPECT_EQ(cc.line_delay_stddev_ns, 0.0) << cc.camera.id;
    EXPECT_FALSE(r->problem.cameras[c].estimate_line_delay);
    EXPECT_LE(std::abs(cc.time_offset_ns - truth[c]), 3.0 * cc.time_offset_stddev_ns)
        << cc.camera.id << " sd " << cc.time_offset_stddev_ns;
  }
}

// Bad input: a rolling-shutter camera without timestamps, stamps that go backwards.
TEST(NetworkCalibrateTime, BadTimestampsAreRefusedNamingTheCamera) {
  RoomSpec spec = FreeRunningRoom();
  spec.num_instants = 120;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  NetworkCalibrationOptions options = TwoThreads();
  {
    Dataset d = room->observations.dataset;
    d.rig.cameras[1].shutter = Shutter::kRolling;
    for (BeadPoint& p : d.points) {
      if (p.camera.value() == 1) p.time_ns = -1;
    }
    auto r = CalibrateNetwork(d, options);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find("camera '" + d.rig.cameras[1].id +
                                        "' has a rolling shutter but observations without a "
                                        "timestamp"),
              std::string::npos)
        << r.status().message();
  }
  {
    Dataset d = room->observations.dataset;
    const int64_t late = d.points.back().time_ns;
    for (BeadPoint& p : d.points) {
      if (p.camera.value() == 2 && p.instant.value() == 10) p.time_ns = late;
    }
    auto r = CalibrateNetwork(d, options);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find("camera '" + d.rig.cameras[2].id +
                                        "': its timestamp at instant 10 is"),
              std::string::npos)
        << r.status().message();
    EXPECT_NE(r.status().message().find("need a common clock"), std::string::npos);
  }
  {
    // One frame in two instants.
    Dataset d = room->observations.dataset;
    int64_t stamp_of_11 = -1;
    for (const BeadPoint& p : d.points) {
      if (p.camera.value() == 2 && p.instant.value() == 11) stamp_of_11 = p.time_ns;
    }
    for (BeadPoint& p : d.points) {
      if (p.camera.value() == 2 && p.instant.value() == 10) p.time_ns = stamp_of_11;
    }
    auto r = CalibrateNetwork(d, options);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find("instants 10 and 11 have the same timestamp"),
              std::string::npos)
        << r.status().message();
  }
}

// The instant ids of OBS.csv need not follow the time order (the contract says nothing of it;
// plumb track numbers a camera's extra frames after all others): instants numbered backwards
// calibrate as well, with the same clock offsets.
TEST(NetworkCalibrateTime, InstantIdsOutOfTimeOrderAreAccepted) {
  RoomSpec spec = FreeRunningRoom();
  spec.num_instants = 120;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  NetworkCalibrationOptions options = TwoThreads();
  auto forward = CalibrateNetwork(room->observations.dataset, options);
  ASSERT_TRUE(forward.ok()) << forward.status().ToString();
  Dataset d = room->observations.dataset;
  for (BeadPoint& p : d.points) p.instant = InstantId(1000 - p.instant.value());
  auto backward = CalibrateNetwork(d, options);
  ASSERT_TRUE(backward.ok()) << backward.status().ToString();
  ASSERT_EQ(forward->calibration.cameras.size(), backward->calibration.cameras.size());
  for (size_t c = 0; c < forward->calibration.cameras.size(); ++c) {
    const CameraCalibration& f = forward->calibration.cameras[c];
    const CameraCalibration& b = backward->calibration.cameras[c];
    ASSERT_EQ(std::isnan(f.time_offset_ns), std::isnan(b.time_offset_ns)) << "camera " << c;
    if (!std::isnan(f.time_offset_ns)) {
      EXPECT_NEAR(f.time_offset_ns, b.time_offset_ns, 0.1 * f.time_offset_stddev_ns + 1.0)
          << "camera " << c;
    }
    EXPECT_NEAR(f.intrinsics.fx, b.intrinsics.fx, 0.01 * f.intrinsics_stddev[0] + 1e-9)
        << "camera " << c;
  }
}

// --- A free-moving wand (RIG.yaml string.motion: free, issue 12).

NetworkCalibrationOptions WandOptions() {
  NetworkCalibrationOptions options = TwoThreads();
  return options;
}

// 4 cameras, 300 wand instants, 3 beads over 0.5 m, 0.3 px: every camera calibrated in the frame
// of camera 0, its intrinsics and pose (relative to camera 0) within the reported uncertainty:
// mean squared normalized error <= 2 over the pose parameters and over all parameters (its
// expectation is 1 when the covariance is right), no error beyond 4.5 sd.
TEST(NetworkCalibrateWand, FreeWandMeetsItsReportedUncertainty) {
  auto wand = sim::SimulateWand(testing::WandRoom(4, 300, 0.3, 7));
  ASSERT_TRUE(wand.ok()) << wand.status().ToString();
  auto r = CalibrateNetwork(wand->dataset, WandOptions());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->has_covariance);
  EXPECT_EQ(r->gauge_camera, 0);
  EXPECT_NE(r->calibration.world_frame.find("the frame of camera 'cam0'"), std::string::npos)
      << r->calibration.world_frame;
  EXPECT_TRUE(r->calibration.suggested_hangings.empty());
  for (int c = 0; c < 4; ++c) ASSERT_TRUE(r->calibration.cameras[c].calibrated) << c;
  const testing::Z2Summary z =
      testing::WandZ2(testing::InGaugeFrame(testing::WandTruthCameras(*wand), 0),
                      testing::InGaugeFrame(r->problem, 0), r->covariance);
  EXPECT_LT(z.worst_abs_z, 4.5) << z.worst;
  ASSERT_EQ(z.pose_n, 18);  // Camera 0 is the gauge.
  EXPECT_LE(z.pose_mean_z2, 2.0);
  EXPECT_LE(z.mean_z2, 2.0);
  // The metric scale from the bead distances: the rms px is the noise.
  EXPECT_NEAR(r->calibration.rms_px, 0.3 * std::sqrt(2.0), 0.1);
}

// Beads that are not on a line in one camera's images (a wrong bead identity in every view) are
// refused naming the camera; a few such views are left out with a count.
TEST(NetworkCalibrateWand, NonCollinearBeadsAreRefusedOrCounted) {
  auto wand = sim::SimulateWand(testing::WandRoom(4, 200, 0.3, 8));
  ASSERT_TRUE(wand.ok()) << wand.status().ToString();
  Dataset bent = wand->dataset;
  int moved = 0;
  for (BeadPoint& p : bent.points) {
    if (p.camera.value() == 2 && p.bead == 1) {
      p.uv += Eigen::Vector2d(25.0, -25.0);
      ++moved;
    }
  }
  ASSERT_GT(moved, 50);
  auto r = CalibrateNetwork(bent, WandOptions());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("camera 'cam2': the beads are not on an image line"),
            std::string::npos)
      << r.status().message();
  // Five views bent: left out, counted, the rest calibrated.
  Dataset few = wand->dataset;
  std::set<int64_t> bent_instants;
  for (BeadPoint& p : few.points) {
    if (p.camera.value() == 2 && p.bead == 1 &&
        (bent_instants.size() < 5 || bent_instants.count(p.instant.value()))) {
      p.uv += Eigen::Vector2d(25.0, -25.0);
      bent_instants.insert(p.instant.value());
    }
  }
  auto ok = CalibrateNetwork(few, WandOptions());
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  bool counted = false;
  for (const std::string& w : ok->calibration.warnings) {
    counted |= w.find("camera 'cam2': the beads are not on an image line") != std::string::npos &&
               w.find("those views are left out") != std::string::npos;
  }
  EXPECT_TRUE(counted);
  for (int c = 0; c < 4; ++c) EXPECT_TRUE(ok->calibration.cameras[c].calibrated) << c;
}

// A camera that shares no wand instant with the others is named and left uncalibrated; with no
// linked pair at all the calibration is refused naming the reason.
TEST(NetworkCalibrateWand, UnlinkedCamerasAreNamed) {
  auto wand = sim::SimulateWand(testing::WandRoom(4, 200, 0.3, 9));
  ASSERT_TRUE(wand.ok()) << wand.status().ToString();
  Dataset apart = wand->dataset;
  for (BeadPoint& p : apart.points) {
    if (p.camera.value() == 3) p.instant = InstantId(p.instant.value() + 100000);
  }
  auto r = CalibrateNetwork(apart, WandOptions());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_FALSE(r->calibration.cameras[3].calibrated);
  EXPECT_TRUE(r->calibration.cameras[0].calibrated && r->calibration.cameras[2].calibrated);
  bool named = false;
  for (const std::string& w : r->calibration.warnings) {
    named |= w.find("cameras 'cam3' are not linked") != std::string::npos;
  }
  EXPECT_TRUE(named);
  // Every camera on its own instants: nothing links them.
  Dataset alone = wand->dataset;
  for (BeadPoint& p : alone.points) {
    p.instant = InstantId(p.instant.value() * 10 + p.camera.value());
  }
  auto none = CalibrateNetwork(alone, WandOptions());
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("no camera pair shares"), std::string::npos)
      << none.status().message();
}

// A wand's timestamps are taken by the continuous-time model (the wand's instants move): these
// cameras share their stamps, so the offsets come out consistent with 0.
TEST(NetworkCalibrateWand, TimestampsAreSolvedInTheContinuousTimeModel) {
  auto wand = sim::SimulateWand(testing::WandRoom(3, 150, 0.3, 10));
  ASSERT_TRUE(wand.ok()) << wand.status().ToString();
  Dataset timed = wand->dataset;
  for (BeadPoint& p : timed.points) p.time_ns = 1'000'000'000 + 33'000'000 * p.instant.value();
  auto r = CalibrateNetwork(timed, WandOptions());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->problem.continuous_time);
  for (const CameraCalibration& cc : r->calibration.cameras) {
    ASSERT_TRUE(cc.calibrated) << cc.camera.id;
    EXPECT_LT(std::abs(cc.time_offset_ns), 3.0 * std::max(cc.time_offset_stddev_ns, 1.0))
        << cc.camera.id << " offset " << cc.time_offset_ns << " sd " << cc.time_offset_stddev_ns;
  }
}

}  // namespace
}  // namespace plumb
