// SPDX-License-Identifier: Apache-2.0
// Tests of the observation generator: exact and noisy points, outliers, missing beads, dropped
// frames, invisible beads and the Dataset it builds.
#include "solver/simulation/observation_generator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace plumb::sim {
namespace {

SimulatedScene Scene(int instants, double drop_probability = 0.0) {
  SceneOptions o;
  o.SetNumInstantsPerHanging(instants);
  o.room.drop_probability = drop_probability;
  StatusOr<SimulatedScene> scene = SimulateScene(o);
  EXPECT_TRUE(scene.ok()) << scene.status().ToString();
  return std::move(scene).value();
}

TEST(ObservationGeneratorTest, NoiselessPointsAreTheExactProjections) {
  const SimulatedScene scene = Scene(50);
  StatusOr<SimulatedObservations> obs = MakeObservations(scene, ObservationOptions());
  ASSERT_TRUE(obs.ok()) << obs.status().ToString();
  const Dataset& d = obs->dataset;
  EXPECT_TRUE(d.Check().ok());
  EXPECT_EQ(d.rig.NumCameras(), 8);
  EXPECT_EQ(d.rig.string.bead_distances_m, scene.options.string.bead_distances_m);
  int expected = 0;
  for (int c = 0; c < 8; ++c) expected += scene.summary.visible_beads_per_camera[c];
  ASSERT_EQ(static_cast<int>(d.points.size()), expected);
  for (size_t i = 0; i < d.points.size(); ++i) {
    const BeadPoint& p = d.points[i];
    const SimInstant& instant = scene.instants[p.instant.value()];
    const BeadProjection& truth = instant.cameras[p.camera.value()].beads[p.bead];
    EXPECT_EQ(p.uv, truth.uv);
    EXPECT_EQ(obs->truth[i].true_uv, truth.uv);
    EXPECT_EQ(p.time_ns, instant.cameras[p.camera.value()].timestamp_ns);
    EXPECT_EQ(p.hanging, instant.hanging);
  }
  // Already in the order Dataset::Sort() gives.
  Dataset sorted = d;
  sorted.Sort();
  for (size_t i = 0; i < d.points.size(); ++i) {
    ASSERT_EQ(sorted.points[i].instant, d.points[i].instant);
    ASSERT_EQ(sorted.points[i].camera, d.points[i].camera);
    ASSERT_EQ(sorted.points[i].bead, d.points[i].bead);
  }
  EXPECT_EQ(obs->summary.final_cost, 0.0);
}

TEST(ObservationGeneratorTest, GaussianNoiseHasTheRequestedSigma) {
  const SimulatedScene scene = Scene(100);
  ObservationOptions o;
  o.noise_sigma_px = 0.7;
  o.seed = 3;
  StatusOr<SimulatedObservations> obs = MakeObservations(scene, o);
  ASSERT_TRUE(obs.ok()) << obs.status().ToString();
  double sum = 0.0, sum_sq = 0.0;
  int n = 0;
  for (size_t i = 0; i < obs->dataset.points.size(); ++i) {
    const Eigen::Vector2d e = obs->dataset.points[i].uv - obs->truth[i].true_uv;
    sum += e.x() + e.y();
    sum_sq += e.squaredNorm();
    n += 2;
  }
  ASSERT_GT(n, 5000);
  // Sample mean within 4 sigma / sqrt(n), sample std within 4 sigma / sqrt(2n).
  EXPECT_NEAR(sum / n, 0.0, 4.0 * 0.7 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(sum_sq / n), 0.7, 4.0 * 0.7 / std::sqrt(2.0 * n));
  EXPECT_NEAR(obs->summary.final_cost, std::sqrt(sum_sq / n), 1e-12);
  // Another seed gives other noise; the same seed the same.
  o.seed = 4;
  StatusOr<SimulatedObservations> other = MakeObservations(scene, o);
  o.seed = 3;
  StatusOr<SimulatedObservations> same = MakeObservations(scene, o);
  EXPECT_NE(other->dataset.points[10].uv, obs->dataset.points[10].uv);
  EXPECT_EQ(same->dataset.points[10].uv, obs->dataset.points[10].uv);
}

TEST(ObservationGeneratorTest, OutliersAreGrossAndCounted) {
  const SimulatedScene scene = Scene(100);
  ObservationOptions o;
  o.noise_sigma_px = 0.5;
  o.outlier_fraction = 0.05;
  o.outlier_min_px = 30.0;
  o.outlier_max_px = 100.0;
  StatusOr<SimulatedObservations> obs = MakeObservations(scene, o);
  ASSERT_TRUE(obs.ok()) << obs.status().ToString();
  const int n = obs->summary.num_points;
  int outliers = 0;
  for (size_t i = 0; i < obs->dataset.points.size(); ++i) {
    const double error = (obs->dataset.points[i].uv - obs->truth[i].true_uv).norm();
    if (obs->truth[i].outlier) {
      ++outliers;
      EXPECT_GE(error, 30.0 - 1e-9);  // Clamping into the image only happens at the border.
      EXPECT_LE(error, 100.0 + 1e-9);
    } else {
      EXPECT_LT(error, 0.5 * 6.0);  // Gaussian: beyond 6 sigma (2-D) essentially never.
    }
  }
  EXPECT_EQ(outliers, obs->summary.num_outliers);
  EXPECT_NEAR(outliers, 0.05 * n, 4.0 * std::sqrt(n * 0.05 * 0.95));
}

TEST(ObservationGeneratorTest, MissingBeadsAndBorderMargin) {
  const SimulatedScene scene = Scene(100);
  StatusOr<SimulatedObservations> all = MakeObservations(scene, ObservationOptions());
  ObservationOptions o;
  o.missing_probability = 0.2;
  StatusOr<SimulatedObservations> some = MakeObservations(scene, o);
  ASSERT_TRUE(all.ok() && some.ok());
  const int n = all->summary.num_points;
  EXPECT_NEAR(some->summary.num_points, 0.8 * n, 4.0 * std::sqrt(n * 0.2 * 0.8));
  EXPECT_EQ(some->summary.num_missing, n - some->summary.num_points);
  // A huge margin removes exactly the beads near the border.
  o = ObservationOptions();
  o.border_margin_px = 300.0;
  StatusOr<SimulatedObservations> inner = MakeObservations(scene, o);
  ASSERT_TRUE(inner.ok());
  EXPECT_LT(inner->summary.num_points, n);
  for (const BeadPoint& p : inner->dataset.points) {
    const CameraInfo& c = inner->dataset.rig.cameras[p.camera.value()];
    EXPECT_GE(p.uv.x(), 299.5);
    EXPECT_LE(p.uv.x(), c.width - 300.5);
    EXPECT_GE(p.uv.y(), 299.5);
    EXPECT_LE(p.uv.y(), c.height - 300.5);
  }
}

TEST(ObservationGeneratorTest, DroppedCapturesReportNothing) {
  const SimulatedScene scene = Scene(100, 0.2);
  StatusOr<SimulatedObservations> obs = MakeObservations(scene, ObservationOptions());
  ASSERT_TRUE(obs.ok()) << obs.status().ToString();
  std::set<std::pair<int, int64_t>> reported;
  for (const BeadPoint& p : obs->dataset.points) {
    reported.insert({p.camera.value(), p.instant.value()});
  }
  int dropped = 0;
  for (const SimInstant& instant : scene.instants) {
    for (int c = 0; c < scene.NumCameras(); ++c) {
      if (instant.cameras[c].dropped) {
        ++dropped;
        EXPECT_EQ(reported.count({c, instant.id.value()}), 0u);
      }
    }
  }
  EXPECT_GT(dropped, 0);
  EXPECT_EQ(obs->summary.num_dropped_captures, dropped);
  ObservationOptions keep;
  keep.apply_drops = false;
  StatusOr<SimulatedObservations> kept = MakeObservations(scene, keep);
  EXPECT_GT(kept->summary.num_points, obs->summary.num_points);
}

TEST(ObservationGeneratorTest, Zhang2004ExperimentKeepsOutOfImagePointsOnRequest) {
  StatusOr<SimulatedScene> scene = SimulateScene(Zhang2004ExperimentOptions(100, 2));
  ASSERT_TRUE(scene.ok());
  StatusOr<SimulatedObservations> visible = MakeObservations(*scene, ObservationOptions());
  ObservationOptions o;
  o.include_invisible = true;
  StatusOr<SimulatedObservations> all = MakeObservations(*scene, o);
  ASSERT_TRUE(visible.ok() && all.ok());
  // Zhang (2004), §2.5.7, projects all three points of every orientation, in the image or not.
  EXPECT_EQ(all->summary.num_points, 300);
  EXPECT_LT(visible->summary.num_points, 300);
  int outside = 0;
  for (const PointTruth& t : all->truth) outside += t.visible ? 0 : 1;
  EXPECT_EQ(outside, 300 - visible->summary.num_points);
}

TEST(ObservationGeneratorTest, CheckRefusesBadOptions) {
  const SimulatedScene scene = Scene(2);
  ObservationOptions o;
  o.noise_sigma_px = -1.0;
  EXPECT_NE(MakeObservations(scene, o).status().message().find("noise_sigma_px"),
            std::string::npos);
  o = ObservationOptions();
  o.outlier_fraction = 1.5;
  EXPECT_NE(MakeObservations(scene, o).status().message().find("outlier_fraction"),
            std::string::npos);
  o = ObservationOptions();
  o.outlier_min_px = 50;
  o.outlier_max_px = 10;
  EXPECT_FALSE(MakeObservations(scene, o).ok());
}

}  // namespace
}  // namespace plumb::sim
