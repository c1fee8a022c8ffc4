// SPDX-License-Identifier: Apache-2.0
// The choice of the distortion model, shared by every calibration path (the 1D path's
// Zhang1dOptions::select_distortion, the plane, stereo and 3D-target paths): the nested models
// none < k1 < k1k2 < k1k2p1p2 < full that lie within a largest model, each calibrated, and the
// smallest of them that no larger calibrated model beats by a likelihood-ratio test: the
// cost difference to the largest calibrated model (the reference), in units of the
// reference's noise variance, against the chi-square quantile of the difference in parameters.
// Thread-compatible: the fits run in the caller's thread, in ladder order.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "solver/camera_model.h"
#include "solver/status.h"

namespace plumb {

using DistortionSet = std::array<bool, kNumDistortionParams>;

// The nested presets none < k1 < k1k2 < k1k2p1p2 < full that lie within `largest` (but are not
// it), then `largest` itself.
std::vector<DistortionSet> DistortionLadder(const DistortionSet& largest);

// What one fit of a model tells the selection.
struct DistortionFit {
  bool success = false;      // Calibrated.
  double sum_squared = 0.0;  // Sum of squared residuals of its own fit, px^2.
  double sigma_px = 0.0;     // Noise of its ML fit (dof-corrected); the reference needs it finite.
  std::string message;       // Its summary (why it failed, when it did).
};

// One model of the ladder as the selection judged it.
struct DistortionCandidate {
  DistortionSet set{};
  std::string name;  // DistortionModelName(set).
  bool success = false;
  double sigma_px = 0.0;
  double sum_squared = 0.0;
  // Chi-square statistic against the reference, its degrees of freedom and the threshold at
  // the test level; 0 for the reference, the larger models and the failed ones.
  double chi2 = 0.0;
  int dof = 0;
  double threshold = 0.0;
  std::string message;
};

struct DistortionSelectionOptions {
  double test_level = 1e-3;  // In (0, 1): the false-selection probability of each test.

  Status Check() const;
};

struct DistortionSelection {
  int chosen = -1;     // Index into candidates; -1 when no model calibrated.
  int reference = -1;  // The largest calibrated model with a finite noise.
  std::vector<DistortionCandidate> candidates;  // One per model of the ladder, in its order.
  std::string verdict;                          // How the model was chosen, in words.
};

// Fits every model of DistortionLadder(largest) with `fit` and chooses. The cost of a smaller
// candidate is compared with the reference's on the data the reference kept:
// `sum_squared_on_reference(candidate, reference)` gives it (indices into the ladder; a path
// whose fits all use the same data may pass nullptr, then each candidate's own sum_squared).
DistortionSelection SelectDistortion(
    const DistortionSet& largest, const DistortionSelectionOptions& options,
    const std::function<DistortionFit(const DistortionSet&)>& fit,
    const std::function<double(int, int)>& sum_squared_on_reference = nullptr);

}  // namespace plumb
