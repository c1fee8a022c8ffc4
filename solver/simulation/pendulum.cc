// SPDX-License-Identifier: Apache-2.0
// The spherical pendulum of the bead string: RK4 on the unit sphere, pushes, lazy trajectory.
#include "solver/simulation/pendulum.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "solver/math/constants.h"
#include "solver/simulation/random.h"

namespace plumb::sim {
namespace {

// Puts a state back on its manifold after an integration step or a push.
void Reproject(const PendulumOptions& options, PendulumState* s) {
  if (options.planar) {
    const Eigen::Vector3d n = options.plane_normal.normalized();
    s->direction -= s->direction.dot(n) * n;
    s->angular_velocity = s->angular_velocity.dot(n) * n;
  }
  s->direction.normalize();
  s->angular_velocity -= s->angular_velocity.dot(s->direction) * s->direction;
}

}  // namespace

Status PendulumOptions::Check() const {
  if (!(gravity_mps2 > 0.0) || !std::isfinite(gravity_mps2)) {
    return InvalidArgument("pendulum: gravity_mps2 must be positive, got " +
                           std::to_string(gravity_mps2));
  }
  if (!(equivalent_length_m > 0.0) || !std::isfinite(equivalent_length_m)) {
    return InvalidArgument("pendulum: equivalent_length_m must be positive, got " +
                           std::to_string(equivalent_length_m));
  }
  if (!(damping_per_s >= 0.0) || !std::isfinite(damping_per_s)) {
    return InvalidArgument("pendulum: damping_per_s must be >= 0, got " +
                           std::to_string(damping_per_s));
  }
  if (!(push_rate_hz >= 0.0) || !std::isfinite(push_rate_hz)) {
    return InvalidArgument("pendulum: push_rate_hz must be >= 0, got " +
                           std::to_string(push_rate_hz));
  }
  if (!(push_strength_rad_s >= 0.0) || !std::isfinite(push_strength_rad_s)) {
    return InvalidArgument("pendulum: push_strength_rad_s must be >= 0, got " +
                           std::to_string(push_strength_rad_s));
  }
  if (!(max_swing_angle_deg > 0.0 && max_swing_angle_deg <= 90.0)) {
    return InvalidArgument("pendulum: max_swing_angle_deg must be in (0, 90], got " +
                           std::to_string(max_swing_angle_deg));
  }
  if (planar) {
    if (!plane_normal.allFinite() || plane_normal.norm() < 1e-9 ||
        std::abs(plane_normal.normalized().z()) > 1e-9) {
      return InvalidArgument("pendulum: plane_normal must be a non-zero horizontal vector");
    }
  }
  if (!(step_s > 0.0 && step_s <= 0.1)) {
    return InvalidArgument("pendulum: step_s must be in (0, 0.1] seconds, got " +
                           std::to_string(step_s));
  }
  if (!(history_s > 0.0)) {
    return InvalidArgument("pendulum: history_s must be positive, got " +
                           std::to_string(history_s));
  }
  return Status::Ok();
}

double EquivalentPendulumLength(const std::vector<double>& bead_distances_m) {
  double sum = 0.0;
  double sum_sq = 0.0;
  for (double d : bead_distances_m) {
    sum += d;
    sum_sq += d * d;
  }
  return sum > 0.0 ? sum_sq / sum : 0.0;
}

PendulumState ReleaseState(double swing_angle_rad, double azimuth_rad, double ellipticity,
                           double gravity_mps2, double equivalent_length_m) {
  const Eigen::Vector3d horizontal(std::cos(azimuth_rad), std::sin(azimuth_rad), 0.0);
  const Eigen::Vector3d sideways(-std::sin(azimuth_rad), std::cos(azimuth_rad), 0.0);
  PendulumState s;
  s.direction =
      std::sin(swing_angle_rad) * horizontal - std::cos(swing_angle_rad) * Eigen::Vector3d::UnitZ();
  // Conical pendulum: rotation rate about the vertical sqrt(g / (L cos(theta))).
  const double cos_theta = std::max(std::cos(swing_angle_rad), 1e-3);
  const double rate = std::sqrt(gravity_mps2 / (equivalent_length_m * cos_theta));
  const Eigen::Vector3d velocity = ellipticity * rate * std::sin(swing_angle_rad) * sideways;
  s.angular_velocity = s.direction.cross(velocity);
  return s;
}

double PendulumEnergy(const PendulumState& state, double gravity_mps2, double equivalent_length_m) {
  return 0.5 * state.angular_velocity.squaredNorm() +
         gravity_mps2 / equivalent_length_m * state.direction.z();
}

void PendulumDerivative(const PendulumOptions& options, const PendulumState& state,
                        Eigen::Vector3d* d_direction, Eigen::Vector3d* d_angular_velocity) {
  const Eigen::Vector3d g(0.0, 0.0, -options.gravity_mps2);
  *d_direction = state.angular_velocity.cross(state.direction);
  *d_angular_velocity = state.direction.cross(g) / options.equivalent_length_m -
                        options.damping_per_s * state.angular_velocity;
}

PendulumState Rk4Step(const PendulumOptions& options, const PendulumState& s, double h) {
  Eigen::Vector3d du1, dw1, du2, dw2, du3, dw3, du4, dw4;
  PendulumDerivative(options, s, &du1, &dw1);
  PendulumState s2{s.direction + 0.5 * h * du1, s.angular_velocity + 0.5 * h * dw1};
  PendulumDerivative(options, s2, &du2, &dw2);
  PendulumState s3{s.direction + 0.5 * h * du2, s.angular_velocity + 0.5 * h * dw2};
  PendulumDerivative(options, s3, &du3, &dw3);
  PendulumState s4{s.direction + h * du3, s.angular_velocity + h * dw3};
  PendulumDerivative(options, s4, &du4, &dw4);
  PendulumState out;
  out.direction = s.direction + h / 6.0 * (du1 + 2.0 * du2 + 2.0 * du3 + du4);
  out.angular_velocity = s.angular_velocity + h / 6.0 * (dw1 + 2.0 * dw2 + 2.0 * dw3 + dw4);
  Reproject(options, &out);
  return out;
}

PendulumTrajectory::PendulumTrajectory(const PendulumOptions& options, const PendulumState& initial)
    : options_(options), initial_(initial) {
  Reproject(options_, &initial_);
  Reset();
}

void PendulumTrajectory::Reset() const {
  knots_.clear();
  knots_.push_back(initial_);
  first_index_ = 0;
  rng_ = MakeRng(options_.seed, RandomStream::kMotion, 0x9057);
  push_times_.clear();
  next_push_s_ = options_.push_rate_hz > 0.0
                     ? std::exponential_distribution<double>(options_.push_rate_hz)(rng_)
                     : std::numeric_limits<double>::infinity();
}

void PendulumTrajectory::ExtendTo(int64_t index) const {
  const double h = options_.step_s;
  const double max_energy = options_.gravity_mps2 / options_.equivalent_length_m *
                            -std::cos(options_.max_swing_angle_deg * kPi / 180.0);
  while (first_index_ + static_cast<int64_t>(knots_.size()) - 1 < index) {
    const int64_t i = first_index_ + static_cast<int64_t>(knots_.size());
    PendulumState s = Rk4Step(options_, knots_.back(), h);
    ++num_steps_;
    const double t = static_cast<double>(i) * h;
    while (next_push_s_ <= t) {
      push_times_.push_back(t);
      const double magnitude = options_.push_strength_rad_s * Uniform(rng_, 0.5, 1.5);
      Eigen::Vector3d kick;
      if (options_.planar) {
        kick = (Uniform(rng_, 0.0, 1.0) < 0.5 ? -1.0 : 1.0) * options_.plane_normal.normalized();
      } else {
        kick = RandomUnitVector(rng_);
        kick -= kick.dot(s.direction) * s.direction;
        if (kick.norm() < 1e-9) kick = s.direction.unitOrthogonal();
        kick.normalize();
      }
      s.angular_velocity += magnitude * kick;
      Reproject(options_, &s);
      // A push may not raise the swing above max_swing_angle_deg.
      const double potential =
          options_.gravity_mps2 / options_.equivalent_length_m * s.direction.z();
      if (PendulumEnergy(s, options_.gravity_mps2, options_.equivalent_length_m) > max_energy) {
        const double kinetic = max_energy - potential;
        const double speed = s.angular_velocity.norm();
        if (kinetic > 0.0 && speed > 0.0) {
          s.angular_velocity *= std::sqrt(2.0 * kinetic) / speed;
        } else {
          s.angular_velocity.setZero();
        }
      }
      next_push_s_ += std::exponential_distribution<double>(options_.push_rate_hz)(rng_);
    }
    knots_.push_back(s);
  }
  // Forget what lies more than history_s before the newest knot.
  const int64_t keep = static_cast<int64_t>(std::ceil(options_.history_s / h)) + 2;
  while (static_cast<int64_t>(knots_.size()) > keep) {
    knots_.pop_front();
    ++first_index_;
  }
}

PendulumState PendulumTrajectory::StateAt(double t_s) const {
  if (!(t_s > 0.0)) return initial_;
  const double h = options_.step_s;
  const int64_t index = static_cast<int64_t>(std::floor(t_s / h));
  PendulumState knot;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (index < first_index_) Reset();  // Older than the history: replay from the release.
    ExtendTo(index);
    knot = knots_[static_cast<size_t>(index - first_index_)];
  }
  const double rest = t_s - static_cast<double>(index) * h;
  return rest > 0.0 ? Rk4Step(options_, knot, rest) : knot;
}

double PendulumTrajectory::Energy(const PendulumState& state) const {
  return PendulumEnergy(state, options_.gravity_mps2, options_.equivalent_length_m);
}

std::vector<double> PendulumTrajectory::PushTimes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return push_times_;
}

int64_t PendulumTrajectory::num_steps() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return num_steps_;
}

}  // namespace plumb::sim
