// SPDX-License-Identifier: Apache-2.0
// The bead string as a rigid spherical pendulum: its equations of motion, an RK4 integrator that
// stays on the unit sphere, random pushes, and a lazily integrated trajectory that can be queried
// at any time (the renderer asks for exposure sub-instants, the simulator for capture times).
//
// Model: point beads of equal mass on a massless rigid rod that pivots freely about the fixed
// point. The rod's direction u (unit, from the fixed point along the string, world frame) and its
// angular velocity w (rad/s, perpendicular to u) obey
//   du/dt = w x u,    dw/dt = (u x g) / L - damping * w,     g = (0, 0, -gravity),
// with L = sum d_k^2 / sum d_k the equivalent simple-pendulum length of the beads. Point masses on
// the axis have no moment about it, so spin about u is irrelevant and w is kept perpendicular to u.
// Without damping and pushes the energy per unit moment of inertia
//   E = |w|^2 / 2 + (gravity / L) u_z
// is conserved; RK4's error in E grows as step^4.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <mutex>
#include <random>
#include <vector>

#include "solver/status.h"

namespace plumb::sim {

struct PendulumState {
  Eigen::Vector3d direction{0.0, 0.0, -1.0};        // Unit, world frame, along the string.
  Eigen::Vector3d angular_velocity{0.0, 0.0, 0.0};  // rad/s, world frame, perpendicular to it.
};

struct PendulumOptions {
  // Gravity, m/s^2; it pulls along -Z of the world frame.
  double gravity_mps2 = 9.81;
  // Equivalent simple-pendulum length, metres (EquivalentPendulumLength() of the beads).
  double equivalent_length_m = 0.75;
  // Linear damping of the angular velocity, 1/s (the amplitude decays as exp(-damping t / 2)).
  double damping_per_s = 0.0;
  // Mean rate of random pushes (a Poisson process), 1/s; 0 = never pushed.
  double push_rate_hz = 0.0;
  // Typical angular-velocity change of a push, rad/s (drawn in [0.5, 1.5] times this).
  double push_strength_rad_s = 0.5;
  // Pushes never raise the energy above that of the string at rest at this angle from the
  // vertical, degrees, in (0, 90].
  double max_swing_angle_deg = 60.0;
  // Planar mode: the motion stays in the vertical plane with this horizontal normal (the
  // degenerate case); pushes only change the amplitude.
  bool planar = false;
  Eigen::Vector3d plane_normal{0.0, 1.0, 0.0};
  // Integrator step, seconds.
  double step_s = 0.005;
  // Integrated states older than this before the latest query are forgotten, seconds; an older
  // query replays the motion from the start (same result, slower).
  double history_s = 300.0;
  // Seed of the pushes.
  uint64_t seed = 1;

  Status Check() const;
};

// L = sum d^2 / sum d for equal point masses at distances d from the pivot; 0 when all are 0.
double EquivalentPendulumLength(const std::vector<double>& bead_distances_m);

// The state at release: the string `swing_angle_rad` from the vertical towards the horizontal
// direction `azimuth_rad` (world, from +X towards +Y), moving sideways with `ellipticity` times
// the speed of a conical pendulum at that angle (0: released at rest, a planar swing; 1: a
// circle; negative: the other way round).
PendulumState ReleaseState(double swing_angle_rad, double azimuth_rad, double ellipticity,
                           double gravity_mps2, double equivalent_length_m);

// Energy per unit moment of inertia (J / (kg m^2)), see the file comment.
double PendulumEnergy(const PendulumState& state, double gravity_mps2, double equivalent_length_m);

// The time derivative of the state (du/dt, dw/dt) under the options' gravity, length and damping.
void PendulumDerivative(const PendulumOptions& options, const PendulumState& state,
                        Eigen::Vector3d* d_direction, Eigen::Vector3d* d_angular_velocity);

// One classical Runge-Kutta step of `step_s` seconds, then the state is put back on the sphere
// (|u| = 1, w perpendicular to u, and into the plane in planar mode).
PendulumState Rk4Step(const PendulumOptions& options, const PendulumState& state, double step_s);

// The motion from a release state at t = 0, integrated lazily on a grid of `step_s` with pushes
// applied at grid times. Queries between grid points take one partial RK4 step from the
// previous grid point, so every time has the integrator's accuracy. Thread-safe: several camera
// threads may query one trajectory.
class PendulumTrajectory {
 public:
  // `options` must pass Check().
  PendulumTrajectory(const PendulumOptions& options, const PendulumState& initial);

  PendulumTrajectory(const PendulumTrajectory&) = delete;
  PendulumTrajectory& operator=(const PendulumTrajectory&) = delete;

  // The state at time t_s >= 0 seconds after release (negative times give the release state).
  PendulumState StateAt(double t_s) const;
  double Energy(const PendulumState& state) const;
  const PendulumOptions& options() const { return options_; }
  // Times (s) of the pushes applied so far (up to the latest query), in order.
  std::vector<double> PushTimes() const;
  // Integrator steps taken so far (grid points computed, including replays).
  int64_t num_steps() const;

 private:
  void Reset() const;
  void ExtendTo(int64_t index) const;

  PendulumOptions options_;
  PendulumState initial_;
  mutable std::mutex mutex_;
  mutable std::deque<PendulumState> knots_;  // knots_[i] is grid point first_index_ + i.
  mutable int64_t first_index_ = 0;
  mutable std::mt19937_64 rng_;
  mutable double next_push_s_ = 0.0;
  mutable std::vector<double> push_times_;
  mutable int64_t num_steps_ = 0;
};

}  // namespace plumb::sim
