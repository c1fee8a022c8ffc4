// SPDX-License-Identifier: Apache-2.0
// Tests of the next-hanging suggestions: on the ceiling and inside the cameras' footprint, and
// the predicted camera-centre uncertainty checked against reality: a second hanging simulated
// at the suggested point and at other candidates, solved, and its reported uncertainty compared
// with the prediction.
#include "solver/network/next_hanging.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "solver/math/statistics.h"
#include "solver/network/network_test_util.h"

namespace plumb {
namespace {

using testing::RoomSpec;
using testing::SimulatedRoom;

RoomSpec OneHanging(uint64_t seed) {
  RoomSpec spec;
  spec.num_cameras = 6;
  spec.num_instants = 200;
  spec.noise_px = 0.3;
  spec.seed = seed;
  return spec;
}

// The maximum-likelihood estimate (solved from the truth: the bundle frame is the world frame,
// camera 0 the gauge) and the covariance it reports.
struct Solved {
  BundleProblem problem;
  NetworkCovariance covariance;
};

Solved SolveFromTruth(const SimulatedRoom& room) {
  Solved s;
  s.problem = testing::TruthProblem(room);
  NetworkBundleOptions options;
  options.loss = RobustLoss::kNone;
  options.max_outlier_rounds = 0;
  options.num_threads = 2;
  auto summary = SolveNetworkBundle(options, &s.problem);
  EXPECT_TRUE(summary.ok()) << summary.status().ToString();
  NetworkCovarianceOptions co;
  co.num_threads = 2;
  auto cov = ComputeNetworkCovariance(s.problem, co);
  EXPECT_TRUE(cov.ok()) << cov.status().ToString();
  if (cov.ok()) {
    s.covariance = std::move(*cov);
  }
  return s;
}

double MeanCenterStdDev(const Solved& s) {
  double sum = 0.0;
  int n = 0;
  for (double sd : CameraCenterStdDevs(s.problem, s.covariance)) {
    if (sd <= 0.0) {
      continue;
    }
    sum += sd;
    ++n;
  }
  return sum / n;
}

NextHangingInput InputFor(const SimulatedRoom& room, const Solved& s) {
  NextHangingInput input;
  input.problem = &s.problem;
  input.covariance = &s.covariance;
  for (const sim::SimCamera& c : room.scene.cameras) {
    input.image_sizes.emplace_back(c.info.width, c.info.height);
    input.camera_names.push_back(c.info.id);
  }
  return input;
}

// The room of `spec` with a second hanging (as many instants as the first) from `second_world`.
SimulatedRoom WithSecondHanging(const RoomSpec& spec, const SimulatedRoom& base,
                                const Eigen::Vector3d& second_world) {
  sim::SceneOptions so = testing::SceneOptionsFor(spec);
  sim::HangingOptions second = so.hangings.front();
  second.fixed_point_in_room = base.scene.world_from_room.Inverse() * second_world;
  so.hangings.push_back(second);
  auto scene = sim::SimulateScene(so);
  EXPECT_TRUE(scene.ok()) << scene.status().ToString();
  sim::ObservationOptions oo;
  oo.noise_sigma_px = spec.noise_px;
  oo.seed = spec.seed + 1000;
  auto obs = sim::MakeObservations(*scene, oo);
  EXPECT_TRUE(obs.ok()) << obs.status().ToString();
  return SimulatedRoom{std::move(*scene), std::move(*obs)};
}

// Cameras of the simulation (the truth) in whose image every bead of the string hanging at rest
// from `fixed_point_world` lies.
int TrueCamerasSeeingAtRest(const sim::SimulatedScene& scene,
                            const Eigen::Vector3d& fixed_point_world) {
  int n = 0;
  for (const sim::SimCamera& cam : scene.cameras) {
    bool all = true;
    for (double d : scene.options.string.bead_distances_m) {
      if (d <= 0.0) {
        continue;
      }
      all = all &&
            sim::ProjectToCamera(cam, fixed_point_world - d * Eigen::Vector3d::UnitZ()).in_image;
    }
    n += all ? 1 : 0;
  }
  return n;
}

TEST(NextHanging, SuggestsPointsOnTheCeilingInsideTheFootprintBestFirst) {
  const RoomSpec spec = OneHanging(3);
  auto room = testing::SimulateRoom(spec);
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  const Solved solved = SolveFromTruth(*room);
  NextHangingOptions options;
  options.num_threads = 2;
  auto r = SuggestNextHangings(InputFor(*room, solved), options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_FALSE(r->suggestions.empty());
  EXPECT_TRUE(r->summary.success);
  EXPECT_EQ(r->summary.num_swing_instants, spec.num_instants);
  const double string_length = spec.bead_distances_m.back();
  // The estimated fixed point (the bundle frame is the world frame here).
  const Eigen::Vector3d first_fixed_point = solved.problem.fixed_points.front();
  for (size_t k = 0; k < r->suggestions.size(); ++k) {
    const SuggestedHanging& s = r->suggestions[k];
    // On the ceiling: the plane through the (estimated) fixed point, normal to gravity (+Z).
    EXPECT_NEAR(s.fixed_point_world.z(), first_fixed_point.z(), 1e-9) << k;
    // Inside the footprint: the true cameras see the whole string hanging there.
    EXPECT_GE(TrueCamerasSeeingAtRest(room->scene, s.fixed_point_world), options.min_cameras) << k;
    EXPECT_LT(s.predicted_mean_center_stddev_m, s.current_mean_center_stddev_m) << k;
    EXPECT_LE(s.predicted_max_center_stddev_m, s.current_max_center_stddev_m) << k;
    EXPECT_FALSE(s.cameras_gaining.empty()) << k;
    if (k > 0) {
      EXPECT_GE(s.predicted_mean_center_stddev_m,
                r->suggestions[k - 1].predicted_mean_center_stddev_m);
      for (size_t j = 0; j < k; ++j) {
        EXPECT_GE((s.fixed_point_world - r->suggestions[j].fixed_point_world).norm(),
                  string_length);
      }
    }
  }
  // The candidates are ranked; the best is the first suggestion, and repeating the existing
  // hanging is a candidate that ranks no better.
  EXPECT_EQ(r->candidates.front().fixed_point_world, r->suggestions.front().fixed_point_world);
  for (size_t k = 1; k < r->candidates.size(); ++k) {
    EXPECT_GE(r->candidates[k].mean_center_stddev_m, r->candidates[k - 1].mean_center_stddev_m);
  }
  auto again = PredictHanging(InputFor(*room, solved), first_fixed_point, options);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_GE(again->mean_center_stddev_m, r->suggestions.front().predicted_mean_center_stddev_m);
  // Repeating the whole swing from the same point doubles the cameras' information (the first
  // fixed point is eliminated from the current one as the new one is from the added one), up to
  // the beads the prediction counts differently (it knows no bead hiding another): the
  // camera-centre standard deviations shrink by sqrt(2 / (2 + delta)) for a relative excess
  // delta of predicted beads, i.e. by 1 - delta / 4 to first order.
  NextHangingOptions whole = options;
  whole.max_swing_instants = 0;
  auto twice = PredictHanging(InputFor(*room, solved), first_fixed_point, whole);
  ASSERT_TRUE(twice.ok()) << twice.status().ToString();
  int num_real = 0;
  for (const BundleObservation& o : solved.problem.observations) {
    num_real += o.inlier ? 1 : 0;
  }
  const double delta = twice->num_observations / num_real - 1.0;
  const double ratio =
      twice->mean_center_stddev_m / (r->current_mean_center_stddev_m / std::sqrt(2.0));
  // Plus the rounding of two inversions: machine epsilon times the condition number.
  const double rounding =
      solved.covariance.condition_number * std::numeric_limits<double>::epsilon();
  EXPECT_NEAR(ratio, std::sqrt(2.0 / (2.0 + delta)), std::abs(delta) / 4.0 + rounding);
}

// The prediction against reality. Per room (seed): the suggested point, the worst-ranked
// candidate and the existing fixed point each get a real second hanging (the simulator's own
// swing, a fresh draw of the same pendulum process, not the predicted one), which is solved; the
// mean camera-centre standard deviation it reports is compared with the predicted one.
//
// The tolerance is the sampling variability of one swing: at the existing fixed point the
// prediction and the real second hanging differ by nothing but the swing drawn (same place,
// same cameras, same data before), so the RMS over the seeds of their relative difference, s,
// is what a different draw of the swing alone does. The suggestion's relative error must stay
// within 3 s in every room and its mean over the K rooms within 3 s / sqrt(K).
TEST(NextHanging, PredictionMatchesTheSolvedSecondHanging) {
  struct Placement {
    const char* name;
    std::vector<double> predicted, realized;
  };
  Placement placements[3] = {
      {"suggested", {}, {}}, {"worst candidate", {}, {}}, {"existing point", {}, {}}};
  std::vector<double> current;
  for (uint64_t seed : {11u, 12u, 13u}) {
    const RoomSpec spec = OneHanging(seed);
    auto room = testing::SimulateRoom(spec);
    ASSERT_TRUE(room.ok()) << room.status().ToString();
    const Solved solved = SolveFromTruth(*room);
    NextHangingOptions options;
    options.num_threads = 2;
    const NextHangingInput input = InputFor(*room, solved);
    auto r = SuggestNextHangings(input, options);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    current.push_back(r->current_mean_center_stddev_m);
    auto existing = PredictHanging(input, solved.problem.fixed_points.front(), options);
    ASSERT_TRUE(existing.ok());
    const CandidateHanging* where[3] = {&r->candidates.front(), &r->candidates.back(), &*existing};
    for (int k = 0; k < 3; ++k) {
      const SimulatedRoom two = WithSecondHanging(spec, *room, where[k]->fixed_point_world);
      placements[k].predicted.push_back(where[k]->mean_center_stddev_m);
      placements[k].realized.push_back(MeanCenterStdDev(SolveFromTruth(two)));
      std::printf(
          "seed %d %-16s (%6.3f, %6.3f): now %.3f mm, predicted %.3f mm, realized %.3f mm\n",
          static_cast<int>(seed), placements[k].name, where[k]->fixed_point_world.x(),
          where[k]->fixed_point_world.y(), 1e3 * current.back(),
          1e3 * placements[k].predicted.back(), 1e3 * placements[k].realized.back());
    }
  }
  const size_t num_rooms = current.size();
  auto relative_error = [](const Placement& p, size_t k) {
    return p.realized[k] / p.predicted[k] - 1.0;
  };
  double sum_sq = 0.0;
  for (size_t k = 0; k < num_rooms; ++k) {
    sum_sq += std::pow(relative_error(placements[2], k), 2);
  }
  const double s = std::sqrt(sum_sq / num_rooms);
  double mean_error = 0.0;
  for (size_t k = 0; k < num_rooms; ++k) {
    // Reality ranks the suggestion first: better than the worst candidate and than hanging again
    // from the same point.
    EXPECT_LT(placements[0].realized[k], placements[1].realized[k]) << "room " << k;
    EXPECT_LT(placements[0].realized[k], placements[2].realized[k]) << "room " << k;
    // And the improvement is the predicted one within the sampling variability.
    for (int p : {0, 1}) {
      EXPECT_LT(std::abs(relative_error(placements[p], k)), 3.0 * s)
          << placements[p].name << " in room " << k << ": predicted " << placements[p].predicted[k]
          << " m, realized " << placements[p].realized[k] << " m";
    }
    mean_error += relative_error(placements[0], k) / num_rooms;
  }
  EXPECT_LT(std::abs(mean_error), 3.0 * s / std::sqrt(static_cast<double>(num_rooms)))
      << "s = " << s;
  // The suggestion is worth it: it shrinks the uncertainty by more than the sampling variability.
  for (size_t k = 0; k < num_rooms; ++k) {
    EXPECT_LT(placements[0].realized[k], current[k] * (1.0 - 3.0 * s)) << "room " << k;
  }
}

TEST(NextHanging, RefusesBadOptionsAndInputs) {
  NextHangingOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.grid_size = 1;
  EXPECT_FALSE(o.Check().ok());
  o = NextHangingOptions();
  o.gaining_fraction = 0.0;
  EXPECT_FALSE(o.Check().ok());
  o = NextHangingOptions();
  o.min_separation_m = -1.0;
  EXPECT_FALSE(o.Check().ok());
  NextHangingInput input;
  auto r = SuggestNextHangings(input, NextHangingOptions());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace plumb
