// SPDX-License-Identifier: Apache-2.0
// Tests of the V4L2 backend against the fake driver behind the system-call seam, and of the real
// system path up to the device boundary (this machine has no /dev/video).
#include "capture/v4l2/v4l2_backend.h"

#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <cmath>

#include "capture/device_clock.h"
#include "capture/v4l2/fake_v4l2_device.h"

namespace plumb {
namespace {

using std::chrono::milliseconds;

FakeV4l2DeviceSpec Spec(const std::string& path, std::vector<uint32_t> fourccs) {
  FakeV4l2DeviceSpec s;
  s.path = path;
  s.card = "Cam " + path;
  s.bus_info = "usb-fake-" + path.substr(path.size() - 1);
  s.fourccs = std::move(fourccs);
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

// The default pattern of the fake driver: byte x of row y of frame s is x + y + s.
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

struct Rig {
  explicit Rig(std::vector<FakeV4l2DeviceSpec> specs)
      : fake(std::make_shared<FakeV4l2>(std::move(specs))), backend(fake) {}
  std::unique_ptr<FrameSource> Open(const std::string& id) {
    auto s = backend.Open(id);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(*s) : nullptr;
  }
  std::shared_ptr<FakeV4l2> fake;
  V4l2Backend backend;
};

TEST(V4l2SystemTest, AMissingDeviceNodeIsAClearError) {
  V4l2Backend backend;  // The real system calls through libv4l2.
  auto devices = backend.Enumerate();
  ASSERT_TRUE(devices.ok());  // Empty here: no /dev/video on this machine.
  auto missing = backend.Open("/dev/video99");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("/dev/video99"), std::string::npos);
  EXPECT_NE(missing.status().message().find("No such file"), std::string::npos);
  auto by_index = backend.Open("7");
  EXPECT_NE(by_index.status().message().find("/dev/video7"), std::string::npos);
  // /dev/null exists but is no V4L2 device: libv4l2 refuses it at open, the raw path at QUERYCAP.
  auto not_video = backend.Open("/dev/null");
  EXPECT_EQ(not_video.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(not_video.status().message().find("/dev/null is not a V4L2 device (ENOTTY"),
            std::string::npos)
      << not_video.status().message();
  V4l2Backend raw;
  ASSERT_TRUE(raw.Initialize({{"libv4l", "0"}}).ok());
  EXPECT_EQ(raw.Open("/dev/video99").status().code(), StatusCode::kNotFound);
  auto raw_null = raw.Open("/dev/null");
  EXPECT_NE(raw_null.status().message().find("VIDIOC_QUERYCAP: ENOTTY"), std::string::npos)
      << raw_null.status().message();
  EXPECT_FALSE(raw.Initialize({{"libv4l", "maybe"}}).ok());
  auto registered = BackendRegistry::Global().Create("v4l2");
  ASSERT_TRUE(registered.ok());
}

TEST(V4l2BackendTest, EnumeratesCaptureNodesAndOpensByPathIndexOrName) {
  auto meta = Spec("/dev/video1", {V4L2_PIX_FMT_GREY});
  meta.capture = false;  // A UVC metadata node, as every UVC camera has.
  Rig rig({Spec("/dev/video0", {V4L2_PIX_FMT_GREY}), meta});
  auto devices = rig.backend.Enumerate();
  ASSERT_TRUE(devices.ok());
  ASSERT_EQ(devices->size(), 1u);
  EXPECT_EQ((*devices)[0].id, "/dev/video0");
  EXPECT_EQ((*devices)[0].model, "Cam /dev/video0");
  EXPECT_EQ((*devices)[0].address, "usb-fake-0");
  EXPECT_TRUE(rig.Open("/dev/video0"));
  EXPECT_TRUE(rig.Open("Cam /dev/video0"));
  auto meta_open = rig.backend.Open("/dev/video1");
  EXPECT_EQ(meta_open.status().code(), StatusCode::kUnimplemented);
  EXPECT_NE(meta_open.status().message().find("not a streaming video capture"), std::string::npos);
  auto unknown = rig.backend.Open("Some Webcam");
  EXPECT_EQ(unknown.status().code(), StatusCode::kNotFound);
  EXPECT_NE(unknown.status().message().find("Cam /dev/video0"), std::string::npos);
  EXPECT_EQ(rig.fake->OpenFileCount(), 0);  // Every probe closed its file.
}

TEST(V4l2BackendTest, StreamsZeroCopyFramesWithSequenceAndRealtimeStamps) {
  Rig rig({Spec("/dev/video0", {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV})});
  {
    auto source = rig.Open("0");
    ASSERT_TRUE(source);
    StreamConfig c = Config("MONO8");
    c.frame_rate_hz = 15;
    ASSERT_TRUE(source->Configure(c).ok());
    ASSERT_TRUE(source->Start().ok());
    int64_t previous_device = 0;
    for (int i = 0; i < 20; ++i) {
      auto f = source->NextFrame(milliseconds(1000));
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      EXPECT_EQ(f->sequence, static_cast<uint64_t>(i));
      EXPECT_EQ(f->image.format, PixelFormat::kMono8);
      EXPECT_EQ(f->image.width, 640);
      EXPECT_EQ(f->image.stride_bytes, 640);
      EXPECT_EQ(PatternErrors(*f, 1), 0);
      // A monotonic stamp mapped onto realtime (the two differ by decades): near now.
      EXPECT_LT(std::llabs(f->timestamp_ns - RealtimeNowNs()), 1'000'000'000);
      EXPECT_GT(f->device_timestamp_ns, previous_device);
      previous_device = f->device_timestamp_ns;
      EXPECT_EQ(f->camera_id, "0");
    }
    const CaptureStats s = source->stats();
    EXPECT_EQ(s.frames_delivered, 20u);
    EXPECT_EQ(s.frames_dropped, 0u);
    EXPECT_EQ(rig.fake->MappedBufferCount(), 4);
    ASSERT_TRUE(source->Stop().ok());
    EXPECT_EQ(rig.fake->MappedBufferCount(), 0);
    // And again after a restart.
    ASSERT_TRUE(source->Start().ok());
    auto f = source->NextFrame(milliseconds(1000));
    ASSERT_TRUE(f.ok());
    EXPECT_EQ(f->sequence, 0u);  // STREAMON restarts the driver's sequence.
  }
  EXPECT_EQ(rig.fake->OpenFileCount(), 0);
  EXPECT_EQ(rig.fake->MappedBufferCount(), 0);
}

TEST(V4l2BackendTest, NegotiatesAndConvertsFormats) {
  Rig rig({Spec("/dev/video0", {V4L2_PIX_FMT_YUYV}), Spec("/dev/video1", {V4L2_PIX_FMT_MJPEG}),
           Spec("/dev/video2", {V4L2_PIX_FMT_BGR24})});
  // YUYV device: MONO8 is its luma, YUYV itself is passed through.
  {
    auto s = rig.Open("/dev/video0");
    ASSERT_TRUE(s->Configure(Config("MONO8")).ok());
    ASSERT_TRUE(s->Start().ok());
    auto f = s->NextFrame(milliseconds(1000));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(f->image.format, PixelFormat::kMono8);
    int errors = 0;
    for (int y = 0; y < f->image.height; ++y) {
      for (int x = 0; x < f->image.width; ++x) {
        errors += f->image.Row(y)[x] != static_cast<uint8_t>(2 * x + y + f->sequence) ? 1 : 0;
      }
    }
    EXPECT_EQ(errors, 0);
    ASSERT_TRUE(s->Stop().ok());
    ASSERT_TRUE(s->Configure(Config("YUYV")).ok());
    ASSERT_TRUE(s->Start().ok());
    f = s->NextFrame(milliseconds(1000));
    ASSERT_TRUE(f.ok());
    EXPECT_EQ(f->image.format, PixelFormat::kYuyv);
    EXPECT_EQ(PatternErrors(*f, 2), 0);
    ASSERT_TRUE(s->Stop().ok());
    Status refused = s->Configure(Config("RGB8"));
    EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(refused.message().find("does not offer pixel format RGB8 (offers: YUYV)"),
              std::string::npos)
        << refused.message();
  }
  // MJPEG device: decoded to grey, BGR and RGB. The painter fills B=40, G=128, R=220.
  {
    rig.fake->SetPainter("/dev/video1",
                         [](uint32_t, uint8_t* data, int w, int h, int stride, uint32_t) {
                           for (int y = 0; y < h; ++y) {
                             for (int x = 0; x < w; ++x) {
                               uint8_t* p = data + y * stride + 3 * x;
                               p[0] = 40;
                               p[1] = 128;
                               p[2] = 220;
                             }
                           }
                         });
    auto s = rig.Open("/dev/video1");
    for (const char* format : {"RGB8", "BGR8", "MONO8", ""}) {
      SCOPED_TRACE(format);
      ASSERT_TRUE(s->Configure(Config(format)).ok());
      ASSERT_TRUE(s->Start().ok());
      auto f = s->NextFrame(milliseconds(1000));
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      const uint8_t* p = f->image.Row(240) + 320 * BytesPerPixel(f->image.format);
      if (std::string(format) == "RGB8") {
        EXPECT_EQ(f->image.format, PixelFormat::kRgb8);
        EXPECT_NEAR(p[0], 220, 4);
        EXPECT_NEAR(p[2], 40, 4);
      } else if (std::string(format) == "MONO8") {
        EXPECT_EQ(f->image.format, PixelFormat::kMono8);
        EXPECT_NEAR(p[0], 0.114 * 40 + 0.587 * 128 + 0.299 * 220, 4);
      } else {
        EXPECT_EQ(f->image.format, PixelFormat::kBgr8);  // Also MJPEG's default.
        EXPECT_NEAR(p[0], 40, 4);
        EXPECT_NEAR(p[2], 220, 4);
      }
      ASSERT_TRUE(s->Stop().ok());
    }
  }
  // BGR3 device asked for RGB8: channels swapped.
  {
    auto s = rig.Open("/dev/video2");
    ASSERT_TRUE(s->Configure(Config("RGB8")).ok());
    ASSERT_TRUE(s->Start().ok());
    auto f = s->NextFrame(milliseconds(1000));
    ASSERT_TRUE(f.ok());
    const uint8_t* p = f->image.Row(3);
    EXPECT_EQ(p[0], static_cast<uint8_t>(2 + 3 + f->sequence));  // R was byte 2 of the pixel.
    EXPECT_EQ(p[2], static_cast<uint8_t>(0 + 3 + f->sequence));
  }
}

TEST(V4l2BackendTest, RefusesSizesRatesControlsAndTriggersItCannotDo) {
  auto no_controls = Spec("/dev/video1", {V4L2_PIX_FMT_GREY});
  no_controls.has_timeperframe = false;
  no_controls.has_exposure = false;
  no_controls.has_gain = false;
  Rig rig({Spec("/dev/video0", {V4L2_PIX_FMT_GREY}), no_controls});
  auto s = rig.Open("/dev/video0");
  auto expect = [&](FrameSource* src, const StreamConfig& c, StatusCode code,
                    const std::string& text) {
    Status st = src->Configure(c);
    EXPECT_EQ(st.code(), code) << st.ToString();
    EXPECT_NE(st.message().find(text), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("camera '"), std::string::npos) << st.message();
  };
  expect(s.get(), Config("MONO8", 800, 600), StatusCode::kInvalidArgument,
         "offers no 800x600 GREY (nearest: 640x480)");
  StreamConfig c = Config("MONO8");
  c.frame_rate_hz = 60;
  expect(s.get(), c, StatusCode::kInvalidArgument, "cannot run at 60");
  c = Config("MONO8");
  c.exposure_us = 2e6;
  expect(s.get(), c, StatusCode::kInvalidArgument, "outside the device's range 1..10000");
  c = Config("MONO8");
  c.gain_db = 500;
  expect(s.get(), c, StatusCode::kInvalidArgument, "gain");
  c = Config("MONO8");
  c.offset_x = 10;
  expect(s.get(), c, StatusCode::kUnimplemented, "cannot crop");
  c = Config("MONO8");
  c.trigger = TriggerMode::kSoftware;
  expect(s.get(), c, StatusCode::kUnimplemented, "no software trigger");
  c = Config("MONO8");
  c.options["zero_copy"] = "1";
  expect(s.get(), c, StatusCode::kInvalidArgument, "unknown v4l2 option 'zero_copy'");
  c = Config("MONO8");
  c.frame_rate_hz = 15;
  c.exposure_us = 5000;
  c.gain_db = 10;
  EXPECT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  expect(s.get(), c, StatusCode::kFailedPrecondition, "while streaming");

  auto plain = rig.Open("/dev/video1");
  c = Config("MONO8");
  c.frame_rate_hz = 30;
  expect(plain.get(), c, StatusCode::kUnimplemented, "cannot set its frame rate");
  c = Config("MONO8");
  c.exposure_us = 1000;
  expect(plain.get(), c, StatusCode::kUnimplemented, "no control for auto exposure");
}

TEST(V4l2BackendTest, SequenceGapsErrorFlagsAndShortBuffersAreCounted) {
  Rig rig({Spec("/dev/video0", {V4L2_PIX_FMT_GREY})});
  auto s = rig.Open("/dev/video0");
  ASSERT_TRUE(s->Configure(Config("MONO8")).ok());
  ASSERT_TRUE(s->Start().ok());
  ASSERT_TRUE(s->NextFrame(milliseconds(1000)).ok());  // Sequence 0.
  rig.fake->DropFrames("/dev/video0", 3);
  auto f = s->NextFrame(milliseconds(1000));
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->sequence, 4u);
  EXPECT_EQ(s->stats().frames_dropped, 3u);
  rig.fake->CorruptNextFrame("/dev/video0");
  f = s->NextFrame(milliseconds(1000));
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->sequence, 6u);  // 5 came flagged V4L2_BUF_FLAG_ERROR and was not delivered.
  EXPECT_EQ(PatternErrors(*f, 1), 0);
  EXPECT_EQ(s->stats().frames_incomplete, 1u);
  rig.fake->ShortNextFrame("/dev/video0", 100);
  auto bad = s->NextFrame(milliseconds(1000));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("camera '/dev/video0' (/dev/video0): frame 7 holds 100 "
                                        "bytes, but a 640x480 GREY image needs 307200"),
            std::string::npos)
      << bad.status().message();
  f = s->NextFrame(milliseconds(1000));  // The stream goes on.
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->sequence, 8u);
  const CaptureStats st = s->stats();
  EXPECT_EQ(st.frames_delivered, 4u);
  EXPECT_EQ(st.frames_incomplete, 2u);
  EXPECT_EQ(st.frames_dropped, 3u);
}

TEST(V4l2BackendTest, AnUnpluggedCameraIsUnavailableAndOthersKeepStreaming) {
  Rig rig({Spec("/dev/video0", {V4L2_PIX_FMT_GREY}), Spec("/dev/video1", {V4L2_PIX_FMT_GREY})});
  auto a = rig.Open("/dev/video0");
  auto b = rig.Open("/dev/video1");
  ASSERT_TRUE(a->Configure(Config("MONO8")).ok());
  ASSERT_TRUE(b->Configure(Config("MONO8")).ok());
  ASSERT_TRUE(a->Start().ok());
  ASSERT_TRUE(b->Start().ok());
  auto held = a->NextFrame(milliseconds(1000));  // A frame still held when the device goes.
  ASSERT_TRUE(held.ok());
  rig.fake->Unplug("/dev/video0");
  auto gone = a->NextFrame(milliseconds(1000));
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(gone.status().message().find("'/dev/video0' (/dev/video0) disappeared"),
            std::string::npos)
      << gone.status().message();
  EXPECT_NE(gone.status().message().find("ENODEV"), std::string::npos);
  EXPECT_EQ(PatternErrors(*held, 1), 0);  // Its memory stays valid.
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(b->NextFrame(milliseconds(1000)).ok());
  EXPECT_TRUE(a->Stop().ok());
  EXPECT_EQ(rig.backend.Open("/dev/video0").status().code(), StatusCode::kNotFound);
  auto devices = rig.backend.Enumerate();
  ASSERT_EQ(devices->size(), 1u);
}

TEST(V4l2BackendTest, HeldFramesStarveThePacedDriverUntilReleased) {
  auto spec = Spec("/dev/video0", {V4L2_PIX_FMT_GREY});
  spec.paced = true;
  spec.frame_rates = {100.0};
  Rig rig({spec});
  auto s = rig.Open("/dev/video0");
  StreamConfig c = Config("MONO8", 320, 240);
  c.buffer_count = 3;
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  std::vector<Frame> held;
  for (int i = 0; i < 3; ++i) {
    auto f = s->NextFrame(milliseconds(1000));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    held.push_back(std::move(*f));
  }
  auto starved = s->NextFrame(milliseconds(150));
  EXPECT_EQ(starved.status().code(), StatusCode::kDeadlineExceeded);
  EXPECT_NE(starved.status().message().find("every driver buffer is held"), std::string::npos);
  // Stopping with frames out keeps their buffers mapped; a restart waits for them.
  ASSERT_TRUE(s->Stop().ok());
  EXPECT_EQ(s->Start().code(), StatusCode::kFailedPrecondition);
  for (const Frame& f : held) EXPECT_EQ(PatternErrors(f, 1), 0);
  held.clear();
  EXPECT_EQ(rig.fake->MappedBufferCount(), 0);
  ASSERT_TRUE(s->Start().ok());
  auto f = s->NextFrame(milliseconds(1000));
  ASSERT_TRUE(f.ok());
  // While streaming, releasing frames hands buffers back; frames lost meanwhile are gaps. `f`
  // holds one of the three buffers, so two more frames take the rest.
  std::vector<Frame> more;
  for (int i = 0; i < 2; ++i) {
    auto g = s->NextFrame(milliseconds(1000));
    ASSERT_TRUE(g.ok()) << g.status().ToString();
    more.push_back(std::move(*g));
  }
  EXPECT_EQ(s->NextFrame(milliseconds(100)).status().code(), StatusCode::kDeadlineExceeded);
  more.clear();
  f = s->NextFrame(milliseconds(1000));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_GE(s->stats().frames_dropped, 5u);  // ~10 frames at 100 Hz found no buffer.
}

TEST(V4l2BackendTest, CopyModeHoldsAnyNumberOfFrames) {
  Rig rig({Spec("/dev/video0", {V4L2_PIX_FMT_GREY})});
  auto s = rig.Open("/dev/video0");
  StreamConfig c = Config("MONO8", 320, 240);
  c.buffer_count = 2;
  c.options["copy"] = "1";
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  std::vector<Frame> held;
  for (int i = 0; i < 10; ++i) {
    auto f = s->NextFrame(milliseconds(1000));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    held.push_back(std::move(*f));
  }
  for (size_t i = 0; i < held.size(); ++i) {
    EXPECT_EQ(held[i].sequence, i);
    EXPECT_EQ(PatternErrors(held[i], 1), 0);
  }
  EXPECT_EQ(s->stats().frames_dropped, 0u);
}

// The time of a frame is its mid-exposure, whether the driver stamps the end of the frame (EOF)
// or the start of the exposure (SOE): 20 ms exposure, so 10 ms before the end of the exposure.
TEST(V4l2BackendTest, TimestampsAreMidExposureForEofAndSoeStamps) {
  for (const bool soe : {false, true}) {
    auto spec = Spec("/dev/video0", {V4L2_PIX_FMT_GREY});
    spec.start_of_exposure_timestamps = soe;
    Rig rig({spec});
    auto source = rig.Open("0");
    ASSERT_TRUE(source);
    StreamConfig c = Config("MONO8");
    c.exposure_us = 20000;
    ASSERT_TRUE(source->Configure(c).ok());
    ASSERT_TRUE(source->Start().ok());
    EXPECT_EQ(rig.fake->ExposureUnits("/dev/video0"), 200);
    for (int i = 0; i < 5; ++i) {
      auto f = source->NextFrame(milliseconds(1000));
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      // V4L2 carries stamps in microseconds (struct timeval).
      const int64_t end_us = rig.fake->LastExposureEndNs("/dev/video0") / 1000;
      const int64_t stamp_ns = (soe ? end_us - 20'000 : end_us) * 1000;  // What the driver gave.
      EXPECT_EQ(f->device_timestamp_ns, stamp_ns + (soe ? 10'000'000 : -10'000'000))
          << (soe ? "SOE" : "EOF") << " frame " << i;
    }
    ASSERT_TRUE(source->Stop().ok());
  }
  // Without the exposure control the stamp is kept as the driver gives it (EOF here).
  auto spec = Spec("/dev/video0", {V4L2_PIX_FMT_GREY});
  spec.has_exposure = false;
  Rig rig({spec});
  auto source = rig.Open("0");
  ASSERT_TRUE(source);
  ASSERT_TRUE(source->Configure(Config("MONO8")).ok());
  ASSERT_TRUE(source->Start().ok());
  auto f = source->NextFrame(milliseconds(1000));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->device_timestamp_ns, rig.fake->LastExposureEndNs("/dev/video0") / 1000 * 1000);
}

// V4L2 does not tell the shutter: rolling unless the user's option says otherwise.
TEST(V4l2BackendTest, ShutterIsRollingUnlessTheOptionSaysGlobal) {
  Rig rig({Spec("/dev/video0", {V4L2_PIX_FMT_GREY})});
  auto source = rig.Open("0");
  ASSERT_TRUE(source);
  StreamConfig c = Config("MONO8");
  ASSERT_TRUE(source->Configure(c).ok());
  EXPECT_EQ(source->info().shutter, ShutterKind::kRolling);
  c.options["shutter"] = "global";
  ASSERT_TRUE(source->Configure(c).ok());
  EXPECT_EQ(source->info().shutter, ShutterKind::kGlobal);
  c.options["shutter"] = "sideways";
  const Status bad = source->Configure(c);
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("shutter"), std::string::npos) << bad.message();
}

}  // namespace
}  // namespace plumb
