// SPDX-License-Identifier: Apache-2.0
// Tests of synchronized grabbing with scripted frame sources: grouping, failing and ending
// cameras, bad frames, software-trigger broadcast and the statistics.
#include "capture/capture_group.h"

#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <set>
#include <thread>

#include "capture/device_clock.h"

namespace plumb {
namespace {

using std::chrono::milliseconds;

constexpr int64_t kPeriodNs = 10'000'000;  // 100 Hz.

// A camera that delivers frame k at wall time start + k * period (so threads interleave as real
// cameras do), stamped with a synthetic timestamp base + k * period + skew, and that fails, ends
// or delivers bad frames on cue. In software-trigger mode it delivers one frame per trigger.
class ScriptedSource : public FrameSource {
 public:
  struct Script {
    int frames = 50;
    int64_t skew_ns = 0;
    int fail_after = -1;        // kUnavailable after this many frames.
    int end_after = -1;         // kOutOfRange after this many frames.
    std::set<int> bad_frames;   // These frame numbers come as kInvalidArgument.
    std::set<int> drop_frames;  // These frame numbers are skipped (sequence gap).
    bool software_trigger = false;
  };
  ScriptedSource(std::string id, Script script) : script_(std::move(script)) {
    info_.id = std::move(id);
  }

  const DeviceInfo& info() const override { return info_; }
  Status Configure(const StreamConfig& config) override {
    if (config.pixel_format == "YUYV") {
      return InvalidArgument("camera '" + info_.id + "' does not offer pixel format YUYV");
    }
    trigger_ = config.trigger;
    return Status::Ok();
  }
  Status Start() override {
    start_ = std::chrono::steady_clock::now();
    return Status::Ok();
  }
  StatusOr<Frame> NextFrame(milliseconds timeout) override {
    if (trigger_ == TriggerMode::kSoftware) {
      std::unique_lock<std::mutex> lock(mutex_);
      if (!cv_.wait_for(lock, timeout, [this] { return pending_triggers_ > 0; })) {
        return DeadlineExceeded("no trigger");
      }
      --pending_triggers_;
      // Stamped with the trigger's number (a sensor exposing on the pulse, the k-th pulse at
      // k periods): how late this thread runs on a loaded machine does not matter.
      const int k = next_++;
      return Make(k, kBase + k * kPeriodNs);
    }
    while (true) {
      const int k = next_;
      if (script_.fail_after >= 0 && k >= script_.fail_after) {
        return Unavailable("camera '" + info_.id + "' stopped answering");
      }
      if (script_.end_after >= 0 && k >= script_.end_after) {
        return OutOfRange("camera '" + info_.id + "': end of recording");
      }
      if (k >= script_.frames) {
        std::this_thread::sleep_for(timeout);
        return DeadlineExceeded("no frame");
      }
      std::this_thread::sleep_until(start_ + std::chrono::nanoseconds(k * kPeriodNs));
      ++next_;
      if (script_.drop_frames.count(k)) continue;
      if (script_.bad_frames.count(k)) {
        return InvalidArgument("camera '" + info_.id + "': frame " + std::to_string(k) +
                               " has a bad size");
      }
      return Make(k, kBase + k * kPeriodNs + script_.skew_ns);
    }
  }
  Status Stop() override { return Status::Ok(); }
  bool SupportsSoftwareTrigger() const override { return script_.software_trigger; }
  Status SoftwareTrigger() override {
    std::lock_guard<std::mutex> lock(mutex_);
    ++pending_triggers_;
    cv_.notify_all();
    return Status::Ok();
  }
  CaptureStats stats() const override {
    CaptureStats s;
    s.frames_delivered = next_;
    return s;
  }

  static constexpr int64_t kBase = 1'800'000'000'000'000'000;

 private:
  Frame Make(int k, int64_t t) {
    Frame f = Frame::FromPixels(std::vector<uint8_t>(16, static_cast<uint8_t>(k)), 4, 4,
                                PixelFormat::kMono8);
    f.camera_id = info_.id;
    f.sequence = static_cast<uint64_t>(k);
    f.timestamp_ns = t;
    return f;
  }
  DeviceInfo info_;
  Script script_;
  TriggerMode trigger_ = TriggerMode::kFreeRun;
  std::chrono::steady_clock::time_point start_;
  std::atomic<int> next_{0};
  std::mutex mutex_;
  std::condition_variable cv_;
  int pending_triggers_ = 0;
};

CaptureGroupOptions Options() {
  CaptureGroupOptions o;
  o.sync.frame_period_ns = kPeriodNs;
  o.sync.tolerance_ns = 2'000'000;
  o.sync.max_latency_ns = 10'000'000'000;  // Scheduling never makes a camera this late.
  o.frame_timeout = milliseconds(100);
  return o;
}

std::vector<CaptureGroup::Instant> Drain(CaptureGroup* group, size_t max) {
  std::vector<CaptureGroup::Instant> out;
  while (out.size() < max) {
    auto instant = group->NextInstant(milliseconds(3000));
    if (!instant.ok()) break;
    out.push_back(std::move(*instant));
  }
  return out;
}

TEST(CaptureGroupTest, GroupsThreeCamerasIntoCompleteInstants) {
  CaptureGroupOptions options = Options();
  std::atomic<int> seen{0};
  options.on_frame = [&](const Frame&) { ++seen; };
  CaptureGroup group(options);
  for (int c = 0; c < 3; ++c) {
    ScriptedSource::Script s;
    s.frames = 60;
    s.skew_ns = (c - 1) * 500'000;  // Within the 2 ms tolerance.
    ASSERT_TRUE(group
                    .AddCamera(std::make_unique<ScriptedSource>("cam" + std::to_string(c), s),
                               StreamConfig())
                    .ok());
  }
  ASSERT_TRUE(group.Start().ok());
  auto instants = Drain(&group, 60);
  ASSERT_EQ(instants.size(), 60u);
  for (size_t k = 0; k < instants.size(); ++k) {
    ASSERT_EQ(instants[k].NumPresent(), 3) << k;
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(instants[k].items[c]->camera_id, "cam" + std::to_string(c));
      EXPECT_EQ(instants[k].items[c]->sequence, k);
    }
    EXPECT_EQ(instants[k].time_ns, ScriptedSource::kBase + static_cast<int64_t>(k) * kPeriodNs);
  }
  ASSERT_TRUE(group.Stop().ok());
  EXPECT_EQ(seen.load(), 180);
  for (const CameraStatus& s : group.CameraStatuses()) {
    EXPECT_EQ(s.state, CameraStatus::State::kIdle);
    EXPECT_EQ(s.sync.grouped, 60u);
    EXPECT_EQ(s.sync.missed, 0u);
    EXPECT_NEAR(s.frame_rate_hz, 100.0, 1e-6);  // From the timestamps, not the wall clock.
  }
}

TEST(CaptureGroupTest, AFailingCameraIsReportedAndTheOthersContinue) {
  CaptureGroup group(Options());
  ScriptedSource::Script good;
  good.frames = 80;
  ScriptedSource::Script failing = good;
  failing.fail_after = 30;
  ASSERT_TRUE(group.AddCamera(std::make_unique<ScriptedSource>("a", good), StreamConfig()).ok());
  ASSERT_TRUE(group.AddCamera(std::make_unique<ScriptedSource>("b", failing), StreamConfig()).ok());
  ASSERT_TRUE(group.AddCamera(std::make_unique<ScriptedSource>("c", good), StreamConfig()).ok());
  ASSERT_TRUE(group.Start().ok());
  auto instants = Drain(&group, 80);
  ASSERT_EQ(instants.size(), 80u);
  for (size_t k = 0; k < instants.size(); ++k) {
    EXPECT_EQ(instants[k].NumPresent(), k < 30 ? 3 : 2) << k;
    EXPECT_EQ(instants[k].items[1].has_value(), k < 30);
  }
  auto statuses = group.CameraStatuses();
  EXPECT_EQ(statuses[1].state, CameraStatus::State::kFailed);
  EXPECT_NE(statuses[1].last_error.find("'b' stopped answering"), std::string::npos);
  EXPECT_EQ(statuses[0].state, CameraStatus::State::kRunning);
  EXPECT_EQ(statuses[2].state, CameraStatus::State::kRunning);
  ASSERT_TRUE(group.Stop().ok());
}

TEST(CaptureGroupTest, BadFramesAreCountedDropsShowAsMissedAndRecordingsEnd) {
  CaptureGroup group(Options());
  ScriptedSource::Script a;
  a.frames = 40;
  a.end_after = 40;
  ScriptedSource::Script b = a;
  b.bad_frames = {5, 6, 20};
  b.drop_frames = {10, 11, 12};
  ASSERT_TRUE(group.AddCamera(std::make_unique<ScriptedSource>("a", a), StreamConfig()).ok());
  ASSERT_TRUE(group.AddCamera(std::make_unique<ScriptedSource>("b", b), StreamConfig()).ok());
  ASSERT_TRUE(group.Start().ok());
  auto instants = Drain(&group, 1000);
  EXPECT_EQ(instants.size(), 40u);
  int partial = 0;
  for (const auto& i : instants) partial += i.NumPresent() == 1 ? 1 : 0;
  EXPECT_EQ(partial, 6);
  // Both cameras ended: the group says so instead of timing out.
  auto after = group.NextInstant(milliseconds(100));
  EXPECT_EQ(after.status().code(), StatusCode::kOutOfRange);
  auto statuses = group.CameraStatuses();
  EXPECT_EQ(statuses[0].state, CameraStatus::State::kEnded);
  EXPECT_EQ(statuses[1].bad_frames, 3u);
  EXPECT_NE(statuses[1].last_error.find("end of recording"), std::string::npos);
  EXPECT_EQ(statuses[1].sync.missed, 6u);
  EXPECT_EQ(statuses[1].sync.sequence_gaps, 6u);  // 5, 6, 10, 11, 12, 20 never arrived.
  EXPECT_EQ(group.sync_stats().complete_instants, 34u);
}

TEST(CaptureGroupTest, SoftwareTriggerIsBroadcastToEveryCamera) {
  CaptureGroupOptions options = Options();
  options.trigger_rate_hz = 20;
  CaptureGroup group(options);
  StreamConfig config;
  config.trigger = TriggerMode::kSoftware;
  ScriptedSource::Script s;
  s.software_trigger = true;
  for (const char* id : {"left", "right", "top"}) {
    ASSERT_TRUE(group.AddCamera(std::make_unique<ScriptedSource>(id, s), config).ok());
  }
  EXPECT_EQ(group.TriggerAll().code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(group.Start().ok());
  auto instants = Drain(&group, 10);
  ASSERT_EQ(instants.size(), 10u);
  for (const auto& i : instants) EXPECT_EQ(i.NumPresent(), 3);
  ASSERT_TRUE(group.Stop().ok());
  for (const CameraStatus& st : group.CameraStatuses()) {
    EXPECT_GE(st.triggers_sent, 10u);
    EXPECT_EQ(st.trigger_failures, 0u);
  }
}

TEST(CaptureGroupTest, RefusesBadSetups) {
  CaptureGroup group(Options());
  ScriptedSource::Script s;
  StreamConfig yuyv;
  yuyv.pixel_format = "YUYV";
  Status refused = group.AddCamera(std::make_unique<ScriptedSource>("x", s), yuyv);
  EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(refused.message().find("'x'"), std::string::npos);
  EXPECT_EQ(group.Start().code(), StatusCode::kFailedPrecondition);  // No camera.
  ASSERT_TRUE(group.AddCamera(std::make_unique<ScriptedSource>("x", s), StreamConfig()).ok());
  Status twice = group.AddCamera(std::make_unique<ScriptedSource>("x", s), StreamConfig());
  EXPECT_NE(twice.message().find("'x' added twice"), std::string::npos);
  ASSERT_TRUE(group.Start().ok());
  Status late = group.AddCamera(std::make_unique<ScriptedSource>("y", s), StreamConfig());
  EXPECT_EQ(late.code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(group.Stop().ok());

  CaptureGroupOptions bad = Options();
  bad.sync.tolerance_ns = kPeriodNs;  // Not below half a period.
  CaptureGroup bad_group(bad);
  ASSERT_TRUE(bad_group.AddCamera(std::make_unique<ScriptedSource>("x", s), StreamConfig()).ok());
  Status check = bad_group.Start();
  EXPECT_EQ(check.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(check.message().find("half the frame period"), std::string::npos);
}

}  // namespace
}  // namespace plumb
