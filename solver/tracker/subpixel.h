// SPDX-License-Identifier: Apache-2.0
// Subpixel localisation of a bead from its blob: an intensity-weighted centroid over a circular
// window with the local background removed (the plane fitted to a surrounding ring, so that a
// sloped background leaves no bias), or a 2D Gaussian fit
// (amplitude, centre, width, background) by Levenberg-Marquardt; both report the uncertainty of
// the centre from the noise measured in the ring and the bead's profile.
//
// Pixel convention: OpenCV, the centre of the top-left pixel is (0, 0). Thread-compatible.
#pragma once

#include <Eigen/Core>
#include <string>

#include "solver/status.h"
#include "solver/tracker/blob_detector.h"
#include "solver/tracker/score_image.h"

namespace plumb::tracker {

enum class LocalizationMethod {
  kCentroid,     // Background-removed intensity-weighted centroid (fast).
  kGaussianFit,  // 2D isotropic Gaussian + constant background, least squares.
};
const char* LocalizationMethodName(LocalizationMethod method);
StatusOr<LocalizationMethod> ParseLocalizationMethod(const std::string& name);  // centroid|gaussian

struct LocalizerOptions {
  LocalizationMethod method = LocalizationMethod::kCentroid;
  // The window is a disk of radius (equivalent radius of the thresholded blob + margin), so
  // that the soft edge of the bead is inside it but a neighbouring bead mostly is not.
  double window_margin_px = 2.5;
  // Width of the ring around the window: its median and MAD give the level and the noise, the
  // plane through its pixels within 3 noise of the median the centroid's background.
  double ring_width_px = 2.0;
  // Centroid: re-centre the window on the estimate this many times.
  int centroid_iterations = 3;
  // Gaussian fit: iteration cap and convergence on the centre step, pixels.
  int max_iterations = 15;
  double convergence_px = 1e-4;
  // Lower bound of the measured noise, score units (quantisation of 8-bit data: 1/sqrt(12)).
  double min_noise = 0.29;
  // A bead partly hidden behind an edge (a pole, the image of another object) has a biased
  // centre; its background ring is then not flat. The candidate is refused when the dark spread
  // of the ring, 2 (median - 10th percentile), exceeds max(ring_spread_sigmas * frame_noise,
  // ring_spread_contrast * bead amplitude). frame_noise (score units) is set per frame by the
  // tracker; 0 disables the test.
  double frame_noise = 0.0;
  double ring_spread_sigmas = 8.0;
  double ring_spread_contrast = 0.1;

  Status Check() const;
};

// A localised bead candidate (identity not yet known).
struct BeadCandidate {
  Eigen::Vector2d uv{0, 0};  // Centre, pixels.
  double sigma_px = 0.0;     // Standard deviation of each coordinate of uv, pixels.
  double amplitude = 0.0;    // Peak above background, score units.
  double background = 0.0;   // Local background, score units.
  double noise = 0.0;        // Local noise, score units.
  double radius_px = 0.0;    // Equivalent radius of the thresholded blob.
  double ring_spread = 0.0;  // 2 (median - 10th percentile) of the background ring.
  double roundness = 0.0;
  int area = 0;
  float quality = 0.0f;  // 0..1 from contrast and roundness.
};

// Localises `blob` in `plane`. False when the window holds no signal above the background or
// the fit diverges (then the candidate should be dropped).
bool LocalizeBlob(const Plane& plane, const Blob& blob, const LocalizerOptions& options,
                  BeadCandidate* candidate);

}  // namespace plumb::tracker
