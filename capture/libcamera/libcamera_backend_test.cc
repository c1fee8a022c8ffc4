// SPDX-License-Identifier: Apache-2.0
// Tests of the libcamera backend: the real CameraManager (no camera on this machine) and fake
// cameras behind the seam that keep libcamera's rules.
#include "capture/libcamera/libcamera_backend.h"

#include <gtest/gtest.h>
#include <libcamera/formats.h>

#include "capture/device_clock.h"
#include "capture/libcamera/fake_libcamera.h"

namespace plumb {
namespace {

using std::chrono::milliseconds;
namespace lf = libcamera::formats;

int PatternErrors(const Frame& f, int bytes_per_pixel) {
  int errors = 0;
  for (int y = 0; y < f.image.height; ++y) {
    const uint8_t* row = f.image.Row(y);
    for (int x = 0; x < f.image.width * bytes_per_pixel; ++x) {
      errors += row[x] != static_cast<uint8_t>(x + y + f.sequence) ? 1 : 0;
    }
  }
  return errors;
}

FakeLcCameraSpec Spec(const std::string& id, std::vector<libcamera::PixelFormat> formats) {
  FakeLcCameraSpec s;
  s.id = id;
  s.model = "model-" + id;
  s.formats = std::move(formats);
  return s;
}

StreamConfig Config(const std::string& format, int w = 640, int h = 480) {
  StreamConfig c;
  c.pixel_format = format;
  c.width = w;
  c.height = h;
  c.buffer_count = 4;
  return c;
}

struct Rig {
  explicit Rig(const std::vector<FakeLcCameraSpec>& specs) {
    for (const auto& s : specs) cameras.push_back(std::make_shared<FakeLcCamera>(s));
    backend = std::make_unique<LibcameraBackend>(std::make_shared<FakeLcManager>(cameras));
  }
  std::unique_ptr<FrameSource> Open(const std::string& id) {
    auto s = backend->Open(id);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(*s) : nullptr;
  }
  std::vector<std::shared_ptr<FakeLcCamera>> cameras;
  std::unique_ptr<LibcameraBackend> backend;
};

TEST(LibcameraSystemTest, RealCameraManagerStartsAndFindsNoCamera) {
  LibcameraBackend backend;  // libcamera's own CameraManager.
  auto devices = backend.Enumerate();
  ASSERT_TRUE(devices.ok()) << devices.status().ToString();
  EXPECT_TRUE(devices->empty());
  auto open = backend.Open("0");
  EXPECT_EQ(open.status().code(), StatusCode::kNotFound);
  EXPECT_NE(open.status().message().find("found: none"), std::string::npos);
  // A second backend shares the process's one CameraManager.
  LibcameraBackend again;
  EXPECT_TRUE(again.Enumerate().ok());
  auto registered = BackendRegistry::Global().Create("libcamera");
  ASSERT_TRUE(registered.ok());
  EXPECT_TRUE((*registered)->Enumerate().ok());
}

TEST(LibcameraBackendTest, EnumeratesOpensByIdIndexOrModelAndAcquiresExclusively) {
  Rig rig({Spec("cam-a", {lf::R8}), Spec("cam-b", {lf::R8})});
  auto devices = rig.backend->Enumerate();
  ASSERT_TRUE(devices.ok());
  ASSERT_EQ(devices->size(), 2u);
  EXPECT_EQ((*devices)[1].id, "cam-b");
  EXPECT_EQ((*devices)[1].model, "model-cam-b");
  {
    auto a = rig.Open("cam-a");
    ASSERT_TRUE(a);
    auto busy = rig.backend->Open("0");
    EXPECT_EQ(busy.status().code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(busy.status().message().find("in use"), std::string::npos);
  }
  EXPECT_TRUE(rig.Open("0"));  // Released when the source went.
  EXPECT_TRUE(rig.Open("model-cam-b"));
  auto missing = rig.backend->Open("cam-z");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("cam-a, cam-b"), std::string::npos);
}

TEST(LibcameraBackendTest, StreamsRequestsWithSequenceAndSensorTimestamps) {
  Rig rig({Spec("cam-a", {lf::R8, lf::YUYV})});
  auto s = rig.Open("cam-a");
  StreamConfig c = Config("MONO8");
  c.frame_rate_hz = 60;
  c.exposure_us = 5000;
  c.gain_db = 6;
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  EXPECT_EQ(rig.cameras[0]->frame_duration_us(), 16667);
  int64_t first = 0, last = 0;
  uint64_t first_sequence = 0, last_sequence = 0;
  const int n = 30;
  for (int i = 0; i < n; ++i) {
    auto f = s->NextFrame(milliseconds(1000));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    // As with a real sensor, a frame that finds no queued request is lost and the sequence skips
    // it: on a busy machine the first frames can come before the requests are queued.
    if (i == 0) {
      first_sequence = f->sequence;
      EXPECT_LE(first_sequence, 5u);
    } else {
      EXPECT_GT(f->sequence, last_sequence);
    }
    last_sequence = f->sequence;
    EXPECT_EQ(f->image.format, PixelFormat::kMono8);
    EXPECT_EQ(PatternErrors(*f, 1), 0);
    // CLOCK_MONOTONIC mapped onto realtime (the two differ by decades): near now.
    EXPECT_LT(std::llabs(f->timestamp_ns - RealtimeNowNs()), 1'000'000'000);
    EXPECT_GT(f->device_timestamp_ns, 0);
    if (i == 0) first = f->timestamp_ns;
    last = f->timestamp_ns;
  }
  EXPECT_NEAR((last - first) / double(n - 1), 16.667e6, 1.5e6);
  const LcControls& sent = rig.cameras[0]->last_request_controls();
  ASSERT_TRUE(sent.frame_duration_us.has_value());
  EXPECT_EQ((*sent.frame_duration_us)[0], 16667);
  EXPECT_EQ(*sent.exposure_us, 5000);
  EXPECT_NEAR(*sent.analogue_gain, 1.995f, 1e-3);  // 6 dB.
  // Every sequence number between the first and the last frame is delivered or counted dropped.
  EXPECT_EQ(last_sequence - first_sequence + 1, n + s->stats().frames_dropped);
  EXPECT_LE(s->stats().frames_dropped, 3u);
  ASSERT_TRUE(s->Stop().ok());
  ASSERT_TRUE(s->Start().ok());  // Buffers are allocated again.
  auto f = s->NextFrame(milliseconds(1000));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
}

TEST(LibcameraBackendTest, NegotiatesFormatsAndRefusesAdjustments) {
  auto no_limits = Spec("plain", {lf::YUYV});
  no_limits.has_frame_duration_limits = false;
  no_limits.has_exposure = false;
  Rig rig({Spec("cam-a", {lf::YUYV, lf::R8}), no_limits});
  auto s = rig.Open("cam-a");
  auto expect = [](FrameSource* src, const StreamConfig& c, StatusCode code,
                   const std::string& text) {
    Status st = src->Configure(c);
    EXPECT_EQ(st.code(), code) << st.ToString();
    EXPECT_NE(st.message().find(text), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("camera '"), std::string::npos) << st.message();
  };
  expect(s.get(), Config("RGB8"), StatusCode::kInvalidArgument,
         "does not offer pixel format RGB8 (offers: YUYV, R8)");
  expect(s.get(), Config("MONO8", 800, 600), StatusCode::kInvalidArgument,
         "offers no 800x600 R8 (nearest: 640x480)");
  StreamConfig c = Config("MONO8");
  c.options["role"] = "raw";
  expect(s.get(), c, StatusCode::kUnimplemented, "no stream for the role 'raw'");
  c = Config("MONO8");
  c.frame_rate_hz = 1000;
  expect(s.get(), c, StatusCode::kInvalidArgument, "frame rate");
  c = Config("MONO8");
  c.exposure_us = 1e6;
  expect(s.get(), c, StatusCode::kInvalidArgument, "outside 100..100000 us");
  c = Config("MONO8");
  c.gain_db = 40;
  expect(s.get(), c, StatusCode::kInvalidArgument, "gain 40");
  c = Config("MONO8");
  c.trigger = TriggerMode::kHardware;
  expect(s.get(), c, StatusCode::kUnimplemented, "no hardware trigger");
  c = Config("MONO8");
  c.options["colour"] = "1";
  expect(s.get(), c, StatusCode::kInvalidArgument, "unknown libcamera option 'colour'");
  // YUYV is also the route to MONO8 on a camera without R8.
  auto plain = rig.Open("plain");
  ASSERT_TRUE(plain->Configure(Config("MONO8")).ok());
  ASSERT_TRUE(plain->Start().ok());
  auto f = plain->NextFrame(milliseconds(1000));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->image.format, PixelFormat::kMono8);
  EXPECT_EQ(f->image.Row(2)[5], static_cast<uint8_t>(2 * 5 + 2 + f->sequence));
  ASSERT_TRUE(plain->Stop().ok());
  c = Config("MONO8");
  c.frame_rate_hz = 30;
  expect(plain.get(), c, StatusCode::kUnimplemented, "no FrameDurationLimits");
}

TEST(LibcameraBackendTest, DropsErrorsAndShortBuffersAreCounted) {
  auto spec = Spec("cam-a", {lf::R8});
  spec.paced = false;
  Rig rig({spec});
  auto s = rig.Open("cam-a");
  ASSERT_TRUE(s->Configure(Config("MONO8")).ok());
  ASSERT_TRUE(s->Start().ok());
  // Requests complete as fast as they are queued: let the first ones through.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(s->NextFrame(milliseconds(1000)).ok());
  const uint64_t base = s->stats().last_sequence;
  rig.cameras[0]->DropFrames(2);
  // Up to a pool of frames completed before the drop; the gap shows within them.
  uint64_t last = base;
  for (int i = 0; i < 10 && s->stats().frames_dropped < 2; ++i) {
    auto f = s->NextFrame(milliseconds(1000));
    ASSERT_TRUE(f.ok());
    last = f->sequence;
  }
  EXPECT_EQ(s->stats().frames_dropped, 2u);
  EXPECT_GE(last, base + 3);
  rig.cameras[0]->FailNextFrame();
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(s->NextFrame(milliseconds(1000)).ok());
  EXPECT_EQ(s->stats().frames_incomplete, 1u);  // Completed with FrameError, not delivered.
  rig.cameras[0]->ShortNextFrame(10);
  int bad = 0;
  for (int i = 0; i < 10; ++i) {
    auto g = s->NextFrame(milliseconds(1000));
    if (!g.ok()) {
      ++bad;
      EXPECT_EQ(g.status().code(), StatusCode::kInvalidArgument);
      EXPECT_NE(g.status().message().find("camera 'cam-a': frame"), std::string::npos);
      EXPECT_NE(g.status().message().find("holds 10 bytes, but a 640x480 R8 image needs 307200"),
                std::string::npos)
          << g.status().message();
    }
  }
  EXPECT_EQ(bad, 1);
  EXPECT_EQ(s->stats().frames_incomplete, 2u);  // The FrameError one and the short one.
}

TEST(LibcameraBackendTest, ADisconnectedCameraIsUnavailableAndOthersContinue) {
  Rig rig({Spec("cam-a", {lf::R8}), Spec("cam-b", {lf::R8})});
  auto a = rig.Open("cam-a");
  auto b = rig.Open("cam-b");
  ASSERT_TRUE(a->Configure(Config("MONO8")).ok());
  ASSERT_TRUE(b->Configure(Config("MONO8")).ok());
  ASSERT_TRUE(a->Start().ok());
  ASSERT_TRUE(b->Start().ok());
  auto held = a->NextFrame(milliseconds(1000));
  ASSERT_TRUE(held.ok());
  rig.cameras[0]->Disconnect();
  auto gone = a->NextFrame(milliseconds(1000));
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(gone.status().message().find("'cam-a' was disconnected"), std::string::npos);
  EXPECT_EQ(PatternErrors(*held, 1), 0);  // Still mapped.
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(b->NextFrame(milliseconds(1000)).ok());
  EXPECT_TRUE(a->Stop().ok());
  EXPECT_EQ(a->Configure(Config("MONO8")).code(), StatusCode::kUnavailable);
}

TEST(LibcameraBackendTest, HeldFramesStarveTheCameraUntilReleased) {
  Rig rig({Spec("cam-a", {lf::R8})});
  auto s = rig.Open("cam-a");
  StreamConfig c = Config("MONO8");
  c.buffer_count = 2;
  c.frame_rate_hz = 100;
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  std::vector<Frame> held;
  held.reserve(2);
  for (int i = 0; i < 2; ++i) held.push_back(s->NextFrame(milliseconds(1000)).value());
  EXPECT_EQ(s->NextFrame(milliseconds(150)).status().code(), StatusCode::kDeadlineExceeded);
  held.clear();
  auto f = s->NextFrame(milliseconds(1000));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_GE(s->stats().frames_dropped, 5u);  // ~15 sensor frames found no request.
  // Stopping with a frame out keeps it valid; the stream restarts with fresh buffers.
  ASSERT_TRUE(s->Stop().ok());
  EXPECT_EQ(PatternErrors(*f, 1), 0);
  ASSERT_TRUE(s->Start().ok());
  ASSERT_TRUE(s->NextFrame(milliseconds(1000)).ok());
}

// SensorTimestamp marks the start of the exposure of the first row: the frame's time is half
// the metadata's ExposureTime later (the requested 8 ms, or the auto exposure's 10 ms).
TEST(LibcameraBackendTest, TimestampsAreMidExposureAndTheShutterIsRollingUnlessSet) {
  for (const double exposure_us : {8000.0, 0.0}) {
    Rig rig({Spec("cam-a", {lf::R8})});
    auto s = rig.Open("cam-a");
    StreamConfig c = Config("MONO8");
    c.exposure_us = exposure_us;
    ASSERT_TRUE(s->Configure(c).ok());
    EXPECT_EQ(s->info().shutter, ShutterKind::kRolling);
    ASSERT_TRUE(s->Start().ok());
    const int64_t half_ns = exposure_us > 0 ? 4'000'000 : 5'000'000;
    for (int i = 0; i < 5; ++i) {
      auto f = s->NextFrame(milliseconds(1000));
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      const int64_t sensor = rig.cameras[0]->SensorTimestampOf(static_cast<unsigned>(f->sequence));
      ASSERT_GT(sensor, 0);
      EXPECT_EQ(f->device_timestamp_ns, sensor + half_ns) << "frame " << i;
    }
    ASSERT_TRUE(s->Stop().ok());
    c.options["shutter"] = "global";
    ASSERT_TRUE(s->Configure(c).ok());
    EXPECT_EQ(s->info().shutter, ShutterKind::kGlobal);
    c.options["shutter"] = "maybe";
    EXPECT_FALSE(s->Configure(c).ok());
  }
}

}  // namespace
}  // namespace plumb
