// SPDX-License-Identifier: Apache-2.0
// Seeded random streams of the simulator: one independent generator per purpose, so that changing
// the pixel noise never changes the motion or the room.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>

namespace plumb::sim {

// The purposes that draw random numbers; each gets its own stream of a scene seed.
enum class RandomStream : uint64_t {
  kRoom = 1,         // Camera placement, intrinsics and distortion variations.
  kMotion = 2,       // Release conditions and pushes of the pendulum.
  kTiming = 3,       // Capture jitter, timestamp jitter, dropped frames.
  kObservation = 4,  // Pixel noise, outliers, missing beads.
  kRender = 5,       // Background texture, sensor noise, distractors.
};

// SplitMix64 finaliser: decorrelates nearby seeds.
inline uint64_t MixSeed(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// A generator for (seed, stream, index): the same triple always gives the same sequence.
inline std::mt19937_64 MakeRng(uint64_t seed, RandomStream stream, uint64_t index = 0) {
  return std::mt19937_64(
      MixSeed(MixSeed(seed) ^ MixSeed(static_cast<uint64_t>(stream) * 0x100000001b3ULL + index)));
}

inline double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

inline double Gaussian(std::mt19937_64& rng, double sigma) {
  return sigma > 0.0 ? std::normal_distribution<double>(0.0, sigma)(rng) : 0.0;
}

// A direction uniformly distributed on the unit sphere.
inline Eigen::Vector3d RandomUnitVector(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(n(rng), n(rng), n(rng));
  } while (v.norm() < 1e-9);
  return v.normalized();
}

}  // namespace plumb::sim
