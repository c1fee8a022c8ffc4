// SPDX-License-Identifier: Apache-2.0
// Tests of the files of a recording: timestamps.csv written and read back, its errors, the
// conversions of stored images to frames (grey+alpha, BGRA, 16-bit colour), PNG round trips and
// the file backend's untimed replay (what `plumb track` opens a folder without a sidecar with).
#include "capture/file/recording_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "capture/file/file_backend.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;

class RecordingIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("plumb_recording_io_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    std::string p = (dir_ / name).string();
    std::ofstream(p) << text;
    return p;
  }
  fs::path dir_;
};

TEST_F(RecordingIoTest, TimestampsRoundTripAndKeepTheirColumns) {
  const std::vector<TimestampRow> rows = {
      {1000, 3, "000003.png"}, {1000, 5, "000005.png"}, {2500, 6, "000006.png"}};
  const std::string path = (dir_ / "timestamps.csv").string();
  ASSERT_TRUE(WriteTimestampsCsv(path, rows).ok());
  StatusOr<std::vector<TimestampRow>> read = ReadTimestampsCsv(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_EQ(read->size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ((*read)[i].timestamp_ns, rows[i].timestamp_ns);
    EXPECT_EQ((*read)[i].frame, rows[i].frame);
    EXPECT_EQ((*read)[i].file, rows[i].file);
  }
  // Any column order and case, comments, CRLF; no frame column: -1.
  read = ReadTimestampsCsv(Write("b.csv", "# comment\r\nTime_NS\r\n5\r\n7\r\n"));
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_EQ(read->size(), 2u);
  EXPECT_EQ((*read)[1].timestamp_ns, 7);
  EXPECT_EQ((*read)[1].frame, -1);
  EXPECT_TRUE((*read)[1].file.empty());
}

TEST_F(RecordingIoTest, BadTimestampsNameFileAndLine) {
  const struct {
    std::string text, message;
  } cases[] = {
      {"frame,file\n1,a.png\n", "no timestamp_ns"},
      {"timestamp_ns,frame\n10,1\n5,2\n", ":3: timestamp goes backwards"},
      {"timestamp_ns,frame\n10,2\n11,2\n", ":3: frame 2 does not increase"},
      {"timestamp_ns,frame\nx,1\n", ":2: timestamp_ns 'x'"},
      {"timestamp_ns,frame\n1,-4\n", "frame '-4'"},
      {"timestamp_ns,frame\n1\n", "1 columns, the header has 2"},
      {"", "no header"},
  };
  for (const auto& c : cases) {
    const std::string path = Write("bad.csv", c.text);
    StatusOr<std::vector<TimestampRow>> read = ReadTimestampsCsv(path);
    ASSERT_FALSE(read.ok()) << c.text;
    EXPECT_NE(read.status().message().find(c.message), std::string::npos)
        << read.status().ToString();
    EXPECT_NE(read.status().message().find(path), std::string::npos) << read.status().ToString();
  }
  EXPECT_FALSE(WriteTimestampsCsv((dir_ / "w.csv").string(), {{1, -1, "a.png"}}).ok());
  EXPECT_FALSE(WriteTimestampsCsv((dir_ / "w.csv").string(), {{1, 0, "a,b.png"}}).ok());
}

TEST_F(RecordingIoTest, StoredImagesBecomeGreyColourOrSixteenBitFrames) {
  cv::Mat grey_alpha(4, 6, CV_8UC2, cv::Scalar(77, 200));
  StatusOr<Frame> f = ImageToFrame(grey_alpha, std::nullopt, "ga");
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->image.format, PixelFormat::kMono8);
  EXPECT_EQ(f->image.data[0], 77);

  cv::Mat bgra(4, 6, CV_8UC4, cv::Scalar(10, 20, 30, 255));
  f = ImageToFrame(bgra, std::nullopt, "bgra");
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->image.format, PixelFormat::kBgr8);
  EXPECT_EQ(f->image.data[2], 30);
  f = ImageToFrame(bgra, PixelFormat::kRgb8, "bgra");
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->image.data[0], 30);

  // 16-bit colour: its grey, kept at 16 bits; as 8 bits the top byte.
  cv::Mat colour16(4, 6, CV_16UC3, cv::Scalar(4000, 4000, 4000));
  f = ImageToFrame(colour16, std::nullopt, "c16");
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->image.format, PixelFormat::kMono16);
  EXPECT_EQ(reinterpret_cast<const uint16_t*>(f->image.data)[0], 4000);
  f = ImageToFrame(colour16, PixelFormat::kMono8, "c16");
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->image.data[0], std::lround(4000 / 256.0));

  EXPECT_FALSE(ImageToFrame(grey_alpha, PixelFormat::kMono16, "ga").ok());
  EXPECT_FALSE(ImageToFrame(cv::Mat(2, 2, CV_32FC1), std::nullopt, "float").ok());
}

TEST_F(RecordingIoTest, PngsRoundTripAndBadFilesAreNamed) {
  cv::Mat m(5, 7, CV_16UC1);
  for (int i = 0; i < m.rows * m.cols; ++i) m.at<uint16_t>(i) = static_cast<uint16_t>(1000 * i);
  const std::string path = (dir_ / "f.png").string();
  ASSERT_TRUE(cv::imwrite(path, m));
  StatusOr<Frame> f = ReadImageFrame(path);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  const std::string copy = (dir_ / "g.png").string();
  ASSERT_TRUE(WriteFramePng(copy, *f).ok());
  const cv::Mat back = cv::imread(copy, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(back.type(), CV_16UC1);
  EXPECT_EQ(cv::countNonZero(back != m), 0);

  const std::string bad = Write("bad.png", "not a png");
  f = ReadImageFrame(bad);
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find("cannot read PNG"), std::string::npos);
  EXPECT_NE(f.status().message().find(bad), std::string::npos);
}

TEST_F(RecordingIoTest, UntimedFolderReplaysInFileOrderWithoutTimes) {
  const fs::path folder = dir_ / "cam";
  fs::create_directories(folder);
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(cv::imwrite((folder / ("f" + std::to_string(k) + ".png")).string(),
                            cv::Mat(4, 4, CV_8UC1, cv::Scalar(k))));
  }
  FileBackend backend;
  StatusOr<std::unique_ptr<FrameSource>> source = backend.Open("c=" + folder.string());
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  StreamConfig config;
  EXPECT_FALSE((*source)->Configure(config).ok());  // No time at all: refused.
  config.options["untimed"] = "1";
  ASSERT_TRUE((*source)->Configure(config).ok());
  ASSERT_TRUE((*source)->Start().ok());
  for (int k = 0; k < 3; ++k) {
    StatusOr<Frame> f = (*source)->NextFrame(std::chrono::milliseconds(0));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(f->sequence, static_cast<uint64_t>(k));
    EXPECT_EQ(f->timestamp_ns, -1);
    EXPECT_EQ(f->image.data[0], k);
  }
  EXPECT_EQ((*source)->NextFrame(std::chrono::milliseconds(0)).status().code(),
            StatusCode::kOutOfRange);
}

}  // namespace
}  // namespace plumb
