// SPDX-License-Identifier: Apache-2.0
// End-to-end test of `plumb solve` with one camera: the real binary on OBS.csv + RIG.yaml files
// (simulated with the scene of Zhang (2004), §2.5.7), CALIB.json read back by the solver's reader
// and by Python's strict JSON parser, the tolerated variations of the input files, and every bad
// input the offline contract names (exit status 1 and a message naming the problem; 2 for usage).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "solver/io/calibration_json.h"
#include "solver/io/observations_csv.h"
#include "solver/io/rig_yaml.h"
#include "solver/math/constants.h"
#include "solver/zhang1d/zhang1d.h"
#include "solver/zhang1d/zhang1d_simulation.h"
#include "tests/cli_test_support.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;

using cli_test::PlumbBinary;
using cli_test::RunCommand;
using cli_test::RunPlumb;
using cli_test::RunResult;

class PlumbSolveCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(PlumbBinary())) << "build the plumb target first: " << PlumbBinary();
    dir_ = fs::temp_directory_path() /
           ("plumb_solve_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  void WriteFile(const std::string& name, const std::string& text) const {
    std::ofstream(Path(name), std::ios::binary) << text;
  }
  std::string ReadFile(const std::string& name) const {
    std::ifstream in(Path(name), std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

  // Writes obs.csv and rig.yaml of a Zhang (2004) scene seen by camera `id`.
  Zhang2004Scene WriteScene(const Zhang2004SceneOptions& so, uint64_t seed,
                            const std::string& id = "cam0") {
    Zhang2004Scene scene = SimulateZhang2004Scene(so, seed);
    Dataset d;
    d.rig.cameras = {{id, so.width, so.height}};
    d.rig.string.bead_distances_m = so.bead_distances_m;
    for (const StringObservation& o : scene.input.observations) {
      for (size_t k = 0; k < o.beads.size(); ++k) {
        BeadPoint p;
        p.instant = o.instant;
        p.bead = o.beads[k];
        p.uv = o.uv[k];
        d.points.push_back(p);
      }
    }
    EXPECT_TRUE(WriteObservationsCsv(Path("obs.csv"), d).ok());
    EXPECT_TRUE(WriteRigYaml(Path("rig.yaml"), d.rig).ok());
    return scene;
  }

  RunResult Solve(const std::string& extra = "") const {
    return RunCommand(PlumbBinary() + " solve --observations " + Path("obs.csv") + " --rig " +
                      Path("rig.yaml") + " --out " + Path("calib.json") + " " + extra);
  }

  // Runs solve and expects failure with `fragment` in the output and no CALIB.json.
  void ExpectFailure(const std::string& fragment, int exit_code = 1,
                     const std::string& extra = "") const {
    fs::remove(Path("calib.json"));
    const RunResult r = Solve(extra);
    EXPECT_EQ(r.exit_code, exit_code) << r.output;
    EXPECT_NE(r.output.find(fragment), std::string::npos) << "output lacks '" << fragment << "':\n"
                                                          << r.output;
    EXPECT_FALSE(fs::exists(Path("calib.json")));
  }

  fs::path dir_;
};

void ExpectWithin4Sigma(const CameraCalibration& cam, const CameraIntrinsics& truth) {
  const auto est = cam.intrinsics.IntrinsicParams();
  const auto tru = truth.IntrinsicParams();
  for (int p = 0; p < kNumIntrinsicParams; ++p) {
    EXPECT_GT(cam.intrinsics_stddev[p], 0.0) << p;
    EXPECT_LT(std::abs(est[p] - tru[p]), 4.0 * cam.intrinsics_stddev[p]) << "parameter " << p;
  }
}

TEST_F(PlumbSolveCli, CalibratesVisibleAndHiddenFixedPoint) {
  for (const std::vector<double>& distances :
       {std::vector<double>{0.0, 0.35, 0.7}, std::vector<double>{0.2, 0.45, 0.7, 0.9}}) {
    Zhang2004SceneOptions so;
    so.noise_px = 0.5;
    so.bead_distances_m = distances;
    WriteScene(so, 3);
    const RunResult r = Solve();
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("camera cam0 (640x480): calibrated"), std::string::npos) << r.output;
    auto calib = ReadCalibrationJson(Path("calib.json"));
    ASSERT_TRUE(calib.ok()) << calib.status().ToString();
    ASSERT_EQ(calib->cameras.size(), 1u);
    const CameraCalibration& cam = calib->cameras[0];
    EXPECT_EQ(cam.camera.id, "cam0");
    ExpectWithin4Sigma(cam, so.camera);
    EXPECT_EQ(cam.cam_from_world.RotationMatrix(), Eigen::Matrix3d::Identity());
    EXPECT_EQ(cam.cam_from_world.translation, Eigen::Vector3d::Zero());
    ASSERT_EQ(calib->fixed_points_world.size(), 1u);
    EXPECT_LT((calib->fixed_points_world[0] - so.fixed_point_in_cam).norm(), 0.02);
    EXPECT_TRUE(std::isnan(calib->bead_spacing_error_pct));
    // Per point: two coordinates of sd 0.5 give about 0.5 sqrt(2).
    EXPECT_GT(calib->rms_px, 0.2 * std::sqrt(2.0));
    EXPECT_LT(calib->rms_px, 0.6 * std::sqrt(2.0));
    // A pinhole camera: the default model selection estimates no distortion.
    EXPECT_EQ(cam.distortion_model, "none") << cam.distortion_selection;
    EXPECT_EQ(cam.intrinsics.dist, (std::array<double, kNumDistortionParams>{}));
  }
}

// The simulated default room's cam0 (k1 = -0.147): with one camera in RIG.yaml the default
// estimates its distortion and every intrinsic lands within 4 of its reported sigmas; the
// pinhole model would put cy tens of sigmas off with a confident standard deviation.
TEST_F(PlumbSolveCli, DefaultEstimatesTheDistortionOfASimulatedLens) {
  const RunResult sim = RunCommand(PlumbBinary() + " simulate --out " + Path("room") +
                                   " --frames 300 --no-images --quiet");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const nlohmann::json truth = nlohmann::json::parse(ReadFile("room/ground_truth.json"));
  const nlohmann::json& cam0 = truth["cameras"][0];
  ASSERT_EQ(cam0["id"], "cam0");
  ASSERT_LT(cam0["dist"][0].get<double>(), -0.05);  // A visible lens distortion.
  // Keep cam0 only: the rig and its noisy observations.
  std::istringstream obs(ReadFile("room/OBS_noisy.csv"));
  std::string line, text;
  std::getline(obs, line);
  text = line + "\n";
  while (std::getline(obs, line)) {
    if (line.rfind("cam0,", 0) == 0) text += line + "\n";
  }
  WriteFile("obs.csv", text);
  const int w = cam0["image_size"][0], h = cam0["image_size"][1];
  std::string distances;
  for (const auto& d : truth["string"]["bead_distances_m"]) {
    distances += (distances.empty() ? "" : ", ") + nlohmann::json(d).dump();
  }
  WriteFile("rig.yaml", "string:\n  bead_distances_m: [" + distances +
                            "]\ncameras:\n  - id: cam0\n    image_size: [" + std::to_string(w) +
                            ", " + std::to_string(h) + "]\n");
  CameraIntrinsics k;
  k.fx = cam0["K"][0][0];
  k.skew = cam0["K"][0][1];
  k.cx = cam0["K"][0][2];
  k.fy = cam0["K"][1][1];
  k.cy = cam0["K"][1][2];

  const RunResult r = Solve("--verbose");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("distortion model: selected"), std::string::npos) << r.output;
  auto calib = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(calib.ok()) << calib.status().ToString();
  const CameraCalibration& cam = calib->cameras[0];
  EXPECT_NE(cam.distortion_model, "none") << cam.distortion_selection;
  EXPECT_NE(cam.distortion_selection.find("selected " + cam.distortion_model), std::string::npos);
  ExpectWithin4Sigma(cam, k);
  EXPECT_LT(std::abs(cam.intrinsics.dist[kK1] - cam0["dist"][0].get<double>()),
            4.0 * cam.distortion_stddev[kK1] + 0.01);

  // The pinhole model, asked for explicitly, is the confident wrong answer.
  ASSERT_EQ(Solve("--distortion none").exit_code, 0);
  auto pinhole = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(pinhole.ok());
  const CameraCalibration& p = pinhole->cameras[0];
  EXPECT_EQ(p.distortion_model, "none");
  EXPECT_EQ(p.distortion_selection, "fixed by the options");
  EXPECT_GT(std::abs(p.intrinsics.cy - k.cy), 8.0 * p.intrinsics_stddev[kCy]);
}

// Any valid input of the contract: 8 beads along a hidden fixed point, each instant showing a
// random subset of 2..8 of them, sparse and negative instant numbers, a few gross outlier beads;
// and a visible fixed point with 5 beads.
TEST_F(PlumbSolveCli, ToleratesAnyValidObservations) {
  for (const std::vector<double>& distances :
       {std::vector<double>{0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8},
        std::vector<double>{0.0, 0.15, 0.3, 0.5, 0.7}}) {
    Zhang2004SceneOptions so;
    so.noise_px = 0.5;
    so.num_instants = 150;
    so.bead_distances_m = distances;
    const Zhang2004Scene scene = SimulateZhang2004Scene(so, 12);
    std::mt19937 rng(13);
    std::uniform_int_distribution<int> count(2, static_cast<int>(distances.size()));
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::string text = "camera,instant,bead,u,v\n";
    int outliers = 0, two_bead_instants = 0;
    for (const StringObservation& o : scene.input.observations) {
      std::vector<int> order(o.beads.size());
      for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
      std::shuffle(order.begin(), order.end(), rng);
      const int shown = count(rng);
      two_bead_instants += shown == 2 ? 1 : 0;
      const long long instant = -5000 + 7919LL * o.instant.value();
      for (int j = 0; j < shown; ++j) {
        const int k = order[j];
        Eigen::Vector2d uv = o.uv[k];
        if (unit(rng) < 0.01) {
          uv += Eigen::Vector2d(25.0, -20.0);
          ++outliers;
        }
        char row[160];
        std::snprintf(row, sizeof(row), "cam0,%lld,%d,%.17g,%.17g\n", instant, o.beads[k], uv.x(),
                      uv.y());
        text += row;
      }
    }
    ASSERT_GT(outliers, 0);
    ASSERT_GT(two_bead_instants, 0);
    WriteFile("obs.csv", text);
    Rig rig;
    rig.cameras = {{"cam0", so.width, so.height}};
    rig.string.bead_distances_m = distances;
    ASSERT_TRUE(WriteRigYaml(Path("rig.yaml"), rig).ok());
    const RunResult r = Solve();
    ASSERT_EQ(r.exit_code, 0) << r.output;
    auto calib = ReadCalibrationJson(Path("calib.json"));
    ASSERT_TRUE(calib.ok()) << calib.status().ToString();
    const CameraCalibration& cam = calib->cameras[0];
    ExpectWithin4Sigma(cam, so.camera);
    EXPECT_GE(cam.num_outliers, outliers / 2) << r.output;
    EXPECT_LT((calib->fixed_points_world[0] - so.fixed_point_in_cam).norm(), 0.02);
  }
}

TEST_F(PlumbSolveCli, CalibJsonIsStrictJsonForPython) {
  WriteScene(Zhang2004SceneOptions{}, 4);
  ASSERT_EQ(Solve().exit_code, 0);
  // The project's venv when there is one (PLUMB_SOURCE_DIR is set by ctest), else the system's.
  std::string python = "python3";
  if (const char* src = std::getenv("PLUMB_SOURCE_DIR")) {
    const fs::path venv = fs::path(src) / ".venv" / "bin" / "python";
    if (fs::exists(venv)) python = venv.string();
  }
  const std::string script =
      "import json,sys\n"
      "def bad(c): raise ValueError('non-standard constant ' + c)\n"
      "d = json.load(open(sys.argv[1]), parse_constant=bad)\n"
      "c = d['cameras'][0]\n"
      "assert c['id'] == 'cam0' and c['image_size'] == [640, 480]\n"
      "assert len(c['K']) == 3 and all(len(r) == 3 for r in c['K'])\n"
      "assert len(c['dist']) == 5 and len(c['t_cam_from_world']) == 3\n"
      "assert set(c['K_stddev']) == {'fx', 'fy', 'cx', 'cy', 'skew'}\n"
      "assert set(c['dist_stddev']) == {'k1', 'k2', 'p1', 'p2', 'k3'}\n"
      "assert d['bead_spacing_error_pct'] is None and d['bead_spacing_error_note']\n"
      "assert len(d['fixed_points_world']) == 1 and isinstance(d['world_frame'], str)\n"
      "print('ok', c['K'][0][0])\n";
  WriteFile("check.py", script);
  const RunResult r = RunCommand(python + " " + Path("check.py") + " " + Path("calib.json"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.rfind("ok ", 0), 0u) << r.output;
}

TEST_F(PlumbSolveCli, ToleratesVariationsOfTheInputFiles) {
  WriteScene(Zhang2004SceneOptions{}, 5, "7");
  // Reorder the columns, add spaces, CRLF, blank lines, a BOM and an extra column.
  std::istringstream csv(ReadFile("obs.csv"));
  std::string line;
  std::getline(csv, line);
  std::string text = "\xEF\xBB\xBF v , u ,extra, bead , instant , camera\r\n\r\n";
  while (std::getline(csv, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    std::string item;
    while (std::getline(ls, item, ',')) f.push_back(item);
    text += " " + f[4] + " , " + f[3] + ",x," + f[2] + "," + f[1] + ", \"" + f[0] + "\"\r\n";
  }
  WriteFile("obs.csv", text);
  // A key RIG.yaml does not have is an error naming it (one policy for every options file,
  // solver/io/yaml_options.h; it was a warning).
  WriteFile("rig.yaml",
            "# rig\nstring:\n  bead_distances_m: [0.0, 0.35, 0.70]\n  colour: red\n"
            "cameras:\n  - id: 7\n    image_size: [640, 480]\n");
  const RunResult refused = Solve();
  EXPECT_EQ(refused.exit_code, 1) << refused.output;
  EXPECT_NE(refused.output.find("rig.yaml:4: unknown key 'string.colour'"), std::string::npos)
      << refused.output;
  // A numeric camera id and the section of plumb track.
  WriteFile("rig.yaml",
            "# rig\nstring:\n  bead_distances_m: [0.0, 0.35, 0.70]\n"
            "tracker: {polarity: bright}\ncameras:\n  - id: 7\n    image_size: [640, 480]\n");
  const RunResult r = Solve();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("ignoring unknown column 'extra'"), std::string::npos) << r.output;
  auto calib = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(calib.ok());
  EXPECT_EQ(calib->cameras[0].camera.id, "7");
}

TEST_F(PlumbSolveCli, EstimatesDistortionWhenAsked) {
  Zhang2004SceneOptions so;
  so.camera.dist = {-0.25, 0.0, 0.0, 0.0, 0.0};
  so.noise_px = 0.2;
  so.num_instants = 200;
  WriteScene(so, 6);
  const RunResult r = Solve("--distortion k1 --fix-skew");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto calib = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(calib.ok());
  const CameraCalibration& cam = calib->cameras[0];
  EXPECT_EQ(cam.intrinsics.skew, 0.0);
  EXPECT_GT(cam.distortion_stddev[kK1], 0.0);
  EXPECT_LT(std::abs(cam.intrinsics.dist[kK1] - so.camera.dist[kK1]),
            4.0 * cam.distortion_stddev[kK1]);
  EXPECT_EQ(cam.intrinsics.dist[kK2], 0.0);
}

TEST_F(PlumbSolveCli, BadObservationsNameFileAndLine) {
  WriteScene(Zhang2004SceneOptions{}, 7);
  const std::string good = ReadFile("obs.csv");
  const std::string header = "camera,instant,bead,u,v\n";
  auto with_row = [&](const std::string& row) { WriteFile("obs.csv", good + row + "\n"); };
  const int last = 1 + 300 + 1;  // Header, 300 rows, the added row.

  with_row("cam0,1000,0,nan,5");
  ExpectFailure("obs.csv:" + std::to_string(last) + ": u = 'nan' is not finite");
  with_row("cam0,1000,0,12,inf");
  ExpectFailure("v = 'inf' is not finite");
  with_row("cam0,1000,3,12,5");
  ExpectFailure("obs.csv:" + std::to_string(last) + ": bead index 3 is outside 0..2");
  with_row("cam0,1000,-1,12,5");
  ExpectFailure("bead index -1");
  with_row("cam0,0,0,12,5");
  ExpectFailure("duplicate observation of bead 0 by camera 'cam0' at instant 0 (first at line 2)");
  with_row("cam0,1000,0,twelve,5");
  ExpectFailure("u 'twelve' is not a number");
  with_row("cam0,x,0,1,5");
  ExpectFailure("instant 'x' is not an integer");
  with_row("camX,1000,0,12,5");
  ExpectFailure("camera 'camX' is not in the rig (cameras: 'cam0')");
  with_row("cam0,1000,0,12");
  ExpectFailure("expected 5 fields");
  WriteFile("obs.csv", "camera,instant,u,v\ncam0,1,2,3\n");
  ExpectFailure("lacks the column(s) 'bead'");
  WriteFile("obs.csv", "");
  ExpectFailure("empty file");
  WriteFile("obs.csv", header);
  ExpectFailure("no bead observation");
  fs::remove(Path("obs.csv"));
  ExpectFailure("obs.csv: no such file");
}

TEST_F(PlumbSolveCli, BadRigNamesTheKey) {
  WriteScene(Zhang2004SceneOptions{}, 8);
  const std::string cams = "cameras:\n  - id: cam0\n    image_size: [640, 480]\n";
  WriteFile("rig.yaml", "string:\n  bead_distances_m: [0.0, 0.7, 0.35]\n" + cams);
  ExpectFailure("strictly increasing");
  WriteFile("rig.yaml", "string:\n  bead_distances_m: [0.0, 0.35, 0.35]\n" + cams);
  ExpectFailure("strictly increasing");
  WriteFile("rig.yaml", cams);
  ExpectFailure("missing required key 'string'");
  WriteFile("rig.yaml", "string:\n  bead_distances_m: [0.0, 0.35, 0.7]\ncameras:\n  - id: cam0\n");
  ExpectFailure("missing required key 'cameras[0].image_size'");
  WriteFile("rig.yaml",
            "string:\n  bead_distances_m: [0.0, 0.35, 0.7]\ncameras:\n  - id: cam0\n"
            "    image_size: [640, big]\n");
  ExpectFailure("rig.yaml:5: cameras[0].image_size[1] (height) must be a positive integer");
  WriteFile("rig.yaml", "string: [\n");
  ExpectFailure("not valid YAML");
}

TEST_F(PlumbSolveCli, CameraThatCannotBeCalibratedFails) {
  Zhang2004SceneOptions so;
  so.num_instants = 5;
  WriteScene(so, 9);
  ExpectFailure("camera 'cam0' cannot be calibrated: too few instants: 5");

  so.num_instants = 60;
  so.noise_px = 0.5;
  so.phi_min = so.phi_max = 1.25 * kPi;
  WriteScene(so, 10);
  ExpectFailure("one plane");
}

TEST_F(PlumbSolveCli, UsageErrorsExitWith2) {
  WriteScene(Zhang2004SceneOptions{}, 11);
  EXPECT_EQ(RunCommand(PlumbBinary() + " solve --rig " + Path("rig.yaml")).exit_code, 2);
  ExpectFailure("unknown flag --bogus", 2, "--bogus");
  ExpectFailure("--distortion 'fisheye'", 2, "--distortion fisheye");
  ExpectFailure("--robust-loss 'l1'", 2, "--robust-loss l1");
  ExpectFailure("Could not convert: --robust-scale = wide", 2, "--robust-scale wide");
  ExpectFailure("loss_scale_px must be > 0", 2, "--robust-scale 0");
  const RunResult help = RunCommand(PlumbBinary() + " solve --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.output.find("--observations OBS.csv"), std::string::npos);
  // The help shows each flag's real default, the value the options hold.
  EXPECT_NE(help.output.find("--robust-scale FLOAT=" +
                             std::to_string(static_cast<int>(Zhang1dOptions{}.loss_scale_px))),
            std::string::npos)
      << help.output;
  EXPECT_NE(
      help.output.find("--max-iterations INT=" + std::to_string(Zhang1dOptions{}.max_iterations)),
      std::string::npos);
}

}  // namespace
}  // namespace plumb
