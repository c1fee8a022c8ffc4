// SPDX-License-Identifier: Apache-2.0
// Tests of the fixed-point image estimation: line fit and its covariance against Monte Carlo,
// exact intersection, statistical efficiency of the weighting, robustness to outlier lines,
// the combined visible estimate (2.48), and degenerate input.
#include "solver/zhang1d/fixed_point.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "solver/math/constants.h"

namespace plumb {
namespace {

// Image lines of a string through `a`: beads at distances `t` (pixels along the line) in random
// directions, with Gaussian noise `sigma` on every bead.
struct Lines {
  std::vector<ImageLine> lines;
  std::vector<Eigen::Vector2d> fixed_observations;  // a + noise, one per line.
};

Lines MakeLines(const Eigen::Vector2d& a, int count, const std::vector<double>& t, double sigma,
                std::mt19937* rng) {
  std::uniform_real_distribution<double> angle(0.0, kPi);
  std::uniform_real_distribution<double> scale(0.6, 1.4);
  std::normal_distribution<double> noise(0.0, sigma);
  Lines out;
  for (int i = 0; i < count; ++i) {
    const double psi = angle(*rng);
    const double s = scale(*rng);
    const Eigen::Vector2d dir(std::cos(psi), std::sin(psi));
    std::vector<Eigen::Vector2d> pts;
    pts.reserve(t.size());
    for (double ti : t) pts.push_back(a + s * ti * dir + Eigen::Vector2d(noise(*rng), noise(*rng)));
    ImageLine line;
    EXPECT_TRUE(FitImageLine(pts, &line));
    out.lines.push_back(line);
    out.fixed_observations.push_back(a + Eigen::Vector2d(noise(*rng), noise(*rng)));
  }
  return out;
}

TEST(FixedPoint, LineFitIsExactAndItsCovarianceMatchesMonteCarlo) {
  const std::vector<Eigen::Vector2d> exact = {{10, 20}, {40, 60}, {70, 100}, {160, 220}};
  ImageLine line;
  ASSERT_TRUE(FitImageLine(exact, &line));
  EXPECT_NEAR(line.l.head<2>().norm(), 1.0, 1e-12);
  for (const auto& p : exact) EXPECT_NEAR(line.Distance(p), 0.0, 1e-9);
  EXPECT_NEAR(line.residual_px2, 0.0, 1e-9);

  // Predicted variance of l^T m~ at a far point versus the spread over noisy refits.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Eigen::Vector2d far(-300.0, -380.0);
  const int trials = 4000;
  double sum = 0.0, sum2 = 0.0;
  double predicted = 0.0;
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<Eigen::Vector2d> pts = exact;
    for (auto& p : pts) p += Eigen::Vector2d(noise(rng), noise(rng));
    ImageLine fit;
    ASSERT_TRUE(FitImageLine(pts, &fit));
    // Compare l up to sign: orient like the exact line.
    if (fit.l.dot(line.l) < 0) fit.l = -fit.l;
    const double r = fit.l.dot(far.homogeneous());
    sum += r;
    sum2 += r * r;
    predicted += fit.Variance(far);
  }
  const double mean = sum / trials;
  const double var = sum2 / trials - mean * mean;
  // The Monte Carlo variance has a relative standard error of sqrt(2/4000) = 2.2 %.
  EXPECT_NEAR(var / (predicted / trials), 1.0, 0.1);
}

TEST(FixedPoint, FitRejectsDegeneratePoints) {
  ImageLine line;
  EXPECT_FALSE(FitImageLine({{1, 1}}, &line));
  EXPECT_FALSE(FitImageLine({{1, 1}, {1, 1}, {1, 1}}, &line));
  EXPECT_TRUE(FitImageLine({{1, 1}, {2, 1}}, &line));
}

TEST(FixedPoint, HiddenIntersectionIsExactOnNoiselessLines) {
  std::mt19937 rng(4);
  const Eigen::Vector2d a(321.5, -45.25);
  const Lines l = MakeLines(a, 30, {150, 280, 400}, 0.0, &rng);
  for (bool robust : {true, false}) {
    FixedPointOptions options;
    options.robust_start = robust;
    auto r = EstimateHiddenFixedPoint(l.lines, options);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_NEAR((r->image_point - a).norm(), 0.0, 1e-9);
    EXPECT_EQ(r->num_outliers, 0);
    EXPECT_TRUE(r->summary.success);
  }
}

TEST(FixedPoint, HiddenEstimateIsUnbiasedWithTheReportedCovariance) {
  std::mt19937 rng(5);
  const Eigen::Vector2d a(300.0, 500.0);
  const int trials = 300;
  Eigen::Matrix2d empirical = Eigen::Matrix2d::Zero();
  Eigen::Matrix2d reported = Eigen::Matrix2d::Zero();
  Eigen::Vector2d bias = Eigen::Vector2d::Zero();
  double sigma_sum = 0.0;
  for (int trial = 0; trial < trials; ++trial) {
    const Lines l = MakeLines(a, 40, {120, 260, 380}, 0.8, &rng);
    auto r = EstimateHiddenFixedPoint(l.lines);
    ASSERT_TRUE(r.ok());
    const Eigen::Vector2d e = r->image_point - a;
    empirical += e * e.transpose();
    bias += e;
    reported += r->covariance;
    sigma_sum += r->sigma_px;
  }
  empirical /= trials;
  reported /= trials;
  bias /= trials;
  EXPECT_NEAR(sigma_sum / trials, 0.8, 0.08);
  // Trace ratio within the Monte Carlo error (~8 % for 300 trials) plus the robust weights' loss.
  EXPECT_NEAR(empirical.trace() / reported.trace(), 1.0, 0.25);
  EXPECT_LT(bias.norm(), 4.0 * std::sqrt(reported.trace() / trials));
}

TEST(FixedPoint, ReweightingBeatsEqualWeights) {
  // Lines whose beads are far from the fixed point are much less certain there; the weights
  // w_i = 1/(a~^T Lambda_i a~) must do better than treating every line alike.
  std::mt19937 rng(6);
  const Eigen::Vector2d a(0.0, 0.0);
  double err_weighted = 0.0, err_equal = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    Lines near_lines = MakeLines(a, 15, {20, 60, 100}, 1.0, &rng);
    Lines far_lines = MakeLines(a, 15, {600, 640, 680}, 1.0, &rng);
    std::vector<ImageLine> all = near_lines.lines;
    all.insert(all.end(), far_lines.lines.begin(), far_lines.lines.end());
    FixedPointOptions options;
    options.loss = FixedPointOptions::Loss::kNone;
    options.robust_start = false;
    auto w = EstimateHiddenFixedPoint(all, options);
    ASSERT_TRUE(w.ok());
    err_weighted += (w->image_point - a).squaredNorm();
    // Equal weights: the unweighted least squares on unit normals.
    Eigen::Matrix2d m = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    for (const ImageLine& line : all) {
      const Eigen::Vector2d n = line.l.head<2>();
      const double q = line.l[2];
      m += n * n.transpose();
      b -= q * n;
    }
    err_equal += (m.inverse() * b - a).squaredNorm();
  }
  EXPECT_LT(err_weighted, 0.5 * err_equal);
}

TEST(FixedPoint, OutlierLinesAreRejected) {
  std::mt19937 rng(7);
  const Eigen::Vector2d a(250.0, -120.0);
  Lines l = MakeLines(a, 40, {100, 220, 330}, 0.5, &rng);
  const size_t good = l.lines.size();
  // 12 lines of beads that belong to something else (30 % of all lines).
  Lines wrong = MakeLines(Eigen::Vector2d(700.0, 400.0), 12, {50, 150, 250}, 0.5, &rng);
  l.lines.insert(l.lines.end(), wrong.lines.begin(), wrong.lines.end());

  auto robust = EstimateHiddenFixedPoint(l.lines);
  ASSERT_TRUE(robust.ok());
  EXPECT_LT((robust->image_point - a).norm(), 4.0 * std::sqrt(robust->covariance.trace()));
  EXPECT_EQ(robust->num_outliers, 12);
  for (size_t i = 0; i < l.lines.size(); ++i) EXPECT_EQ(robust->line_inlier[i], i < good) << i;

  FixedPointOptions plain;
  plain.loss = FixedPointOptions::Loss::kNone;
  plain.robust_start = false;
  plain.outlier_sigmas = 1e9;
  auto naive = EstimateHiddenFixedPoint(l.lines, plain);
  ASSERT_TRUE(naive.ok());
  EXPECT_GT((naive->image_point - a).norm(), 10.0 * (robust->image_point - a).norm());
}

TEST(FixedPoint, VisibleCombinedEstimateBeatsTheMeanOfTheObservations) {
  // Lines fitted to the moving beads (50 px and 400 px from the fixed point) carry information on
  // a along their normals: per axis about 30 / 1.33 / 2 = 11 on top of the 30 of the points, an
  // expected mean squared error ratio of 30 / 41 = 0.73 (Monte Carlo error ~5 % here).
  std::mt19937 rng(8);
  const Eigen::Vector2d a(320.0, 470.0);
  for (FixedPointOptions::Loss loss :
       {FixedPointOptions::Loss::kNone, FixedPointOptions::Loss::kHuber}) {
    double err_combined = 0.0, err_mean = 0.0;
    for (int trial = 0; trial < 400; ++trial) {
      const Lines l = MakeLines(a, 30, {50, 400}, 1.0, &rng);
      FixedPointOptions options;
      options.loss = loss;
      auto r = EstimateVisibleFixedPoint(l.lines, l.fixed_observations, options);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      err_combined += (r->image_point - a).squaredNorm();
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const auto& p : l.fixed_observations) mean += p;
      mean /= l.fixed_observations.size();
      err_mean += (mean - a).squaredNorm();
    }
    EXPECT_LT(err_combined, 0.85 * err_mean) << static_cast<int>(loss);
  }
}

TEST(FixedPoint, VisibleRejectsOutlierObservations) {
  std::mt19937 rng(9);
  const Eigen::Vector2d a(100.0, 100.0);
  Lines l = MakeLines(a, 30, {200, 400}, 0.5, &rng);
  for (int i = 0; i < 5; ++i) l.fixed_observations[i] += Eigen::Vector2d(40.0, 25.0);
  auto r = EstimateVisibleFixedPoint(l.lines, l.fixed_observations);
  ASSERT_TRUE(r.ok());
  EXPECT_LT((r->image_point - a).norm(), 4.0 * std::sqrt(r->covariance.trace()));
  for (int i = 0; i < 30; ++i) EXPECT_EQ(r->point_inlier[i], i >= 5) << i;
}

TEST(FixedPoint, ParallelLinesFail) {
  std::vector<ImageLine> lines;
  for (int i = 0; i < 10; ++i) {
    ImageLine line;
    ASSERT_TRUE(FitImageLine({{0.0, 10.0 * i}, {100.0, 10.0 * i}, {200.0, 10.0 * i}}, &line));
    lines.push_back(line);
  }
  auto r = EstimateHiddenFixedPoint(lines);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("parallel"), std::string::npos);
  EXPECT_FALSE(EstimateHiddenFixedPoint({lines[0]}).ok());
  EXPECT_FALSE(EstimateVisibleFixedPoint({}, {}).ok());
}

TEST(FixedPoint, OptionsAreChecked) {
  FixedPointOptions options;
  options.loss_scale_sigmas = 0.0;
  EXPECT_FALSE(options.Check().ok());
  options = FixedPointOptions();
  options.max_iterations = 0;
  EXPECT_FALSE(options.Check().ok());
  std::mt19937 rng(10);
  const Lines l = MakeLines({0, 0}, 5, {10, 20, 30}, 0.1, &rng);
  EXPECT_EQ(EstimateHiddenFixedPoint(l.lines, options).status().code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace plumb
