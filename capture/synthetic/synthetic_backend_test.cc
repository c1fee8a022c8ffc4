// SPDX-License-Identifier: Apache-2.0
// Tests of the synthetic backend through the registry: enumerate, open, configure, start,
// NextFrame, stop; synchronized instants across cameras, drops as sequence gaps, software
// trigger, timeouts, the recording length, the prerendered image loop, bad options, a camera
// unplugged through the fault file that a CaptureGroup reopens when it comes back, and a camera
// turned by the fault file's bump line.
#include "capture/synthetic/synthetic_backend.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <thread>

#include "capture/capture_group.h"
#include "capture/frame_source.h"
#include "solver/math/constants.h"

namespace plumb::synthetic {
namespace {

using std::chrono::milliseconds;

std::unique_ptr<Backend> MakeBackend(const std::map<std::string, std::string>& options) {
  StatusOr<std::unique_ptr<Backend>> backend = BackendRegistry::Global().Create("synthetic");
  EXPECT_TRUE(backend.ok()) << backend.status().ToString();
  Status status = (*backend)->Initialize(options);
  EXPECT_TRUE(status.ok()) << status.ToString();
  return std::move(backend).value();
}

std::string WriteRoom(const std::string& name, const std::string& text) {
  // The process id keeps parallel ctest processes, which share TempDir, off each other's files.
  std::string path = ::testing::TempDir() + "/" + std::to_string(::getpid()) + "_" + name;
  std::ofstream(path) << text;
  return path;
}

constexpr const char* kSmallRoom = R"(
seed: 4
cameras:
  count: 3
  image_size: [320, 240]
  focal_length_px: 330
  frame_rate_hz: 50
  exposure_us: 2000
  timing: {offset_spread_ms: 3, drop_probability: DROP}
string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}
render: {distractors: {count: 0}}
)";

std::string SmallRoom(double drop) {
  std::string text = kSmallRoom;
  text.replace(text.find("DROP"), 4, std::to_string(drop));
  return WriteRoom("small_" + std::to_string(drop) + ".yaml", text);
}

TEST(SyntheticBackendTest, RegisteredAndEnumeratesTheDefaultRoom) {
  const std::vector<std::string> names = BackendRegistry::Global().Names();
  EXPECT_NE(std::find(names.begin(), names.end(), "synthetic"), names.end());
  StatusOr<std::unique_ptr<Backend>> backend = BackendRegistry::Global().Create("synthetic");
  ASSERT_TRUE(backend.ok());
  EXPECT_EQ((*backend)->name(), "synthetic");
  // Enumerate() without Initialize() uses the default room.
  StatusOr<std::vector<DeviceInfo>> devices = (*backend)->Enumerate();
  ASSERT_TRUE(devices.ok()) << devices.status().ToString();
  ASSERT_EQ(devices->size(), 8u);
  EXPECT_EQ((*devices)[0].id, "cam0");
  EXPECT_EQ((*devices)[7].id, "cam7");
  EXPECT_EQ((*devices)[3].backend, "synthetic");
  EXPECT_NE((*devices)[3].model.find("1280x1024"), std::string::npos);
}

// Free-running clocks: each camera counts from its own start, exposes at its own phase and
// stamps the exposure centre late by its own latency (the room's draw, in the world's clocks).
TEST(SyntheticBackendTest, FreeRunningCamerasCountFromTheirOwnStartAndStampLate) {
  std::string text = kSmallRoom;
  text.replace(text.find("timing: {offset_spread_ms: 3, drop_probability: DROP}"), 53,
               "timing: {phase: random, latency_spread_ms: 8, own_counters: true}");
  auto backend = MakeBackend({{"room", WriteRoom("free_running.yaml", text)}});
  auto* synthetic = dynamic_cast<SyntheticBackend*>(backend.get());
  ASSERT_NE(synthetic, nullptr);
  const std::vector<CameraClock>& clocks = synthetic->world()->clocks();
  ASSERT_EQ(clocks.size(), 3u);
  EXPECT_NE(clocks[0].counter_start, clocks[1].counter_start);
  const int64_t epoch = synthetic->world()->epoch_ns();
  for (int c = 0; c < 3; ++c) {
    StatusOr<std::unique_ptr<FrameSource>> s = backend->Open("cam" + std::to_string(c));
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    ASSERT_TRUE((*s)->Start().ok());
    const auto* src = static_cast<SyntheticFrameSource*>(s->get());
    EXPECT_LE(std::abs(clocks[c].latency_ns), 8'000'000);
    EXPECT_EQ(src->camera().timestamp_bias_ns, clocks[c].latency_ns);
    for (uint64_t k = 0; k < 3; ++k) {
      StatusOr<Frame> f = (*s)->NextFrame(milliseconds(1000));
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      EXPECT_EQ(f->sequence, clocks[c].counter_start + k);
      EXPECT_EQ(src->last_truth().sequence, f->sequence);
      // The stamp: the exposure centre (the device clock) plus the latency.
      EXPECT_EQ(f->device_timestamp_ns,
                static_cast<int64_t>(k) * 20'000'000 + src->camera().time_offset_ns);
      EXPECT_EQ(f->timestamp_ns - epoch - f->device_timestamp_ns, clocks[c].latency_ns);
    }
  }
}

TEST(SyntheticBackendTest, FramesOfOneInstantShareItAcrossCameras) {
  auto backend = MakeBackend({{"room", SmallRoom(0.0)}});
  auto* synthetic = dynamic_cast<SyntheticBackend*>(backend.get());
  ASSERT_NE(synthetic, nullptr);
  std::vector<std::unique_ptr<FrameSource>> sources;
  for (const char* id : {"cam0", "cam1", "cam2"}) {
    StatusOr<std::unique_ptr<FrameSource>> s = backend->Open(id);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    ASSERT_TRUE((*s)->Start().ok());
    sources.push_back(std::move(s).value());
  }
  const int64_t epoch = synthetic->world()->epoch_ns();
  for (uint64_t k = 0; k < 10; ++k) {
    std::vector<Frame> frames;
    for (auto& s : sources) {
      StatusOr<Frame> f = s->NextFrame(milliseconds(1000));
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      frames.push_back(std::move(f).value());
    }
    for (size_t c = 0; c < frames.size(); ++c) {
      const Frame& f = frames[c];
      EXPECT_EQ(f.sequence, k);
      EXPECT_EQ(f.camera_id, "cam" + std::to_string(c));
      EXPECT_EQ(f.image.width, 320);
      EXPECT_EQ(f.image.format, PixelFormat::kMono8);
      // Frame k of every camera is exposed at k / 50 Hz plus that camera's offset.
      const auto* src = static_cast<SyntheticFrameSource*>(sources[c].get());
      const int64_t expected =
          epoch + static_cast<int64_t>(k) * 20'000'000 + src->camera().time_offset_ns;
      EXPECT_EQ(f.timestamp_ns, expected);
      EXPECT_LE(std::abs(src->camera().time_offset_ns), 3'000'000);
      // The pose behind it is the shared string's at that time.
      EXPECT_NEAR(src->last_truth().capture_time_s, (expected - epoch) * 1e-9, 1e-12);
    }
    // One string for all: every camera's truth comes from the same hanging.
    EXPECT_EQ(
        static_cast<SyntheticFrameSource*>(sources[0].get())->last_truth().pose.fixed_point_world,
        static_cast<SyntheticFrameSource*>(sources[2].get())->last_truth().pose.fixed_point_world);
  }
  for (auto& s : sources) {
    EXPECT_EQ(s->stats().frames_delivered, 10u);
    EXPECT_EQ(s->stats().frames_dropped, 0u);
    EXPECT_TRUE(s->Stop().ok());
    EXPECT_EQ(s->NextFrame(milliseconds(10)).status().code(), StatusCode::kFailedPrecondition);
  }
}

TEST(SyntheticBackendTest, DropsShowAsSequenceGaps) {
  auto backend = MakeBackend({{"room", SmallRoom(0.2)}, {"seed", "9"}});
  StatusOr<std::unique_ptr<FrameSource>> s = backend->Open("cam1");
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE((*s)->Start().ok());
  uint64_t previous = 0, gaps = 0;
  bool first = true;
  for (int i = 0; i < 200; ++i) {
    StatusOr<Frame> f = (*s)->NextFrame(milliseconds(1000));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    if (!first) {
      ASSERT_GT(f->sequence, previous);
      gaps += f->sequence - previous - 1;
    } else {
      gaps += f->sequence;
    }
    previous = f->sequence;
    first = false;
  }
  const CaptureStats stats = (*s)->stats();
  EXPECT_EQ(stats.frames_delivered, 200u);
  EXPECT_EQ(stats.frames_dropped, gaps);
  EXPECT_EQ(stats.last_sequence, previous);
  // Binomial: 200 delivered of ~250 produced at p = 0.2, within 4 sigma.
  const double produced = 200.0 + gaps;
  EXPECT_NEAR(gaps, 0.2 * produced, 4.0 * std::sqrt(produced * 0.2 * 0.8));
  // The same seed loses the same frames.
  auto again = MakeBackend({{"room", SmallRoom(0.2)}, {"seed", "9"}});
  StatusOr<std::unique_ptr<FrameSource>> s2 = again->Open("cam1");
  ASSERT_TRUE(s2.ok() && (*s2)->Start().ok());
  uint64_t last = 0;
  for (int i = 0; i < 200; ++i) last = (*s2)->NextFrame(milliseconds(1000))->sequence;
  EXPECT_EQ(last, previous);
}

TEST(SyntheticBackendTest, SoftwareTriggerAndTimeout) {
  auto backend = MakeBackend({{"room", SmallRoom(0.0)}});
  std::vector<std::unique_ptr<FrameSource>> sources;
  for (const char* id : {"cam0", "cam2"}) {
    StatusOr<std::unique_ptr<FrameSource>> s = backend->Open(id);
    ASSERT_TRUE(s.ok());
    ASSERT_TRUE((*s)->SupportsSoftwareTrigger());
    StreamConfig config;
    config.trigger = TriggerMode::kSoftware;
    ASSERT_TRUE((*s)->Configure(config).ok());
    EXPECT_EQ((*s)->SoftwareTrigger().code(), StatusCode::kFailedPrecondition);  // Not started.
    ASSERT_TRUE((*s)->Start().ok());
    sources.push_back(std::move(s).value());
  }
  // No trigger: no frame, a timeout.
  StatusOr<Frame> none = sources[0]->NextFrame(milliseconds(20));
  EXPECT_EQ(none.status().code(), StatusCode::kDeadlineExceeded);
  EXPECT_EQ(sources[0]->stats().timeouts, 1u);
  for (int n = 0; n < 3; ++n) {
    for (auto& s : sources) ASSERT_TRUE(s->SoftwareTrigger().ok());
    std::vector<int64_t> stamps;
    for (auto& s : sources) {
      StatusOr<Frame> f = s->NextFrame(milliseconds(1000));
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      EXPECT_EQ(f->sequence, static_cast<uint64_t>(n));
      const auto* src = static_cast<SyntheticFrameSource*>(s.get());
      stamps.push_back(f->timestamp_ns - src->camera().time_offset_ns);
    }
    EXPECT_EQ(stamps[0], stamps[1]);  // One trigger instant for both (offsets aside).
  }
  // A free-running camera refuses triggers.
  StatusOr<std::unique_ptr<FrameSource>> free_run = backend->Open("cam1");
  ASSERT_TRUE(free_run.ok() && (*free_run)->Start().ok());
  EXPECT_EQ((*free_run)->SoftwareTrigger().code(), StatusCode::kFailedPrecondition);
}

TEST(SyntheticBackendTest, ConfigureFormatsAndRefusals) {
  auto backend = MakeBackend({{"room", SmallRoom(0.0)}, {"pixel_format", "RGB8"}});
  StatusOr<std::unique_ptr<FrameSource>> s = backend->Open("cam0");
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE((*s)->Start().ok());
  StatusOr<Frame> rgb = (*s)->NextFrame(milliseconds(100));
  ASSERT_TRUE(rgb.ok());
  EXPECT_EQ(rgb->image.format, PixelFormat::kRgb8);
  StreamConfig config;
  config.pixel_format = "YUYV";
  EXPECT_EQ((*s)->Configure(config).code(), StatusCode::kFailedPrecondition);  // Started.
  ASSERT_TRUE((*s)->Stop().ok());
  ASSERT_TRUE((*s)->Configure(config).ok());
  ASSERT_TRUE((*s)->Start().ok());
  StatusOr<Frame> yuyv = (*s)->NextFrame(milliseconds(100));
  ASSERT_TRUE(yuyv.ok());
  EXPECT_EQ(yuyv->image.format, PixelFormat::kYuyv);
  EXPECT_EQ(yuyv->image.stride_bytes, 640);
  ASSERT_TRUE((*s)->Stop().ok());

  auto refused = [&](const StreamConfig& c, StatusCode code, const std::string& text) {
    const Status status = (*s)->Configure(c);
    EXPECT_EQ(status.code(), code) << status.ToString();
    EXPECT_NE(status.message().find("cam0"), std::string::npos) << status.ToString();
    EXPECT_NE(status.message().find(text), std::string::npos) << status.ToString();
  };
  StreamConfig c;
  c.width = 100;
  refused(c, StatusCode::kInvalidArgument, "320x240");
  c = StreamConfig();
  c.pixel_format = "H264";
  refused(c, StatusCode::kInvalidArgument, "H264");
  c = StreamConfig();
  c.exposure_us = 30000;  // Longer than 1/50 s.
  refused(c, StatusCode::kInvalidArgument, "frame period");
  c = StreamConfig();
  c.trigger = TriggerMode::kHardware;
  refused(c, StatusCode::kUnimplemented, "trigger");
  c = StreamConfig();
  c.options["wobble"] = "1";
  refused(c, StatusCode::kInvalidArgument, "wobble");
  // A new frame rate changes the timestamps' spacing.
  c = StreamConfig();
  c.frame_rate_hz = 25;
  ASSERT_TRUE((*s)->Configure(c).ok());
}

TEST(SyntheticBackendTest, RecordingLengthAndOpenErrors) {
  auto backend = MakeBackend({{"room", SmallRoom(0.0)}, {"frames", "3"}});
  StatusOr<std::unique_ptr<FrameSource>> s = backend->Open("cam2");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(backend->Open("cam2").status().code(), StatusCode::kFailedPrecondition);  // Busy.
  EXPECT_EQ(backend->Open("cam9").status().code(), StatusCode::kNotFound);
  EXPECT_NE(backend->Open("cam9").status().message().find("cam0, cam1, cam2"), std::string::npos);
  ASSERT_TRUE((*s)->Start().ok());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE((*s)->NextFrame(milliseconds(100)).ok());
  EXPECT_EQ((*s)->NextFrame(milliseconds(100)).status().code(), StatusCode::kOutOfRange);
  s->reset();  // Closing frees the camera.
  EXPECT_TRUE(backend->Open("cam2").ok());
}

TEST(SyntheticBackendTest, RealtimeFramesCarryTheWallClock) {
  auto backend = MakeBackend({{"room", SmallRoom(0.0)}, {"realtime", "true"}});
  StatusOr<std::unique_ptr<FrameSource>> s = backend->Open("cam0");
  ASSERT_TRUE(s.ok() && (*s)->Start().ok());
  const int64_t before = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  StatusOr<Frame> a = (*s)->NextFrame(milliseconds(2000));
  StatusOr<Frame> b = (*s)->NextFrame(milliseconds(2000));
  ASSERT_TRUE(a.ok() && b.ok()) << a.status().ToString() << b.status().ToString();
  // CLOCK_REALTIME semantics: near now (within the 3 ms offset spread and one frame).
  EXPECT_GT(a->timestamp_ns, before - 30'000'000);
  EXPECT_LT(a->timestamp_ns, before + 10'000'000'000);
  EXPECT_GE(b->sequence, a->sequence + 1);
  EXPECT_EQ(b->timestamp_ns - a->timestamp_ns,
            static_cast<int64_t>(b->sequence - a->sequence) * 20'000'000);
}

bool SameImage(const Frame& a, const Frame& b) {
  if (a.image.width != b.image.width || a.image.height != b.image.height ||
      a.image.format != b.image.format) {
    return false;
  }
  const size_t row = static_cast<size_t>(a.image.width) * BytesPerPixel(a.image.format);
  for (int r = 0; r < a.image.height; ++r) {
    if (std::memcmp(a.image.Row(r), b.image.Row(r), row) != 0) return false;
  }
  return true;
}

TEST(SyntheticBackendTest, PrerenderedFramesLoopWithContinuingStamps) {
  constexpr uint64_t kLoop = 5;
  auto looped = MakeBackend({{"room", SmallRoom(0.0)}, {"prerender_frames", "5"}});
  auto plain = MakeBackend({{"room", SmallRoom(0.0)}});
  StatusOr<std::unique_ptr<FrameSource>> s = looped->Open("cam1");
  StatusOr<std::unique_ptr<FrameSource>> p = plain->Open("cam1");
  ASSERT_TRUE(s.ok() && p.ok());
  ASSERT_TRUE((*s)->Start().ok() && (*p)->Start().ok());
  const auto* src = static_cast<SyntheticFrameSource*>(s->get());
  std::vector<Frame> frames, reference;
  std::vector<double> truth_times;
  for (uint64_t k = 0; k < 3 * kLoop; ++k) {
    StatusOr<Frame> f = (*s)->NextFrame(milliseconds(1000));
    StatusOr<Frame> g = (*p)->NextFrame(milliseconds(1000));
    ASSERT_TRUE(f.ok() && g.ok()) << f.status().ToString() << g.status().ToString();
    // Sequence numbers and stamps continue as without the loop.
    EXPECT_EQ(f->sequence, k);
    EXPECT_EQ(f->sequence, g->sequence);
    EXPECT_EQ(f->timestamp_ns, g->timestamp_ns);
    EXPECT_EQ(f->device_timestamp_ns, g->device_timestamp_ns);
    if (!frames.empty()) {
      EXPECT_GT(f->timestamp_ns, frames.back().timestamp_ns);
    }
    EXPECT_EQ(src->last_truth().sequence, k);
    truth_times.push_back(src->last_truth().capture_time_s);
    frames.push_back(std::move(f).value());
    reference.push_back(std::move(g).value());
  }
  for (uint64_t k = 0; k < kLoop; ++k) {
    // The first loop is what the camera renders anyway; later frames repeat it.
    EXPECT_TRUE(SameImage(frames[k], reference[k])) << "frame " << k;
    EXPECT_TRUE(SameImage(frames[k + kLoop], frames[k])) << "frame " << k + kLoop;
    EXPECT_TRUE(SameImage(frames[k + 2 * kLoop], frames[k])) << "frame " << k + 2 * kLoop;
    EXPECT_FALSE(SameImage(frames[k + kLoop], reference[k + kLoop])) << "frame " << k + kLoop;
    // The truth follows the image shown.
    EXPECT_EQ(truth_times[k + kLoop], truth_times[k]);
  }
  EXPECT_FALSE(SameImage(frames[1], frames[0]));  // Noise and motion differ frame to frame.
  EXPECT_EQ((*s)->stats().frames_delivered, 3 * kLoop);
}

TEST(SyntheticBackendTest, PrerenderBoundAndBadValues) {
  StatusOr<std::unique_ptr<Backend>> backend = BackendRegistry::Global().Create("synthetic");
  ASSERT_TRUE(backend.ok());
  for (const char* bad : {"-1", "ten", "", "3x"}) {
    const Status s = (*backend)->Initialize({{"prerender_frames", bad}});
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(s.message().find("prerender_frames"), std::string::npos) << s.ToString();
  }
  // The default room: 8 cameras x 1280x1024 MONO8 = 10 MiB a frame, 204 frames fit in 2 GiB.
  EXPECT_TRUE((*backend)->Initialize({{"prerender_frames", "204"}}).ok());
  Status s = (*backend)->Initialize({{"prerender_frames", "205"}});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("prerender_frames"), std::string::npos) << s.ToString();
  EXPECT_NE(s.message().find("2048 MiB"), std::string::npos) << s.ToString();
  s = (*backend)->Initialize({{"prerender_frames", "204"}, {"pixel_format", "RGB8"}});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  s = (*backend)->Initialize({{"prerender_frames", "99999999999999999"}});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  // A camera switched to a wider format must fit too: 3 cameras x 320x240 x 9000 frames fit in
  // MONO8, not in RGB8.
  auto small = MakeBackend({{"room", SmallRoom(0.0)}, {"prerender_frames", "9000"}});
  StatusOr<std::unique_ptr<FrameSource>> source = small->Open("cam0");
  ASSERT_TRUE(source.ok());
  StreamConfig config;
  config.pixel_format = "RGB8";
  s = (*source)->Configure(config);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("prerender_frames"), std::string::npos) << s.ToString();
  EXPECT_NE(s.message().find("cam0"), std::string::npos) << s.ToString();
  config.pixel_format = "MONO8";
  EXPECT_TRUE((*source)->Configure(config).ok());
}

TEST(SyntheticBackendTest, BadBackendOptions) {
  StatusOr<std::unique_ptr<Backend>> backend = BackendRegistry::Global().Create("synthetic");
  ASSERT_TRUE(backend.ok());
  Status s = (*backend)->Initialize({{"colour", "yes"}});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("colour"), std::string::npos);
  s = (*backend)->Initialize({{"seed", "-3"}});
  EXPECT_NE(s.message().find("seed"), std::string::npos);
  s = (*backend)->Initialize({{"realtime", "perhaps"}});
  EXPECT_NE(s.message().find("realtime"), std::string::npos);
  s = (*backend)->Initialize({{"room", "/nonexistent.yaml"}});
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  const std::string bad = WriteRoom("bad.yaml", "cameras: {count: 1}\nstring: {}\n");
  s = (*backend)->Initialize({{"room", bad}});
  EXPECT_NE(s.message().find("bad.yaml"), std::string::npos) << s.ToString();
  EXPECT_NE(s.message().find("cameras.image_size"), std::string::npos) << s.ToString();
}

// Waits up to `seconds` for `done`.
template <typename F>
bool WaitFor(double seconds, F done) {
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
  while (std::chrono::steady_clock::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(milliseconds(20));
  }
  return done();
}

// A camera pulled out mid-stream (listed in the fault file): its grab thread reports it lost,
// with since when, the other cameras keep delivering, reopening is retried with backoff while it
// is away, and once it is back (removed from the file) it delivers frames again.
// `bump cam1 yaw_deg 2` in the fault file turns cam1 about its centre from its next frame on: its
// beads move right by about f tan(2 deg) (yaw is about the camera's y axis; off the axis a
// little more, up to f (tan(28) - tan(26)) at the edge of this 330 px lens), barely vertically;
// the other cameras are unchanged, a malformed bump line is ignored (and unplugs nobody), and
// without the line the camera is back where it was.
TEST(SyntheticBackendTest, BumpLineTurnsTheCameraFromItsNextFrame) {
  const std::string faults =
      ::testing::TempDir() + "/synthetic_bump_" + std::to_string(::getpid()) + ".txt";
  std::ofstream(faults) << "bump cam1 yaw_deg 2\nbump cam2 sideways 3\n";
  auto plain = MakeBackend({{"room", SmallRoom(0.0)}});
  auto bumped = MakeBackend({{"room", SmallRoom(0.0)}, {"fault_file", faults}});
  std::vector<std::unique_ptr<FrameSource>> a, b;
  for (const char* id : {"cam0", "cam1", "cam2"}) {
    for (auto* pair : {&a, &b}) {
      auto source = (pair == &a ? plain : bumped)->Open(id);
      ASSERT_TRUE(source.ok()) << id << ": " << source.status().ToString();
      ASSERT_TRUE((*source)->Start().ok());
      pair->push_back(std::move(source).value());
    }
  }
  const double shift = 330.0 * std::tan(2.0 * kDegToRad);  // 11.5 px.
  // Frame by frame, each camera of both worlds; the beads' truth of the frame delivered.
  auto compare = [&](bool expect_turned) {
    int compared = 0;
    for (size_t c = 0; c < 3; ++c) {
      ASSERT_TRUE(a[c]->NextFrame(milliseconds(1000)).ok());
      StatusOr<Frame> f = b[c]->NextFrame(milliseconds(1000));
      ASSERT_TRUE(f.ok()) << c << ": " << f.status().ToString();  // Not unplugged.
      const auto& ta = static_cast<SyntheticFrameSource*>(a[c].get())->last_truth().beads;
      const auto& tb = static_cast<SyntheticFrameSource*>(b[c].get())->last_truth().beads;
      ASSERT_EQ(ta.size(), tb.size());
      for (size_t i = 0; i < ta.size(); ++i) {
        if (!ta[i].projectable || !tb[i].projectable) continue;
        const Eigen::Vector2d d = tb[i].uv - ta[i].uv;
        if (c == 1 && expect_turned) {
          EXPECT_GT(d.x(), 0.95 * shift) << "bead " << i;
          EXPECT_LT(d.x(), 1.35 * shift) << "bead " << i;
          EXPECT_LT(std::abs(d.y()), 3.0) << "bead " << i;
          ++compared;
        } else {
          EXPECT_LT(d.norm(), 1e-9) << "camera " << c << ", bead " << i;
        }
      }
    }
    if (expect_turned) {
      EXPECT_GT(compared, 0);
    }
  };
  for (int k = 0; k < 3; ++k) compare(true);
  std::ofstream(faults) << "\n";  // Back: read again after 100 ms.
  std::this_thread::sleep_for(milliseconds(150));
  compare(false);
}

TEST(SyntheticBackendTest, UnpluggedCameraIsReopenedWhenItComesBack) {
  const std::string faults =
      ::testing::TempDir() + "/synthetic_faults_" + std::to_string(::getpid()) + ".txt";
  std::remove(faults.c_str());
  auto backend =
      MakeBackend({{"room", SmallRoom(0.0)}, {"realtime", "true"}, {"fault_file", faults}});
  std::atomic<int> frames[3] = {0, 0, 0};
  CaptureGroupOptions options;
  options.synchronize = false;
  options.on_frame = [&](const Frame& f) { ++frames[f.camera_id.back() - '0']; };
  options.reopen = [&](const std::string& id) { return backend->Open(id); };
  options.reopen_backoff = milliseconds(100);
  options.reopen_max_backoff = milliseconds(400);
  CaptureGroup group(options);
  for (const char* id : {"cam0", "cam1", "cam2"}) {
    auto source = backend->Open(id);
    ASSERT_TRUE(source.ok()) << source.status().ToString();
    ASSERT_TRUE(group.AddCamera(std::move(*source), StreamConfig{}).ok());
  }
  ASSERT_TRUE(group.Start().ok());
  auto status_of = [&](int c) { return group.CameraStatuses()[static_cast<size_t>(c)]; };
  ASSERT_TRUE(WaitFor(5, [&] { return frames[1] > 5; }));

  const int64_t pulled = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  std::ofstream(faults) << "cam1\n";
  ASSERT_TRUE(WaitFor(5, [&] { return status_of(1).state == CameraStatus::State::kFailed; }));
  CameraStatus lost = status_of(1);
  EXPECT_GE(lost.lost_since_unix_ns, pulled);
  EXPECT_LT(lost.lost_since_unix_ns, pulled + 5'000'000'000);
  EXPECT_NE(lost.last_error.find("unplugged"), std::string::npos) << lost.last_error;
  // Away: retried (100, 200, 400, 400 ms...) and refused; the others go on.
  ASSERT_TRUE(WaitFor(5, [&] { return status_of(1).reopen_attempts >= 2; }));
  const int others = frames[0] + frames[2];
  const int lost_frames = frames[1];
  ASSERT_TRUE(WaitFor(5, [&] { return frames[0] + frames[2] > others + 10; }));
  EXPECT_EQ(frames[1], lost_frames);
  EXPECT_EQ(status_of(0).state, CameraStatus::State::kRunning);
  EXPECT_NE(status_of(1).last_error.find("reopening failed"), std::string::npos);

  std::ofstream(faults, std::ios::trunc).flush();  // Plugged in again.
  ASSERT_TRUE(WaitFor(5, [&] { return status_of(1).state == CameraStatus::State::kRunning; }));
  EXPECT_EQ(status_of(1).reopens, 1u);
  EXPECT_EQ(status_of(1).lost_since_unix_ns, 0);
  EXPECT_TRUE(WaitFor(5, [&] { return frames[1] > lost_frames + 5; }));
  // The counters of the replaced source are kept.
  EXPECT_GE(status_of(1).source.frames_delivered, static_cast<uint64_t>(lost_frames));
  ASSERT_TRUE(group.Stop().ok());
  std::remove(faults.c_str());
}

}  // namespace
}  // namespace plumb::synthetic
