// SPDX-License-Identifier: Apache-2.0
// End-to-end test of `plumb track`: the real binary on folders of PNG frames (8-bit grey,
// colour, 16-bit, different sizes per camera, frames without the string), checked against the
// known bead positions through the real OBS.csv reader; and its errors on bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <string>
#include <tuple>

#include "capture/file/recording_io.h"
#include "solver/io/observations_csv.h"
#include "solver/io/rig_yaml.h"
#include "solver/tracker/tracker_test_util.h"
#include "tests/cli_test_support.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;
using tracker::testing::SwingScene;

using cli_test::PlumbBinary;
using cli_test::RunCommand;
using cli_test::RunPlumb;
using cli_test::RunResult;

class TrackerCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("plumb_tracker_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes `frames` frames of `scene` into dir/name as PNG of the given kind.
  void WriteFolder(const std::string& name, const SwingScene& scene, int frames,
                   const std::string& kind, int blank_every = 0) {
    const fs::path folder = dir_ / name;
    fs::create_directories(folder);
    for (int f = 0; f < frames; ++f) {
      tracker::testing::Canvas canvas =
          (blank_every > 0 && f % blank_every == blank_every - 1)
              ? tracker::testing::Canvas(scene.width, scene.height,
                                         {scene.background, scene.background, scene.background})
              : scene.Draw(f);
      cv::Mat img;
      if (kind == "grey") {
        const Frame fr = canvas.Mono8(2.0, f);
        img = cv::Mat(scene.height, scene.width, CV_8UC1, const_cast<uint8_t*>(fr.image.data))
                  .clone();
      } else if (kind == "colour") {
        const Frame fr = canvas.Rgb8(2.0, f, /*bgr=*/true);
        img = cv::Mat(scene.height, scene.width, CV_8UC3, const_cast<uint8_t*>(fr.image.data))
                  .clone();
      } else {
        const Frame fr = canvas.Mono16(2.0, f);
        img = cv::Mat(scene.height, scene.width, CV_16UC1, const_cast<uint8_t*>(fr.image.data))
                  .clone();
      }
      char file[32];
      std::snprintf(file, sizeof(file), "frame_%d.png", f);  // Not zero-padded: natural order.
      ASSERT_TRUE(cv::imwrite((folder / file).string(), img));
    }
  }

  std::string WriteRig(const std::vector<std::pair<std::string, SwingScene>>& cams,
                       const std::string& extra = "") {
    Rig rig;
    rig.string.bead_distances_m = cams.front().second.distances_m;
    for (const auto& [id, scene] : cams) rig.cameras.push_back({id, scene.width, scene.height});
    std::string path = (dir_ / "RIG.yaml").string();
    std::ofstream(path) << RigToYaml(rig) << extra;
    return path;
  }

  fs::path dir_;
};

TEST_F(TrackerCliTest, TracksGreyColourAndSixteenBitFoldersOfDifferentSizes) {
  SwingScene a;  // 640x480 grey, with frames where the string is absent.
  SwingScene b;
  b.width = 800;
  b.height = 600;
  b.fixed_point = {420, 50};
  b.amplitude_rad = 0.4;
  b.distractors = true;
  SwingScene c;
  c.width = 512;
  c.height = 512;
  c.fixed_point = {250, 20};
  c.pixels_per_m = 330;
  const int frames = 40;
  WriteFolder("cam_a", a, frames, "grey", /*blank_every=*/10);
  WriteFolder("cam_b", b, frames, "colour");
  WriteFolder("cam_c", c, frames, "16bit");
  const std::string rig = WriteRig({{"a", a}, {"b", b}, {"c", c}});
  const std::string out = (dir_ / "OBS.csv").string();
  const RunResult r = RunPlumb(
      "track --input a=" + (dir_ / "cam_a").string() + " --input b=" + (dir_ / "cam_b").string() +
      " --input c=" + (dir_ / "cam_c").string() + " --rig " + rig + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::printf("%s", r.output.c_str());

  StatusOr<Rig> parsed_rig = ReadRigYaml(rig);
  ASSERT_TRUE(parsed_rig.ok());
  StatusOr<ObservationsCsvReadResult> obs = ReadObservationsCsv(out, *parsed_rig);
  ASSERT_TRUE(obs.ok()) << obs.status().ToString();
  const SwingScene* scenes[3] = {&a, &b, &c};
  int counts[3] = {0, 0, 0};
  int wrong = 0;
  double sum_sq = 0;
  for (const BeadPoint& p : obs->points) {
    const int cam = p.camera.value();
    const int f = static_cast<int>(p.instant.value());
    ASSERT_GE(f, 0);
    ASSERT_LT(f, frames);
    if (cam == 0) {
      EXPECT_NE(f % 10, 9) << "a bead reported in a blank frame";
    }
    const double err = (p.uv - scenes[cam]->Truth(f)[p.bead].first).norm();
    wrong += err > 1.0;
    sum_sq += err * err;
    ++counts[cam];
  }
  EXPECT_EQ(wrong, 0);
  const int beads = static_cast<int>(a.distances_m.size());
  const int unblanked_frames = frames - frames / 10;  // Camera 0's frames f % 10 == 9 are blank.
  EXPECT_GE(counts[0], unblanked_frames * beads * 0.97);
  EXPECT_GE(counts[1], frames * beads * 0.97);
  EXPECT_GE(counts[2], frames * beads * 0.97);
  EXPECT_LT(std::sqrt(sum_sq / (2.0 * obs->points.size())), 0.05);
}

// `plumb simulate` renders a room (the real renderer: perspective, lens distortion, motion
// blur, textured background, distractors, occluding bars, dropped frames), `plumb track` tracks
// its folders, and the result is compared with the exact OBS.csv of the simulation: no wrong
// index, sub-0.05 px RMS, the missed rate printed (beads cut by a bar's edge are refused on
// purpose) and bounded, the hanging column equal to the truth's.
struct Comparison {
  int64_t reported = 0, wrong = 0, missed = 0, truth = 0, hanging_wrong = 0;
  double sum_sq = 0;
  double Rms() const {
    return reported > wrong ? std::sqrt(sum_sq / (2.0 * (reported - wrong))) : 0;
  }
  double MissRate() const { return truth ? static_cast<double>(missed) / truth : 0; }
};

class TrackerCliSimulateTest : public TrackerCliTest {
 protected:
  // Simulates `room_yaml` with `frames` instants and tracks every camera; instants in `skip`
  // are not compared.
  Comparison SimulateAndTrack(const std::string& room_yaml, int frames,
                              const std::set<int64_t>& skip = {}) {
    Comparison c;
    const fs::path room = dir_ / "room.yaml";
    std::ofstream(room) << room_yaml;
    const fs::path sim = dir_ / "sim";
    RunResult r = RunPlumb("simulate --room " + room.string() + " --out " + sim.string() +
                           " --frames " + std::to_string(frames) + " --quiet");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    StatusOr<Rig> rig = ReadRigYaml((sim / "RIG.yaml").string());
    EXPECT_TRUE(rig.ok()) << rig.status().ToString();
    if (r.exit_code != 0 || !rig.ok()) return c;
    std::string inputs;
    for (const CameraInfo& cam : rig->cameras) {
      inputs += " --input " + cam.id + "=" + (sim / cam.id).string();
    }
    const std::string out = (dir_ / "tracked.csv").string();
    r = RunPlumb("track" + inputs + " --rig " + (sim / "RIG.yaml").string() + " --out " + out);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    std::printf("%s", r.output.c_str());
    StatusOr<ObservationsCsvReadResult> truth =
        ReadObservationsCsv((sim / "OBS.csv").string(), *rig);
    StatusOr<ObservationsCsvReadResult> got = ReadObservationsCsv(out, *rig);
    EXPECT_TRUE(truth.ok() && got.ok());
    if (!truth.ok() || !got.ok()) return c;
    std::map<std::tuple<int, int64_t, int>, const BeadPoint*> by_key;
    for (const BeadPoint& p : truth->points) {
      if (skip.count(p.instant.value())) continue;
      by_key[{p.camera.value(), p.instant.value(), p.bead}] = &p;
      ++c.truth;
    }
    int64_t matched = 0;
    for (const BeadPoint& p : got->points) {
      if (skip.count(p.instant.value())) continue;
      ++c.reported;
      const auto it = by_key.find({p.camera.value(), p.instant.value(), p.bead});
      if (it == by_key.end() || (p.uv - it->second->uv).norm() > 1.0) {
        ++c.wrong;
        ADD_FAILURE() << "wrong: camera " << rig->cameras[p.camera.value()].id << " instant "
                      << p.instant.value() << " bead " << p.bead << " at " << p.uv.transpose();
        continue;
      }
      ++matched;
      c.sum_sq += (p.uv - it->second->uv).squaredNorm();
      c.hanging_wrong += p.hanging != it->second->hanging;
      c.hanging_wrong += p.time_ns != it->second->time_ns;
    }
    c.missed = c.truth - matched;
    std::printf("reported %lld, wrong %lld, missed %lld of %lld (%.4f), rms %.4f px\n",
                static_cast<long long>(c.reported), static_cast<long long>(c.wrong),
                static_cast<long long>(c.missed), static_cast<long long>(c.truth), c.MissRate(),
                c.Rms());
    return c;
  }
};

TEST_F(TrackerCliSimulateTest, DefaultRoomWithDistractorsAndOccluders) {
  // The default room (1280x1024 MONO8, 4 beads), two of its cameras, three distractors and a
  // bar per camera.
  const Comparison c = SimulateAndTrack(
      "cameras: {count: 2, image_size: [1280, 1024], focal_length_px: 1300}\n"
      "string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}\n"
      "hangings: [{fixed_point_m: [0, 0, 2.5], duration_s: 30}]\n"
      "render: {distractors: {count: 3}, occluders: {count: 1}}\n",
      30);
  EXPECT_EQ(c.wrong, 0);
  EXPECT_GT(c.truth, 30 * 2 * 3);
  EXPECT_LT(c.Rms(), 0.05);
  EXPECT_LT(c.MissRate(), 0.1);
  EXPECT_EQ(c.hanging_wrong, 0);
}

TEST_F(TrackerCliSimulateTest, ColourLabRoomWithDroppedFrames) {
  // capture/synthetic/rooms/lab_rgb.yaml with two of its six cameras (one of them 640x480):
  // RGB8 frames, orange beads, a visible bead at the fixed point, lamps, a pole, dropped frames
  // (the folders' timestamps.csv give the instants).
  const Comparison c = SimulateAndTrack(R"(seed: 11
cameras:
  count: 2
  image_size: [1280, 1024]
  focal_length_px: 1250
  ring_radius_m: 2.3
  ring_height_m: 2.0
  exposure_us: 5000
  timing: {offset_spread_ms: 8, capture_jitter_ms: 0.2, timestamp_jitter_ms: 0.5,
           drop_probability: 0.05}
  overrides:
    - {index: 1, image_size: [640, 480], fx: 620, fy: 620}
string:
  bead_distances_m: [0, 0.3, 0.6, 0.9, 1.2]
  bead_radius_m: 0.015
hangings:
  - {fixed_point_m: [0.1, 0.2, 2.6], duration_s: 40}
motion: {push_rate_hz: 0.25}
render:
  pixel_format: RGB8
  background_tint: [0.9, 1.0, 0.8]
  bead_color: [1.0, 0.55, 0.1]
  read_noise_dn: 3
  shot_noise_gain: 0.2
  distractors: {count: 2, radius_px: [10, 30], level: 255}
  occluders: {count: 1, width_px: [15, 40], level: 20}
)",
                                        22);
  EXPECT_EQ(c.wrong, 0);
  EXPECT_GT(c.truth, 22 * 2 * 3);
  EXPECT_LT(c.Rms(), 0.05);
  EXPECT_LT(c.MissRate(), 0.1);
  EXPECT_EQ(c.hanging_wrong, 0);
}

TEST_F(TrackerCliSimulateTest, ReHungStringGetsTheHangingColumn) {
  // Two hangings; the simulation's exposure of the first instant of the second hanging still
  // shows the first string (its blur samples span the change), so that instant is not compared.
  const std::string room =
      "cameras: {count: 2, image_size: [640, 480], focal_length_px: 650}\n"
      "string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}\n"
      "hangings:\n"
      "  - {fixed_point_m: [0, 0, 2.5], duration_s: 4}\n"
      "  - {fixed_point_m: [0.4, -0.3, 2.45], duration_s: 4}\n";
  const Comparison c = SimulateAndTrack(room, 80, {40});
  EXPECT_EQ(c.wrong, 0);
  EXPECT_LT(c.Rms(), 0.05);
  EXPECT_LT(c.MissRate(), 0.05);  // The change of fixed point costs (almost) no frame.
  EXPECT_EQ(c.hanging_wrong, 0);
}

// Free-running cameras: each counts its frames from anywhere (1000 and 7) and stamps them with
// its own phase (5 ms) and latency (+6 ms on the second camera's clock), with dropped frames.
// Instants come from the times: every instant's rows are within a frame period of each other,
// each instant is one instant of the simulation, and both cameras share most instants (with the
// frame counters as instants they would share none).
TEST_F(TrackerCliTest, FreeRunningCamerasAreGroupedByTime) {
  const fs::path room = dir_ / "room.yaml";
  std::ofstream(room) << "cameras:\n"
                         "  count: 2\n"
                         "  image_size: [640, 480]\n"
                         "  focal_length_px: 650\n"
                         "  timing: {drop_probability: 0.05}\n"
                         "  overrides: [{index: 1, offset_ms: 5}]\n"
                         "string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}\n"
                         "hangings: [{fixed_point_m: [0, 0, 2.5], duration_s: 30}]\n"
                         "sampling: {instant_rate_hz: 30}\n";
  const fs::path sim = dir_ / "sim";
  RunResult r = RunPlumb("simulate --room " + room.string() + " --out " + sim.string() +
                         " --frames 40 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  StatusOr<Rig> rig = ReadRigYaml((sim / "RIG.yaml").string());
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  ASSERT_EQ(rig->cameras.size(), 2u);
  const int64_t counter_start[2] = {1000, 7};
  const int64_t latency_ns[2] = {0, 6000000};
  for (int c = 0; c < 2; ++c) {
    const std::string csv = (sim / rig->cameras[c].id / "timestamps.csv").string();
    StatusOr<std::vector<TimestampRow>> rows = ReadTimestampsCsv(csv);
    ASSERT_TRUE(rows.ok()) << rows.status().ToString();
    for (TimestampRow& row : *rows) {
      row.frame += counter_start[c];
      row.timestamp_ns += latency_ns[c];
    }
    ASSERT_TRUE(WriteTimestampsCsv(csv, *rows).ok());
  }
  const std::string out = (dir_ / "tracked.csv").string();
  r = RunPlumb("track --input " + rig->cameras[0].id + "=" + (sim / rig->cameras[0].id).string() +
               " --input " + rig->cameras[1].id + "=" + (sim / rig->cameras[1].id).string() +
               " --rig " + (sim / "RIG.yaml").string() + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::printf("%s", r.output.c_str());
  StatusOr<ObservationsCsvReadResult> truth = ReadObservationsCsv((sim / "OBS.csv").string(), *rig);
  StatusOr<ObservationsCsvReadResult> got = ReadObservationsCsv(out, *rig);
  ASSERT_TRUE(truth.ok() && got.ok());
  // The simulation's instant of each camera's frame, by the frame's (restamped) time.
  std::map<std::pair<int, int64_t>, int64_t> truth_instant;
  std::map<std::tuple<int, int64_t, int>, Eigen::Vector2d> truth_uv;
  for (const BeadPoint& p : truth->points) {
    const int c = p.camera.value();
    truth_instant[{c, p.time_ns + latency_ns[c]}] = p.instant.value();
    truth_uv[{c, p.instant.value(), p.bead}] = p.uv;
  }
  const double period_ns = 1e9 / 30;
  std::map<int64_t, std::set<int64_t>> sim_instants_of;  // Tracked instant -> simulation's.
  std::map<int64_t, std::pair<int64_t, int64_t>> time_range;
  std::map<int64_t, std::set<int>> cameras_of;
  int wrong = 0;
  for (const BeadPoint& p : got->points) {
    const int c = p.camera.value();
    const auto it = truth_instant.find({c, p.time_ns});
    ASSERT_NE(it, truth_instant.end()) << "camera " << c << " time " << p.time_ns;
    sim_instants_of[p.instant.value()].insert(it->second);
    wrong += (p.uv - truth_uv.at({c, it->second, p.bead})).norm() > 1.0;
    auto [range, fresh] =
        time_range.emplace(p.instant.value(), std::make_pair(p.time_ns, p.time_ns));
    range->second.first = std::min(range->second.first, p.time_ns);
    range->second.second = std::max(range->second.second, p.time_ns);
    cameras_of[p.instant.value()].insert(c);
  }
  EXPECT_EQ(wrong, 0);
  int shared = 0;
  for (const auto& [instant, sims] : sim_instants_of) {
    EXPECT_EQ(sims.size(), 1u) << "instant " << instant << " mixes frames of different instants";
    const auto& [lo, hi] = time_range.at(instant);
    EXPECT_LT(hi - lo, period_ns) << "instant " << instant;
    shared += cameras_of.at(instant).size() == 2;
  }
  // Both cameras see the string at every instant; 5 % of frames are dropped per camera.
  EXPECT_GE(shared, 0.8 * 40) << r.output;
}

// Times that cannot relate the cameras' frames are refused, naming the camera and the frame.
TEST_F(TrackerCliTest, FrameTimesThatCannotBeRelatedFailClearly) {
  SwingScene a;
  const int frames = 6;
  WriteFolder("cam0", a, frames, "grey");
  WriteFolder("cam1", a, frames, "grey");
  const std::string rig = WriteRig({{"cam0", a}, {"cam1", a}});
  const std::string out = (dir_ / "OBS.csv").string();
  const std::string base = "track --input cam0=" + (dir_ / "cam0").string() +
                           " --input cam1=" + (dir_ / "cam1").string() + " --rig " + rig +
                           " --out " + out;
  auto write_times = [&](const std::string& camera, const std::vector<int64_t>& ms) {
    std::ofstream csv(dir_ / camera / "timestamps.csv");
    csv << "timestamp_ns\n";
    for (int64_t t : ms) csv << t * 1000000 << "\n";
  };
  // Without timestamps anywhere: the synchronized assumption (frame index = instant).
  RunResult r = RunPlumb(base);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("by frame index"), std::string::npos) << r.output;
  // One folder timed, the other not.
  write_times("cam1", {0, 100, 200, 300, 400, 500});
  r = RunPlumb(base);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("camera 'cam0'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("no timestamps.csv"), std::string::npos) << r.output;
  // A repeated time.
  write_times("cam0", {10, 110, 210, 210, 410, 510});
  r = RunPlumb(base);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("camera 'cam0'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frame 3 at 210000000 ns repeats the time of frame 2"), std::string::npos)
      << r.output;
  // A clock that jumps 5 s forward between two consecutive frames.
  write_times("cam0", {10, 110, 210, 310, 5410, 5510});
  r = RunPlumb(base);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("camera 'cam0'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("clock jumps by 5.000 s at frame 4"), std::string::npos) << r.output;
  // Good times: both cameras on every instant.
  write_times("cam0", {10, 110, 210, 310, 410, 510});
  r = RunPlumb(base);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("frame period 100.000 ms); 6 frames of the other cameras on its "
                          "instants, 0 on instants of their own"),
            std::string::npos)
      << r.output;
}

TEST_F(TrackerCliTest, TrackerSectionAndFlagsApply) {
  SwingScene a;
  WriteFolder("cam", a, 20, "grey");
  // A threshold above the beads finds nothing; the flag overrides the file.
  const std::string rig = WriteRig({{"cam0", a}}, "tracker:\n  threshold: 250\n");
  const std::string out = (dir_ / "OBS.csv").string();
  const std::string base =
      "track --input cam0=" + (dir_ / "cam").string() + " --rig " + rig + " --out " + out;
  RunResult r = RunPlumb(base);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  StatusOr<Rig> parsed = ReadRigYaml(rig);
  ASSERT_TRUE(parsed.ok());
  EXPECT_TRUE(ReadObservationsCsv(out, *parsed)->points.empty());
  r = RunPlumb(base + " --threshold 0 --tracker localization=centroid");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_GT(ReadObservationsCsv(out, *parsed)->points.size(), 20u * 4);
}

TEST_F(TrackerCliTest, BadInputFailsClearly) {
  SwingScene a;
  WriteFolder("cam", a, 3, "grey");
  const std::string rig = WriteRig({{"cam0", a}});
  const std::string out = (dir_ / "OBS.csv").string();
  const std::string in = " --input cam0=" + (dir_ / "cam").string();
  struct Case {
    std::string args;
    int code;
    std::string message;
  };
  fs::create_directories(dir_ / "cam_bad");
  std::ofstream(dir_ / "cam_bad" / "000.png") << "not a png";
  fs::create_directories(dir_ / "empty");
  std::ofstream(dir_ / "badrig.yaml") << "string: {bead_distances_m: [0.5, 0.2]}\n";
  const std::vector<Case> cases = {
      {"track" + in + " --rig " + rig, 2, "required"},
      {"track --input cam0 --rig " + rig + " --out " + out, 2, "CAMID=FOLDER"},
      {"track --input cam9=" + (dir_ / "cam").string() + " --rig " + rig + " --out " + out, 1,
       "camera 'cam9' is not in"},
      {"track --input cam0=" + (dir_ / "missing").string() + " --rig " + rig + " --out " + out, 1,
       "does not exist"},
      {"track --input cam0=" + (dir_ / "empty").string() + " --rig " + rig + " --out " + out, 1,
       "no PNG"},
      {"track --input cam0=" + (dir_ / "cam_bad").string() + " --rig " + rig + " --out " + out, 1,
       "cannot read PNG"},
      {"track" + in + " --rig " + (dir_ / "nope.yaml").string() + " --out " + out, 1, "nope.yaml"},
      {"track" + in + " --rig " + (dir_ / "badrig.yaml").string() + " --out " + out, 1,
       "badrig.yaml"},
      {"track" + in + " --rig " + rig + " --out " + out + " --tracker min_area_px=x", 1,
       "min_area_px"},
      {"track" + in + " --rig " + rig + " --out " + out + " --polarity purple", 1, "purple"},
      {"track" + in + " --rig " + rig + " --out " + (dir_ / "no" / "dir" / "O.csv").string(), 1,
       "O.csv"},
      {"track" + in + in + " --rig " + rig + " --out " + out, 2, "twice"},
  };
  for (const Case& c : cases) {
    const RunResult r = RunPlumb(c.args);
    EXPECT_EQ(r.exit_code, c.code) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << "\n" << r.output;
  }
}

}  // namespace
}  // namespace plumb
