// SPDX-License-Identifier: Apache-2.0
// Noisy, incomplete observations of a simulated scene as a plumb::Dataset.
#include "solver/simulation/observation_generator.h"

#include <algorithm>
#include <cmath>

#include "solver/math/constants.h"
#include "solver/simulation/random.h"

namespace plumb::sim {
namespace {

bool InsideWithMargin(const Eigen::Vector2d& uv, int width, int height, double margin) {
  return uv.x() >= -0.5 + margin && uv.x() <= width - 0.5 - margin && uv.y() >= -0.5 + margin &&
         uv.y() <= height - 0.5 - margin;
}

}  // namespace

Status ObservationOptions::Check() const {
  if (!(noise_sigma_px >= 0.0) || !std::isfinite(noise_sigma_px)) {
    return InvalidArgument("observations: noise_sigma_px must be >= 0");
  }
  if (!(outlier_fraction >= 0.0 && outlier_fraction < 1.0)) {
    return InvalidArgument("observations: outlier_fraction must be in [0, 1)");
  }
  if (!(outlier_min_px >= 0.0) || !(outlier_max_px >= outlier_min_px) ||
      !std::isfinite(outlier_max_px)) {
    return InvalidArgument("observations: need 0 <= outlier_min_px <= outlier_max_px");
  }
  if (!(missing_probability >= 0.0 && missing_probability < 1.0)) {
    return InvalidArgument("observations: missing_probability must be in [0, 1)");
  }
  if (!(border_margin_px >= 0.0) || !std::isfinite(border_margin_px)) {
    return InvalidArgument("observations: border_margin_px must be >= 0");
  }
  return Status::Ok();
}

StatusOr<SimulatedObservations> MakeObservations(const SimulatedScene& scene,
                                                 const ObservationOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  SimulatedObservations out;
  out.dataset.rig = scene.MakeRig();
  ObservationSummary& summary = out.summary;
  const int num_cameras = scene.NumCameras();
  summary.points_per_camera.assign(num_cameras, 0);
  double sum_sq = 0.0;
  int num_inliers = 0;
  for (const SimInstant& instant : scene.instants) {
    for (int c = 0; c < num_cameras; ++c) {
      const SimCamera& camera = scene.cameras[c];
      const CameraCapture& capture = instant.cameras[c];
      // One stream per (camera, instant): the noise of one point never depends on another's
      // visibility or on the other options.
      std::mt19937_64 rng =
          MakeRng(options.seed, RandomStream::kObservation,
                  static_cast<uint64_t>(instant.id.value()) * 4096u + static_cast<uint64_t>(c));
      if (capture.dropped && options.apply_drops) {
        ++summary.num_dropped_captures;
        continue;
      }
      for (int b = 0; b < static_cast<int>(capture.beads.size()); ++b) {
        const BeadProjection& bead = capture.beads[b];
        const double missing_draw = Uniform(rng, 0.0, 1.0);
        const double outlier_draw = Uniform(rng, 0.0, 1.0);
        const Eigen::Vector2d noise(Gaussian(rng, options.noise_sigma_px),
                                    Gaussian(rng, options.noise_sigma_px));
        const double outlier_angle = Uniform(rng, 0.0, 2.0 * kPi);
        const double outlier_distance =
            Uniform(rng, options.outlier_min_px,
                    std::max(options.outlier_max_px, options.outlier_min_px + 1e-12));
        if (!bead.projectable) continue;  // Behind the camera or beyond the lens model.
        const bool visible = bead.visible();
        if (!visible && !options.include_invisible) continue;
        if (visible) {
          if (!InsideWithMargin(bead.uv, camera.info.width, camera.info.height,
                                options.border_margin_px) ||
              missing_draw < options.missing_probability) {
            ++summary.num_missing;
            continue;
          }
        }
        BeadPoint p;
        p.camera = CameraIndex(c);
        p.instant = instant.id;
        p.hanging = instant.hanging;
        p.bead = b;
        p.time_ns = options.include_time ? capture.timestamp_ns : -1;
        PointTruth truth;
        truth.true_uv = bead.uv;
        truth.visible = visible;
        if (outlier_draw < options.outlier_fraction) {
          truth.outlier = true;
          Eigen::Vector2d uv =
              bead.uv +
              outlier_distance * Eigen::Vector2d(std::cos(outlier_angle), std::sin(outlier_angle));
          if (!InsideWithMargin(uv, camera.info.width, camera.info.height, 0.0)) {
            uv = bead.uv - (uv - bead.uv);  // The other way, towards the image.
          }
          uv.x() = std::clamp(uv.x(), 0.0, camera.info.width - 1.0);
          uv.y() = std::clamp(uv.y(), 0.0, camera.info.height - 1.0);
          p.uv = uv;
          ++summary.num_outliers;
        } else {
          p.uv = bead.uv + noise;
          sum_sq += noise.squaredNorm();
          ++num_inliers;
        }
        out.dataset.points.push_back(p);
        out.truth.push_back(truth);
        ++summary.points_per_camera[c];
      }
    }
  }
  // Points were produced in (hanging, instant, camera, bead) order already: the order Sort() makes.
  summary.num_points = static_cast<int>(out.dataset.points.size());
  summary.final_cost = num_inliers > 0 ? std::sqrt(sum_sq / (2.0 * num_inliers)) : 0.0;
  summary.success = true;
  summary.message = std::to_string(summary.num_points) + " points (" +
                    std::to_string(summary.num_outliers) + " outliers, " +
                    std::to_string(summary.num_missing) + " missing, " +
                    std::to_string(summary.num_dropped_captures) + " dropped captures)";
  PLUMB_RETURN_IF_ERROR(out.dataset.Check().WithContext("simulated dataset"));
  return out;
}

}  // namespace plumb::sim
