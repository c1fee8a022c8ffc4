// SPDX-License-Identifier: Apache-2.0
// CalibrateNetwork on simulated rooms: a camera the 1D method cannot start (too few instants)
// (one image line of a hanging) is posed by resection and then held to the model (zero skew)
// like every other camera.
#include "solver/network/network_calibrate.h"

#include <gtest/gtest.h>

#include "solver/network/network_test_util.h"

namespace plumb {
namespace {

using testing::RoomSpec;

// Regression: the DLT of the resection estimates a skew, and the bundle holds a skew it does not
// estimate at its start; a resected camera kept the DLT's skew (a few px), which biased its
// distortion, principal point and pose by up to 25 standard deviations (4-hanging rooms of
// network_bundle_benchmark, seeds 105, 107, 108, 113).
TEST(NetworkCalibrate, ResectedCameraIsHeldToZeroSkewAndMeetsItsUncertainty) {
  // The benchmark's 4-hanging room, seed 107: camera 2 sees hanging 2 on one image line only, so
  // its 1D start fails ("a hidden fixed point needs at least 2 image lines") and it is resected.
  RoomSpec spec;
  spec.num_cameras = 8;
  spec.num_instants = 1500;
  spec.num_hangings = 4;
  spec.noise_px = 0.3;
  spec.seed = 107;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  constexpr int kSparse = 2;
  const Dataset& dataset = room->observations.dataset;
  NetworkCalibrationOptions options;
  options.bundle.num_threads = 2;
  options.init.num_threads = 2;
  auto r = CalibrateNetwork(dataset, options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  bool resected = false;
  for (const std::string& w : r->calibration.warnings) {
    resected |= w.find("posed by resection") != std::string::npos;
  }
  ASSERT_TRUE(resected) << "the sparse camera was not resected; the test no longer covers it: "
                        << r->calibration.message;
  ASSERT_TRUE(r->has_covariance);
  for (size_t c = 0; c < r->problem.cameras.size(); ++c) {
    ASSERT_TRUE(r->problem.cameras[c].active) << "camera " << c;
    EXPECT_EQ(r->problem.cameras[c].intrinsics.skew, 0.0) << "camera " << c;
  }
  // The resected camera's errors within 4.5 reported standard deviations (16 parameters; about
  // one in 10^4 Gaussian draws exceeds it).
  const int gauge = r->gauge_camera;
  const BundleProblem truth_g = testing::InGaugeFrame(testing::TruthProblem(*room), gauge);
  const BundleProblem est_g = testing::InGaugeFrame(r->problem, gauge);
  const auto e = testing::CameraErrors(est_g.cameras[kSparse], truth_g.cameras[kSparse]);
  for (int k = 0; k < kNumCameraParams; ++k) {
    const double sd = r->covariance.StdDev(kSparse, k);
    if (sd <= 0.0) continue;
    EXPECT_LT(std::abs(e[k]) / sd, 4.5) << CameraParamName(k) << " error " << e[k] << " sd " << sd;
  }
}

// A planar swing is refused as such, whichever stage sees it first (the single-camera starts or
// the initial directions), with the reason for the user.
TEST(NetworkCalibrate, PlanarSwingIsRefusedAsAPlanarSwing) {
  RoomSpec spec;
  spec.num_cameras = 3;
  spec.num_instants = 120;
  spec.planar = true;
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  NetworkCalibrationOptions options;
  options.bundle.num_threads = 2;
  options.init.num_threads = 2;
  auto r = CalibrateNetwork(room->observations.dataset, options);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(r.failure().kind, NetworkFailureKind::kPlanarSwing)
      << NetworkFailureKindName(r.failure().kind) << ": " << r.status().message();
  EXPECT_NE(r.status().message().find("one plane"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace plumb
