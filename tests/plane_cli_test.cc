// SPDX-License-Identifier: Apache-2.0
// End-to-end tests of `plumb calibrate-plane`, `calibrate-stereo` and `calibrate-3d`: the
// commands on OpenCV's sample chessboards against cv::calibrateCamera / cv::stereoCalibrate on
// the same images (printed side by side with times), a synthetic surveyed target, and the bad
// inputs a user makes (board not found, wrong board size, too few or parallel views, mixed
// image sizes, a coplanar 3D target).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "solver/io/calibration_json.h"
#include "solver/plane/chessboard_detector.h"
#include "solver/plane/opencv_samples_test_util.h"
#include "tests/cli_test_support.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;
using cli_test::RunPlumb;
using Clock = std::chrono::steady_clock;

class PlaneCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("plumb_plane_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    samples_ = opencv_samples::SamplesDir();
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Pattern(const std::string& side) const {
    return "'" + samples_ + "/" + side + "[0-9][0-9].jpg'";
  }

  fs::path dir_;
  std::string samples_;
};

double Seconds(Clock::time_point a) {
  return std::chrono::duration<double>(Clock::now() - a).count();
}

struct CvCalib {
  cv::Mat k, dist;
  double rms = 0.0;
  double seconds = 0.0;
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
};

// OpenCV alone on the images: its own detection (the same detector plumb uses) and calibration.
CvCalib OpenCvOnImages(const std::vector<std::string>& files) {
  CvCalib c;
  const auto t0 = Clock::now();
  const ChessboardSpec board;
  cv::Size size;
  for (const std::string& f : files) {
    const cv::Mat img = cv::imread(f, cv::IMREAD_GRAYSCALE);
    size = img.size();
    std::vector<cv::Point2f> corners;
    if (!cv::findChessboardCorners(img, cv::Size(9, 6), corners,
                                   cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      continue;
    }
    cv::cornerSubPix(img, corners, cv::Size(11, 11), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 1e-3));
    c.object.push_back(opencv_samples::ObjectPoints(board));
    c.image.push_back(corners);
  }
  std::vector<cv::Mat> rv, tv;
  c.rms = cv::calibrateCamera(c.object, c.image, size, c.k, c.dist, rv, tv);
  c.seconds = Seconds(t0);
  return c;
}

TEST_F(PlaneCli, CalibratePlaneMatchesOpenCvOnItsSamples) {
  if (samples_.empty()) {
    GTEST_SKIP() << "OpenCV's sample chessboards (package opencv-doc) not found";
  }
  const auto t0 = Clock::now();
  const auto run =
      RunPlumb("calibrate-plane --images " + Pattern("left") +
               " --board 9x6 --square 0.025 --distortion full --out " + Path("c.json"));
  const double plumb_s = Seconds(t0);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  auto calib = ReadCalibrationJson(Path("c.json"));
  ASSERT_TRUE(calib.ok()) << calib.status().ToString();
  ASSERT_EQ(calib->cameras.size(), 1u);
  const CameraCalibration& c = calib->cameras[0];
  const CvCalib cv = OpenCvOnImages(opencv_samples::SampleFiles(samples_, "left"));
  const double plumb_rms = c.rms_px;  // Per point, as OpenCV's.
  std::printf("calibrate-plane on %zu sample images   plumb                 OpenCV\n",
              cv.object.size());
  std::printf("  fx          %12.3f +- %-7.3f %12.3f\n", c.intrinsics.fx, c.intrinsics_stddev[kFx],
              cv.k.at<double>(0, 0));
  std::printf("  fy          %12.3f +- %-7.3f %12.3f\n", c.intrinsics.fy, c.intrinsics_stddev[kFy],
              cv.k.at<double>(1, 1));
  std::printf("  cx          %12.3f +- %-7.3f %12.3f\n", c.intrinsics.cx, c.intrinsics_stddev[kCx],
              cv.k.at<double>(0, 2));
  std::printf("  cy          %12.3f +- %-7.3f %12.3f\n", c.intrinsics.cy, c.intrinsics_stddev[kCy],
              cv.k.at<double>(1, 2));
  std::printf("  k1          %12.5f +- %-7.5f %12.5f\n", c.intrinsics.dist[0],
              c.distortion_stddev[0], cv.dist.at<double>(0));
  std::printf("  k2          %12.5f +- %-7.5f %12.5f\n", c.intrinsics.dist[1],
              c.distortion_stddev[1], cv.dist.at<double>(1));
  std::printf("  rms/point   %12.5f            %12.5f\n", plumb_rms, cv.rms);
  std::printf("  time s      %12.3f            %12.3f  (both: read, detect, calibrate)\n", plumb_s,
              cv.seconds);
  EXPECT_NEAR(plumb_rms / cv.rms, 1.0, 0.03);
  EXPECT_NEAR(c.intrinsics.fx / cv.k.at<double>(0, 0), 1.0, 0.002);
  EXPECT_NEAR(c.intrinsics.fy / cv.k.at<double>(1, 1), 1.0, 0.002);
  EXPECT_TRUE(calib->success);
  EXPECT_EQ(c.cam_from_world.translation.norm(), 0.0);
  EXPECT_EQ(c.camera.width, 640);
  EXPECT_EQ(c.distortion_model, "full");
}

TEST_F(PlaneCli, CalibrateStereoMatchesOpenCvOnItsSamples) {
  if (samples_.empty()) {
    GTEST_SKIP() << "OpenCV's sample chessboards (package opencv-doc) not found";
  }
  const auto t0 = Clock::now();
  const auto run =
      RunPlumb("calibrate-stereo --left " + Pattern("left") + " --right " + Pattern("right") +
               " --board 9x6 --square 0.025 --distortion full --out " + Path("s.json"));
  const double plumb_s = Seconds(t0);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  auto calib = ReadCalibrationJson(Path("s.json"));
  ASSERT_TRUE(calib.ok()) << calib.status().ToString();
  ASSERT_EQ(calib->cameras.size(), 2u);
  EXPECT_EQ(calib->cameras[0].camera.id, "left");
  EXPECT_EQ(calib->cameras[1].camera.id, "right");
  const double baseline = calib->cameras[1].cam_from_world.translation.norm();

  const auto t1 = Clock::now();
  const CvCalib l = OpenCvOnImages(opencv_samples::SampleFiles(samples_, "left"));
  const CvCalib r = OpenCvOnImages(opencv_samples::SampleFiles(samples_, "right"));
  ASSERT_EQ(l.object.size(), r.object.size());  // Every sample pair is found in both.
  cv::Mat kl = l.k, dl = l.dist, kr = r.k, dr = r.dist, rot, t, e, f;
  const double cv_rms =
      cv::stereoCalibrate(l.object, l.image, r.image, kl, dl, kr, dr, cv::Size(640, 480), rot, t, e,
                          f, cv::CALIB_USE_INTRINSIC_GUESS);
  const double cv_s = Seconds(t1);
  std::printf("calibrate-stereo on %zu sample pairs   plumb                 OpenCV\n",
              l.object.size());
  std::printf("  baseline m  %12.6f            %12.6f\n", baseline, cv::norm(t));
  std::printf("  left fx     %12.3f            %12.3f\n", calib->cameras[0].intrinsics.fx,
              kl.at<double>(0, 0));
  std::printf("  right fx    %12.3f            %12.3f\n", calib->cameras[1].intrinsics.fx,
              kr.at<double>(0, 0));
  std::printf("  rms/point   %12.5f            %12.5f\n", calib->rms_px, cv_rms);
  std::printf("  time s      %12.3f            %12.3f  (both: read, detect, calibrate)\n", plumb_s,
              cv_s);
  EXPECT_NEAR(baseline / cv::norm(t), 1.0, 0.005);
}

TEST_F(PlaneCli, BoardsNotFoundAreListedAndCounted) {
  if (samples_.empty()) {
    GTEST_SKIP() << "OpenCV's sample chessboards (package opencv-doc) not found";
  }
  for (const char* name : {"left01.jpg", "left02.jpg", "left03.jpg", "left04.jpg"}) {
    fs::copy_file(samples_ + "/" + name, Path(name));
  }
  cv::imwrite(Path("left05.jpg"), cv::Mat(480, 640, CV_8U, cv::Scalar(90)));  // No board.
  const auto run = RunPlumb("calibrate-plane --images '" + Path("*.jpg") +
                            "' --board 9x6 --square 0.025 --out " + Path("c.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("board not found, skipped: " + Path("left05.jpg")), std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("found in 4 of 5 images (1 skipped)"), std::string::npos) << run.output;
  auto calib = ReadCalibrationJson(Path("c.json"));
  ASSERT_TRUE(calib.ok());
  EXPECT_EQ(calib->cameras[0].num_instants, 4);
}

TEST_F(PlaneCli, BadInputIsRefusedWithTheReason) {
  if (samples_.empty()) {
    GTEST_SKIP() << "OpenCV's sample chessboards (package opencv-doc) not found";
  }
  const std::string out = " --square 0.025 --out " + Path("c.json");
  // Wrong board size: found nowhere.
  auto wrong = RunPlumb("calibrate-plane --images " + Pattern("left") + " --board 8x5" + out);
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_NE(wrong.output.find("board was not found in any of the 13 images: check --board"),
            std::string::npos)
      << wrong.output;
  // A malformed board size is a usage error.
  auto malformed = RunPlumb("calibrate-plane --images " + Pattern("left") + " --board 9by6" + out);
  EXPECT_EQ(malformed.exit_code, 2);
  EXPECT_NE(malformed.output.find("expected COLUMNSxROWS"), std::string::npos);
  // One usable view.
  fs::create_directories(Path("one"));
  fs::copy_file(samples_ + "/left01.jpg", Path("one/a.jpg"));
  auto one = RunPlumb("calibrate-plane --images '" + Path("one/*.jpg") + "' --board 9x6" + out);
  EXPECT_EQ(one.exit_code, 1);
  EXPECT_NE(one.output.find("1 usable view(s) of 1, plane-based calibration needs at least 2"),
            std::string::npos)
      << one.output;
  // The same image twice: parallel boards (2.4.3).
  fs::copy_file(samples_ + "/left01.jpg", Path("one/b.jpg"));
  auto parallel =
      RunPlumb("calibrate-plane --images '" + Path("one/*.jpg") + "' --board 9x6" + out);
  EXPECT_EQ(parallel.exit_code, 1);
  EXPECT_NE(parallel.output.find("parallel"), std::string::npos) << parallel.output;
  EXPECT_NE(parallel.output.find("2.4.3"), std::string::npos) << parallel.output;
  // Mixed image sizes in one camera.
  fs::create_directories(Path("mixed"));
  fs::copy_file(samples_ + "/left01.jpg", Path("mixed/a.jpg"));
  cv::Mat small;
  cv::resize(cv::imread(samples_ + "/left02.jpg"), small, cv::Size(320, 240));
  cv::imwrite(Path("mixed/b.jpg"), small);
  auto mixed = RunPlumb("calibrate-plane --images '" + Path("mixed/*.jpg") + "' --board 9x6" + out);
  EXPECT_EQ(mixed.exit_code, 1);
  EXPECT_NE(mixed.output.find("b.jpg: the image is 320x240 but"), std::string::npos)
      << mixed.output;
  // No image at all.
  auto none =
      RunPlumb("calibrate-plane --images '" + Path("nothing/*.jpg") + "' --board 9x6" + out);
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_NE(none.output.find("no file matches"), std::string::npos);
  // Stereo with unequal image counts.
  auto unequal = RunPlumb("calibrate-stereo --left " + Pattern("left") + " --right '" +
                          Path("one/*.jpg") + "' --board 9x6" + out);
  EXPECT_EQ(unequal.exit_code, 1);
  EXPECT_NE(unequal.output.find("13 left images but 2 right images"), std::string::npos)
      << unequal.output;
  EXPECT_FALSE(fs::exists(Path("c.json")));
}

// A synthetic surveyed target (two orthogonal checkered planes) seen by one camera.
void WritePoints(const std::string& path, bool coplanar) {
  CameraIntrinsics k;
  k.fx = 900;
  k.fy = 905;
  k.cx = 321;
  k.cy = 242;
  k.dist = {-0.1, 0.02, 0, 0, 0};
  const Eigen::Vector3d eye(1.0, 0.6, 0.5), centre(0.12, 0.12, 0.12);
  const Eigen::Vector3d z = (centre - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Matrix3d r;
  r << x.transpose(), z.cross(x).transpose(), z.transpose();
  const Rigid3d cam_from_target(Eigen::Quaterniond(r), -(r * eye));
  std::ofstream out(path);
  out << "camera,view,point,x,y,z,u,v\n";
  int n = 0;
  for (int i = 0; i < 8; ++i) {
    for (int j = 0; j < 8; ++j) {
      for (int plane = 0; plane < 2; ++plane) {
        const Eigen::Vector3d p = plane == 0 || coplanar
                                      ? Eigen::Vector3d(0.02 + 0.03 * i, 0.0, 0.02 + 0.03 * j)
                                      : Eigen::Vector3d(0.0, 0.02 + 0.03 * i, 0.02 + 0.03 * j);
        if (coplanar && plane == 1) continue;
        Eigen::Vector2d px;
        k.Project(cam_from_target * p, &px);
        char line[256];
        std::snprintf(line, sizeof(line), "cam0,0,p%d,%.9f,%.9f,%.9f,%.6f,%.6f\n", n++, p.x(),
                      p.y(), p.z(), px.x(), px.y());
        out << line;
      }
    }
  }
}

TEST_F(PlaneCli, Calibrate3dOnASurveyedTargetAndACoplanarOne) {
  std::ofstream(Path("rig.yaml")) << "cameras:\n  - id: cam0\n    image_size: [640, 480]\n";
  WritePoints(Path("points.csv"), false);
  auto run = RunPlumb("calibrate-3d --points " + Path("points.csv") + " --rig " + Path("rig.yaml") +
                      " --distortion k1k2 --out " + Path("c.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  auto calib = ReadCalibrationJson(Path("c.json"));
  ASSERT_TRUE(calib.ok());
  EXPECT_NEAR(calib->cameras[0].intrinsics.fx, 900.0, 1e-3);  // Pixels rounded to 1e-6.
  EXPECT_NEAR(calib->cameras[0].intrinsics.dist[0], -0.1, 1e-5);
  EXPECT_NE(calib->world_frame.find("target"), std::string::npos);

  WritePoints(Path("flat.csv"), true);
  auto flat = RunPlumb("calibrate-3d --points " + Path("flat.csv") + " --rig " + Path("rig.yaml") +
                       " --out " + Path("f.json"));
  EXPECT_EQ(flat.exit_code, 1);
  EXPECT_NE(flat.output.find("coplanar"), std::string::npos) << flat.output;
  EXPECT_NE(flat.output.find("camera 'cam0', view 0"), std::string::npos) << flat.output;
}

}  // namespace
}  // namespace plumb
