// SPDX-License-Identifier: Apache-2.0
// End-to-end tests of the multi-camera `plumb solve`: the real `plumb` binary on rooms simulated
// by `plumb simulate --no-images` (8 cameras with lens distortion, one and four hangings,
// outliers), CALIB.json compared with ground_truth.json within bounds derived from the
// standard deviations it reports, and the inputs that must not give a confident wrong answer:
// a disconnected camera, a planar swing, malformed files, plus the valid variations a user's
// data have (arbitrary instant numbers, partial visibility, a camera that never saw the string,
// a camera that saw few instants, three beads with a visible fixed point), free-running
// cameras whose clock offsets it estimates, and a free-moving wand (string.motion: free).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "solver/io/calibration_json.h"
#include "solver/io/observations_csv.h"
#include "solver/io/rig_yaml.h"
#include "solver/math/constants.h"
#include "solver/math/geometry.h"
#include "solver/network/network_test_util.h"
#include "solver/simulation/wand.h"
#include "tests/cli_test_support.h"
#include "tests/truth_check.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;

using cli_test::PlumbBinary;
using cli_test::RunCommand;
using cli_test::RunPlumb;
using cli_test::RunResult;

struct TruthCamera {
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  std::array<double, 5> dist{};
  Rigid3d cam_from_world;
};

struct Truth {
  std::map<std::string, TruthCamera> cameras;
  std::vector<Eigen::Vector3d> fixed_points_world;
};

Eigen::Matrix3d Matrix3(const nlohmann::json& j) {
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = j[r][c].get<double>();
  }
  return m;
}

Eigen::Vector3d Vector3(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

// What the comparison with the truth found (for messages and aggregate checks).
struct Comparison {
  int cameras = 0;
  int gauge = -1;
  double worst_intrinsic_z = 0.0;  // max |error| / reported sd over fx fy cx cy k1.
  double worst_pose_chi2 = 0.0;    // max Mahalanobis^2 of the relative pose errors (6 dof).
  double worst_axis_deg = 0.0;     // World frame axes vs the truth's.
};

class NetworkSolveCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(PlumbBinary())) << "build the plumb target first: " << PlumbBinary();
    dir_ = fs::temp_directory_path() /
           ("plumb_network_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  void WriteFile(const std::string& name, const std::string& text) const {
    std::ofstream(Path(name), std::ios::binary) << text;
  }

  // `plumb simulate --no-images` of `room_yaml` (empty: the default room) into sim/.
  void Simulate(const std::string& room_yaml, int frames, int seed) {
    std::string room;
    if (!room_yaml.empty()) {
      WriteFile("room.yaml", room_yaml);
      room = " --room " + Path("room.yaml");
    }
    const RunResult r = RunCommand(PlumbBinary() + " simulate --no-images --quiet --frames " +
                                   std::to_string(frames) + " --seed " + std::to_string(seed) +
                                   room + " --out " + Path("sim"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }

  RunResult Solve(const std::string& obs, const std::string& rig,
                  const std::string& extra = "") const {
    return RunCommand(PlumbBinary() + " solve --observations " + obs + " --rig " + rig + " --out " +
                      Path("calib.json") + " " + extra);
  }
  RunResult SolveSimulated(const std::string& obs_name = "OBS_noisy.csv") const {
    return Solve(Path("sim/" + obs_name), Path("sim/RIG.yaml"));
  }

  Truth ReadTruth() const {
    std::ifstream in(Path("sim/ground_truth.json"));
    const nlohmann::json j = nlohmann::json::parse(in);
    Truth t;
    for (const nlohmann::json& c : j["cameras"]) {
      TruthCamera tc;
      tc.k = Matrix3(c["K"]);
      for (int k = 0; k < 5; ++k) tc.dist[k] = c["dist"][k].get<double>();
      tc.cam_from_world = Rigid3d(Eigen::Quaterniond(Matrix3(c["R_cam_from_world"])),
                                  Vector3(c["t_cam_from_world"]));
      t.cameras[c["id"].get<std::string>()] = tc;
    }
    for (const nlohmann::json& f : j["fixed_points_world"]) {
      t.fixed_points_world.push_back(Vector3(f));
    }
    return t;
  }

  StatusOr<Dataset> ReadSimulated(const std::string& obs_name, Rig* rig) const {
    PLUMB_ASSIGN_OR_RETURN(*rig, ReadRigYaml(Path("sim/RIG.yaml")));
    return ReadDataset(Path("sim/" + obs_name), *rig);
  }

  void WriteDataset(const std::string& obs, const std::string& rig, const Dataset& d) const {
    ObservationsCsvWriteOptions o;
    o.hanging = ObservationsCsvWriteOptions::Column::kAlways;
    ASSERT_TRUE(WriteObservationsCsv(Path(obs), d, o).ok());
    ASSERT_TRUE(WriteRigYaml(Path(rig), d.rig).ok());
  }

  // Compares every calibrated camera of `cal` with the truth: fx fy cx cy k1 within
  // `z_bound` reported sds; the pose of every camera relative to the gauge camera (the one
  // whose pose the covariance holds fixed) within a chi-square(6) bound of its reported
  // covariance; the world frame's axes within `axis_deg` of the truth's.
  Comparison Compare(const Calibration& cal, const Truth& truth, double z_bound = 5.0,
                     double chi2_bound = 40.0, double axis_deg = 1.0) const {
    Comparison out;
    for (size_t c = 0; c < cal.cameras.size(); ++c) {
      const CameraCalibration& cam = cal.cameras[c];
      if (cam.calibrated && cam.pose_covariance.isZero(0.0)) out.gauge = static_cast<int>(c);
    }
    EXPECT_GE(out.gauge, 0) << "no camera has a zero pose covariance (the gauge)";
    if (out.gauge < 0) return out;
    const CameraCalibration& gauge = cal.cameras[out.gauge];
    const TruthCamera& gauge_truth = truth.cameras.at(gauge.camera.id);
    for (const CameraCalibration& cam : cal.cameras) {
      if (!cam.calibrated) continue;
      ++out.cameras;
      const std::string& id = cam.camera.id;
      const TruthCamera& t = truth.cameras.at(id);
      const CameraIntrinsics& k = cam.intrinsics;
      const double est[5] = {k.fx, k.fy, k.cx, k.cy, k.dist[0]};
      const double tru[5] = {t.k(0, 0), t.k(1, 1), t.k(0, 2), t.k(1, 2), t.dist[0]};
      const double sd[5] = {cam.intrinsics_stddev[0], cam.intrinsics_stddev[1],
                            cam.intrinsics_stddev[2], cam.intrinsics_stddev[3],
                            cam.distortion_stddev[0]};
      for (int p = 0; p < 5; ++p) {
        EXPECT_GT(sd[p], 0.0) << id << " parameter " << p;
        const double z = std::abs(est[p] - tru[p]) / sd[p];
        out.worst_intrinsic_z = std::max(out.worst_intrinsic_z, z);
        EXPECT_LT(z, z_bound) << id << " parameter " << p << ": " << est[p] << " vs " << tru[p]
                              << " sd " << sd[p];
      }
      // Relative pose to the gauge camera: T = cam_from_world * world_from_gauge.
      const Rigid3d est_rel = cam.cam_from_world * gauge.cam_from_world.Inverse();
      const Rigid3d tru_rel = t.cam_from_world * gauge_truth.cam_from_world.Inverse();
      const Eigen::AngleAxisd aa(est_rel.rotation * tru_rel.rotation.conjugate());
      Eigen::Matrix<double, 6, 1> e;
      e << aa.angle() * aa.axis(), est_rel.translation - tru_rel.translation;
      if (&cam != &gauge) {
        // With the world attached to the gauge, a left perturbation (w, dt) of cam_from_world
        // moves the relative translation by w x (t_rel - t) + dt.
        Eigen::Matrix<double, 6, 6> j = Eigen::Matrix<double, 6, 6>::Identity();
        j.block<3, 3>(3, 0) =
            -CrossProductMatrix(est_rel.translation - cam.cam_from_world.translation);
        const Eigen::Matrix<double, 6, 6> cov = j * cam.pose_covariance * j.transpose();
        const double chi2 = e.dot(cov.ldlt().solve(e));
        out.worst_pose_chi2 = std::max(out.worst_pose_chi2, chi2);
        EXPECT_LT(chi2, chi2_bound) << id << " relative pose error " << e.transpose();
      } else {
        EXPECT_LT(e.norm(), 1e-9);
      }
      // World axes: the rotation from the estimated to the true world frame.
      const Eigen::Matrix3d world_est_from_true =
          cam.cam_from_world.RotationMatrix().transpose() * t.cam_from_world.RotationMatrix();
      const double angle =
          Eigen::AngleAxisd(Eigen::Quaterniond(world_est_from_true)).angle() * 180.0 / kPi;
      out.worst_axis_deg = std::max(out.worst_axis_deg, angle);
      EXPECT_LT(angle, axis_deg) << id;
    }
    EXPECT_FALSE(cal.fixed_points_world.empty());
    if (!cal.fixed_points_world.empty()) {
      EXPECT_LT(cal.fixed_points_world[0].norm(), 1e-9) << "origin at the first fixed point";
    }
    return out;
  }

  fs::path dir_;
};

TEST_F(NetworkSolveCli, EightCamerasOneHangingWithDistortionWithinTheReportedUncertainty) {
  Simulate("", 400, 11);
  const RunResult r = SolveSimulated();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  StatusOr<Calibration> cal = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  ASSERT_EQ(cal->cameras.size(), 8u);
  const Comparison c = Compare(*cal, ReadTruth());
  EXPECT_EQ(c.cameras, 8) << r.output;
  // sigma = 0.3 px per coordinate: the RMS of |r| is sqrt(2) sigma.
  EXPECT_NEAR(cal->rms_px, 0.3 * std::sqrt(2.0), 0.05);
  for (const CameraCalibration& cam : cal->cameras) {
    EXPECT_NEAR(cam.rms_px, 0.3 * std::sqrt(2.0), 0.06) << cam.camera.id;
    EXPECT_GT(cam.coverage, 0.0);
  }
  EXPECT_EQ(cal->num_outliers, 0);
  ASSERT_TRUE(std::isfinite(cal->bead_spacing_error_pct));
  EXPECT_LT(cal->bead_spacing_error_pct, 0.3);
  EXPECT_NE(cal->world_frame.find("fixed point"), std::string::npos) << cal->world_frame;
  EXPECT_NE(r.output.find("camera cam7 (1280x1024): calibrated"), std::string::npos) << r.output;
}

// CALIB.json says where to hang the string next: points of the ceiling (the plane of the fixed
// point, normal to the world's +Z), best first, each predicted to shrink the camera-centre
// uncertainty, naming calibrated cameras that gain; the reader gives them back.
TEST_F(NetworkSolveCli, SuggestedHangingsAreWrittenBestFirstAndReadBack) {
  Simulate("", 300, 13);
  const RunResult r = SolveSimulated();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(Path("calib.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_TRUE(j.contains("suggested_hangings")) << j.dump(2);
  ASSERT_TRUE(j["suggested_hangings"].is_array());
  ASSERT_FALSE(j["suggested_hangings"].empty());
  EXPECT_TRUE(j["suggested_hangings"][0]["fixed_point_world"].is_array());
  StatusOr<Calibration> cal = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  ASSERT_EQ(cal->suggested_hangings.size(), j["suggested_hangings"].size());
  ASSERT_FALSE(cal->fixed_points_world.empty());
  const double ceiling_z = cal->fixed_points_world[0].z();
  for (size_t k = 0; k < cal->suggested_hangings.size(); ++k) {
    const SuggestedHanging& s = cal->suggested_hangings[k];
    EXPECT_NEAR(s.fixed_point_world.z(), ceiling_z, 1e-9) << k;
    EXPECT_GT(s.predicted_mean_center_stddev_m, 0.0) << k;
    EXPECT_LT(s.predicted_mean_center_stddev_m, s.current_mean_center_stddev_m) << k;
    if (k > 0) {
      EXPECT_GE(s.predicted_mean_center_stddev_m,
                cal->suggested_hangings[k - 1].predicted_mean_center_stddev_m);
    }
    ASSERT_FALSE(s.cameras_gaining.empty()) << k;
    for (const std::string& id : s.cameras_gaining) {
      const int c = cal->FindCamera(id);
      ASSERT_GE(c, 0) << id;
      EXPECT_TRUE(cal->cameras[c].calibrated) << id;
    }
  }
}

// --distortion, --max-iterations and --threads reach the joint bundle of several cameras.
TEST_F(NetworkSolveCli, SolverFlagsReachTheNetworkPath) {
  Simulate("", 300, 12);
  RunResult r = Solve(Path("sim/OBS_noisy.csv"), Path("sim/RIG.yaml"),
                      "--distortion k1 --threads 2 --max-iterations 30");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  StatusOr<Calibration> cal = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  int calibrated = 0;
  for (const CameraCalibration& cam : cal->cameras) {
    if (!cam.calibrated) continue;
    ++calibrated;
    EXPECT_NE(cam.intrinsics.dist[kK1], 0.0) << cam.camera.id;
    for (int k : {kK2, kP1, kP2, kK3}) EXPECT_EQ(cam.intrinsics.dist[k], 0.0) << cam.camera.id;
  }
  EXPECT_EQ(calibrated, 8) << r.output;
  // One iteration cannot reach the optimum of the bundle: a state that is no minimum is no
  // calibration. Refused (exit 1), naming the limit and how to raise it; no CALIB.json written.
  std::remove(Path("calib.json").c_str());
  r = Solve(Path("sim/OBS_noisy.csv"), Path("sim/RIG.yaml"), "--distortion k1 --max-iterations 1");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("stopped at its iteration limit"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--max-iterations"), std::string::npos) << r.output;
  EXPECT_FALSE(ReadCalibrationJson(Path("calib.json")).ok());
}

// Free-running cameras (own phases and stamp latencies, 60 fps) through OBS.csv with time_ns:
// plumb solve estimates the clock offsets within their reported uncertainty, prints them and
// writes them to CALIB.json (the reference camera at 0); --synchronized solves the same data as
// triggered (no offsets).
TEST_F(NetworkSolveCli, FreeRunningCamerasGetTheirClockOffsets) {
  testing::RoomSpec spec;
  spec.num_cameras = 4;
  spec.num_instants = 240;
  spec.instant_rate_hz = 60.0;
  spec.free_running = true;
  spec.seed = 21;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  WriteDataset("obs.csv", "rig.yaml", room->observations.dataset);
  RunResult r = Solve(Path("obs.csv"), Path("rig.yaml"), "--threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("time offset"), std::string::npos) << r.output;
  StatusOr<Calibration> cal = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  int reference = -1;
  for (size_t c = 0; c < cal->cameras.size(); ++c) {
    const CameraCalibration& cam = cal->cameras[c];
    ASSERT_TRUE(cam.calibrated) << cam.camera.id;
    ASSERT_FALSE(std::isnan(cam.time_offset_ns)) << cam.camera.id;
    if (cam.time_offset_stddev_ns == 0.0) reference = static_cast<int>(c);
  }
  ASSERT_GE(reference, 0);
  const std::vector<double> truth = testing::TrueTimeOffsetsNs(*room, reference);
  // Within 3 reported sd (this small room of weak coverage gives sds of ~100 us; the 0.2 ms of
  // the 5-camera room is checked by network_calibrate_test).
  for (size_t c = 0; c < truth.size(); ++c) {
    const CameraCalibration& cam = cal->cameras[c];
    if (static_cast<int>(c) == reference) {
      EXPECT_EQ(cam.time_offset_ns, 0.0);
      continue;
    }
    EXPECT_LT(std::abs(cam.time_offset_ns - truth[c]), 3.0 * cam.time_offset_stddev_ns)
        << cam.camera.id << " sd " << cam.time_offset_stddev_ns;
  }
  r = Solve(Path("obs.csv"), Path("rig.yaml"), "--threads 2 --synchronized");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  cal = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  EXPECT_TRUE(std::isnan(cal->cameras[0].time_offset_ns));
}

// The offline contract relates frames through time_ns, not through the instant column: four
// free-running cameras (random phases, +-8 ms stamp latencies, 60 fps) written by plumb simulate,
// once with the simulator's common instants and once with every camera's instants renumbered
// from its own start (as free-running cameras count). Both solve to the truth (6 reported sd, no
// floor: exact geometry plus 0.3 px noise) and to the same calibration within a reported sd;
// the renumbered one says that it regrouped the frames by time.
TEST_F(NetworkSolveCli, OwnFrameCountersAreRegroupedByTime) {
  Simulate(
      "seed: 5\n"
      "cameras:\n"
      "  count: 4\n"
      "  image_size: [1024, 768]\n"
      "  focal_length_px: 1000\n"
      "  frame_rate_hz: 60\n"
      "  exposure_us: 2000\n"
      "  timing: {phase: random, latency_spread_ms: 8, own_counters: true}\n"
      "string:\n"
      "  bead_distances_m: [0.25, 0.5, 0.75, 1.0]\n"
      "hangings:\n"
      "  - fixed_point_m: [0, 0, 2.5]\n"
      "    duration_s: 4\n"
      "sampling: {instant_rate_hz: 60}\n"
      "observations: {noise_sigma_px: 0.3}\n",
      240, 5);
  Rig rig;
  StatusOr<Dataset> d = ReadSimulated("OBS_noisy.csv", &rig);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  std::mt19937_64 rng(3);
  std::vector<int64_t> start(d->rig.cameras.size());
  for (int64_t& s : start) s = static_cast<int64_t>(rng() % 100000);
  for (BeadPoint& p : d->points) p.instant = InstantId(p.instant.value() + start[p.camera.value()]);
  WriteDataset("own.csv", "rig.yaml", *d);
  std::ifstream truth_file(Path("sim/ground_truth.json"));
  const nlohmann::json truth = nlohmann::json::parse(truth_file);
  const truth_check::Floors exact{0.0, 0.0, 0.0, 0.0};

  RunResult r = Solve(Path("sim/OBS_noisy.csv"), Path("sim/RIG.yaml"), "--threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  StatusOr<Calibration> common = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(common.ok()) << common.status().message();
  truth_check::ExpectMatchesTruth(*common, truth, exact, "common instants");

  r = Solve(Path("own.csv"), Path("rig.yaml"), "--threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("regrouped by time"), std::string::npos) << r.output;
  StatusOr<Calibration> own = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(own.ok()) << own.status().message();
  truth_check::ExpectMatchesTruth(*own, truth, exact, "own counters");
  ASSERT_EQ(own->cameras.size(), common->cameras.size());
  for (size_t c = 0; c < own->cameras.size(); ++c) {
    const auto a = own->cameras[c].intrinsics.IntrinsicParams();
    const auto b = common->cameras[c].intrinsics.IntrinsicParams();
    for (int k = 0; k < 4; ++k) {
      EXPECT_LT(std::abs(a[k] - b[k]), own->cameras[c].intrinsics_stddev[k])
          << own->cameras[c].camera.id << " parameter " << k;
    }
  }
}

TEST_F(NetworkSolveCli, FourHangingsEachGetTheirFixedPoint) {
  const std::string room =
      "seed: 4\n"
      "cameras: {count: 8, image_size: [1280, 1024], focal_length_px: 1300}\n"
      "string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}\n"
      "hangings:\n"
      "  - {fixed_point_m: [0, 0, 2.5], duration_s: 10}\n"
      "  - {fixed_point_m: [0.5, 0, 2.45], duration_s: 10}\n"
      "  - {fixed_point_m: [0, 0.5, 2.55], duration_s: 10}\n"
      "  - {fixed_point_m: [-0.45, -0.3, 2.5], duration_s: 10}\n"
      "observations: {noise_sigma_px: 0.3}\n";
  Simulate(room, 480, 4);
  const RunResult r = SolveSimulated();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  StatusOr<Calibration> cal = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  const Truth truth = ReadTruth();
  const Comparison c = Compare(*cal, truth);
  EXPECT_EQ(c.cameras, 8) << r.output;
  ASSERT_EQ(cal->fixed_points_world.size(), 4u);
  ASSERT_EQ(truth.fixed_points_world.size(), 4u);
  // The world frame is tied to the estimated vertical (within ~0.3 deg at this sample size):
  // a 0.6 m lever arm moves a fixed point by a few millimetres.
  for (int h = 0; h < 4; ++h) {
    EXPECT_LT((cal->fixed_points_world[h] - truth.fixed_points_world[h]).norm(), 0.01)
        << "hanging " << h << ": " << cal->fixed_points_world[h].transpose() << " vs "
        << truth.fixed_points_world[h].transpose();
  }
}

TEST_F(NetworkSolveCli, OutliersAreFlaggedAndTheEstimateStaysWithinBounds) {
  const std::string room =
      "seed: 7\n"
      "cameras: {count: 8, image_size: [1280, 1024], focal_length_px: 1300}\n"
      "string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}\n"
      "hangings: [{fixed_point_m: [0, 0, 2.5], duration_s: 30}]\n"
      "observations: {noise_sigma_px: 0.3, outlier_fraction: 0.02, outlier_range_px: [20, 200]}\n";
  Simulate(room, 300, 7);
  // The outliers are the beads of OBS_noisy.csv far from their exact position in OBS.csv.
  Rig rig;
  StatusOr<Dataset> exact = ReadSimulated("OBS.csv", &rig);
  StatusOr<Dataset> noisy = ReadSimulated("OBS_noisy.csv", &rig);
  ASSERT_TRUE(exact.ok() && noisy.ok());
  ASSERT_EQ(exact->points.size(), noisy->points.size());
  int injected = 0;
  for (size_t k = 0; k < exact->points.size(); ++k) {
    injected += (exact->points[k].uv - noisy->points[k].uv).norm() > 10.0 ? 1 : 0;
  }
  ASSERT_GT(injected, 0);
  const RunResult r = SolveSimulated();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  StatusOr<Calibration> cal = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  const Comparison c = Compare(*cal, ReadTruth());
  EXPECT_EQ(c.cameras, 8);
  // Every injected outlier (>= 20 px) is flagged; a few Gaussian tail inliers may be too.
  EXPECT_GE(cal->num_outliers, injected);
  EXPECT_LE(cal->num_outliers, injected + injected / 10 + 5);
  EXPECT_NEAR(cal->rms_px, 0.3 * std::sqrt(2.0), 0.05);
}

TEST_F(NetworkSolveCli, DisconnectedCameraIsNamedAndTheRestIsCalibrated) {
  Simulate("", 300, 12);
  Rig rig;
  StatusOr<Dataset> d = ReadSimulated("OBS_noisy.csv", &rig);
  ASSERT_TRUE(d.ok());
  // cam5's frames carry instant numbers no other camera has, and no times (with times they
  // would be related to the others' frames through them): it shares nothing with them.
  const int cam5 = rig.FindCamera("cam5");
  ASSERT_GE(cam5, 0);
  for (BeadPoint& p : d->points) {
    if (p.camera.value() != cam5) continue;
    p.instant = InstantId(p.instant.value() + 1000000);
    p.time_ns = -1;
  }
  WriteDataset("obs.csv", "rig.yaml", *d);
  const RunResult r = Solve(Path("obs.csv"), Path("rig.yaml"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("disconnected cameras (not calibrated): 'cam5'"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("need the time_ns column"), std::string::npos) << r.output;
  StatusOr<Calibration> cal = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  EXPECT_FALSE(cal->cameras[cam5].calibrated);
  const Comparison c = Compare(*cal, ReadTruth());
  EXPECT_EQ(c.cameras, 7);
}

TEST_F(NetworkSolveCli, PlanarSwingIsRefusedWithTheReason) {
  const std::string room =
      "seed: 3\n"
      "cameras: {count: 3, image_size: [1280, 1024], focal_length_px: 1300}\n"
      "string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}\n"
      "hangings: [{fixed_point_m: [0, 0, 2.5], duration_s: 30}]\n"
      "motion: {mode: planar, plane_azimuth_deg: 30, push_rate_hz: 0.2}\n"
      "observations: {noise_sigma_px: 0.3}\n";
  // Few cameras and instants: the single-camera starts struggle with degenerate data before
  // the refusal, and the test must stay fast.
  Simulate(room, 90, 3);
  const RunResult r = SolveSimulated();
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("degenerate"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("one plane"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(Path("calib.json")));
}

// The variations of real data: instants numbered arbitrarily (large, negative, unsorted rows),
// a quarter of the detections missing, one camera that saw only 25 instants, one rig camera
// that never saw the string, and a string of three beads whose first is the fixed point.
TEST_F(NetworkSolveCli, ToleratesTheVariationsOfValidInput) {
  const std::string room =
      "seed: 9\n"
      "cameras: {count: 6, image_size: [1280, 1024], focal_length_px: 1300}\n"
      "string: {bead_distances_m: [0.0, 0.45, 0.9]}\n"
      "hangings: [{fixed_point_m: [0, 0, 2.5], duration_s: 40}]\n"
      "observations: {noise_sigma_px: 0.3}\n";
  Simulate(room, 400, 9);
  Rig rig;
  StatusOr<Dataset> d = ReadSimulated("OBS_noisy.csv", &rig);
  ASSERT_TRUE(d.ok()) << d.status().message();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int few = rig.FindCamera("cam3");
  ASSERT_GE(few, 0);
  std::vector<BeadPoint> kept;
  for (BeadPoint p : d->points) {
    if (u(rng) < 0.25) continue;
    if (p.camera.value() == few && p.instant.value() % 16 != 0) continue;
    p.instant = InstantId(p.instant.value() * 7919 - 1234567);
    kept.push_back(p);
  }
  std::shuffle(kept.begin(), kept.end(), rng);
  d->points = kept;
  d->rig.cameras.push_back({"never", 640, 480});
  WriteDataset("obs.csv", "rig.yaml", *d);
  const RunResult r = Solve(Path("obs.csv"), Path("rig.yaml"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  StatusOr<Calibration> cal = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  ASSERT_EQ(cal->cameras.size(), 7u);
  EXPECT_FALSE(cal->cameras.back().calibrated);
  EXPECT_NE(r.output.find("'never' is not calibrated: it saw no bead"), std::string::npos)
      << r.output;
  Truth truth = ReadTruth();
  truth.cameras["never"] = TruthCamera();
  const Comparison c = Compare(*cal, truth);
  // The camera with few instants is either calibrated within its (larger) uncertainty, checked
  // above, or left out with a reason.
  EXPECT_GE(c.cameras, 5) << r.output;
  if (!cal->cameras[few].calibrated) {
    EXPECT_NE(r.output.find("'cam3'"), std::string::npos) << r.output;
  }
}

TEST_F(NetworkSolveCli, MalformedInputIsRefusedNamingTheProblem) {
  Simulate("", 100, 2);
  const std::string rig = Path("sim/RIG.yaml");
  struct Case {
    std::string csv;
    std::string fragment;
  };
  const std::vector<Case> cases = {
      {"camera,instant,bead,u\ncam0,1,0,10\n", "v"},
      {"camera,instant,bead,u,v\ncam0,1,0,10,abc\n", "abc"},
      {"camera,instant,bead,u,v\ncam0,1,0,10,nan\ncam1,1,0,10,20\n", "not finite"},
      {"camera,instant,bead,u,v\nnobody,1,0,10,20\ncam1,1,0,10,20\n", "nobody"},
      {"camera,instant,bead,u,v\ncam0,1,9,10,20\ncam1,1,0,10,20\n", "bead"},
      {"camera,instant,bead,u,v\ncam0,1,0,10,20\ncam0,1,0,10,20\n", "duplicate"},
  };
  for (const Case& c : cases) {
    WriteFile("bad.csv", c.csv);
    fs::remove(Path("calib.json"));
    const RunResult r = Solve(Path("bad.csv"), rig);
    EXPECT_EQ(r.exit_code, 1) << c.csv << r.output;
    EXPECT_NE(r.output.find(c.fragment), std::string::npos) << c.csv << r.output;
    EXPECT_FALSE(fs::exists(Path("calib.json")));
  }
  WriteFile("bad_rig.yaml", "cameras:\n  - {id: cam0, image_size: [1280, 1024]}\n");
  const RunResult r = Solve(Path("sim/OBS_noisy.csv"), Path("bad_rig.yaml"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("string"), std::string::npos) << r.output;
}

// A free wand end to end: OBS.csv + RIG.yaml (motion: free) of a simulated 4-camera room through
// `plumb solve`; CALIB.json in the frame of camera 0, every relative pose within a chi-square(6)
// bound of its reported covariance; a hanging the rig's string.hangings lacks is refused naming
// the row.
TEST_F(NetworkSolveCli, FreeWandIsCalibratedInTheFrameOfTheFirstCamera) {
  auto wand = sim::SimulateWand(testing::WandRoom(4, 250, 0.3, 21));
  ASSERT_TRUE(wand.ok()) << wand.status().ToString();
  ASSERT_TRUE(WriteObservationsCsv(Path("obs.csv"), wand->dataset).ok());
  ASSERT_TRUE(WriteRigYaml(Path("rig.yaml"), wand->dataset.rig).ok());
  const RunResult r = Solve(Path("obs.csv"), Path("rig.yaml"), "--threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("world frame: right-handed, metres; the frame of camera 'cam0'"),
            std::string::npos)
      << r.output;
  StatusOr<Calibration> cal = ReadCalibrationJson(Path("calib.json"));
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  ASSERT_EQ(cal->cameras.size(), 4u);
  EXPECT_TRUE(cal->fixed_points_world.empty());
  const Rigid3d room_from_cam0 = wand->cameras[0].cam_from_world.Inverse();
  for (size_t c = 0; c < 4; ++c) {
    const CameraCalibration& cam = cal->cameras[c];
    ASSERT_TRUE(cam.calibrated) << c;
    const Rigid3d truth = wand->cameras[c].cam_from_world * room_from_cam0;
    const Eigen::AngleAxisd aa(cam.cam_from_world.rotation * truth.rotation.conjugate());
    Eigen::Matrix<double, 6, 1> e;
    e << aa.angle() * aa.axis(), cam.cam_from_world.translation - truth.translation;
    if (c == 0) {
      EXPECT_LT(e.norm(), 1e-9);
      continue;
    }
    const double chi2 = e.dot(cam.pose_covariance.ldlt().solve(e));
    EXPECT_LT(chi2, 40.0) << cam.camera.id << " pose error " << e.transpose();
    const double sd_fx = cam.intrinsics_stddev[0];
    EXPECT_LT(std::abs(cam.intrinsics.fx - wand->cameras[c].intrinsics.fx), 5.0 * sd_fx)
        << cam.camera.id;
  }
  // string.hangings lists one hanging; OBS.csv uses hanging 1: refused naming the line.
  Dataset two = wand->dataset;
  two.rig.string.hanging_motions = {StringMotion::kFree};
  two.points.back().hanging = HangingId(1);
  WriteDataset("obs2.csv", "rig2.yaml", two);
  const RunResult bad = Solve(Path("obs2.csv"), Path("rig2.yaml"));
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("hanging 1 has no entry in the rig's string.hangings"),
            std::string::npos)
      << bad.output;
  EXPECT_NE(bad.output.find("obs2.csv:"), std::string::npos) << bad.output;
  // An unknown motion names the key.
  WriteFile("rig3.yaml",
            "string:\n  bead_distances_m: [0, 0.2, 0.5]\n  motion: flying\ncameras:\n  - id: "
            "cam0\n    image_size: [1280, 1024]\n");
  const RunResult motion = Solve(Path("obs.csv"), Path("rig3.yaml"));
  EXPECT_EQ(motion.exit_code, 1) << motion.output;
  EXPECT_NE(motion.output.find("string.motion must be fixed_point"), std::string::npos)
      << motion.output;
}

}  // namespace
}  // namespace plumb
