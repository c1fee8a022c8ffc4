// SPDX-License-Identifier: Apache-2.0
// End-to-end test of `plumb simulate`: the real binary renders a small room; its RIG.yaml and
// OBS.csv are read back with the real readers, the ground truth JSON agrees with them, the PNG
// frames and timestamps.csv are complete, `plumb track` on the frames finds the beads where the
// truth says, and bad input is refused with the file and key named.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>
#include <string>

#include "capture/file/recording_io.h"
#include "solver/io/calibration_json.h"
#include "solver/io/observations_csv.h"
#include "solver/io/rig_yaml.h"
#include "tests/cli_test_support.h"
#include "tests/truth_check.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;

using cli_test::PlumbBinary;
using cli_test::RunCommand;
using cli_test::RunPlumb;
using cli_test::RunResult;

constexpr const char* kRoom = R"(
seed: 7
cameras:
  count: 3
  image_size: [640, 480]
  focal_length_px: 650
  timing: {offset_spread_ms: 2}
  overrides:
    - {index: 2, id: side, image_size: [800, 600], fx: 800, fy: 800}
string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0], bead_radius_m: 0.015}
hangings:
  - {fixed_point_m: [0, 0, 2.5], duration_s: 1}
  - {fixed_point_m: [0.3, 0.2, 2.5], duration_s: 1}
observations: {noise_sigma_px: 0.5}
render: {distractors: {count: 0}}
)";

class SyntheticSimulateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("plumb_simulate_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    room_ = (dir_ / "room.yaml").string();
    std::ofstream(room_) << kRoom;
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path dir_;
  std::string room_;
};

TEST_F(SyntheticSimulateTest, WritesAConsistentRecording) {
  const fs::path out = dir_ / "out";
  const RunResult r =
      RunPlumb("simulate --room " + room_ + " --out " + out.string() + " --frames 20");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("would calibrate: 3 cameras from 20 instants"), std::string::npos)
      << r.output;

  StatusOr<Rig> rig = ReadRigYaml((out / "RIG.yaml").string());
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  ASSERT_EQ(rig->NumCameras(), 3);
  EXPECT_EQ(rig->cameras[2].id, "side");
  EXPECT_EQ(rig->cameras[2].width, 800);
  EXPECT_EQ(rig->string.bead_distances_m.size(), 4u);
  StatusOr<Dataset> exact = ReadDataset((out / "OBS.csv").string(), *rig);
  StatusOr<Dataset> noisy = ReadDataset((out / "OBS_noisy.csv").string(), *rig);
  ASSERT_TRUE(exact.ok()) << exact.status().ToString();
  ASSERT_TRUE(noisy.ok()) << noisy.status().ToString();
  EXPECT_GT(exact->points.size(), 20u * 3u * 3u);
  EXPECT_EQ(noisy->points.size(), exact->points.size());

  std::ifstream truth_file(out / "ground_truth.json");
  const nlohmann::json truth = nlohmann::json::parse(truth_file);
  ASSERT_EQ(truth["cameras"].size(), 3u);
  ASSERT_EQ(truth["instants"].size(), 20u);
  ASSERT_EQ(truth["fixed_points_world"].size(), 2u);
  EXPECT_EQ(truth["fixed_points_world"][0], nlohmann::json::array({0.0, 0.0, 0.0}));
  EXPECT_EQ(truth["cameras"][2]["K"][0][0], 800.0);
  // Camera 0 lies on +X of the world frame.
  EXPECT_NEAR(truth["cameras"][0]["center_world"][1].get<double>(), 0.0, 1e-9);
  int hanging_1 = 0;
  double noise_sq = 0.0;
  for (size_t i = 0; i < exact->points.size(); ++i) {
    const BeadPoint& p = exact->points[i];
    const std::string& id = rig->cameras[p.camera.value()].id;
    const nlohmann::json& cam = truth["instants"][p.instant.value()]["cameras"][id];
    EXPECT_TRUE(cam["visible"][p.bead].get<bool>());
    EXPECT_NEAR(cam["uv"][p.bead][0].get<double>(), p.uv.x(), 1e-9);
    EXPECT_NEAR(cam["uv"][p.bead][1].get<double>(), p.uv.y(), 1e-9);
    EXPECT_EQ(cam["timestamp_ns"].get<int64_t>(), p.time_ns);
    EXPECT_EQ(truth["instants"][p.instant.value()]["hanging"].get<int>(), p.hanging.value());
    hanging_1 += p.hanging.value() == 1;
    noise_sq += (noisy->points[i].uv - p.uv).squaredNorm();
  }
  EXPECT_GT(hanging_1, 0);
  // The noisy file carries the room's 0.5 px noise (within 5 standard errors of the estimate).
  const double n = 2.0 * exact->points.size();
  EXPECT_NEAR(std::sqrt(noise_sq / n), 0.5, 5.0 * 0.5 / std::sqrt(2.0 * n));

  for (const CameraInfo& c : rig->cameras) {
    int frames = 0;
    for (const auto& e : fs::directory_iterator(out / c.id)) {
      frames += e.path().extension() == ".png";
    }
    EXPECT_EQ(frames, 20) << c.id;
    const cv::Mat image = cv::imread((out / c.id / "000007.png").string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty()) << c.id;
    EXPECT_EQ(image.cols, c.width);
    EXPECT_EQ(image.rows, c.height);
    EXPECT_EQ(image.type(), CV_8UC1);
    std::ifstream stamps(out / c.id / "timestamps.csv");
    std::string line;
    std::getline(stamps, line);
    EXPECT_EQ(line, "frame,file,timestamp_ns");
    int rows = 0;
    while (std::getline(stamps, line)) ++rows;
    EXPECT_EQ(rows, 20);
  }
}

TEST_F(SyntheticSimulateTest, TrackerFindsTheBeadsWhereTheTruthSays) {
  // One hanging: `plumb track` estimates one fixed-point image per camera folder.
  std::string text = kRoom;
  const std::string second = "  - {fixed_point_m: [0.3, 0.2, 2.5], duration_s: 1}\n";
  text.erase(text.find(second), second.size());
  const std::string room = (dir_ / "one_hanging.yaml").string();
  std::ofstream(room) << text;
  const fs::path out = dir_ / "out";
  RunResult r = RunPlumb("simulate --room " + room + " --out " + out.string() + " --frames 10");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  if (RunPlumb("help").output.find("track") == std::string::npos) {
    GTEST_SKIP() << "this build has no `plumb track`";
  }
  r = RunPlumb(
      "track --input cam0=" + (out / "cam0").string() + " --input cam1=" + (out / "cam1").string() +
      " --input side=" + (out / "side").string() + " --rig " + (out / "RIG.yaml").string() +
      " --out " + (dir_ / "tracked.csv").string() + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  StatusOr<Rig> rig = ReadRigYaml((out / "RIG.yaml").string());
  ASSERT_TRUE(rig.ok());
  StatusOr<Dataset> exact = ReadDataset((out / "OBS.csv").string(), *rig);
  StatusOr<Dataset> tracked = ReadDataset((dir_ / "tracked.csv").string(), *rig);
  ASSERT_TRUE(exact.ok() && tracked.ok()) << tracked.status().ToString();
  std::map<std::tuple<int, int64_t, int>, Eigen::Vector2d> truth;
  for (const BeadPoint& p : exact->points) {
    truth[{p.camera.value(), p.instant.value(), p.bead}] = p.uv;
  }
  int matched = 0;
  std::vector<double> errors;
  for (const BeadPoint& p : tracked->points) {
    auto it = truth.find({p.camera.value(), p.instant.value(), p.bead});
    if (it == truth.end()) continue;
    errors.push_back((p.uv - it->second).norm());
    ++matched;
  }
  // Nearly every bead found and identified, at a fraction of a pixel (2 DN sensor noise).
  EXPECT_GE(matched, static_cast<int>(0.95 * exact->points.size()));
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.2);
}

// A free-running room: each camera exposes at its own phase (anywhere in the 100 ms period),
// stamps with its own latency (within +-8 ms), counts from its own start, reads its rows 25 us
// apart (rolling shutter) and exposes 2 ms. The truth names all of it; the stamps are the
// mid-exposure times of row 0 plus the latency; `plumb track` relates the frames through their
// times and finds every bead where the rolling-shutter truth says.
TEST_F(SyntheticSimulateTest, FreeRunningRollingShutterRoom) {
  const std::string room = (dir_ / "free.yaml").string();
  std::ofstream(room) << R"(
seed: 5
cameras:
  count: 3
  image_size: [640, 480]
  focal_length_px: 650
  exposure_us: 2000
  line_delay_us: 25
  timing: {phase: random, latency_spread_ms: 8, own_counters: true}
string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0], bead_radius_m: 0.015}
hangings:
  - {fixed_point_m: [0, 0, 2.5], duration_s: 2}
render: {distractors: {count: 0}}
)";
  const fs::path out = dir_ / "out";
  RunResult r =
      RunPlumb("simulate --room " + room + " --out " + out.string() + " --frames 20 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream truth_file(out / "ground_truth.json");
  const nlohmann::json truth = nlohmann::json::parse(truth_file);
  std::set<int64_t> starts, phases;
  for (const nlohmann::json& cam : truth["cameras"]) {
    EXPECT_EQ(cam["shutter"], "rolling");
    EXPECT_EQ(cam["line_delay_ns"].get<double>(), 25000.0);
    const int64_t bias = cam["timestamp_bias_ns"].get<int64_t>();
    EXPECT_LE(std::abs(bias), 8000000);
    EXPECT_EQ(cam["clock_offset_ns"].get<int64_t>(), -bias);
    EXPECT_LE(std::abs(cam["time_offset_ns"].get<int64_t>()), 50000000);
    phases.insert(cam["time_offset_ns"].get<int64_t>());
    starts.insert(cam["frame_counter_start"].get<int64_t>());
    // Each camera's timestamps.csv counts from its own start.
    const std::string id = cam["id"];
    StatusOr<std::vector<TimestampRow>> rows =
        ReadTimestampsCsv((out / id / "timestamps.csv").string());
    ASSERT_TRUE(rows.ok()) << rows.status().ToString();
    ASSERT_EQ(rows->size(), 20u);
    EXPECT_EQ(rows->front().frame, cam["frame_counter_start"].get<int64_t>());
    // The stamp is the mid-exposure time plus the latency.
    for (const nlohmann::json& instant : truth["instants"]) {
      const nlohmann::json& c = instant["cameras"][id];
      EXPECT_EQ(c["timestamp_ns"].get<int64_t>() - c["capture_time_ns"].get<int64_t>(), bias);
    }
  }
  EXPECT_EQ(starts.size(), 3u);
  EXPECT_EQ(phases.size(), 3u);

  r = RunPlumb("track --input cam0=" + (out / "cam0").string() + " --input cam1=" +
               (out / "cam1").string() + " --input cam2=" + (out / "cam2").string() + " --rig " +
               (out / "RIG.yaml").string() + " --out " + (dir_ / "tracked.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::printf("%s", r.output.c_str());
  StatusOr<Rig> rig = ReadRigYaml((out / "RIG.yaml").string());
  ASSERT_TRUE(rig.ok());
  StatusOr<Dataset> exact = ReadDataset((out / "OBS.csv").string(), *rig);
  StatusOr<Dataset> tracked = ReadDataset((dir_ / "tracked.csv").string(), *rig);
  ASSERT_TRUE(exact.ok() && tracked.ok()) << tracked.status().ToString();
  // The truth by (camera, frame time, bead): the tracked instants are not the simulation's.
  std::map<std::tuple<int, int64_t, int>, Eigen::Vector2d> by_time;
  for (const BeadPoint& p : exact->points) by_time[{p.camera.value(), p.time_ns, p.bead}] = p.uv;
  std::map<int64_t, std::pair<int64_t, int64_t>> span;  // Tracked instant -> time range.
  std::vector<double> errors;
  for (const BeadPoint& p : tracked->points) {
    const auto it = by_time.find({p.camera.value(), p.time_ns, p.bead});
    ASSERT_NE(it, by_time.end());
    errors.push_back((p.uv - it->second).norm());
    auto [s, fresh] = span.emplace(p.instant.value(), std::make_pair(p.time_ns, p.time_ns));
    s->second.first = std::min(s->second.first, p.time_ns);
    s->second.second = std::max(s->second.second, p.time_ns);
  }
  EXPECT_GE(errors.size(), static_cast<size_t>(0.95 * exact->points.size()));
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.2);
  EXPECT_LT(errors.back(), 1.0);
  for (const auto& [instant, range] : span) {
    EXPECT_LT(range.second - range.first, 100000000) << "instant " << instant;
  }
}

TEST_F(SyntheticSimulateTest, BadInputIsRefused) {
  std::ofstream(dir_ / "bad.yaml")
      << "cameras: {count: 2, image_size: [640, -1], focal_length_px: 500}\n"
         "string: {bead_distances_m: [0.3, 0.6]}\n";
  RunResult r = RunPlumb("simulate --room " + (dir_ / "bad.yaml").string() + " --out " +
                         (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("bad.yaml:1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("cameras.image_size"), std::string::npos) << r.output;
  r = RunPlumb("simulate --frames 3");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
  r = RunPlumb("simulate --out " + (dir_ / "o").string() + " --frames zero");
  EXPECT_EQ(r.exit_code, 2);
  r = RunPlumb("simulate --out " + (dir_ / "o").string() + " --format YUYV");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("PNG"), std::string::npos) << r.output;
  r = RunPlumb("simulate --room /nonexistent.yaml --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("/nonexistent.yaml"), std::string::npos) << r.output;
}

TEST_F(SyntheticSimulateTest, GeometryOnlyAndDeterministic) {
  const std::string a = (dir_ / "a").string(), b = (dir_ / "b").string();
  ASSERT_EQ(
      RunPlumb("simulate --room " + room_ + " --out " + a + " --frames 30 --no-images --quiet")
          .exit_code,
      0);
  ASSERT_EQ(
      RunPlumb("simulate --room " + room_ + " --out " + b + " --frames 30 --no-images --quiet")
          .exit_code,
      0);
  auto read = [](const fs::path& p) {
    std::ifstream f(p);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  };
  EXPECT_EQ(read(fs::path(a) / "OBS_noisy.csv"), read(fs::path(b) / "OBS_noisy.csv"));
  EXPECT_FALSE(fs::exists(fs::path(a) / "cam0" / "000000.png"));
  const std::string c = (dir_ / "c").string();
  ASSERT_EQ(RunPlumb("simulate --room " + room_ + " --out " + c +
                     " --frames 30 --no-images --quiet --seed 8")
                .exit_code,
            0);
  EXPECT_NE(read(fs::path(a) / "OBS.csv"), read(fs::path(c) / "OBS.csv"));
}

constexpr const char* kWandRoom = R"(
seed: 3
cameras:
  count: 5
  image_size: [800, 600]
  focal_length_px: 650
  ring_radius_m: 2.5
  ring_height_m: 2.0
  distortion: [-0.08, 0.02, 0, 0, 0]
string: {bead_distances_m: [0, 0.2, 0.5], motion: free}
hangings:
  - {duration_s: 30, volume_center_m: [0, 0, 1.1], volume_half_size_m: [0.6, 0.6, 0.4]}
observations: {noise_sigma_px: 0.3}
)";

// A hand-held wand: `plumb simulate` writes a RIG.yaml with string.motion: free, and `plumb
// solve` recovers the room from its noisy OBS.csv (exact geometry + 0.3 px noise): against
// ground_truth.json, intrinsics and poses relative to camera 0 within 6 reported sigmas plus
// small floors (0.1 % focal, 0.5 px, 0.05 deg, 3 mm; tests/truth_check.h). The metric scale comes
// from the wand's bead distances. A mirrored, swapped or mis-scaled camera misses by far.
TEST_F(SyntheticSimulateTest, WandRoomIsSolvedFromItsRecording) {
  std::ofstream(room_) << kWandRoom;
  const fs::path out = dir_ / "wand";
  RunResult r =
      RunPlumb("simulate --room " + room_ + " --out " + out.string() + " --frames 300 --no-images");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("wand (free) motion"), std::string::npos) << r.output;
  StatusOr<Rig> rig = ReadRigYaml((out / "RIG.yaml").string());
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  EXPECT_EQ(rig->string.motion, StringMotion::kFree);

  const std::string calib = (out / "CALIB.json").string();
  r = RunPlumb("solve --observations " + (out / "OBS_noisy.csv").string() + " --rig " +
               (out / "RIG.yaml").string() + " --out " + calib + " --synchronized");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  StatusOr<Calibration> c = ReadCalibrationJson(calib);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  std::ifstream truth(out / "ground_truth.json");
  truth_check::ExpectMatchesTruth(*c, nlohmann::json::parse(truth), truth_check::Floors{},
                                  "wand room");
}

}  // namespace
}  // namespace plumb
