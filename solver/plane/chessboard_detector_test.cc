// SPDX-License-Identifier: Apache-2.0
// Tests of the chessboard detection: corners of a rendered board found where the homography
// puts them (which checks the pixel convention: centre of the top-left pixel = 0, 0), in board
// order; a wrong board size not found; mixed image sizes and unreadable files refused; board
// sizes parsed; file patterns expanded.
#include "solver/plane/chessboard_detector.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace plumb {
namespace {

namespace fs = std::filesystem;

constexpr int kSquarePx = 40;  // Side of a square in the flat board image.
constexpr int kMarginPx = 60;

// A flat image of a board with `columns` x `rows` inner corners; inner corner (c, r) is at
// pixel-centre coordinates (kMarginPx + (c + 1) kSquarePx - 0.5, ...).
cv::Mat FlatBoard(int columns, int rows) {
  cv::Mat img((rows + 1) * kSquarePx + 2 * kMarginPx, (columns + 1) * kSquarePx + 2 * kMarginPx,
              CV_8U, cv::Scalar(255));
  for (int r = 0; r <= rows; ++r) {
    for (int c = 0; c <= columns; ++c) {
      if ((r + c) % 2) continue;
      cv::rectangle(
          img, cv::Rect(kMarginPx + c * kSquarePx, kMarginPx + r * kSquarePx, kSquarePx, kSquarePx),
          cv::Scalar(0), cv::FILLED);
    }
  }
  return img;
}

struct Rendered {
  cv::Mat image;
  std::vector<Eigen::Vector2d> corners;  // True positions, board order.
};

Rendered Render(int columns, int rows, const cv::Size& size) {
  const cv::Mat flat = FlatBoard(columns, rows);
  // A mild perspective view of the flat board.
  Eigen::Matrix3d h;
  h << 0.92, 0.12, 60.0, -0.05, 0.95, 50.0, 1.2e-4, 2.0e-4, 1.0;
  cv::Mat hm(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) hm.at<double>(i, j) = h(i, j);
  }
  Rendered out;
  cv::warpPerspective(flat, out.image, hm, size, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                      cv::Scalar(255));
  cv::GaussianBlur(out.image, out.image, cv::Size(3, 3), 0.7);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      const Eigen::Vector3d p(kMarginPx + (c + 1) * kSquarePx - 0.5,
                              kMarginPx + (r + 1) * kSquarePx - 0.5, 1.0);
      out.corners.push_back((h * p).hnormalized());
    }
  }
  return out;
}

class TempDir {
 public:
  TempDir()
      : path_(fs::temp_directory_path() / ("plumb_chessboard_" + std::to_string(::getpid()))) {
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

TEST(ChessboardDetector, CornersAreWhereTheBoardPutsThemInBoardOrder) {
  const Rendered r = Render(9, 6, cv::Size(640, 480));
  for (ChessboardMethod method : {ChessboardMethod::kClassic, ChessboardMethod::kSectorBased}) {
    ChessboardDetectorOptions options;
    options.method = method;
    options.subpixel_half_window = 5;
    auto d = DetectChessboard(r.image, options);
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    ASSERT_TRUE(d->found);
    ASSERT_EQ(d->corners.size(), 54u);
    // OpenCV may start at either end of a 9 x 6 board (a half turn maps it onto itself).
    const bool reversed =
        (d->corners[0] - r.corners[0]).norm() > (d->corners[0] - r.corners[53]).norm();
    double worst = 0.0;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int k = 0; k < 54; ++k) {
      const Eigen::Vector2d e = d->corners[k] - r.corners[reversed ? 53 - k : k];
      worst = std::max(worst, e.norm());
      mean += e / 54.0;
    }
    const char* name = method == ChessboardMethod::kClassic ? "classic" : "sb";
    // A half-pixel convention error would shift every corner by ~0.45 px; the bilinear
    // rendering of sharp edges leaves ~0.1-0.2 px per corner, without a common shift.
    EXPECT_LT(mean.norm(), 0.05) << name << " mean offset " << mean.transpose();
    EXPECT_LT(worst, 0.3) << name;
  }
}

TEST(ChessboardDetector, AWrongBoardSizeIsNotFound) {
  const Rendered r = Render(9, 6, cv::Size(640, 480));
  ChessboardDetectorOptions options;
  options.board.columns = 8;
  options.board.rows = 5;
  auto d = DetectChessboard(r.image, options);
  ASSERT_TRUE(d.ok());
  EXPECT_FALSE(d->found);
}

TEST(ChessboardDetector, FilesAreListedSkippedAndCounted) {
  TempDir dir;
  ASSERT_TRUE(cv::imwrite(dir.File("a.png"), Render(9, 6, cv::Size(640, 480)).image));
  ASSERT_TRUE(cv::imwrite(dir.File("b.png"), cv::Mat(480, 640, CV_8U, cv::Scalar(128))));
  auto files = ExpandFilePattern(dir.File("*.png"));
  ASSERT_TRUE(files.ok());
  ASSERT_EQ(files->size(), 2u);
  ChessboardDetectorOptions options;
  options.subpixel_half_window = 5;
  auto images = DetectChessboardInFiles(*files, options);
  ASSERT_TRUE(images.ok()) << images.status().ToString();
  EXPECT_EQ(images->not_found, std::vector<std::string>{dir.File("b.png")});
  EXPECT_EQ(images->found, (std::vector<bool>{true, false}));
  EXPECT_EQ(images->views[0].uv.size(), 54u);
  EXPECT_TRUE(images->views[1].uv.empty());
  EXPECT_EQ(images->summary.message, "board 9x6 found in 1 of 2 images");
  EXPECT_EQ(images->width, 640);

  // Mixed sizes in one camera.
  ASSERT_TRUE(cv::imwrite(dir.File("c.png"), cv::Mat(240, 320, CV_8U, cv::Scalar(128))));
  auto mixed = DetectChessboardInFiles({dir.File("a.png"), dir.File("c.png")}, options);
  ASSERT_FALSE(mixed.ok());
  EXPECT_NE(mixed.status().message().find("c.png: the image is 320x240 but"), std::string::npos)
      << mixed.status().message();

  // Not an image.
  std::ofstream(dir.File("d.jpg")) << "not an image";
  auto bad = DetectChessboardInFiles({dir.File("d.jpg")}, options);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kIoError);
  EXPECT_NE(bad.status().message().find("d.jpg"), std::string::npos);

  auto none = ExpandFilePattern(dir.File("*.tiff"));
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), StatusCode::kNotFound);
}

TEST(ChessboardDetector, BoardSizesAreParsed) {
  auto s = ParseChessboardSpec("9x6", 0.025);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->columns, 9);
  EXPECT_EQ(s->rows, 6);
  const auto pts = s->BoardPoints();
  ASSERT_EQ(pts.size(), 54u);
  EXPECT_EQ(pts[10], Eigen::Vector2d(0.025, 0.025));
  for (const char* bad : {"9", "9x", "x6", "9x6x2", "-9x6", "1x6", "nine by six"}) {
    auto b = ParseChessboardSpec(bad, 0.025);
    ASSERT_FALSE(b.ok()) << bad;
    EXPECT_EQ(b.status().code(), StatusCode::kInvalidArgument);
  }
  EXPECT_FALSE(ParseChessboardSpec("9x6", 0.0).ok());
}

}  // namespace
}  // namespace plumb
