// SPDX-License-Identifier: Apache-2.0
// Tests of recording replay: image folders and videos, sidecar timestamps, conversions, errors,
// software-trigger lock-step and synchronized replay of several cameras.
#include "capture/file/file_backend.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "capture/capture_group.h"
#include "capture/synchronizer.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

class FileBackendTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("plumb_file_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Grey frames whose pixel (x, y) is x + 2y + 10k, written as <folder>/<prefix><k>.png.
  fs::path WriteSequence(const std::string& folder, int n, const std::string& prefix = "frame",
                         int w = 64, int h = 48) {
    fs::path p = dir_ / folder;
    fs::create_directories(p);
    for (int k = 0; k < n; ++k) {
      cv::Mat m(h, w, CV_8UC1);
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) m.at<uint8_t>(y, x) = static_cast<uint8_t>(x + 2 * y + 10 * k);
      }
      cv::imwrite((p / (prefix + std::to_string(k) + ".png")).string(), m);
    }
    return p;
  }
  static void WriteText(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }
  std::unique_ptr<FrameSource> Open(const std::string& id) {
    auto s = backend_.Open(id);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(*s) : nullptr;
  }

  fs::path dir_;
  FileBackend backend_;
};

TEST_F(FileBackendTest, ReplaysAFolderInNaturalOrderAtTheFrameRate) {
  const fs::path p = WriteSequence("cam0", 12);  // frame0 .. frame11, unpadded names.
  auto s = Open("left=" + p.string());
  ASSERT_TRUE(s);
  EXPECT_EQ(s->info().id, "left");
  StreamConfig c;
  c.frame_rate_hz = 25;
  c.options["start_ns"] = "1000";
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  for (int k = 0; k < 12; ++k) {
    auto f = s->NextFrame(milliseconds(100));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(f->camera_id, "left");
    EXPECT_EQ(f->sequence, static_cast<uint64_t>(k));
    EXPECT_EQ(f->timestamp_ns, 1000 + k * 40'000'000LL);
    EXPECT_EQ(f->image.format, PixelFormat::kMono8);
    EXPECT_EQ(f->image.Row(3)[5], static_cast<uint8_t>(5 + 6 + 10 * k));  // frame10 after frame9.
  }
  auto end = s->NextFrame(milliseconds(100));
  EXPECT_EQ(end.status().code(), StatusCode::kOutOfRange);
  EXPECT_NE(end.status().message().find("end of the recording"), std::string::npos);
  EXPECT_EQ(s->stats().frames_delivered, 12u);
}

TEST_F(FileBackendTest, SidecarCsvGivesTimestampsAndFrameCounterGaps) {
  const fs::path p = WriteSequence("cam0", 4);
  WriteText(p / "timestamps.csv",
            "# recorded by a test\nframe,timestamp_ns\n100,5000000000\n101,5033000000\n"
            "104,5133000000\n105,5166000000\n");
  auto s = Open(p.string());
  ASSERT_TRUE(s->Configure(StreamConfig()).ok());
  ASSERT_TRUE(s->Start().ok());
  std::vector<Frame> frames;
  frames.reserve(4);
  for (int k = 0; k < 4; ++k) frames.push_back(s->NextFrame(milliseconds(100)).value());
  EXPECT_EQ(frames[2].sequence, 104u);
  EXPECT_EQ(frames[2].timestamp_ns, 5'133'000'000);
  EXPECT_EQ(s->stats().frames_dropped, 2u);  // 102 and 103 were never recorded.
}

TEST_F(FileBackendTest, CsvRowsMayNameTheirImages) {
  const fs::path p = WriteSequence("cam0", 3);
  WriteText(p / "stamps.csv", "file,time_ns\nframe2.png,30\nframe0.png,40\nframe1.png,50\n");
  auto s = Open(p.string());
  StreamConfig c;
  c.options["timestamps"] = (p / "stamps.csv").string();
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  auto f = s->NextFrame(milliseconds(100));
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->timestamp_ns, 30);
  EXPECT_EQ(f->image.Row(0)[0], 20);  // frame2 first, as the CSV says.
}

TEST_F(FileBackendTest, BadSidecarsAndPathsAreNamedInTheError) {
  const fs::path p = WriteSequence("cam0", 3);
  struct Case {
    std::string csv;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"frame,stamp\n1,2\n", "timestamps.csv:1: the header has no timestamp_ns"},
      {"timestamp_ns\n10\nabc\n30\n", "timestamps.csv:3: timestamp_ns 'abc' is not an integer"},
      {"timestamp_ns\n10\n20\n", "has 2 rows for 3 images"},
      {"timestamp_ns\n10\n5\n30\n", "timestamps.csv:3: timestamp goes backwards"},
      {"frame,timestamp_ns\n1,10\n1,20\n2,30\n", "timestamps.csv:3: frame 1 does not increase"},
      {"timestamp_ns,frame\n10,1\n20\n", "timestamps.csv:3: 1 columns, the header has 2"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.csv);
    WriteText(p / "timestamps.csv", c.csv);
    auto s = Open(p.string());
    Status st = s->Configure(StreamConfig());
    EXPECT_FALSE(st.ok());
    EXPECT_NE(st.message().find(c.expected), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("camera '"), std::string::npos);
  }
  fs::remove(p / "timestamps.csv");
  auto s = Open(p.string());
  Status no_time = s->Configure(StreamConfig());
  EXPECT_NE(no_time.message().find("no timestamps"), std::string::npos);
  EXPECT_EQ(backend_.Open((dir_ / "missing").string()).status().code(), StatusCode::kNotFound);
  fs::create_directories(dir_ / "empty");
  auto empty = backend_.Open((dir_ / "empty").string());
  EXPECT_NE(empty.status().message().find("no image files"), std::string::npos);
  StreamConfig bad;
  bad.frame_rate_hz = 10;
  bad.options["speed"] = "2";
  EXPECT_NE(s->Configure(bad).message().find("unknown file option 'speed'"), std::string::npos);
}

TEST_F(FileBackendTest, ConvertsFormatsAndReportsBadFrames) {
  const fs::path p = dir_ / "color";
  fs::create_directories(p);
  for (int k = 0; k < 3; ++k) {
    cv::Mat m(10, 20, CV_8UC3, cv::Scalar(10, 100, 200));  // B, G, R.
    cv::imwrite((p / ("img_" + std::to_string(k) + ".png")).string(), m);
  }
  WriteText(p / "img_3.png", "this is not a png");
  cv::imwrite((p / "img_4.png").string(), cv::Mat(12, 20, CV_8UC3, cv::Scalar(0, 0, 0)));
  auto s = Open(p.string());
  StreamConfig c;
  c.frame_rate_hz = 10;
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  auto f = s->NextFrame(milliseconds(100));
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->image.format, PixelFormat::kBgr8);  // As stored.
  EXPECT_EQ(f->image.Row(0)[2], 200);
  ASSERT_TRUE(s->Stop().ok());
  c.pixel_format = "RGB8";
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  f = s->NextFrame(milliseconds(100));
  EXPECT_EQ(f->image.Row(0)[0], 200);
  ASSERT_TRUE(s->Stop().ok());
  c.pixel_format = "MONO8";
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  for (int k = 0; k < 3; ++k) {
    f = s->NextFrame(milliseconds(100));
    ASSERT_TRUE(f.ok());
    EXPECT_NEAR(f->image.Row(5)[5], 0.114 * 10 + 0.587 * 100 + 0.299 * 200, 1);
  }
  auto broken = s->NextFrame(milliseconds(100));
  EXPECT_EQ(broken.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(broken.status().message().find("cannot decode"), std::string::npos);
  EXPECT_NE(broken.status().message().find("img_3.png"), std::string::npos);
  auto resized = s->NextFrame(milliseconds(100));
  EXPECT_NE(resized.status().message().find("is 20x12, the recording so far 20x10"),
            std::string::npos)
      << resized.status().message();
  EXPECT_EQ(s->NextFrame(milliseconds(100)).status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(s->stats().frames_incomplete, 2u);
  ASSERT_TRUE(s->Stop().ok());
  c.width = 640;
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  EXPECT_NE(s->NextFrame(milliseconds(100)).status().message().find("not the requested 640x0"),
            std::string::npos);
  c = StreamConfig();
  c.pixel_format = "YUYV";
  EXPECT_FALSE(s->Configure(c).ok());
}

TEST_F(FileBackendTest, ReplaysAVideoAtItsRateOrItsSidecar) {
  const fs::path video = dir_ / "cam1.avi";
  {
    cv::VideoWriter w(video.string(), cv::CAP_OPENCV_MJPEG,
                      cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 20.0, cv::Size(64, 48), true);
    ASSERT_TRUE(w.isOpened());
    for (int k = 0; k < 15; ++k) w.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(8 * k, 8 * k, 8 * k)));
  }
  auto s = Open("cam1=" + video.string());
  StreamConfig c;
  c.pixel_format = "MONO8";
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  int n = 0;
  while (true) {
    auto f = s->NextFrame(milliseconds(100));
    if (!f.ok()) {
      EXPECT_EQ(f.status().code(), StatusCode::kOutOfRange) << f.status().ToString();
      break;
    }
    EXPECT_EQ(f->timestamp_ns, n * 50'000'000LL);  // 20 fps.
    EXPECT_NEAR(f->image.Row(20)[30], 8 * n, 3);
    ++n;
  }
  EXPECT_EQ(n, 15);
  // A sidecar next to the video wins over its rate.
  std::string csv = "timestamp_ns\n";
  for (int k = 0; k < 15; ++k) csv += std::to_string(7'000'000'000LL + k * 33'000'000LL) + "\n";
  WriteText(dir_ / "cam1.csv", csv);
  auto t = Open(video.string());
  ASSERT_TRUE(t->Configure(StreamConfig()).ok());
  ASSERT_TRUE(t->Start().ok());
  ASSERT_TRUE(t->NextFrame(milliseconds(100)).ok());
  auto second = t->NextFrame(milliseconds(100));
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(second->timestamp_ns, 7'033'000'000LL);
  EXPECT_EQ(second->image.format, PixelFormat::kBgr8);
  WriteText(dir_ / "bad.avi", "garbage");
  auto bad = Open((dir_ / "bad.avi").string());
  EXPECT_NE(bad->Configure(StreamConfig()).message().find("cannot read the video"),
            std::string::npos);
}

TEST_F(FileBackendTest, SoftwareTriggerLoopAndEnumeration) {
  const fs::path p = WriteSequence("cam0", 3);
  WriteSequence("cam1", 2);
  ASSERT_TRUE(backend_.Initialize({{"root", dir_.string()}}).ok());
  auto devices = backend_.Enumerate();
  ASSERT_TRUE(devices.ok());
  ASSERT_EQ(devices->size(), 2u);
  EXPECT_EQ((*devices)[0].model, "image sequence (3 frames)");
  auto s = Open(p.string());
  StreamConfig c;
  c.frame_rate_hz = 10;
  c.trigger = TriggerMode::kSoftware;
  c.options["loop"] = "1";
  ASSERT_TRUE(s->Configure(c).ok());
  ASSERT_TRUE(s->Start().ok());
  EXPECT_EQ(s->NextFrame(milliseconds(50)).status().code(), StatusCode::kDeadlineExceeded);
  for (int k = 0; k < 7; ++k) {
    ASSERT_TRUE(s->SoftwareTrigger().ok());
    auto f = s->NextFrame(milliseconds(100));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(f->sequence, static_cast<uint64_t>(k));  // Looping goes on counting.
    EXPECT_EQ(f->timestamp_ns, k * 100'000'000LL);
    EXPECT_EQ(f->image.Row(0)[0], static_cast<uint8_t>(10 * (k % 3)));
  }
}

TEST_F(FileBackendTest, RecordingsOfSeveralCamerasReplayIntoSynchronizedInstants) {
  // Two recordings at 30 Hz with clocks 1 ms apart, the second missing frame 4: replayed through
  // a CaptureGroup they give 10 instants, one partial.
  const fs::path a = WriteSequence("a", 10);
  const fs::path b = WriteSequence("b", 10);
  fs::remove(b / "frame4.png");
  std::string csv_a = "frame,timestamp_ns\n", csv_b = "frame,timestamp_ns\n";
  for (int k = 0; k < 10; ++k) {
    csv_a += std::to_string(k) + "," + std::to_string(1'000'000'000LL + k * 33'333'333LL) + "\n";
    if (k != 4) {
      csv_b += std::to_string(k) + "," + std::to_string(1'001'000'000LL + k * 33'333'333LL) + "\n";
    }
  }
  WriteText(a / "timestamps.csv", csv_a);
  WriteText(b / "timestamps.csv", csv_b);
  CaptureGroupOptions options;
  options.sync.frame_period_ns = 33'333'333;
  options.sync.tolerance_ns = 5'000'000;
  options.sync.max_latency_ns = 60'000'000'000;
  CaptureGroup group(options);
  ASSERT_TRUE(group.AddCamera(Open("a=" + a.string()), StreamConfig()).ok());
  ASSERT_TRUE(group.AddCamera(Open("b=" + b.string()), StreamConfig()).ok());
  ASSERT_TRUE(group.Start().ok());
  std::vector<CaptureGroup::Instant> instants;
  while (true) {
    auto i = group.NextInstant(milliseconds(2000));
    if (!i.ok()) {
      EXPECT_EQ(i.status().code(), StatusCode::kOutOfRange) << i.status().ToString();
      break;
    }
    instants.push_back(std::move(*i));
  }
  ASSERT_EQ(instants.size(), 10u);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(instants[k].NumPresent(), k == 4 ? 1 : 2) << k;
  const auto statuses = group.CameraStatuses();
  EXPECT_EQ(statuses[1].source.frames_dropped, 1u);
  EXPECT_EQ(statuses[1].sync.missed, 1u);
  EXPECT_EQ(statuses[0].state, CameraStatus::State::kEnded);
}

}  // namespace
}  // namespace plumb
