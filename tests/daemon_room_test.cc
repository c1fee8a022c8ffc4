// SPDX-License-Identifier: Apache-2.0
// End-to-end tests of plumbd with real components, in a private network namespace: the
// synthetic capture room (8 cameras rendered at 1280x1024), the bead tracker, LCM UDP multicast,
// the solver; the published calibration_t is received by a C++ subscriber and by the Python
// client example, and checked against the renderer's ground truth. Role `all` in one process,
// and one `capture` + one `solver` process.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "daemon/lcm_messages.h"
#include "solver/math/constants.h"
#include "tests/daemon_test_support.h"

namespace plumb {
namespace {

using daemon_test::Child;
using daemon_test::FreshDir;
using daemon_test::Peer;
using std::chrono::milliseconds;
using std::chrono::seconds;

struct TrueCamera {
  Eigen::Matrix3d K;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

std::map<std::string, TrueCamera> LoadTruth(const std::string& path) {
  std::map<std::string, TrueCamera> out;
  const nlohmann::json j = nlohmann::json::parse(daemon_test::ReadFile(path));
  for (const auto& c : j.at("cameras")) {
    TrueCamera t;
    for (int r = 0; r < 3; ++r) {
      t.t[r] = c.at("t_cam_from_world")[r].get<double>();
      for (int k = 0; k < 3; ++k) {
        t.K(r, k) = c.at("K")[r][k].get<double>();
        t.R(r, k) = c.at("R_cam_from_world")[r][k].get<double>();
      }
    }
    out[c.at("id").get<std::string>()] = t;
  }
  return out;
}

// The gauge camera of the bundle: the one whose pose covariance is zero (the other poses'
// covariances are relative to it, the world frame held fixed to it).
int GaugeCamera(const calibration_t& c) {
  for (int i = 0; i < c.num_cameras; ++i) {
    const camera_pose_t& p = c.poses[static_cast<size_t>(i)];
    double sum = 0;
    for (double v : p.covariance) sum += std::abs(v);
    if (sum == 0.0) return i;
  }
  return -1;
}

Eigen::Vector3d RotationVector(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

// Checks every camera of the calibration against the truth with bounds made of the standard
// deviations it reports and an allowance for what they cannot know.
//  - Intrinsics: |error| of fx, fy, cx, cy <= 6 K_stddev + floor.
//  - Poses: the estimated world frame differs from the true one by the error of its vertical (the
//    mean hanging direction of a short swing: tenths of a degree here), which the published pose
//    covariances leave out by definition (world held fixed to the gauge camera). So each pose is
//    taken relative to the gauge camera and carried into the true world through the gauge's true
//    pose; its rotation error <= 6 sigma + floor and its centre's error <= 6 sigma + floor, the
//    sigmas from the largest eigenvalue of the published 6x6 covariance (the centre's propagated
//    through c = -R^T t). The Mahalanobis distance of the 6-vector error is printed.
// 6 sigma is a 1e-9 tail for a Gaussian: the random part. The floors allow for what the
// covariance cannot see: the perspective offset of a sphere's silhouette (0.003 px rms here; on
// the rendered 5-camera room it moves the focal length by 0.003 % and a centre by 0.2 mm).
// Floors: 0.01 % of the focal length, 0.1 px of principal point, 0.01 deg and 0.5 mm of relative
// pose. They were 10-30 times larger while two systematic errors stood: the daemon estimated k1
// k2 only, which left the lens' tangential part in the principal points (13 sigma, 1 px off),
// and the tracker's weights carried the background's slope into the beads. Without them the
// worst check uses 56-58 % of a 6-sigma bound with no floor (the worst error: a focal length at
// 3.4 sigma); a mirrored, swapped or mis-scaled camera is off by tens of percent, hundreds of
// pixels, degrees and decimetres.
struct TruthErrors {
  double focal_pct = 0, pp_px = 0, rel_rot_deg = 0, rel_pos_mm = 0;  // Worst over the cameras.
  double focal_sigma = 0, pp_sigma = 0, pose_mahalanobis = 0;        // Worst normalised.
  double bound_used = 0;  // The largest error / bound ratio of all checks (< 1 passes).
};

TruthErrors ExpectMatchesTruth(const calibration_t& c,
                               const std::map<std::string, TrueCamera>& truth) {
  TruthErrors worst;
  EXPECT_NE(c.status, +calibration_t::STATUS_FAILED)
      << (c.warnings.empty() ? std::string("failed") : c.warnings[0]);
  if (c.status == calibration_t::STATUS_FAILED) return worst;
  EXPECT_EQ(c.num_cameras, 8);
  EXPECT_LT(c.rms_px_overall, 0.3);
  const int gauge = GaugeCamera(c);
  EXPECT_GE(gauge, 0) << "no camera with a zero pose covariance (the gauge)";
  if (gauge < 0) return worst;
  auto pose_of = [&](int i, Eigen::Matrix3d* R, Eigen::Vector3d* t) {
    const camera_pose_t& p = c.poses[static_cast<size_t>(i)];
    *R = Eigen::Quaterniond(p.q_cam_from_world[0], p.q_cam_from_world[1], p.q_cam_from_world[2],
                            p.q_cam_from_world[3])
             .normalized()
             .toRotationMatrix();
    *t = Eigen::Vector3d(p.t_cam_from_world[0], p.t_cam_from_world[1], p.t_cam_from_world[2]);
  };
  Eigen::Matrix3d r_g;
  Eigen::Vector3d t_g;
  pose_of(gauge, &r_g, &t_g);
  const std::string gauge_id = c.intrinsics[static_cast<size_t>(gauge)].camera_id;
  EXPECT_TRUE(truth.count(gauge_id)) << gauge_id;
  if (!truth.count(gauge_id)) return worst;
  const TrueCamera& true_g = truth.at(gauge_id);
  std::printf(
      "  camera  fx sig  fy sig  cx sig  cy sig   pose maha  (fx %%, cx px, relrot deg, "
      "relpos mm)\n");
  for (int i = 0; i < c.num_cameras; ++i) {
    const camera_intrinsics_t& in = c.intrinsics[static_cast<size_t>(i)];
    EXPECT_TRUE(truth.count(in.camera_id)) << in.camera_id;
    if (!truth.count(in.camera_id)) continue;
    const TrueCamera& g = truth.at(in.camera_id);
    EXPECT_EQ(in.width, 1280);
    // Intrinsics, in sigmas.
    const double value[4] = {in.K[0], in.K[4], in.K[2], in.K[5]};
    const double true_value[4] = {g.K(0, 0), g.K(1, 1), g.K(0, 2), g.K(1, 2)};
    const double floor[4] = {1e-4 * g.K(0, 0), 1e-4 * g.K(1, 1), 0.1, 0.1};
    double sigmas[4];
    for (int k = 0; k < 4; ++k) {
      const double sd = in.K_stddev[k];
      EXPECT_TRUE(std::isfinite(sd) && sd > 0) << in.camera_id << " K_stddev[" << k << "]";
      const double error = std::abs(value[k] - true_value[k]);
      sigmas[k] = error / sd;
      worst.bound_used = std::max(worst.bound_used, error / (6.0 * sd + floor[k]));
      EXPECT_LE(error, 6.0 * sd + floor[k])
          << in.camera_id << " parameter " << k << ": " << value[k] << " vs true " << true_value[k]
          << ", sd " << sd;
    }
    worst.focal_sigma = std::max({worst.focal_sigma, sigmas[0], sigmas[1]});
    worst.pp_sigma = std::max({worst.pp_sigma, sigmas[2], sigmas[3]});
    worst.focal_pct = std::max({worst.focal_pct, 100 * std::abs(value[0] / true_value[0] - 1),
                                100 * std::abs(value[1] / true_value[1] - 1)});
    worst.pp_px = std::max(
        {worst.pp_px, std::abs(value[2] - true_value[2]), std::abs(value[3] - true_value[3])});

    // Pose relative to the gauge, carried into the true world through the gauge's true pose.
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    pose_of(i, &R, &t);
    // The world frame itself (its vertical from the mean hanging direction): loosely.
    EXPECT_LT(Eigen::AngleAxisd(R * g.R.transpose()).angle() * 180.0 / kPi, 5.0) << in.camera_id;
    EXPECT_LT((-R.transpose() * t + g.R.transpose() * g.t).norm(), 0.15) << in.camera_id;
    const Eigen::Matrix3d r_rel = R * r_g.transpose();  // cam_from_gauge
    const Eigen::Vector3d t_rel = t - r_rel * t_g;
    const Eigen::Matrix3d r_aligned = r_rel * true_g.R;
    const Eigen::Vector3d t_aligned = r_rel * true_g.t + t_rel;
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = RotationVector(r_aligned * g.R.transpose());
    e.tail<3>() = t_aligned - g.t;
    const Eigen::Matrix3d true_rel = g.R * true_g.R.transpose();
    const double rel_rot_deg = Eigen::AngleAxisd(r_rel * true_rel.transpose()).angle() * 180 / kPi;
    const Eigen::Vector3d centre = -r_aligned.transpose() * t_aligned;
    const Eigen::Vector3d true_centre = -g.R.transpose() * g.t;
    const double rel_pos_mm = 1000 * (centre - true_centre).norm();
    worst.rel_rot_deg = std::max(worst.rel_rot_deg, rel_rot_deg);
    worst.rel_pos_mm = std::max(worst.rel_pos_mm, rel_pos_mm);
    double maha = 0;
    if (i != gauge) {
      Eigen::Matrix<double, 6, 6> cov;
      for (int r = 0; r < 6; ++r) {
        for (int k = 0; k < 6; ++k) {
          cov(r, k) = c.poses[static_cast<size_t>(i)].covariance[6 * r + k];
        }
      }
      const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(cov);
      EXPECT_TRUE(ldlt.info() == Eigen::Success && ldlt.isPositive()) << in.camera_id;
      maha = std::sqrt(std::max(0.0, e.dot(ldlt.solve(e))));
      worst.pose_mahalanobis = std::max(worst.pose_mahalanobis, maha);
      // Centre c = -R^T t: dc = -R^T [t]x w - R^T dt for R' = exp(w) R, t' = t + dt.
      Eigen::Matrix<double, 3, 6> jc;
      Eigen::Matrix3d tx;
      tx << 0, -t_aligned.z(), t_aligned.y(), t_aligned.z(), 0, -t_aligned.x(), -t_aligned.y(),
          t_aligned.x(), 0;
      jc.leftCols<3>() = -r_aligned.transpose() * tx;
      jc.rightCols<3>() = -r_aligned.transpose();
      const Eigen::Matrix3d cov_c = jc * cov * jc.transpose();
      const double sd_rot_deg =
          std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov.topLeftCorner<3, 3>())
                        .eigenvalues()
                        .maxCoeff()) *
          180 / kPi;
      const double sd_pos_mm =
          1000 *
          std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov_c).eigenvalues().maxCoeff());
      worst.bound_used = std::max({worst.bound_used, rel_rot_deg / (6 * sd_rot_deg + 0.01),
                                   rel_pos_mm / (6 * sd_pos_mm + 0.5)});
      EXPECT_LE(rel_rot_deg, 6 * sd_rot_deg + 0.01)
          << in.camera_id << ": relative rotation error, sd " << sd_rot_deg << " deg";
      EXPECT_LE(rel_pos_mm, 6 * sd_pos_mm + 0.5)
          << in.camera_id << ": relative position error, sd " << sd_pos_mm << " mm";
    } else {
      EXPECT_LT(e.norm(), 1e-9);  // The gauge aligned onto itself.
    }
    std::printf("  %-6s %6.2f  %6.2f  %6.2f  %6.2f   %9.2f  (%.3f, %.2f, %.4f, %.2f)\n",
                in.camera_id.c_str(), sigmas[0], sigmas[1], sigmas[2], sigmas[3], maha,
                100 * (value[0] / true_value[0] - 1), value[2] - true_value[2], rel_rot_deg,
                rel_pos_mm);
  }
  return worst;
}

class DaemonRoomTest : public daemon_test::DaemonTest {
 protected:
  DaemonRoomTest() : DaemonTest(/*needs_plumb=*/true) {}
  void SetUp() override {
    DaemonTest::SetUp();
    if (IsSkipped()) return;
    std::string out;
    ASSERT_EQ(daemon_test::RunCommand({daemon_test::PlumbPath(), "simulate", "--out",
                                       dir_ + "/truth", "--frames", "1", "--no-images", "--quiet"},
                                      &out),
              0)
        << out;
    truth_ = LoadTruth(dir_ + "/truth/ground_truth.json");
    ASSERT_EQ(truth_.size(), 8u);
  }
  bool StartPython(Child* client) {
    return client->Start(
        {daemon_test::PythonPath(), daemon_test::SourceDir() + "/tools/plumb_client.py", "--types",
         daemon_test::BinaryDir() + "/proto/python", "--ground-truth",
         dir_ + "/truth/ground_truth.json", "--timeout", "240", "--json", dir_ + "/client.json",
         "--max-focal-error-pct", "0.3", "--max-relative-position-error-mm", "10",
         "--max-relative-rotation-error-deg", "0.3"},
        dir_ + "/client.log");
  }

  void Report(const TruthErrors& e) {
    std::printf(
        "worst over the cameras: focal %.3f %% (%.1f sigma), principal point %.2f px (%.1f "
        "sigma), relative rotation %.4f deg, relative position %.2f mm, pose Mahalanobis "
        "%.2f; %.0f %% of the tightest bound used\n",
        e.focal_pct, e.focal_sigma, e.pp_px, e.pp_sigma, e.rel_rot_deg, e.rel_pos_mm,
        e.pose_mahalanobis, 100 * e.bound_used);
    RecordProperty("focal_error_pct", std::to_string(e.focal_pct));
    RecordProperty("principal_point_error_px", std::to_string(e.pp_px));
    RecordProperty("relative_rotation_error_deg", std::to_string(e.rel_rot_deg));
    RecordProperty("relative_position_error_mm", std::to_string(e.rel_pos_mm));
  }

  std::map<std::string, TrueCamera> truth_;
};

TEST_F(DaemonRoomTest, RoleAllCollectsSolvesPublishesAndRepublishes) {
  if (::access(daemon_test::PythonPath().c_str(), X_OK) != 0) GTEST_SKIP() << "no .venv";
  Peer peer;
  ASSERT_TRUE(peer.good());
  Child client;
  ASSERT_TRUE(StartPython(&client));
  Child plumbd;
  ASSERT_TRUE(
      plumbd.Start({daemon_test::PlumbdPath(), "--config", "default", "--state-dir",
                    dir_ + "/state", "--set", "collection.instants_per_camera=100", "--set",
                    "publish.republish_period_s=0.5", "--set", "security.control_socket=none"},
                   dir_ + "/plumbd.log"));
  ASSERT_TRUE(
      peer.WaitFor([&] { return !peer.calibrations().empty() || !plumbd.Running(); }, seconds(240)))
      << plumbd.Log();
  ASSERT_FALSE(peer.calibrations().empty()) << plumbd.Log();
  const calibration_t c = peer.calibrations().front();
  EXPECT_EQ(c.calibration_id, 0);
  const TruthErrors errors = ExpectMatchesTruth(c, truth_);
  Report(errors);
  EXPECT_GE(c.num_instants, 100);

  // The Python subscriber received the same calibration and found it within its bounds.
  const int st = client.Wait(seconds(60));
  ASSERT_NE(st, -1) << client.Log();
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << client.Log();
  const nlohmann::json result = nlohmann::json::parse(daemon_test::ReadFile(dir_ + "/client.json"));
  EXPECT_EQ(result.at("calibration_id").get<int>(), 0);
  EXPECT_EQ(result.at("errors").at("matched").get<int>(), 8);

  // Republished for late subscribers.
  const size_t n = peer.calibrations().size();
  peer.WaitFor([] { return false; }, milliseconds(1600));
  ASSERT_GE(peer.calibrations().size(), n + 2);
  EXPECT_EQ(peer.calibrations().back().calibration_id, 0);
  EXPECT_EQ(plumbd::Encode(peer.calibrations().back()), plumbd::Encode(c));
  // Release 2's message beside it (and republished too): the same calibration, with the reason
  // and a clock entry per camera (this simulated room is triggered: none estimated).
  ASSERT_GE(peer.calibrations_v2().size(), 2u);
  const calibration_v2_t& v2 = peer.calibrations_v2().back();
  EXPECT_EQ(v2.calibration_id, 0);
  EXPECT_EQ(v2.reason, "solve");
  ASSERT_EQ(v2.num_cameras, c.num_cameras);
  for (int i = 0; i < c.num_cameras; ++i) {
    EXPECT_EQ(plumbd::Encode(v2.intrinsics[i]), plumbd::Encode(c.intrinsics[i]));
    EXPECT_EQ(v2.timing[i].camera_id, c.intrinsics[i].camera_id);
  }
  EXPECT_EQ(v2.rms_px_overall, c.rms_px_overall);
  auto s = peer.LastStatus("plumbd");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->state, +status_t::STATE_IDLE);
  EXPECT_EQ(s->last_calibration_id, 0);

  // Written to the state directory: calibration.json (and current/ with the exports).
  const std::string state = dir_ + "/state";
  EXPECT_TRUE(std::filesystem::exists(state + "/calibration.json"));
  EXPECT_TRUE(std::filesystem::exists(state + "/current/calibration.json"));
  const nlohmann::json calib =
      nlohmann::json::parse(daemon_test::ReadFile(state + "/calibration.json"));
  EXPECT_EQ(calib.at("cameras").size(), 8u);
  for (const char* f : {"opencv/cam0.yml", "ros/cam0.yaml", "ros/extrinsics.yaml",
                        "kalibr/camchain.yaml", "colmap/cameras.txt", "colmap/images.txt"}) {
    EXPECT_TRUE(std::filesystem::exists(state + "/current/" + f)) << f;
  }

  plumbd.Signal(SIGTERM);
  ASSERT_NE(plumbd.Wait(seconds(20)), -1);

  // Restarted, it republishes the last calibration to subscribers that came late.
  Peer late;
  Child again;
  const std::string control = dir_ + "/plumbd.sock";
  ASSERT_TRUE(
      again.Start({daemon_test::PlumbdPath(), "--config", "default", "--state-dir", state, "--set",
                   "publish.republish_period_s=0.5", "--set", "security.control_socket=" + control},
                  dir_ + "/plumbd2.log"));
  ASSERT_TRUE(late.WaitFor([&] { return !late.calibrations().empty(); }, seconds(20)))
      << again.Log();
  EXPECT_EQ(late.calibrations().front().calibration_id, 0);
  ASSERT_TRUE(late.WaitFor([&] { return late.LastStatus("plumbd").has_value(); }, seconds(10)));
  EXPECT_EQ(late.LastStatus("plumbd")->state, +status_t::STATE_IDLE);  // Not collecting again.
  // It resumed the collection from its log: solving again gives the same dataset, calibration 1,
  // and the history holds both.
  // (Replayed at once, the log may give an instant or two more than the live collection, whose
  // synchronizer had to close instants before a late observation came.)
  EXPECT_GE(late.LastStatus("plumbd")->instants_collected, c.num_instants);
  // The embedded default config obeys plumb ctl on the control socket, not LCM.
  std::string ctl;
  EXPECT_EQ(daemon_test::RunCommand({daemon_test::PlumbPath(), "ctl", "solve", "--socket", control},
                                    &ctl),
            0)
      << ctl;
  EXPECT_NE(ctl.find("ok: solve: solving"), std::string::npos) << ctl;
  ASSERT_TRUE(late.WaitFor(
      [&] { return late.calibrations().back().calibration_id == 1 || !again.Running(); },
      seconds(120)))
      << again.Log();
  const calibration_t second = late.calibrations().back();
  ASSERT_EQ(second.calibration_id, 1) << again.Log();
  EXPECT_GE(second.num_instants, c.num_instants);
  EXPECT_GE(second.num_observations, c.num_observations);
  ExpectMatchesTruth(second, truth_);
  // The files are written after the message is sent; idle again once they are.
  ASSERT_TRUE(late.WaitFor(
      [&] {
        auto st = late.LastStatus("plumbd");
        return st && st->state == status_t::STATE_IDLE && st->last_calibration_id == 1;
      },
      seconds(30)));
  int history = 0;
  for (const auto& e : std::filesystem::directory_iterator(state + "/history")) {
    history += e.is_directory() ? 1 : 0;
  }
  EXPECT_EQ(history, 2);
  EXPECT_EQ(std::filesystem::read_symlink(state + "/current").filename().string().substr(0, 2),
            "1-");
}

TEST_F(DaemonRoomTest, CaptureAndSolverInTwoProcesses) {
  Peer peer;
  ASSERT_TRUE(peer.good());
  std::string solver_yaml = daemon_test::SolverConfigYaml(
      [&] {
        Rig rig;
        rig.string.bead_distances_m = {0.25, 0.5, 0.75, 1.0};
        for (int i = 0; i < 8; ++i) rig.cameras.push_back({"cam" + std::to_string(i), 1280, 1024});
        return rig;
      }(),
      "solver-z",
      "collection: {instants_per_camera: 100, start_on_boot: true}\n"
      "security: {control_socket: none, key_file: " +
          dir_ + "/room.key}\n");
  // The capture host signs its observations with the room's key; the solver accepts only
  // those (proto/README.md, "Signed messages").
  std::ofstream(dir_ + "/room.key") << "a room key of more than sixteen bytes\n";
  ASSERT_EQ(::chmod((dir_ + "/room.key").c_str(), 0600), 0);
  std::ofstream(dir_ + "/solver.yaml") << solver_yaml;
  Child solver, capture;
  ASSERT_TRUE(solver.Start({daemon_test::PlumbdPath(), "--config", dir_ + "/solver.yaml",
                            "--state-dir", dir_ + "/solver_state"},
                           dir_ + "/solver.log"));
  ASSERT_TRUE(peer.WaitFor([&] { return peer.LastStatus("solver-z").has_value(); }, seconds(20)))
      << solver.Log();
  ASSERT_TRUE(capture.Start(
      {daemon_test::PlumbdPath(), "--config", "default", "--set", "role=capture", "--set",
       "name=capture-a", "--state-dir", dir_ + "/capture_state", "--set",
       "security.key_file=" + dir_ + "/room.key", "--set", "security.control_socket=none"},
      dir_ + "/capture.log"));
  ASSERT_TRUE(
      peer.WaitFor([&] { return !peer.calibrations().empty() || !solver.Running(); }, seconds(240)))
      << solver.Log() << capture.Log();
  ASSERT_FALSE(peer.calibrations().empty()) << solver.Log();
  Report(ExpectMatchesTruth(peer.calibrations().front(), truth_));

  // The capture host reports its cameras; the solver shows their frame and drop counts.
  auto cap = peer.LastStatus("capture-a");
  ASSERT_TRUE(cap);
  EXPECT_EQ(cap->num_cameras, 8);
  auto sol = peer.LastStatus("solver-z");
  ASSERT_TRUE(sol);
  ASSERT_EQ(sol->num_cameras, 8);
  for (int i = 0; i < 8; ++i) {
    // Per-camera statistics of the capture host, relayed by the solver.
    const size_t k = static_cast<size_t>(i);
    EXPECT_EQ(cap->camera_state[k], +status_v2_t::CAMERA_RUNNING) << cap->camera_ids[k];
    EXPECT_GT(cap->frame_rate_hz[k], 0.0f) << cap->camera_ids[k];
    EXPECT_EQ(cap->incomplete[k], 0) << cap->camera_ids[k];
    EXPECT_EQ(sol->camera_state[k], +status_v2_t::CAMERA_RUNNING) << sol->camera_ids[k];
    EXPECT_GT(sol->frame_rate_hz[k], 0.0f) << sol->camera_ids[k];
    EXPECT_GT(sol->frames[static_cast<size_t>(i)], 0);
    EXPECT_GE(sol->observations[static_cast<size_t>(i)], 100);
  }
  EXPECT_EQ(sol->bad_messages, 0);
  auto sol3 = peer.LastStatusV3("solver-z");
  ASSERT_TRUE(sol3);
  EXPECT_EQ(sol3->refused_bad_signature + sol3->refused_wrong_key + sol3->refused_unsigned +
                sol3->refused_replayed + sol3->refused_stale + sol3->refused_malformed,
            0);
}

}  // namespace
}  // namespace plumb
