// SPDX-License-Identifier: Apache-2.0
// The random-orientation simulation of a 1D object about a fixed point of Zhang (2004), §2.5.7.
#include "solver/zhang1d/zhang1d_simulation.h"

#include <random>

namespace plumb {

Zhang2004Scene SimulateZhang2004Scene(const Zhang2004SceneOptions& options, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> theta(options.theta_min, options.theta_max);
  std::uniform_real_distribution<double> phi(options.phi_min, options.phi_max);
  std::normal_distribution<double> noise(0.0, 1.0);
  Zhang2004Scene scene;
  scene.input.string.bead_distances_m = options.bead_distances_m;
  scene.input.image_width = options.width;
  scene.input.image_height = options.height;
  scene.truth.intrinsics = options.camera;
  scene.truth.fixed_points_in_cam = {options.fixed_point_in_cam};
  for (int i = 0; i < options.num_instants; ++i) {
    const double t = theta(rng);
    const double p = phi(rng);
    const Eigen::Vector3d n(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t));
    scene.truth.directions_in_cam.push_back(n);
    StringObservation o;
    o.instant = InstantId(i);
    o.hanging = HangingId(0);
    for (size_t k = 0; k < options.bead_distances_m.size(); ++k) {
      Eigen::Vector2d px;
      options.camera.Project(options.fixed_point_in_cam + options.bead_distances_m[k] * n, &px);
      const double du = noise(rng);
      const double dv = noise(rng);
      o.beads.push_back(static_cast<int>(k));
      o.uv.push_back(px + options.noise_px * Eigen::Vector2d(du, dv));
    }
    scene.input.observations.push_back(std::move(o));
  }
  return scene;
}

}  // namespace plumb
