// SPDX-License-Identifier: Apache-2.0
// Tests of the single-camera 1D calibration: the conic formulas on exact data (1e-9), the
// closed form and the whole pipeline on noiseless data (hidden and visible fixed point, 3, 4
// and 6 beads), noisy recovery within 4 Cramer-Rao standard deviations, the reported standard
// deviations, the options, degenerate motion and bad input.
#include "solver/zhang1d/zhang1d.h"

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/sphere_manifold.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <string>

#include "solver/math/constants.h"
#include "solver/zhang1d/bead_reprojection.h"
#include "solver/zhang1d/zhang1d_simulation.h"

namespace plumb {
namespace {

CameraIntrinsics RandomCamera(std::mt19937* rng) {
  std::uniform_real_distribution<double> f(400.0, 3000.0), c(-200.0, 900.0), g(-20.0, 20.0);
  CameraIntrinsics k;
  k.fx = f(*rng);
  k.fy = f(*rng);
  k.cx = c(*rng);
  k.cy = c(*rng);
  k.skew = g(*rng);
  return k;
}

void ExpectIntrinsicsNear(const CameraIntrinsics& a, const CameraIntrinsics& b, double rel) {
  const double scale = b.fx;
  EXPECT_NEAR(a.fx, b.fx, rel * scale);
  EXPECT_NEAR(a.fy, b.fy, rel * scale);
  EXPECT_NEAR(a.cx, b.cx, rel * scale);
  EXPECT_NEAR(a.cy, b.cy, rel * scale);
  EXPECT_NEAR(a.skew, b.skew, rel * scale);
}

// ---- The formulas of Zhang (2004), §2.5.4, on exact data.

TEST(Zhang1dConic, AbsoluteConicIsInverseTransposeTimesInverse) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 50; ++trial) {
    const CameraIntrinsics k = RandomCamera(&rng);
    const Eigen::Matrix3d k_inv = k.K().inverse();
    const Eigen::Matrix3d expected = k_inv.transpose() * k_inv;
    const Eigen::Matrix3d b = AbsoluteConic(k);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(b(r, c), expected(r, c), 1e-9 * std::abs(expected(r, c)) + 1e-18)
            << "entry " << r << c;
      }
    }
  }
}

Eigen::Matrix<double, 6, 1> ConicVector(const CameraIntrinsics& k, double z) {
  const Eigen::Matrix3d b = AbsoluteConic(k);
  Eigen::Matrix<double, 6, 1> x;
  x << b(0, 0), b(0, 1), b(1, 1), b(0, 2), b(1, 2), b(2, 2);
  return z * z * x;
}

TEST(Zhang1dConic, ExtractionRecoversIntrinsicsAndDepth) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> depth(0.2, 20.0);
  for (int trial = 0; trial < 50; ++trial) {
    const CameraIntrinsics k = RandomCamera(&rng);
    const double z = depth(rng);
    double z_out = 0.0;
    auto got = IntrinsicsFromConicVector(ConicVector(k, z), &z_out);
    ASSERT_TRUE(got.ok()) << got.status().ToString();
    ExpectIntrinsicsNear(*got, k, 1e-9);
    EXPECT_NEAR(z_out, z, 1e-9 * z);

    // The same through a Cholesky factorization X = L L^T, L = z A^-T (an independent route).
    Eigen::Matrix3d x = AbsoluteConic(k) * z * z;
    const Eigen::Matrix3d l = x.llt().matrixL();
    const Eigen::Matrix3d a = l(2, 2) * l.transpose().inverse();
    EXPECT_NEAR(a(0, 0), got->fx, 1e-9 * k.fx);
    EXPECT_NEAR(a(0, 1), got->skew, 1e-9 * k.fx);
    EXPECT_NEAR(a(0, 2), got->cx, 1e-9 * k.fx);
    EXPECT_NEAR(a(1, 2), got->cy, 1e-9 * k.fx);
  }
}

TEST(Zhang1dConic, PrintedExtractionLosesASquare) {
  // The printed alpha = sqrt(z_A / x1) is right only for z_A = 1; the derivation gives
  // sqrt(z_A^2 / x1). Guard against "fixing" the implementation back to the print.
  CameraIntrinsics k;
  k.fx = 1000.0;
  k.fy = 1000.0;
  k.cx = 320.0;
  k.cy = 240.0;
  const double z = 1.5;
  const Eigen::Matrix<double, 6, 1> x = ConicVector(k, z);
  EXPECT_GT(std::abs(std::sqrt(z / x[0]) - k.fx), 100.0);
  EXPECT_NEAR(std::sqrt(z * z / x[0]), k.fx, 1e-9 * k.fx);
}

TEST(Zhang1dConic, ExtractionRejectsQuantitiesThatAreNotReal) {
  CameraIntrinsics k;
  k.fx = 800.0;
  k.fy = 900.0;
  k.cx = 300.0;
  k.cy = 200.0;
  Eigen::Matrix<double, 6, 1> x = ConicVector(k, 2.0);
  Eigen::Matrix<double, 6, 1> bad = -x;
  auto r = IntrinsicsFromConicVector(bad, nullptr);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("not real"), std::string::npos);

  bad = x;
  bad[1] = 10.0 * std::sqrt(x[0] * x[2]);  // B11 B22 - B12^2 < 0.
  r = IntrinsicsFromConicVector(bad, nullptr);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("B11 B22 - B12^2"), std::string::npos);

  bad = x;
  bad[5] = 0.0;  // Squared depth < 0.
  r = IntrinsicsFromConicVector(bad, nullptr);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("squared depth"), std::string::npos);

  bad = x;
  bad[2] = std::nan("");
  EXPECT_FALSE(IntrinsicsFromConicVector(bad, nullptr).ok());
}

// ---- Noiseless recovery: hidden and visible fixed point, 3, 4 and 6 beads.

struct StringCase {
  const char* name;
  std::vector<double> distances;
};

std::vector<StringCase> StringCases() {
  return {
      {"Visible3", {0.0, 0.35, 0.70}},
      {"Visible4", {0.0, 0.2, 0.45, 0.70}},
      {"Visible6", {0.0, 0.1, 0.25, 0.4, 0.55, 0.70}},
      {"Hidden3", {0.2, 0.45, 0.70}},
      {"Hidden4", {0.1, 0.3, 0.5, 0.70}},
      {"Hidden6", {0.15, 0.26, 0.37, 0.48, 0.59, 0.70}},
  };
}

class Zhang1dStrings : public ::testing::TestWithParam<StringCase> {};

TEST_P(Zhang1dStrings, ClosedFormIsExactOnNoiselessData) {
  Zhang2004SceneOptions so;
  so.bead_distances_m = GetParam().distances;
  so.camera.skew = 3.0;
  so.camera.fy = 950.0;
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, 11);
  for (bool normalize : {true, false}) {
    Zhang1dOptions options;
    options.normalize = normalize;
    Eigen::Vector2d a;
    ASSERT_TRUE(so.camera.Project(so.fixed_point_in_cam, &a));
    auto cf = ClosedFormZhang1d(scene.input, scene.hangings, {a}, {}, options);
    ASSERT_TRUE(cf.ok()) << cf.status().ToString();
    ExpectIntrinsicsNear(cf->state.intrinsics, so.camera, 1e-9);
    EXPECT_NEAR((cf->state.fixed_points_in_cam[0] - so.fixed_point_in_cam).norm(), 0.0, 1e-9);
    for (size_t i = 0; i < scene.truth.directions_in_cam.size(); ++i) {
      EXPECT_NEAR((cf->state.directions_in_cam[i] - scene.truth.directions_in_cam[i]).norm(), 0.0,
                  1e-8);
    }
  }
}

TEST_P(Zhang1dStrings, PipelineRecoversNoiselessSceneTo1e6) {
  Zhang2004SceneOptions so;
  so.bead_distances_m = GetParam().distances;
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, 12);
  auto r = CalibrateZhang1d(scene.input);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->summary.success) << r->summary.message;
  EXPECT_TRUE(r->closed_form_ok);
  ExpectIntrinsicsNear(r->state.intrinsics, so.camera, 1e-6);
  EXPECT_NEAR((r->state.fixed_points_in_cam[0] - so.fixed_point_in_cam).norm(), 0.0, 1e-6);
  EXPECT_LT(r->rms_px, 1e-6);
  EXPECT_EQ(r->num_outliers, 0);
  EXPECT_EQ(r->num_instants, so.num_instants);
}

TEST_P(Zhang1dStrings, NoisyRecoveryWithin4CramerRaoSigmas) {
  Zhang2004SceneOptions so;
  so.bead_distances_m = GetParam().distances;
  so.noise_px = 0.5;
  for (uint64_t seed : {21u, 22u, 23u}) {
    const Zhang2004Scene scene = SimulateZhang2004Scene(so, seed);
    auto r = CalibrateZhang1d(scene.input);
    ASSERT_TRUE(r.ok() && r->summary.success) << (r.ok() ? r->summary.message : "");
    auto crlb = ComputeZhang1dCovariance(scene.input, scene.hangings, scene.truth, so.noise_px);
    ASSERT_TRUE(crlb.ok()) << crlb.status().ToString();
    const auto est = r->state.intrinsics.IntrinsicParams();
    const auto truth = so.camera.IntrinsicParams();
    for (int p = 0; p < kNumIntrinsicParams; ++p) {
      EXPECT_LT(std::abs(est[p] - truth[p]), 4.0 * crlb->camera.intrinsics_stddev[p])
          << "parameter " << p << " seed " << seed;
      // The reported sd (at the estimate, with the estimated noise) matches the bound.
      EXPECT_GT(r->covariance.camera.intrinsics_stddev[p],
                0.75 * crlb->camera.intrinsics_stddev[p]);
      EXPECT_LT(r->covariance.camera.intrinsics_stddev[p],
                1.33 * crlb->camera.intrinsics_stddev[p]);
    }
    EXPECT_NEAR(r->sigma_px, so.noise_px, 0.25 * so.noise_px);
    EXPECT_NEAR(r->robust_collinearity_sigma_px, so.noise_px, 0.3 * so.noise_px);
    for (const std::string& w : r->warnings) {
      EXPECT_EQ(w.find("times what the collinearity"), std::string::npos) << w;
    }
    // The ML estimate is a minimum: never above the cost at the truth.
    EXPECT_LE(Zhang1dCost(scene.input, scene.hangings, r->state),
              Zhang1dCost(scene.input, scene.hangings, scene.truth));
  }
}

INSTANTIATE_TEST_SUITE_P(Strings, Zhang1dStrings, ::testing::ValuesIn(StringCases()),
                         [](const auto& info) { return std::string(info.param.name); });

// ---- Options.

TEST(Zhang1d, FixedSkewAndAspectRatioAreHeld) {
  Zhang2004SceneOptions so;
  so.noise_px = 0.3;
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, 31);
  Zhang1dOptions options;
  options.fix_skew = true;
  options.fix_aspect_ratio = true;
  options.aspect_ratio = 1.0;
  auto r = CalibrateZhang1d(scene.input, options);
  ASSERT_TRUE(r.ok() && r->summary.success) << (r.ok() ? r->summary.message : "");
  EXPECT_EQ(r->state.intrinsics.skew, 0.0);
  EXPECT_DOUBLE_EQ(r->state.intrinsics.fy, r->state.intrinsics.fx);
  EXPECT_EQ(r->covariance.camera.intrinsics_stddev[kSkew], 0.0);
  EXPECT_NEAR(r->covariance.camera.intrinsics_stddev[kFy],
              r->covariance.camera.intrinsics_stddev[kFx], 1e-12);
  // Fewer free parameters: a tighter focal length than with everything free.
  auto free_r = CalibrateZhang1d(scene.input);
  ASSERT_TRUE(free_r.ok() && free_r->summary.success);
  EXPECT_LT(r->covariance.camera.intrinsics_stddev[kFx],
            free_r->covariance.camera.intrinsics_stddev[kFx]);
  auto crlb =
      ComputeZhang1dCovariance(scene.input, scene.hangings, scene.truth, so.noise_px, options);
  ASSERT_TRUE(crlb.ok());
  EXPECT_LT(std::abs(r->state.intrinsics.fx - so.camera.fx),
            4.0 * crlb->camera.intrinsics_stddev[kFx]);
}

TEST(Zhang1d, EstimatesRadialDistortion) {
  Zhang2004SceneOptions so;
  so.camera.dist = {-0.25, 0.1, 0.0, 0.0, 0.0};
  so.noise_px = 0.2;
  so.num_instants = 300;
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, 41);
  Zhang1dOptions options;
  options.estimate_distortion = {true, true, false, false, false};
  auto r = CalibrateZhang1d(scene.input, options);
  ASSERT_TRUE(r.ok() && r->summary.success) << (r.ok() ? r->summary.message : "");
  auto crlb =
      ComputeZhang1dCovariance(scene.input, scene.hangings, scene.truth, so.noise_px, options);
  ASSERT_TRUE(crlb.ok()) << crlb.status().ToString();
  for (int d : {kK1, kK2}) {
    EXPECT_LT(std::abs(r->state.intrinsics.dist[d] - so.camera.dist[d]),
              4.0 * crlb->camera.distortion_stddev[d])
        << "k" << d + 1;
    EXPECT_GT(r->covariance.camera.distortion_stddev[d], 0.0);
  }
  EXPECT_EQ(r->state.intrinsics.dist[kP1], 0.0);
  EXPECT_EQ(r->covariance.camera.distortion_stddev[kP1], 0.0);
  EXPECT_LT(std::abs(r->state.intrinsics.fx - so.camera.fx),
            4.0 * crlb->camera.intrinsics_stddev[kFx]);
  EXPECT_NEAR(r->sigma_px, so.noise_px, 0.2 * so.noise_px);
  // Ignoring the distortion leaves residuals well above the noise, without taking the beads that
  // do not fit for outliers.
  auto ignored = CalibrateZhang1d(scene.input);
  ASSERT_TRUE(ignored.ok());
  EXPECT_GT(ignored->rms_px, 2.0 * r->rms_px);
  EXPECT_LE(ignored->num_outliers, 3);  // Of 900 beads.
}

TEST(Zhang1d, DistortionSelectionKeepsAPinholeCameraPinhole) {
  Zhang2004SceneOptions so;
  so.noise_px = 0.5;
  Zhang1dOptions select;
  select.select_distortion = true;
  select.estimate_distortion = {true, true, true, true, false};
  for (uint64_t seed : {61u, 62u, 63u}) {
    const Zhang2004Scene scene = SimulateZhang2004Scene(so, seed);
    auto r = CalibrateZhang1d(scene.input, select);
    ASSERT_TRUE(r.ok() && r->summary.success) << (r.ok() ? r->summary.message : "");
    EXPECT_EQ(r->distortion_model, "none") << r->distortion_selection;
    ASSERT_EQ(r->distortion_candidates.size(), 4u);
    EXPECT_EQ(r->distortion_candidates[0].name, "none");
    EXPECT_EQ(r->distortion_candidates[0].dof, 4);
    EXPECT_LE(r->distortion_candidates[0].chi2, r->distortion_candidates[0].threshold);
    EXPECT_EQ(r->estimated_distortion, (std::array<bool, kNumDistortionParams>{}));
    // The chosen fit is the fixed-model fit of that model.
    auto fixed = CalibrateZhang1d(scene.input);
    ASSERT_TRUE(fixed.ok());
    EXPECT_EQ(r->state.intrinsics.IntrinsicParams(), fixed->state.intrinsics.IntrinsicParams());
    EXPECT_EQ(fixed->distortion_selection, "fixed by the options");
  }
}

TEST(Zhang1d, DistortionSelectionFindsTheLensDistortion) {
  Zhang2004SceneOptions so;
  so.camera.dist = {-0.25, 0.1, 0.0, 0.0, 0.0};
  so.camera.cx = 300.0;  // Off-centre, as real principal points are.
  so.camera.cy = 260.0;
  so.noise_px = 0.2;
  so.num_instants = 300;
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, 42);
  Zhang1dOptions select;
  select.select_distortion = true;
  select.estimate_distortion = {true, true, true, true, false};
  auto r = CalibrateZhang1d(scene.input, select);
  ASSERT_TRUE(r.ok() && r->summary.success) << (r.ok() ? r->summary.message : "");
  ASSERT_TRUE(r->estimated_distortion[kK1]) << r->distortion_selection;
  ASSERT_EQ(r->distortion_candidates.size(), 4u);
  EXPECT_GT(r->distortion_candidates[0].chi2, 10.0 * r->distortion_candidates[0].threshold);
  EXPECT_NE(r->distortion_selection.find("selected " + r->distortion_model), std::string::npos);
  // Within the bound of the model it chose (the coefficients it leaves out are 0 or negligible).
  Zhang1dOptions chosen;
  chosen.estimate_distortion = r->estimated_distortion;
  auto crlb =
      ComputeZhang1dCovariance(scene.input, scene.hangings, scene.truth, so.noise_px, chosen);
  ASSERT_TRUE(crlb.ok()) << crlb.status().ToString();
  const auto est = r->state.intrinsics.IntrinsicParams();
  const auto truth = so.camera.IntrinsicParams();
  for (int p = 0; p < kNumIntrinsicParams; ++p) {
    EXPECT_LT(std::abs(est[p] - truth[p]), 4.0 * crlb->camera.intrinsics_stddev[p])
        << "parameter " << p;
  }
  // Without distortion the same data give a confident wrong answer, which a misfit warning
  // cannot reveal (the lines curve as well): the selection is what prevents it.
  auto pinhole = CalibrateZhang1d(scene.input);
  ASSERT_TRUE(pinhole.ok() && pinhole->summary.success);
  double worst = 0.0;
  const auto wrong = pinhole->state.intrinsics.IntrinsicParams();
  for (int p = 0; p < kNumIntrinsicParams; ++p) {
    worst = std::max(
        worst, std::abs(wrong[p] - truth[p]) / pinhole->covariance.camera.intrinsics_stddev[p]);
  }
  EXPECT_GT(worst, 5.0);
}

TEST(Zhang1d, RejectsOutlierBeadsAndStaysWithinTheBound) {
  Zhang2004SceneOptions so;
  so.noise_px = 0.5;
  Zhang2004Scene scene = SimulateZhang2004Scene(so, 51);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> pick(0, so.num_instants - 1);
  for (int k = 0; k < 8; ++k) {
    scene.input.observations[pick(rng)].uv[1] += Eigen::Vector2d(25.0, -30.0);
  }
  for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy}) {
    Zhang1dOptions options;
    options.loss = loss;
    auto r = CalibrateZhang1d(scene.input, options);
    ASSERT_TRUE(r.ok() && r->summary.success) << (r.ok() ? r->summary.message : "");
    EXPECT_GE(r->num_outliers, 7) << RobustLossName(loss);
    auto crlb = ComputeZhang1dCovariance(scene.input, scene.hangings, scene.truth, so.noise_px);
    ASSERT_TRUE(crlb.ok());
    EXPECT_LT(std::abs(r->state.intrinsics.fx - so.camera.fx),
              4.0 * crlb->camera.intrinsics_stddev[kFx])
        << RobustLossName(loss);
  }
  // Without outlier rejection or robust loss the same data pull the estimate away.
  Zhang1dOptions plain;
  plain.outlier_threshold_sigmas = 0.0;
  auto r = CalibrateZhang1d(scene.input, plain);
  ASSERT_TRUE(r.ok());
  EXPECT_GT(r->rms_px, 1.5);
}

// Gross outliers in instants that show few beads (a hidden fixed point, 4 beads, a fifth of the
// beads missing): the outlier pulls its instant's direction so that its neighbours look wrong
// (masking). The screening solve and the single-bead direction hypotheses remove the outliers
// and not their neighbours, and the estimate stays within the bound.
TEST(Zhang1d, OutliersAmongFewBeadsAreFoundWithoutTheirNeighbours) {
  Zhang2004SceneOptions so;
  so.noise_px = 0.3;
  so.num_instants = 200;
  so.bead_distances_m = {0.25, 0.5, 0.75, 1.0};
  Zhang2004Scene scene = SimulateZhang2004Scene(so, 53);
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::set<std::pair<int, int>> outliers;
  for (StringObservation& o : scene.input.observations) {
    for (size_t k = o.beads.size(); k-- > 0;) {
      if (o.beads.size() > 2 && unit(rng) < 0.2) {
        o.beads.erase(o.beads.begin() + k);
        o.uv.erase(o.uv.begin() + k);
      }
    }
    for (size_t k = 0; k < o.beads.size(); ++k) {
      if (unit(rng) < 0.03) {
        o.uv[k] += 60.0 * Eigen::Vector2d(unit(rng) - 0.5, unit(rng) - 0.5).normalized();
        outliers.insert({static_cast<int>(o.instant.value()), o.beads[k]});
      }
    }
  }
  ASSERT_GE(outliers.size(), 10u);
  auto r = CalibrateZhang1d(scene.input);
  ASSERT_TRUE(r.ok() && r->summary.success) << (r.ok() ? r->summary.message : "");
  int found = 0, good_removed = 0;
  for (size_t i = 0; i < scene.input.observations.size(); ++i) {
    const StringObservation& o = scene.input.observations[i];
    for (size_t k = 0; k < o.beads.size(); ++k) {
      if (r->inlier[i][k]) continue;
      (outliers.count({static_cast<int>(o.instant.value()), o.beads[k]}) ? found : good_removed)++;
    }
  }
  EXPECT_GE(found, static_cast<int>(outliers.size()) - 1);
  EXPECT_LE(good_removed, 2);
  auto crlb = ComputeZhang1dCovariance(scene.input, scene.hangings, scene.truth, so.noise_px, {},
                                       r->used, r->inlier);
  ASSERT_TRUE(crlb.ok()) << crlb.status().ToString();
  const auto est = r->state.intrinsics.IntrinsicParams();
  const auto truth = so.camera.IntrinsicParams();
  for (int p = 0; p < kNumIntrinsicParams; ++p) {
    EXPECT_LT(std::abs(est[p] - truth[p]), 4.0 * crlb->camera.intrinsics_stddev[p])
        << "parameter " << p;
  }
}

TEST(Zhang1d, TooManyLargeResidualsAreAMisfitNotOutliers) {
  Zhang2004SceneOptions so;
  so.noise_px = 0.5;
  Zhang2004Scene scene = SimulateZhang2004Scene(so, 52);
  // A third of the instants have their middle bead 30 px away (11 % of the beads): more than
  // outliers can be.
  for (int i = 0; i < so.num_instants; i += 3) {
    scene.input.observations[i].uv[1] += Eigen::Vector2d(30.0, 30.0);
  }
  auto r = CalibrateZhang1d(scene.input);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->num_outliers, 0);
  bool misfit = false, noise = false;
  for (const std::string& w : r->warnings) {
    misfit |= w.find("does not fit") != std::string::npos;
    noise |= w.find("times what the collinearity of the beads shows") != std::string::npos;
  }
  // Either the misfit of the beads (when the chosen start kept them all in) or the noise
  // against the collinearity (when the start's own noise estimate hid them) says so.
  EXPECT_TRUE(misfit || noise) << (r->summary.success ? "calibrated" : r->summary.message);
  EXPECT_TRUE(noise || !r->summary.success);
  EXPECT_LT(r->robust_collinearity_sigma_px, 2.0 * so.noise_px);  // Robust, not unbiased here.
  // A robust loss copes with them.
  Zhang1dOptions cauchy;
  cauchy.loss = RobustLoss::kCauchy;
  cauchy.loss_scale_px = 1.0;
  auto robust = CalibrateZhang1d(scene.input, cauchy);
  ASSERT_TRUE(robust.ok() && robust->summary.success);
  auto crlb = ComputeZhang1dCovariance(scene.input, scene.hangings, scene.truth, so.noise_px);
  ASSERT_TRUE(crlb.ok());
  EXPECT_LT(
      std::abs(robust->state.intrinsics.fx - so.camera.fx),
      4.0 * crlb->camera.intrinsics_stddev[kFx] * std::sqrt(1.12));  // 89 % of the beads' info.
}

TEST(Zhang1d, FallbackStartsAloneFindTheMinimum) {
  Zhang2004SceneOptions so;
  so.noise_px = 1.0;
  for (const std::vector<double>& distances :
       {std::vector<double>{0.0, 0.35, 0.7}, std::vector<double>{0.2, 0.45, 0.7}}) {
    so.bead_distances_m = distances;
    const Zhang2004Scene scene = SimulateZhang2004Scene(so, 61);
    Zhang1dOptions options;
    options.closed_form_start = false;
    auto r = CalibrateZhang1d(scene.input, options);
    ASSERT_TRUE(r.ok() && r->summary.success) << (r.ok() ? r->summary.message : "");
    EXPECT_EQ(r->summary.num_starts, options.num_fallback_starts);
    EXPECT_LE(Zhang1dCost(scene.input, scene.hangings, r->state),
              Zhang1dCost(scene.input, scene.hangings, scene.truth));
  }
}

TEST(Zhang1d, TwoHangingsShareTheCamera) {
  Zhang2004SceneOptions so;
  so.bead_distances_m = {0.2, 0.45, 0.7};
  so.num_instants = 40;
  Zhang2004Scene a = SimulateZhang2004Scene(so, 71);
  so.fixed_point_in_cam = {-0.2, 0.3, 2.1};
  Zhang2004Scene b = SimulateZhang2004Scene(so, 72);
  Zhang1dInput input = a.input;
  for (StringObservation o : b.input.observations) {
    o.instant = InstantId(o.instant.value() + 1000);
    o.hanging = HangingId(3);
    input.observations.push_back(o);
  }
  auto r = CalibrateZhang1d(input);
  ASSERT_TRUE(r.ok() && r->summary.success) << (r.ok() ? r->summary.message : "");
  ASSERT_EQ(r->hangings.size(), 2u);
  EXPECT_EQ(r->hangings[1], HangingId(3));
  ExpectIntrinsicsNear(r->state.intrinsics, so.camera, 1e-6);
  EXPECT_NEAR((r->state.fixed_points_in_cam[0] - a.truth.fixed_points_in_cam[0]).norm(), 0, 1e-6);
  EXPECT_NEAR((r->state.fixed_points_in_cam[1] - so.fixed_point_in_cam).norm(), 0, 1e-6);
}

// ---- Covariance.

TEST(Zhang1d, SchurReducedCovarianceMatchesCeresCovariance) {
  Zhang2004SceneOptions so;
  so.num_instants = 15;
  so.bead_distances_m = {0.2, 0.45, 0.7};
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, 81);
  auto ours = ComputeZhang1dCovariance(scene.input, scene.hangings, scene.truth, 1.0);
  ASSERT_TRUE(ours.ok()) << ours.status().ToString();

  std::array<double, 5> intrinsics = so.camera.IntrinsicParams();
  Eigen::Vector3d fixed_point = so.fixed_point_in_cam;
  std::vector<Eigen::Vector3d> directions = scene.truth.directions_in_cam;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::SphereManifold<3> sphere;
  for (size_t i = 0; i < directions.size(); ++i) {
    const StringObservation& o = scene.input.observations[i];
    for (size_t k = 0; k < o.beads.size(); ++k) {
      problem.AddResidualBlock(
          CreateBeadReprojectionCost(o.uv[k], so.bead_distances_m[o.beads[k]], false, false),
          nullptr, intrinsics.data(), fixed_point.data(), directions[i].data());
    }
    problem.SetManifold(directions[i].data(), &sphere);
  }
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> blocks = {
      {intrinsics.data(), intrinsics.data()}};
  ASSERT_TRUE(covariance.Compute(blocks, &problem));
  double c[25];
  ASSERT_TRUE(covariance.GetCovarianceBlock(intrinsics.data(), intrinsics.data(), c));
  for (int p = 0; p < 5; ++p) {
    EXPECT_NEAR(ours->camera.intrinsics_stddev[p], std::sqrt(c[p * 5 + p]),
                1e-6 * ours->camera.intrinsics_stddev[p])
        << "parameter " << p;
  }
  EXPECT_EQ(ours->num_parameters, 5 + 3 + 2 * so.num_instants);
  EXPECT_EQ(ours->num_residuals, 2 * 3 * so.num_instants);
}

// ---- Degenerate motion and too little data.

TEST(Zhang1d, PlanarSwingFailsWithThatReason) {
  for (double noise : {0.0, 0.5}) {
    for (const std::vector<double>& distances :
         {std::vector<double>{0.0, 0.35, 0.7}, std::vector<double>{0.2, 0.45, 0.7}}) {
      Zhang2004SceneOptions so;
      so.noise_px = noise;
      so.bead_distances_m = distances;
      so.phi_min = so.phi_max = 1.25 * kPi;  // One plane, not through the camera centre.
      const Zhang2004Scene scene = SimulateZhang2004Scene(so, 91);
      auto r = CalibrateZhang1d(scene.input);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      EXPECT_FALSE(r->summary.success) << r->summary.message;
      EXPECT_NE(r->summary.message.find("one plane"), std::string::npos) << r->summary.message;
    }
  }
}

TEST(Zhang1d, TooSimilarDirectionsFailWithThatReason) {
  Zhang2004SceneOptions so;
  so.noise_px = 0.5;
  so.theta_min = 0.5 * kPi - 0.02;
  so.theta_max = 0.5 * kPi + 0.02;
  so.phi_min = 1.5 * kPi - 0.02;
  so.phi_max = 1.5 * kPi + 0.02;
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, 92);
  auto r = CalibrateZhang1d(scene.input);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->summary.success);
  EXPECT_NE(r->summary.message.find("too similar"), std::string::npos) << r->summary.message;
}

TEST(Zhang1d, FewerThanSixInstantsFail) {
  Zhang2004SceneOptions so;
  so.num_instants = 5;
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, 93);
  auto r = CalibrateZhang1d(scene.input);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->summary.success);
  EXPECT_NE(r->summary.message.find("too few instants: 5"), std::string::npos)
      << r->summary.message;
  // An instant with a single moving bead does not count.
  so.num_instants = 8;
  Zhang2004Scene more = SimulateZhang2004Scene(so, 94);
  for (int i = 0; i < 3; ++i) {
    more.input.observations[i].beads.resize(2);
    more.input.observations[i].uv.resize(2);
  }
  r = CalibrateZhang1d(more.input);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->summary.success);
  EXPECT_NE(r->summary.message.find("too few instants: 5"), std::string::npos)
      << r->summary.message;
}

// ---- Bad input and options.

TEST(Zhang1d, RejectsBadInput) {
  const Zhang2004Scene scene = SimulateZhang2004Scene(Zhang2004SceneOptions{}, 95);
  auto expect_error = [](const Zhang1dInput& input, const std::string& fragment) {
    auto r = CalibrateZhang1d(input);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find(fragment), std::string::npos) << r.status().message();
  };
  Zhang1dInput in = scene.input;
  in.observations[3].beads[1] = 7;
  expect_error(in, "bead index 7");
  in = scene.input;
  in.observations[4].uv[0].x() = std::numeric_limits<double>::infinity();
  expect_error(in, "non-finite");
  in = scene.input;
  in.observations[4].uv[1].y() = std::numeric_limits<double>::quiet_NaN();
  expect_error(in, "instant 4: bead 1 has non-finite pixel coordinates");
  in = scene.input;
  in.observations[3].beads[0] = -1;
  expect_error(in, "instant 3: bead index -1 is outside 0..2");
  in = scene.input;
  in.observations[5].beads[2] = in.observations[5].beads[1];
  expect_error(in, "observed twice");
  in = scene.input;
  in.observations[6].instant = in.observations[7].instant;
  expect_error(in, "appears twice");
  in = scene.input;
  in.string.bead_distances_m = {0.0, 0.5, 0.4};
  expect_error(in, "strictly increasing");
  in = scene.input;
  in.observations[2].uv.pop_back();
  expect_error(in, "pixel positions");

  Zhang1dOptions bad;
  bad.loss_scale_px = 0.0;
  auto r = CalibrateZhang1d(scene.input, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  bad = Zhang1dOptions();
  bad.fix_aspect_ratio = true;
  bad.aspect_ratio = -1.0;
  EXPECT_FALSE(CalibrateZhang1d(scene.input, bad).ok());
  bad = Zhang1dOptions();
  bad.select_distortion = true;
  bad.distortion_test_level = 0.0;
  r = CalibrateZhang1d(scene.input, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("distortion_test_level"), std::string::npos);
}

TEST(Zhang1d, FromDatasetGroupsOneCamerasBeadsByInstant) {
  Dataset dataset;
  dataset.rig.cameras = {{"a", 640, 480}, {"b", 800, 600}};
  dataset.rig.string.bead_distances_m = {0.0, 0.3, 0.6};
  for (int instant : {5, 2}) {
    for (int bead = 0; bead < 3; ++bead) {
      for (int cam = 0; cam < 2; ++cam) {
        BeadPoint p;
        p.camera = CameraIndex(cam);
        p.instant = InstantId(instant);
        p.bead = bead;
        p.uv = {10.0 * bead + cam, static_cast<double>(instant)};
        dataset.points.push_back(p);
      }
    }
  }
  auto in = Zhang1dInput::FromDataset(dataset, CameraIndex(1));
  ASSERT_TRUE(in.ok()) << in.status().ToString();
  EXPECT_EQ(in->image_width, 800);
  ASSERT_EQ(in->observations.size(), 2u);
  EXPECT_EQ(in->observations[0].instant, InstantId(2));
  ASSERT_EQ(in->observations[0].beads.size(), 3u);
  EXPECT_EQ(in->observations[0].uv[2].x(), 21.0);
  EXPECT_FALSE(Zhang1dInput::FromDataset(dataset, CameraIndex(2)).ok());
}

}  // namespace
}  // namespace plumb
