// SPDX-License-Identifier: Apache-2.0
// Tests of the spherical pendulum: physics (period, energy, damping), integrator order, planar
// mode, pushes and the lazily integrated trajectory.
#include "solver/simulation/pendulum.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "solver/math/constants.h"

namespace plumb::sim {
namespace {

PendulumOptions FreeOptions(double step_s) {
  PendulumOptions o;
  o.equivalent_length_m = 0.75;
  o.step_s = step_s;
  return o;
}

// Largest |E(t) - E(0)| over `duration_s`, relative to the potential scale g / L.
double MaxRelativeEnergyError(double step_s, double duration_s) {
  const PendulumOptions o = FreeOptions(step_s);
  const PendulumState release =
      ReleaseState(30.0 * kPi / 180.0, 0.3, 0.5, o.gravity_mps2, o.equivalent_length_m);
  PendulumTrajectory trajectory(o, release);
  const double e0 = trajectory.Energy(release);
  double worst = 0.0;
  for (int i = 0; 0.0137 * i <= duration_s; ++i) {  // Also between grid points.
    const double t = 0.0137 * i;
    worst = std::max(worst, std::abs(trajectory.Energy(trajectory.StateAt(t)) - e0));
  }
  return worst / (o.gravity_mps2 / o.equivalent_length_m);
}

TEST(PendulumTest, EquivalentLengthOfEqualBeads) {
  EXPECT_DOUBLE_EQ(EquivalentPendulumLength({0.25, 0.5, 0.75, 1.0}), 1.875 / 2.5);
  EXPECT_DOUBLE_EQ(EquivalentPendulumLength({0.0, 0.35, 0.70}), (0.35 * 0.35 + 0.49) / 1.05);
  EXPECT_EQ(EquivalentPendulumLength({0.0}), 0.0);
}

TEST(PendulumTest, SmallSwingHasThePendulumPeriod) {
  const PendulumOptions o = FreeOptions(0.001);
  const double theta0 = 2.0 * kPi / 180.0;
  PendulumTrajectory trajectory(o, ReleaseState(theta0, 0.0, 0.0, o.gravity_mps2, 0.75));
  // Released at rest at +x: u_x crosses zero downwards at T/4, 5T/4, ... Find two crossings.
  std::vector<double> crossings;
  double previous = trajectory.StateAt(0.0).direction.x();
  for (double t = 0.001; t < 4.0 && crossings.size() < 2; t += 0.001) {
    const double x = trajectory.StateAt(t).direction.x();
    if (previous > 0.0 && x <= 0.0) crossings.push_back(t - 0.001 * x / (x - previous));
    previous = x;
  }
  ASSERT_EQ(crossings.size(), 2u);
  // Finite-amplitude period: 2 pi sqrt(L/g) (1 + theta0^2 / 16 + ...).
  const double expected = 2.0 * kPi * std::sqrt(0.75 / o.gravity_mps2) * (1 + theta0 * theta0 / 16);
  // Linear interpolation of the crossing errs by O(step^2 * omega^2) ~ 1e-6 s.
  EXPECT_NEAR(crossings[1] - crossings[0], expected, 1e-5);
}

TEST(PendulumTest, EnergyConservedToIntegratorOrder) {
  // RK4 is fourth order: halving the step must shrink the energy error over a fixed horizon by
  // at least 2^4 (with 25 % slack; on this smooth oscillation it is observed near 2^5), and no
  // more than 2^6 (a larger ratio would mean the error is rounding, not truncation).
  const double coarse = MaxRelativeEnergyError(0.02, 60.0);
  const double fine = MaxRelativeEnergyError(0.01, 60.0);
  const double order = std::log2(coarse / fine);
  EXPECT_GT(order, 3.6) << "coarse " << coarse << " fine " << fine;
  EXPECT_LT(order, 6.0) << "coarse " << coarse << " fine " << fine;
  // At the default step the fourth-order law predicts at most fine / 16.
  const double at_default = MaxRelativeEnergyError(0.005, 60.0);
  EXPECT_LT(at_default, fine / 16.0);
  EXPECT_LT(at_default, 1e-8);
}

TEST(PendulumTest, DampingNeverAddsEnergy) {
  PendulumOptions o = FreeOptions(0.005);
  o.damping_per_s = 0.2;
  const PendulumState release = ReleaseState(0.5, 1.0, 0.7, o.gravity_mps2, 0.75);
  PendulumTrajectory trajectory(o, release);
  double previous = trajectory.Energy(release);
  for (int i = 1; i < 400; ++i) {  // t = 0.05, 0.10, ..., 19.95 s.
    const double t = 0.05 * i;
    const double e = trajectory.Energy(trajectory.StateAt(t));
    EXPECT_LE(e, previous + 1e-9) << "t = " << t;
    previous = e;
  }
  // dE/dt = -damping |w|^2: after 20 s the swing must have lost a good part of its energy.
  const double bottom = -o.gravity_mps2 / 0.75;
  EXPECT_LT(previous - bottom, 0.2 * (trajectory.Energy(release) - bottom));
}

TEST(PendulumTest, StateStaysOnTheSphere) {
  PendulumOptions o = FreeOptions(0.005);
  o.push_rate_hz = 1.0;
  PendulumTrajectory trajectory(o, ReleaseState(0.4, 2.0, 0.3, o.gravity_mps2, 0.75));
  for (int i = 0; i < 411; ++i) {  // t = 0, 0.0731, ..., 29.971 s.
    const double t = 0.0731 * i;
    const PendulumState s = trajectory.StateAt(t);
    EXPECT_NEAR(s.direction.norm(), 1.0, 1e-12);
    EXPECT_NEAR(s.direction.dot(s.angular_velocity), 0.0, 1e-12);
  }
}

TEST(PendulumTest, PlanarModeStaysInItsPlaneThroughPushes) {
  PendulumOptions o = FreeOptions(0.005);
  o.planar = true;
  const double azimuth = 0.7;
  o.plane_normal = Eigen::Vector3d(-std::sin(azimuth), std::cos(azimuth), 0.0);
  o.push_rate_hz = 0.5;
  o.push_strength_rad_s = 1.0;
  o.seed = 3;
  PendulumTrajectory trajectory(o, ReleaseState(0.3, azimuth, 0.0, o.gravity_mps2, 0.75));
  double min_energy = 1e9, max_energy = -1e9;
  for (int i = 0; i < 1161; ++i) {  // t = 0, 0.0517, ..., 59.972 s.
    const double t = 0.0517 * i;
    const PendulumState s = trajectory.StateAt(t);
    EXPECT_NEAR(s.direction.dot(o.plane_normal), 0.0, 1e-12) << "t = " << t;
    const double e = trajectory.Energy(s);
    min_energy = std::min(min_energy, e);
    max_energy = std::max(max_energy, e);
  }
  ASSERT_GE(trajectory.PushTimes().size(), 10u);
  // Without damping only the pushes change the energy: they did change the amplitude.
  EXPECT_GT(max_energy - min_energy, 0.5);
}

TEST(PendulumTest, PushesChangeTheSwingPlane) {
  PendulumOptions o = FreeOptions(0.005);
  o.push_rate_hz = 0.2;
  o.seed = 11;
  const double azimuth = 0.0;
  const Eigen::Vector3d normal(0.0, 1.0, 0.0);  // Released at rest: swings in the x-z plane.
  PendulumTrajectory trajectory(o, ReleaseState(0.4, azimuth, 0.0, o.gravity_mps2, 0.75));
  trajectory.StateAt(60.0);
  const std::vector<double> pushes = trajectory.PushTimes();
  ASSERT_GE(pushes.size(), 2u);
  ASSERT_GT(pushes[0], 0.5);
  double before = 0.0;
  for (int i = 0; 0.01 * i < pushes[0] - 1e-3; ++i) {
    const double t = 0.01 * i;
    before = std::max(before, std::abs(trajectory.StateAt(t).direction.dot(normal)));
  }
  EXPECT_LT(before, 1e-9);
  // The vertical angular momentum (conserved between pushes) is 0 in a planar swing; a push
  // gives it a value, and the string leaves the plane.
  EXPECT_NEAR(trajectory.StateAt(pushes[0] - 1e-3).angular_velocity.z(), 0.0, 1e-9);
  const double lz_after = trajectory.StateAt(pushes[0] + 0.01).angular_velocity.z();
  EXPECT_GT(std::abs(lz_after), 1e-3);
  double after = 0.0;
  for (int i = 0; pushes[0] + 0.01 * i < pushes[1]; ++i) {
    const double t = pushes[0] + 0.01 * i;
    after = std::max(after, std::abs(trajectory.StateAt(t).direction.dot(normal)));
    // Between pushes, L_z is conserved (gravity's torque is horizontal).
    EXPECT_NEAR(trajectory.StateAt(t).angular_velocity.z(), lz_after, 1e-6);
  }
  EXPECT_GT(after, 0.02);
}

TEST(PendulumTest, PushesNeverExceedTheMaximumSwingAngle) {
  PendulumOptions o = FreeOptions(0.005);
  o.push_rate_hz = 2.0;
  o.push_strength_rad_s = 3.0;
  o.max_swing_angle_deg = 35.0;
  o.seed = 5;
  PendulumTrajectory trajectory(o, ReleaseState(0.2, 0.0, 0.5, o.gravity_mps2, 0.75));
  double max_angle = 0.0;
  for (int i = 0; i <= 6000; ++i) {  // t = 0, 0.01, ..., 60 s.
    const double t = 0.01 * i;
    const Eigen::Vector3d u = trajectory.StateAt(t).direction;
    max_angle = std::max(max_angle, std::acos(std::clamp(-u.z(), -1.0, 1.0)));
  }
  EXPECT_LE(max_angle, 35.0 * kPi / 180.0 + 1e-6);
  EXPECT_GT(max_angle, 30.0 * kPi / 180.0);  // The strong pushes do reach the cap.
}

TEST(PendulumTest, PartialStepsMatchAFineReference) {
  PendulumOptions o = FreeOptions(0.01);
  const PendulumState release = ReleaseState(0.5, 0.2, 0.6, o.gravity_mps2, 0.75);
  PendulumTrajectory coarse(o, release);
  PendulumTrajectory fine(FreeOptions(0.0005), release);
  for (double t : {0.0033, 1.2345, 7.777}) {
    const Eigen::Vector3d a = coarse.StateAt(t).direction;
    const Eigen::Vector3d b = fine.StateAt(t).direction;
    // RK4 global error ~ (omega h)^4 omega t with omega ~ 4 rad/s, h = 0.01: ~ 1e-6 rad.
    EXPECT_LT((a - b).norm(), 1e-5) << "t = " << t;
  }
}

TEST(PendulumTest, QueriesAreDeterministicInAnyOrder) {
  PendulumOptions o = FreeOptions(0.005);
  o.push_rate_hz = 0.5;
  o.damping_per_s = 0.05;
  o.seed = 42;
  o.history_s = 2.0;  // Forces a replay when going back in time.
  const PendulumState release = ReleaseState(0.4, 1.0, 0.2, o.gravity_mps2, 0.75);
  PendulumTrajectory forward(o, release);
  PendulumTrajectory backward(o, release);
  const std::vector<double> times = {0.5, 3.3, 10.01, 25.7};
  std::vector<Eigen::Vector3d> a, b(times.size());
  for (double t : times) a.push_back(forward.StateAt(t).direction);
  for (int i = static_cast<int>(times.size()) - 1; i >= 0; --i) {
    b[i] = backward.StateAt(times[i]).direction;
  }
  for (size_t i = 0; i < times.size(); ++i) {
    EXPECT_EQ(a[i], b[i]) << "t = " << times[i];
  }
  o.seed = 43;
  PendulumTrajectory other(o, release);
  EXPECT_GT((other.StateAt(25.7).direction - a.back()).norm(), 1e-3);
}

TEST(PendulumTest, CheckRefusesBadOptions) {
  PendulumOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.equivalent_length_m = -1.0;
  EXPECT_FALSE(o.Check().ok());
  o = PendulumOptions();
  o.step_s = 0.0;
  EXPECT_FALSE(o.Check().ok());
  o = PendulumOptions();
  o.planar = true;
  o.plane_normal = Eigen::Vector3d(0, 0, 1);
  EXPECT_NE(o.Check().message().find("horizontal"), std::string::npos);
  o = PendulumOptions();
  o.max_swing_angle_deg = 120.0;
  EXPECT_FALSE(o.Check().ok());
}

}  // namespace
}  // namespace plumb::sim
