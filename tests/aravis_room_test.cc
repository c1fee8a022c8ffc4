// SPDX-License-Identifier: Apache-2.0
// Integration test over real GigE Vision traffic: a simulated room of cameras served by Aravis'
// GigE Vision emulator on 127.0.0.x in a private network namespace, each frame painted with that
// camera's view of the swinging bead string (capture/synthetic's renderer), grabbed through the
// aravis backend and a CaptureGroup (software trigger broadcast), synchronized, tracked, and the
// room calibrated from what arrived (checked against the scene's cameras). A second test runs the
// group through lost packets and a camera that stops answering.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>

#include "capture/capture_group.h"
#include "capture/device_clock.h"
#include "capture/synthetic/renderer.h"
#include "solver/calibrate.h"
#include "solver/simulation/scene.h"
#include "solver/tracker/tracker.h"

#if __has_include(<arv.h>)
#include "capture/aravis/aravis_backend.h"
#include "capture/aravis/fake_gige_camera.h"
#include "solver/math/constants.h"
#define PLUMB_TEST_HAVE_ARAVIS 1
#endif

namespace plumb {
namespace {

using std::chrono::milliseconds;

#ifdef PLUMB_TEST_HAVE_ARAVIS

// Pre-rendered frames of one camera, painted into the emulator's buffers in turn. The painted
// frame's index is written into its first four bytes (a dark corner), so the test can check that
// every instant the group assembled holds the same scene instant from every camera.
class RoomPainter {
 public:
  explicit RoomPainter(std::vector<Frame> frames) : frames_(std::move(frames)) {}
  void Paint(uint8_t* data, int width, int height, int stride) {
    const uint32_t k = static_cast<uint32_t>(next_++ % frames_.size());
    const Frame& f = frames_[k];
    for (int y = 0; y < std::min(height, f.image.height); ++y) {
      std::memcpy(data + static_cast<size_t>(y) * stride, f.image.Row(y),
                  std::min(stride, f.image.width));
    }
    std::memcpy(data, &k, sizeof(k));
  }

 private:
  std::vector<Frame> frames_;
  std::atomic<uint64_t> next_{0};
};

uint32_t PaintedIndex(const Frame& f) {
  uint32_t k = 0;
  std::memcpy(&k, f.image.data, sizeof(k));
  return k;
}

// A calibration of the room against the scene's cameras. Intrinsics: error <= 6 reported
// standard deviations + a floor for what no covariance can see (the perspective offset of a
// sphere's silhouette; see tests/daemon_room_test.cc): 0.01 % of the focal length, 0.1 px of
// principal point. Poses are compared relative to camera 0 (the world frame's vertical comes
// from the mean hanging direction of the swing and is off by a degree or so): rotation within
// 6 sigma + 0.01 deg, camera centre within 6 sigma + 0.5 mm. (The floors were 0.2 %, 3 px,
// 0.2 deg and 1 % of the distance while the tracker's weights carried the background's slope
// into the beads.) The worst check uses 27 % of its bound; a mirrored, swapped or mis-scaled
// camera misses these by far.
void ExpectRoomMatchesTruth(const Calibration& c, const sim::SimulatedScene& scene) {
  const Rigid3d ref = c.cameras[0].cam_from_world, true_ref = scene.cameras[0].cam_from_world;
  double worst_focal_pct = 0, worst_pp_px = 0, worst_rot_deg = 0, worst_pos_mm = 0;
  double bound_used = 0;  // Largest error / bound of all checks.
  for (size_t i = 0; i < c.cameras.size(); ++i) {
    const CameraCalibration& cam = c.cameras[i];
    const sim::SimCamera& truth = scene.cameras[i];
    ASSERT_EQ(cam.camera.id, truth.info.id);
    EXPECT_TRUE(cam.calibrated) << cam.camera.id;
    const auto value = cam.intrinsics.IntrinsicParams();
    const auto true_value = truth.intrinsics.IntrinsicParams();
    for (int k = 0; k < 4; ++k) {
      const double floor = k < 2 ? 1e-4 * true_value[k] : 0.1;
      const double sd = cam.intrinsics_stddev[k];
      EXPECT_TRUE(std::isfinite(sd) && sd > 0) << cam.camera.id << " parameter " << k;
      bound_used = std::max(bound_used, std::abs(value[k] - true_value[k]) / (6 * sd + floor));
      EXPECT_LE(std::abs(value[k] - true_value[k]), 6 * sd + floor)
          << cam.camera.id << " parameter " << k << ": " << value[k] << " vs " << true_value[k]
          << ", sd " << sd;
    }
    worst_focal_pct = std::max({worst_focal_pct, 100 * std::abs(value[0] / true_value[0] - 1),
                                100 * std::abs(value[1] / true_value[1] - 1)});
    worst_pp_px = std::max(
        {worst_pp_px, std::abs(value[2] - true_value[2]), std::abs(value[3] - true_value[3])});
    if (i == 0) continue;
    // cam_from_ref, estimated and true; the centre of the camera in the reference camera.
    const Rigid3d rel = cam.cam_from_world * ref.Inverse();
    const Rigid3d true_rel = truth.cam_from_world * true_ref.Inverse();
    const double rot_deg =
        Eigen::AngleAxisd(rel.rotation * true_rel.rotation.inverse()).angle() * 180 / kPi;
    const Eigen::Vector3d centre = rel.Inverse().translation;
    const Eigen::Vector3d true_centre = true_rel.Inverse().translation;
    const double pos_mm = 1000 * (centre - true_centre).norm();
    // The sigmas: those of the camera's and the reference's poses, added (both are relative to
    // the bundle's gauge camera).
    const double sd_rot_deg =
        std::sqrt(cam.pose_covariance.topLeftCorner<3, 3>().trace() +
                  c.cameras[0].pose_covariance.topLeftCorner<3, 3>().trace()) *
        180 / kPi;
    const double sd_pos_mm =
        1000 * std::sqrt(cam.pose_covariance.bottomRightCorner<3, 3>().trace() +
                         c.cameras[0].pose_covariance.bottomRightCorner<3, 3>().trace());
    bound_used =
        std::max({bound_used, rot_deg / (6 * sd_rot_deg + 0.01), pos_mm / (6 * sd_pos_mm + 0.5)});
    EXPECT_LE(rot_deg, 6 * sd_rot_deg + 0.01) << cam.camera.id << ", sd " << sd_rot_deg;
    EXPECT_LE(pos_mm, 6 * sd_pos_mm + 0.5) << cam.camera.id << ", sd " << sd_pos_mm << " mm";
    worst_rot_deg = std::max(worst_rot_deg, rot_deg);
    worst_pos_mm = std::max(worst_pos_mm, pos_mm);
  }
  std::printf(
      "calibrated from GigE Vision frames: rms %.3f px; worst focal %.3f %%, principal "
      "point %.2f px, relative rotation %.3f deg, relative position %.2f mm; %.0f %% of the "
      "tightest bound used\n",
      c.rms_px, worst_focal_pct, worst_pp_px, worst_rot_deg, worst_pos_mm, 100 * bound_used);
  ::testing::Test::RecordProperty("focal_error_pct", std::to_string(worst_focal_pct));
  ::testing::Test::RecordProperty("principal_point_error_px", std::to_string(worst_pp_px));
  ::testing::Test::RecordProperty("relative_rotation_error_deg", std::to_string(worst_rot_deg));
  ::testing::Test::RecordProperty("relative_position_error_mm", std::to_string(worst_pos_mm));
}

class AravisRoomTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { network_ = EnterPrivateLoopbackNetwork(8); }
  void SetUp() override {
    if (!network_.ok()) GTEST_SKIP() << "no private network namespace: " << network_.message();
  }
  // Google style names a static data member like a field (trailing _); .clang-tidy sets no
  // ClassMember style, so the check applies the local-variable rule to it.
  // NOLINTNEXTLINE(readability-identifier-naming)
  static Status network_;
};
Status AravisRoomTest::network_ = Status::Ok();

TEST_F(AravisRoomTest, FourCamerasOverGigEVisionAreSynchronizedTrackedAndCalibrated) {
  constexpr int kCameras = 4;
  // Enough instants of the swing for the 1D method and the joint bundle of 4 cameras.
  constexpr int kInstants = 100;
  constexpr int kFrames = kInstants + 20;  // Scene instants painted in turn (warm-up included).
  sim::SceneOptions options;
  options.room.num_cameras = kCameras;
  options.room.image_width = 640;
  options.room.image_height = 512;
  options.room.focal_length_px = 560;
  options.instant_rate_hz = 10;
  options.SetNumInstantsPerHanging(kFrames);
  options.seed = 7;
  auto scene = sim::SimulateScene(options);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();

  // Render every camera's view of every instant with the synthetic renderer (projected spheres,
  // motion blur over the exposure, textured background, sensor noise); keep the true bead
  // centres at mid-exposure.
  std::vector<std::unique_ptr<RoomPainter>> painters;
  std::vector<std::vector<std::vector<sim::BeadProjection>>> truth(kCameras);
  synthetic::RenderOptions render;
  render.seed = 11;
  for (int c = 0; c < kCameras; ++c) {
    auto renderer = synthetic::CameraRenderer::Create(scene->cameras[c], options.string,
                                                      options.bead_radius_m, render, c);
    ASSERT_TRUE(renderer.ok()) << renderer.status().ToString();
    std::vector<Frame> frames;
    for (int k = 0; k < kFrames; ++k) {
      synthetic::RenderedFrame r =
          (*renderer)->Render(*scene->motion, scene->instants[k].cameras[c].capture_time_s,
                              scene->cameras[c].exposure_us, static_cast<uint64_t>(k));
      frames.push_back(std::move(r.frame));
      truth[c].push_back(std::move(r.beads));
    }
    painters.push_back(std::make_unique<RoomPainter>(std::move(frames)));
  }

  std::vector<std::unique_ptr<FakeGigeCamera>> fakes;
  CaptureGroupOptions group_options;
  // Triggered cameras count the same trigger pulses: group by frame counter. (By timestamp, the
  // four trigger commands and the emulators' scheduling on two loaded cores spread one trigger's
  // frames over up to ~25 ms, too close to the tolerance for a deterministic test.)
  group_options.sync.mode = SyncMode::kFrameCounter;
  group_options.sync.counters_aligned = true;
  group_options.sync.frame_period_ns = 50'000'000;  // The trigger rate.
  group_options.sync.tolerance_ns = 20'000'000;
  group_options.max_ready_instants = 64;
  CaptureGroup group(group_options);
  AravisBackend backend;
  for (int c = 0; c < kCameras; ++c) {
    FakeGigeCameraOptions o;
    o.address = "127.0.0." + std::to_string(2 + c);
    o.serial = "ROOM" + std::to_string(c);
    auto fake = FakeGigeCamera::Create(o);
    ASSERT_TRUE(fake.ok()) << fake.status().ToString();
    RoomPainter* painter = painters[c].get();
    (*fake)->SetPainter([painter](uint64_t, int64_t, uint8_t* data, int w, int h, int stride,
                                  PixelFormat) { painter->Paint(data, w, h, stride); });
    fakes.push_back(std::move(*fake));
    auto source = backend.Open(o.address);
    ASSERT_TRUE(source.ok()) << source.status().ToString();
    StreamConfig config;
    config.pixel_format = "MONO8";
    config.width = 640;
    config.height = 512;
    config.frame_rate_hz = 200;  // How often the emulator looks for a trigger.
    config.trigger = TriggerMode::kSoftware;
    config.options["packet_size"] = "8000";
    config.options["copy"] = "1";  // The test keeps every frame; the driver buffers go back.
    ASSERT_TRUE(group.AddCamera(std::move(*source), config).ok());
  }
  ASSERT_TRUE(group.Start().ok());
  // An emulator answers the first trigger of a stream late or not at all (it polls slowly until
  // it has sent a frame): warm up with paced triggers until one instant is complete.
  auto last_trigger = std::chrono::steady_clock::now();
  auto trigger = [&] {
    // At least 50 ms apart: the synchronizer's frame period.
    std::this_thread::sleep_until(last_trigger + milliseconds(50));
    last_trigger = std::chrono::steady_clock::now();
    return group.TriggerAll();
  };
  bool warm = false;
  for (int i = 0; i < 30 && !warm; ++i) {
    ASSERT_TRUE(trigger().ok());
    std::this_thread::sleep_for(milliseconds(30));
    while (true) {
      auto instant = group.NextInstant(milliseconds(0));
      if (!instant.ok()) break;
      warm = instant->NumPresent() == kCameras;
    }
  }
  ASSERT_TRUE(warm) << "the cameras never answered one trigger together";
  const std::vector<CameraStatus> after_warm_up = group.CameraStatuses();
  std::vector<CaptureGroup::Instant> instants;
  while (instants.size() < static_cast<size_t>(kInstants)) {
    ASSERT_TRUE(trigger().ok());
    auto instant = group.NextInstant(milliseconds(3000));
    ASSERT_TRUE(instant.ok()) << instant.status().ToString() << " after " << instants.size();
    instants.push_back(std::move(*instant));
  }
  ASSERT_TRUE(group.Stop().ok());

  // Every instant is complete and shows one scene instant in every camera, the next one each time.
  const uint32_t first = PaintedIndex(*instants[0].items[0]);
  for (int k = 0; k < kInstants; ++k) {
    ASSERT_EQ(instants[k].NumPresent(), kCameras) << "instant " << k;
    for (int c = 0; c < kCameras; ++c) {
      EXPECT_EQ(PaintedIndex(*instants[k].items[c]), (first + k) % kFrames)
          << "instant " << k << " camera " << c;
    }
  }
  // Nothing lost after the warm-up (whose first frame an emulator may send before the stream
  // is ready).
  const std::vector<CameraStatus> statuses = group.CameraStatuses();
  for (int c = 0; c < kCameras; ++c) {
    const CameraStatus& s = statuses[c];
    EXPECT_EQ(s.source.frames_dropped, after_warm_up[c].source.frames_dropped) << s.camera_id;
    EXPECT_EQ(s.source.frames_incomplete, after_warm_up[c].source.frames_incomplete) << s.camera_id;
    EXPECT_EQ(s.triggers_sent - after_warm_up[c].triggers_sent, static_cast<uint64_t>(kInstants))
        << s.camera_id;
    EXPECT_EQ(s.trigger_failures, 0u) << s.camera_id;
  }

  // Track each camera's frames and compare with the true bead positions.
  int visible = 0, found = 0;
  std::vector<double> errors;
  // What arrived, as the offline contract's dataset: the rig, and every identified bead of every
  // camera in the synchronized instant its frame was grouped into.
  Dataset dataset;
  dataset.rig = scene->MakeRig();
  ASSERT_EQ(dataset.rig.NumCameras(), kCameras);
  for (int c = 0; c < kCameras; ++c) {
    auto tracker = tracker::BeadTracker::Create(options.string);
    ASSERT_TRUE(tracker.ok()) << tracker.status().ToString();
    std::vector<BeadObservation> observations;
    std::map<uint64_t, int> instant_of_frame;  // Frame sequence -> scene instant it shows.
    std::map<uint64_t, int> synced_of_frame;   // Frame sequence -> synchronized instant.
    for (int k = 0; k < kInstants; ++k) {
      Frame frame = *instants[k].items[c];
      instant_of_frame[frame.sequence] = static_cast<int>(PaintedIndex(frame));
      synced_of_frame[frame.sequence] = k;
      ASSERT_TRUE((*tracker)->Process(frame, &observations).ok());
    }
    (*tracker)->Flush(&observations);
    for (const BeadObservation& o : observations) {
      const int k = instant_of_frame.at(o.frame_sequence);
      const auto& beads = truth[c][k];
      for (const DetectedBead& b : o.beads) {
        if (b.bead < 0 || b.bead >= static_cast<int>(beads.size())) continue;
        errors.push_back((b.uv - beads[b.bead].uv).norm());
        ++found;
        BeadPoint p;
        p.camera = CameraIndex(c);
        p.instant = InstantId(synced_of_frame.at(o.frame_sequence));
        p.bead = b.bead;
        p.uv = b.uv;
        // No time_ns: the cameras are triggered, and the fake cameras' stamps are the host's
        // arrival times, whose jitter on a loaded machine (milliseconds) the continuous-time
        // model would take for real exposure times of a moving string (a mirrored camera in 3
        // of 4 loaded runs). The instants of the trigger are the synchronization.
        dataset.points.push_back(p);
      }
    }
    for (int k = 0; k < kInstants; ++k) {
      const int shown = static_cast<int>(PaintedIndex(*instants[k].items[c]));
      for (const sim::BeadProjection& b : truth[c][shown]) {
        visible += b.visible() && b.radius_px >= 2.0 ? 1 : 0;
      }
    }
  }
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2];
  RecordProperty("median_bead_error_px", std::to_string(median));
  std::printf("tracked %d of %d visible beads, median error %.3f px, 95%% %.3f px\n", found,
              visible, median, errors[errors.size() * 95 / 100]);
  // Rendered beads with blur and 2 DN noise: the tracker's subpixel error is a few hundredths of
  // a pixel; a wrong pairing of frames and scene instants would be off by the motion (pixels).
  EXPECT_LT(median, 0.15);
  EXPECT_GT(found, visible * 8 / 10);

  // Calibrate the room from what arrived, and compare with the scene's cameras.
  auto calibration = Calibrate(dataset);
  ASSERT_TRUE(calibration.ok()) << calibration.status().ToString();
  ASSERT_TRUE(calibration->success) << calibration->message;
  ASSERT_EQ(calibration->cameras.size(), static_cast<size_t>(kCameras));
  ExpectRoomMatchesTruth(*calibration, *scene);
}

TEST_F(AravisRoomTest, LostPacketsAndACameraThatStopsAnsweringLeaveTheOthersRunning) {
  // Three free-running cameras at 20 Hz (the emulator aligns its frames to the clock, so their
  // frames coincide), camera 1 losing 0.1 % of its packets, camera 2 unplugged after a second.
  std::vector<std::unique_ptr<FakeGigeCamera>> fakes;
  CaptureGroupOptions group_options;
  group_options.sync.frame_period_ns = 50'000'000;
  // By frame counter, aligned by time on each camera's first frame: the emulators stamp a frame
  // when their thread fills it, which on two loaded cores lags the frame time by up to ~20 ms.
  group_options.sync.mode = SyncMode::kFrameCounter;
  group_options.sync.tolerance_ns = 20'000'000;
  group_options.sync.max_latency_ns = 400'000'000;
  group_options.max_ready_instants = 256;
  CaptureGroup group(group_options);
  AravisBackend backend;
  for (int c = 0; c < 3; ++c) {
    FakeGigeCameraOptions o;
    o.address = "127.0.0." + std::to_string(2 + c);
    o.serial = "FAULT" + std::to_string(c);
    o.lost_packet_ratio = c == 1 ? 0.001 : 0.0;
    auto fake = FakeGigeCamera::Create(o);
    ASSERT_TRUE(fake.ok());
    fakes.push_back(std::move(*fake));
    auto source = backend.Open(o.address);
    ASSERT_TRUE(source.ok()) << source.status().ToString();
    StreamConfig config;
    config.pixel_format = "MONO8";
    config.width = 640;
    config.height = 512;
    config.frame_rate_hz = 20;
    config.options["packet_size"] = "1500";
    config.options["packet_resend"] = "0";
    config.options["copy"] = "1";
    ASSERT_TRUE(group.AddCamera(std::move(*source), config).ok());
  }
  ASSERT_TRUE(group.Start().ok());
  std::vector<CaptureGroup::Instant> instants;
  const int64_t start = MonotonicNowNs();
  bool unplugged = false;
  int64_t unplugged_ns = 0, reported_ns = 0;
  int64_t failed_at = -1;
  while (MonotonicNowNs() - start < 12'000'000'000) {
    if (!unplugged && MonotonicNowNs() - start > 1'000'000'000) {
      fakes[2]->Disconnect();
      unplugged = true;
      unplugged_ns = MonotonicNowNs();
    }
    auto instant = group.NextInstant(milliseconds(200));
    if (instant.ok()) instants.push_back(std::move(*instant));
    if (failed_at < 0 && group.CameraStatuses()[2].state == CameraStatus::State::kFailed) {
      failed_at = static_cast<int64_t>(instants.size());
      reported_ns = MonotonicNowNs();
    }
    // Two seconds of instants after the failure was reported.
    if (failed_at >= 0 && static_cast<int64_t>(instants.size()) > failed_at + 40) break;
  }
  ASSERT_TRUE(group.Stop().ok());
  const std::vector<CameraStatus> st = group.CameraStatuses();
  ASSERT_GE(failed_at, 0) << "the unplugged camera was never reported";
  EXPECT_NE(st[2].last_error.find("'127.0.0.4' stopped answering"), std::string::npos)
      << st[2].last_error;
  EXPECT_EQ(st[0].state, CameraStatus::State::kIdle);  // Ran until Stop().
  EXPECT_EQ(st[1].state, CameraStatus::State::kIdle);
  // Camera 0 is in every instant taken once it has started (another camera's first frame may
  // come first). Camera 1's damaged frames never arrive: they are misses, and every frame of it
  // that did arrive is intact (the emulator's ramp: byte (x, y) = x + y + frame id).
  int without_camera_0 = 0;
  int camera_1_missed = 0;
  bool camera_0_started = false;
  bool camera_1_started = false;
  for (const auto& instant : instants) {
    camera_0_started = camera_0_started || instant.items[0].has_value();
    camera_1_started = camera_1_started || instant.items[1].has_value();
    without_camera_0 += camera_0_started && !instant.items[0] ? 1 : 0;
    camera_1_missed += camera_1_started && !instant.items[1] ? 1 : 0;
    if (instant.items[1]) {
      const Frame& f = *instant.items[1];
      int errors = 0;
      for (int y = 0; y < f.image.height; y += 7) {
        for (int x = 0; x < f.image.width; x += 5) {
          errors += f.image.Row(y)[x] != static_cast<uint8_t>(f.image.data[0] + x + y) ? 1 : 0;
        }
      }
      EXPECT_EQ(errors, 0) << "a damaged frame was delivered";
    }
  }
  EXPECT_EQ(without_camera_0, 0);
  EXPECT_GT(st[1].source.frames_incomplete, 0u);
  EXPECT_GT(camera_1_missed, 0);
  EXPECT_LE(static_cast<uint64_t>(camera_1_missed),
            st[1].source.frames_incomplete + st[1].source.frames_dropped);
  int after_failure_with_two = 0;
  for (size_t k = static_cast<size_t>(failed_at); k < instants.size(); ++k) {
    EXPECT_FALSE(instants[k].items[2].has_value());
    EXPECT_TRUE(instants[k].items[0].has_value()) << k;
    after_failure_with_two += instants[k].NumPresent() == 2 ? 1 : 0;
  }
  EXPECT_GT(after_failure_with_two, 20);
  // How fast the loss was noticed is printed, not asserted (wall time under load): the backend's
  // own GVCP probe after probe_after_ms of silence, typically well under a second here.
  std::printf("camera 2 reported lost %.2f s after it was unplugged\n",
              static_cast<double>(reported_ns - unplugged_ns) * 1e-9);
  RecordProperty("lost_camera_detection_s",
                 std::to_string(static_cast<double>(reported_ns - unplugged_ns) * 1e-9));
  std::printf("camera 1: %llu incomplete, %llu dropped, missed %d of %zu instants\n",
              static_cast<unsigned long long>(st[1].source.frames_incomplete),
              static_cast<unsigned long long>(st[1].source.frames_dropped), camera_1_missed,
              instants.size());
}

#else

TEST(AravisRoomTest, NeedsAravis) { GTEST_SKIP() << "built without the aravis backend"; }

#endif

}  // namespace
}  // namespace plumb
