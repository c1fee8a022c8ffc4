// SPDX-License-Identifier: Apache-2.0
// Tests of the Aravis backend against Aravis' GigE Vision camera emulator: real GVCP and GVSP
// packets over loopback inside a private network namespace.
#include "capture/aravis/aravis_backend.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "capture/aravis/fake_gige_camera.h"
#include "capture/capture_group.h"
#include "capture/device_clock.h"

namespace plumb {
namespace {

using std::chrono::milliseconds;

// Frames carry the emulator's frame id in their first 4 bytes; every other pixel is a function of
// that id and the position, so a delivered frame can be checked byte for byte.
void PaintPattern(uint64_t frame_id, int64_t, uint8_t* data, int width, int height, int stride,
                  PixelFormat) {
  for (int y = 0; y < height; ++y) {
    uint8_t* row = data + static_cast<size_t>(y) * stride;
    for (int x = 0; x < stride; ++x) row[x] = static_cast<uint8_t>(x + 3 * y + frame_id);
  }
  const uint32_t id = static_cast<uint32_t>(frame_id);
  std::memcpy(data, &id, sizeof(id));
}

// Number of pixels that differ from the pattern of the frame's embedded id.
int PatternErrors(const Frame& f) {
  uint32_t id = 0;
  std::memcpy(&id, f.image.data, sizeof(id));
  int errors = 0;
  const int row_bytes = f.image.width * BytesPerPixel(f.image.format);
  for (int y = 0; y < f.image.height; ++y) {
    const uint8_t* row = f.image.Row(y);
    for (int x = (y == 0 ? 4 : 0); x < row_bytes; ++x) {
      errors += row[x] != static_cast<uint8_t>(x + 3 * y + id) ? 1 : 0;
    }
  }
  return errors;
}

uint32_t EmbeddedId(const Frame& f) {
  uint32_t id = 0;
  std::memcpy(&id, f.image.data, sizeof(id));
  return id;
}

class AravisBackendTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { network_ = EnterPrivateLoopbackNetwork(8); }
  void SetUp() override {
    if (!network_.ok()) GTEST_SKIP() << "no private network namespace: " << network_.message();
  }

  std::unique_ptr<FakeGigeCamera> MakeCamera(int host, const std::string& serial,
                                             double loss = 0.0) {
    FakeGigeCameraOptions o;
    o.address = "127.0.0." + std::to_string(host);
    o.serial = serial;
    o.lost_packet_ratio = loss;
    auto camera = FakeGigeCamera::Create(o);
    EXPECT_TRUE(camera.ok()) << camera.status().ToString();
    if (!camera.ok()) return nullptr;
    (*camera)->SetPainter(&PaintPattern);
    return std::move(*camera);
  }

  std::unique_ptr<FrameSource> OpenCamera(const std::string& id) {
    auto source = backend_.Open(id);
    EXPECT_TRUE(source.ok()) << source.status().ToString();
    return source.ok() ? std::move(*source) : nullptr;
  }

  static StreamConfig Config(int width = 320, int height = 240, double rate = 50) {
    StreamConfig c;
    c.pixel_format = "MONO8";
    c.width = width;
    c.height = height;
    c.frame_rate_hz = rate;
    c.buffer_count = 8;
    // Aravis' emulator stamps a frame when it has "exposed" it (it fills and sends it then).
    c.options["timestamp_latch"] = "exposure_end";
    return c;
  }

  // Google style names a static data member like a field (trailing _); .clang-tidy sets no
  // ClassMember style, so the check applies the local-variable rule to it.
  // NOLINTNEXTLINE(readability-identifier-naming)
  static Status network_;
  AravisBackend backend_;
};

Status AravisBackendTest::network_ = Status::Ok();

TEST_F(AravisBackendTest, EnumeratesAndOpensByIdSerialAndAddress) {
  auto a = MakeCamera(2, "ENUM2");
  auto b = MakeCamera(3, "ENUM3");
  ASSERT_TRUE(a && b);
  auto devices = backend_.Enumerate();
  ASSERT_TRUE(devices.ok()) << devices.status().ToString();
  int found = 0;
  for (const DeviceInfo& d : *devices) {
    if (d.serial == "ENUM2") {
      EXPECT_EQ(d.address, "127.0.0.2");
      EXPECT_EQ(d.id, a->device_id());
      ++found;
    }
    if (d.serial == "ENUM3") ++found;
  }
  EXPECT_EQ(found, 2);
  for (const std::string& id : {a->device_id(), std::string("ENUM2"), std::string("127.0.0.2")}) {
    SCOPED_TRACE(id);
    auto source = OpenCamera(id);
    ASSERT_TRUE(source);
    EXPECT_EQ(source->info().serial, "ENUM2");
    EXPECT_EQ(source->info().address, "127.0.0.2");
    EXPECT_EQ(source->info().id, id);
  }
  auto missing = backend_.Open("NOSUCHCAM");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("'NOSUCHCAM'"), std::string::npos);
  EXPECT_NE(missing.status().message().find(a->device_id()), std::string::npos);
  auto unreachable = backend_.Open("127.0.0.9");
  EXPECT_EQ(unreachable.status().code(), StatusCode::kNotFound);
  EXPECT_NE(unreachable.status().message().find("127.0.0.9"), std::string::npos);

  auto registry = BackendRegistry::Global().Create("aravis");
  ASSERT_TRUE(registry.ok());
  EXPECT_EQ((*registry)->name(), "aravis");
}

TEST_F(AravisBackendTest, GrabsIntactFramesWithSequenceAndHostTimestamps) {
  auto fake = MakeCamera(2, "GRAB2");
  ASSERT_TRUE(fake);
  auto source = OpenCamera("127.0.0.2");
  ASSERT_TRUE(source);
  ASSERT_TRUE(source->Configure(Config(640, 480, 50)).ok());
  ASSERT_TRUE(source->Start().ok());
  std::vector<Frame> frames;
  uint64_t first_sequence = 0;
  uint64_t last_sequence = 0;
  int64_t last_offset = 0;
  for (int i = 0; i < 40; ++i) {
    auto f = source->NextFrame(milliseconds(2000));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    const int64_t now = RealtimeNowNs();
    EXPECT_EQ(f->image.width, 640);
    EXPECT_EQ(f->image.height, 480);
    EXPECT_EQ(f->image.stride_bytes, 640);
    EXPECT_EQ(f->image.format, PixelFormat::kMono8);
    EXPECT_EQ(f->camera_id, "127.0.0.2");
    EXPECT_EQ(PatternErrors(*f), 0);
    EXPECT_LE(f->timestamp_ns, now);
    // The emulator's clock is this host's realtime clock, so timestamp - device timestamp is the
    // mapping's offset: the lower envelope of the arrival latencies so far (never growing within
    // its 2 s window), not each frame's own arrival, which lags by the transfer and by
    // milliseconds more whenever the receiving thread runs late on a loaded machine.
    EXPECT_GT(f->device_timestamp_ns, 0);
    const int64_t offset = f->timestamp_ns - f->device_timestamp_ns;
    EXPECT_GE(offset, 0);
    if (i > 0) {
      EXPECT_LE(offset, last_offset);
    }
    last_offset = offset;
    if (i == 0) first_sequence = f->sequence;
    last_sequence = f->sequence;
    frames.push_back(std::move(*f));
    if (frames.size() > 6) frames.erase(frames.begin());  // Keep fewer than the pool.
    if (frames.size() >= 2) {
      const Frame& p = frames[frames.size() - 2];
      const Frame& c = frames.back();
      EXPECT_GT(c.sequence, p.sequence);
      EXPECT_EQ(EmbeddedId(c) - EmbeddedId(p), c.sequence - p.sequence);  // Gaps are drops.
      EXPECT_GT(c.timestamp_ns, p.timestamp_ns);
    }
  }
  frames.clear();
  EXPECT_LT(last_offset, 5'000'000);  // Some of 40 frames came without delay.
  const CaptureStats s = source->stats();
  EXPECT_EQ(s.frames_delivered, 40u);
  // Every frame between the first and the last is accounted for (on loopback none is lost
  // unless the machine is too loaded to empty the socket; the emulator's very first frame may
  // come damaged, before the first delivered one).
  const uint64_t span = last_sequence - first_sequence + 1;
  EXPECT_GE(s.frames_delivered + s.frames_dropped + s.frames_incomplete, span);
  EXPECT_LE(s.frames_delivered + s.frames_dropped + s.frames_incomplete, span + 2);
  EXPECT_TRUE(source->Stop().ok());
}

TEST_F(AravisBackendTest, RefusesWhatTheCameraDoesNotOffer) {
  auto fake = MakeCamera(2, "CONF2");
  ASSERT_TRUE(fake);
  auto source = OpenCamera("CONF2");
  ASSERT_TRUE(source);
  auto expect_error = [&](const StreamConfig& c, StatusCode code, const std::string& text) {
    Status s = source->Configure(c);
    EXPECT_EQ(s.code(), code) << s.ToString();
    EXPECT_NE(s.message().find("'CONF2'"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find(text), std::string::npos) << s.message();
  };
  StreamConfig c = Config();
  c.pixel_format = "YUYV";
  expect_error(c, StatusCode::kInvalidArgument, "does not offer pixel format YUYV");
  c = Config();
  c.pixel_format = "NV12";
  expect_error(c, StatusCode::kInvalidArgument, "unknown pixel format 'NV12'");
  c = Config(4000, 240);
  expect_error(c, StatusCode::kInvalidArgument, "outside the sensor");
  c = Config(320, 240, 1e6);
  expect_error(c, StatusCode::kInvalidArgument, "frame rate");
  c = Config();
  c.trigger = TriggerMode::kHardware;
  c.trigger_source = "Line1";
  expect_error(c, StatusCode::kInvalidArgument, "no trigger source 'Line1' (offers: Line0");
  c = Config();
  c.options["packet_sise"] = "1500";
  expect_error(c, StatusCode::kInvalidArgument,
               "unknown aravis option 'packet_sise' (did you mean 'packet_size'?)");
  c = Config();
  c.options["packet_size"] = "big";
  expect_error(c, StatusCode::kInvalidArgument,
               "packet_size must be auto or an integer >= 64, got 'big'");
  c = Config();
  c.options["probe_retries"] = "0";
  expect_error(c, StatusCode::kInvalidArgument, "probe_retries must be a positive integer, got 0");
  c = Config();
  c.options["probe_after_ms"] = "soon";
  expect_error(c, StatusCode::kInvalidArgument,
               "probe_after_ms must be an integer >= 10, got 'soon'");
  c = Config();
  c.options["ptp"] = "1";
  expect_error(c, StatusCode::kUnimplemented, "no PTP support");
  c = Config();
  c.buffer_count = 0;
  expect_error(c, StatusCode::kInvalidArgument, "buffer_count");
  // And a configuration it does offer is still accepted afterwards: an offset ROI, exposure and
  // gain (ExposureTimeAbs and GainRaw on this camera), frames of the ROI's size.
  c = Config(256, 128, 50);
  c.offset_x = 64;
  c.offset_y = 32;
  c.exposure_us = 5000;
  c.gain_db = 2;
  Status accepted = source->Configure(c);
  ASSERT_TRUE(accepted.ok()) << accepted.ToString();
  ASSERT_TRUE(source->Start().ok());
  auto f = source->NextFrame(milliseconds(2000));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->image.width, 256);
  EXPECT_EQ(f->image.height, 128);
  EXPECT_EQ(PatternErrors(*f), 0);
  EXPECT_TRUE(source->Stop().ok());
}

TEST_F(AravisBackendTest, SoftwareTriggerGivesOneFramePerTrigger) {
  auto fake = MakeCamera(2, "SOFT2");
  ASSERT_TRUE(fake);
  auto source = OpenCamera("SOFT2");
  ASSERT_TRUE(source);
  StreamConfig c = Config();
  c.trigger = TriggerMode::kSoftware;
  ASSERT_TRUE(source->SupportsSoftwareTrigger());
  EXPECT_EQ(source->SoftwareTrigger().code(), StatusCode::kFailedPrecondition);  // Not started.
  ASSERT_TRUE(source->Configure(c).ok());
  ASSERT_TRUE(source->Start().ok());
  // Without a trigger the camera is silent.
  auto none = source->NextFrame(milliseconds(300));
  EXPECT_EQ(none.status().code(), StatusCode::kDeadlineExceeded);
  uint64_t previous = 0;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(source->SoftwareTrigger().ok());
    auto f = source->NextFrame(milliseconds(2000));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(PatternErrors(*f), 0);
    if (i > 0) {
      EXPECT_EQ(f->sequence, previous + 1);
    }
    previous = f->sequence;
    // Exactly one frame per trigger.
    EXPECT_EQ(source->NextFrame(milliseconds(150)).status().code(), StatusCode::kDeadlineExceeded);
  }
  EXPECT_EQ(source->stats().frames_dropped, 0u);
}

TEST_F(AravisBackendTest, HardwareTriggerLineGivesOneFramePerPulse) {
  auto fake = MakeCamera(2, "LINE2");
  ASSERT_TRUE(fake);
  auto source = OpenCamera("LINE2");
  ASSERT_TRUE(source);
  StreamConfig c = Config();
  c.trigger = TriggerMode::kHardware;
  c.trigger_source = "Line0";
  ASSERT_TRUE(source->Configure(c).ok());
  ASSERT_TRUE(source->Start().ok());
  // No pulse, no frame.
  EXPECT_EQ(source->NextFrame(milliseconds(300)).status().code(), StatusCode::kDeadlineExceeded);
  fake->SetTriggerFrequency(40);
  int frames = 0;
  for (int i = 0; i < 20; ++i) {
    auto f = source->NextFrame(milliseconds(2000));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(PatternErrors(*f), 0);
    ++frames;
  }
  fake->SetTriggerFrequency(0);  // The line stops: the frames of the pulses sent still come.
  while (source->NextFrame(milliseconds(300)).ok()) ++frames;
  const CaptureStats s = source->stats();
  EXPECT_EQ(static_cast<uint64_t>(frames) + s.frames_dropped + s.frames_incomplete,
            fake->trigger_pulses());
}

TEST_F(AravisBackendTest, FramesWithLostPacketsAreCountedAndNeverDelivered) {
  // 0.2 % of GVSP packets lost, no resend: with ~210 packets per 640x480 frame, about a third of
  // the frames miss a packet. None of them may reach the caller, and every frame the camera sent
  // is accounted for as delivered, incomplete or dropped.
  auto fake = MakeCamera(2, "LOSS2", 0.002);
  ASSERT_TRUE(fake);
  auto source = OpenCamera("LOSS2");
  ASSERT_TRUE(source);
  StreamConfig c = Config(640, 480, 50);
  c.options["packet_resend"] = "0";
  c.options["packet_size"] = "1500";
  ASSERT_TRUE(source->Configure(c).ok());
  ASSERT_TRUE(source->Start().ok());
  uint64_t first_sequence = 0;
  uint64_t last_sequence = 0;
  int delivered = 0;
  CaptureStats at_first;
  for (int i = 0; i < 60; ++i) {
    auto f = source->NextFrame(milliseconds(2000));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(PatternErrors(*f), 0) << "a damaged frame was delivered";
    if (i == 0) {
      first_sequence = f->sequence;
      at_first = source->stats();  // Statistics change only inside NextFrame(), on this thread.
    }
    last_sequence = f->sequence;
    ++delivered;
  }
  const CaptureStats s = source->stats();
  EXPECT_GT(s.frames_incomplete + s.frames_dropped, 0u);
  EXPECT_EQ(s.frames_delivered, static_cast<uint64_t>(delivered));
  // Every frame the camera sent after the first delivered one, up to the last delivered one, is
  // accounted for exactly once: delivered, incomplete (popped and refused) or dropped (a gap in
  // the block ids; a frame emitted late, after newer ones, is not counted twice). What happened
  // before the first delivered frame (losses at stream start, a slow start under load) is left
  // out by counting from the snapshot taken then, except frames older than the first delivered
  // one that the stream emits late, after it (at most the few frames the receiver holds).
  const uint64_t sent_after_first = last_sequence - first_sequence;
  const uint64_t accounted_after_first = (s.frames_delivered - at_first.frames_delivered) +
                                         (s.frames_incomplete - at_first.frames_incomplete) +
                                         (s.frames_dropped - at_first.frames_dropped);
  EXPECT_LE(sent_after_first, accounted_after_first);
  EXPECT_LE(accounted_after_first, sent_after_first + 3);
  auto* aravis = dynamic_cast<AravisSource*>(source.get());
  ASSERT_NE(aravis, nullptr);
  EXPECT_GT(aravis->stream_statistics().missing_packets, 0u);
}

TEST_F(AravisBackendTest, CameraThatStopsAnsweringIsReportedWhileTheOtherContinues) {
  auto fake_a = MakeCamera(2, "GONE2");
  auto fake_b = MakeCamera(3, "STAY3");
  ASSERT_TRUE(fake_a && fake_b);
  auto a = OpenCamera("GONE2");
  auto b = OpenCamera("STAY3");
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->Configure(Config()).ok());
  ASSERT_TRUE(b->Configure(Config()).ok());
  ASSERT_TRUE(a->Start().ok());
  ASSERT_TRUE(b->Start().ok());
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(a->NextFrame(milliseconds(2000)).ok());
    ASSERT_TRUE(b->NextFrame(milliseconds(2000)).ok());
  }
  fake_a->Disconnect();
  Status a_status = Status::Ok();
  int b_frames = 0;
  std::thread grab_b([&] {
    for (int i = 0; i < 150; ++i) {
      if (b->NextFrame(milliseconds(1000)).ok()) ++b_frames;
    }
  });
  const int64_t start = MonotonicNowNs();
  while (MonotonicNowNs() - start < 15'000'000'000) {
    auto f = a->NextFrame(milliseconds(200));
    if (f.ok()) continue;
    if (f.status().code() == StatusCode::kDeadlineExceeded) continue;
    a_status = f.status();
    break;
  }
  const double detect_s = (MonotonicNowNs() - start) * 1e-9;
  RecordProperty("seconds_to_report_lost_camera", std::to_string(detect_s));
  std::printf("lost camera reported after %.2f s\n", detect_s);
  grab_b.join();
  EXPECT_EQ(a_status.code(), StatusCode::kUnavailable) << a_status.ToString();
  EXPECT_NE(a_status.message().find("'GONE2'"), std::string::npos) << a_status.message();
  EXPECT_NE(a_status.message().find("stopped answering"), std::string::npos);
  // b kept delivering at 50 Hz while a was failing (a loaded machine may lose a few).
  EXPECT_GE(b_frames, 140);
  EXPECT_TRUE(a->Stop().ok());
  EXPECT_TRUE(b->Stop().ok());
}

// The fake camera process goes away (Disconnect) and a new one comes up at the same address with
// the same serial: a CaptureGroup with `reopen` reports the camera lost, with since when, keeps the
// other camera running, and reopens the camera once it answers again, whose frames then flow.
TEST_F(AravisBackendTest, LostCameraIsReopenedWhenItComesBack) {
  auto fake_a = MakeCamera(4, "BACK4");
  auto fake_b = MakeCamera(5, "STAY5");
  ASSERT_TRUE(fake_a && fake_b);
  std::atomic<int> frames_a{0}, frames_b{0};
  CaptureGroupOptions options;
  options.synchronize = false;
  options.on_frame = [&](const Frame& f) { ++(f.camera_id == "BACK4" ? frames_a : frames_b); };
  options.reopen = [&](const std::string&) { return backend_.Open("BACK4"); };
  options.reopen_backoff = milliseconds(200);
  options.reopen_max_backoff = milliseconds(800);
  CaptureGroup group(options);
  for (const char* id : {"BACK4", "STAY5"}) {
    auto source = OpenCamera(id);
    ASSERT_TRUE(source);
    ASSERT_TRUE(group.AddCamera(std::move(source), Config()).ok());
  }
  ASSERT_TRUE(group.Start().ok());
  auto wait_for = [](double seconds, const std::function<bool()>& done) {
    const int64_t until = MonotonicNowNs() + static_cast<int64_t>(seconds * 1e9);
    while (MonotonicNowNs() < until && !done()) std::this_thread::sleep_for(milliseconds(20));
    return done();
  };
  auto status_a = [&] { return group.CameraStatuses()[0]; };
  ASSERT_TRUE(wait_for(10, [&] { return frames_a > 10 && frames_b > 10; }));

  fake_a->Disconnect();
  ASSERT_TRUE(wait_for(20, [&] { return status_a().state == CameraStatus::State::kFailed; }));
  EXPECT_GT(status_a().lost_since_unix_ns, 0);
  const int b_before = frames_b;
  ASSERT_TRUE(wait_for(10, [&] { return frames_b > b_before + 25; }));  // b goes on.

  fake_a.reset();
  fake_a = MakeCamera(4, "BACK4");  // The camera is back.
  ASSERT_TRUE(fake_a);
  const int a_before = frames_a;
  ASSERT_TRUE(wait_for(20, [&] { return status_a().state == CameraStatus::State::kRunning; }))
      << status_a().last_error;
  EXPECT_EQ(status_a().reopens, 1u);
  EXPECT_EQ(status_a().lost_since_unix_ns, 0);
  EXPECT_TRUE(wait_for(10, [&] { return frames_a > a_before + 10; }));
  EXPECT_TRUE(group.Stop().ok());
}

TEST_F(AravisBackendTest, HeldFramesKeepTheirBuffersAndStarveThePool) {
  auto fake = MakeCamera(2, "POOL2");
  ASSERT_TRUE(fake);
  auto source = OpenCamera("POOL2");
  ASSERT_TRUE(source);
  StreamConfig c = Config(320, 240, 50);
  c.buffer_count = 3;
  ASSERT_TRUE(source->Configure(c).ok());
  ASSERT_TRUE(source->Start().ok());
  std::vector<Frame> held;
  for (int i = 0; i < 3; ++i) {
    auto f = source->NextFrame(milliseconds(2000));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    held.push_back(std::move(*f));
  }
  // Every buffer is held: the camera's frames find none and are lost.
  EXPECT_EQ(source->NextFrame(milliseconds(300)).status().code(), StatusCode::kDeadlineExceeded);
  for (const Frame& f : held) EXPECT_EQ(PatternErrors(f), 0);  // Still intact while held.
  held.clear();                                                // Buffers go back to the stream.
  auto f = source->NextFrame(milliseconds(2000));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_GE(source->stats().frames_dropped, 5u);  // ~15 frames at 50 Hz in 300 ms.
  auto* aravis = dynamic_cast<AravisSource*>(source.get());
  EXPECT_GT(aravis->stream_statistics().underruns, 0u);
}

TEST_F(AravisBackendTest, CopyModeHoldsAnyNumberOfFramesAndRestarts) {
  auto fake = MakeCamera(2, "COPY2");
  ASSERT_TRUE(fake);
  auto source = OpenCamera("COPY2");
  ASSERT_TRUE(source);
  StreamConfig c = Config(320, 240, 50);
  c.buffer_count = 2;
  c.options["copy"] = "1";
  ASSERT_TRUE(source->Configure(c).ok());
  for (int round = 0; round < 2; ++round) {
    ASSERT_TRUE(source->Start().ok());
    EXPECT_EQ(source->Configure(c).code(), StatusCode::kFailedPrecondition);
    std::vector<Frame> held;
    for (int i = 0; i < 10; ++i) {
      auto f = source->NextFrame(milliseconds(2000));
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      held.push_back(std::move(*f));
    }
    for (size_t i = 0; i < held.size(); ++i) {
      EXPECT_EQ(PatternErrors(held[i]), 0);
      // Held copies do not starve the two driver buffers: consecutive frames, no gap (but what a
      // loaded machine cannot take off the socket in time).
      if (i > 0) {
        EXPECT_LE(held[i].sequence - held[i - 1].sequence, 2u);
      }
    }
    ASSERT_TRUE(source->Stop().ok());
  }
}

// The time of a frame is its mid-exposure: the emulator's own stamp of each frame id (what its
// painter receives) moved by half the 4 ms exposure, earlier for a camera that stamps the end of
// the exposure, later for one that stamps its start. The emulator has no SensorShutterMode.
TEST_F(AravisBackendTest, TimestampsAreMidExposureOfTheLatchedStamp) {
  auto fake = MakeCamera(2, "MID2");
  ASSERT_TRUE(fake);
  struct Stamps {
    std::mutex mutex;
    std::map<uint64_t, int64_t> by_id;  // The emulator's stamp of each frame id.
  };
  auto stamps = std::make_shared<Stamps>();  // Shared with the emulator's thread.
  fake->SetPainter([stamps](uint64_t frame_id, int64_t timestamp_ns, uint8_t* data, int width,
                            int height, int stride, PixelFormat format) {
    PaintPattern(frame_id, timestamp_ns, data, width, height, stride, format);
    std::lock_guard<std::mutex> lock(stamps->mutex);
    stamps->by_id[frame_id] = timestamp_ns;
  });
  for (const char* latch : {"exposure_end", "exposure_start", "as_is"}) {
    SCOPED_TRACE(latch);
    auto source = OpenCamera("127.0.0.2");
    ASSERT_TRUE(source);
    StreamConfig c = Config();
    c.exposure_us = 4000;
    c.options["timestamp_latch"] = latch;
    ASSERT_TRUE(source->Configure(c).ok());
    EXPECT_EQ(source->info().shutter, ShutterKind::kUnknown);
    ASSERT_TRUE(source->Start().ok());
    const int64_t shift = std::string(latch) == "exposure_end"     ? -2'000'000
                          : std::string(latch) == "exposure_start" ? 2'000'000
                                                                   : 0;
    int checked = 0;
    for (int i = 0; i < 10; ++i) {
      auto f = source->NextFrame(milliseconds(2000));
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      uint32_t id = 0;
      std::memcpy(&id, f->image.data, sizeof(id));
      std::lock_guard<std::mutex> lock(stamps->mutex);
      const auto it = stamps->by_id.find(id);
      if (it == stamps->by_id.end()) continue;
      EXPECT_NEAR(static_cast<double>(f->device_timestamp_ns - (it->second + shift)), 0.0, 1000.0)
          << "frame " << id;  // Aravis carries the stamp in microseconds.
      ++checked;
    }
    EXPECT_GE(checked, 8);
    ASSERT_TRUE(source->Stop().ok());
  }
}

}  // namespace
}  // namespace plumb
