// SPDX-License-Identifier: Apache-2.0
// Coarse clock offsets of free-running cameras, and the instants regrouped by time (DESIGN.md's
// offline contract: frames of different cameras are related through time_ns, never through
// equal frame counters).
//
// Every camera is calibrated alone by the 1D method on a subsample of its frames; that gives the
// string's direction in the camera's own frame at each of its frames (rays, EstimateDirections-
// FromRays), hence the string's angular speed |d(direction)/dt|, which is the same function of
// time for every camera (a rotation does not change it), whatever the camera's pose or its
// counters. The offset of camera c is the lag that maximises the normalised cross-correlation of
// its angular speed with the reference camera's, over lags up to max_offset_s, on a grid of
// lag_step_s refined by a parabola through the peak, then refined by aligning the directions
// themselves (RefineByAlignment). A camera whose peak is low or not distinct
// (another hill of the correlation nearly as high) is refused: its times cannot be related to
// the others'.
//
// Then every frame of every camera is placed on the reference camera's frame grid by its shifted
// time (time_ns + offset), nearest frame within half a frame period: those are the instants the
// network solve uses. The rows keep their own time_ns; the offsets are the start of the bundle's
// continuous-time model.
#pragma once

#include <string>
#include <vector>

#include "solver/dataset.h"
#include "solver/network/network_bundle.h"
#include "solver/status.h"
#include "solver/zhang1d/zhang1d.h"

namespace plumb {

struct CoarseOffsetOptions {
  // The single-camera starts (distortion, skew); select_distortion and the covariance are off.
  Zhang1dOptions zhang;
  int max_start_instants = 200;  // Frames per single-camera 1D solve (a regular subsample).
  // The angular speed is measured between frames this far apart (at least one frame period on
  // either side).
  double speed_baseline_s = 0.1;
  double max_offset_s = 0.5;  // Largest offset searched, either sign.
  double lag_step_s = 0.002;  // Lag grid (then a parabola through the peak).
  // The peak's normalised correlation must reach this, and every rival peak farther than
  // distinct_lag_s from it (a hill of its own, FindCorrelationPeaks) must stay at least
  // min_peak_margin below it.
  double min_peak_correlation = 0.6;
  double min_peak_margin = 0.1;
  double distinct_lag_s = 0.05;
  // The correlation's lag is then refined by aligning the directions themselves (the rotation
  // between the cameras' frames fitted at each lag) over lags within refine_window_s of it, on a
  // grid of refine_step_s (and a parabola).
  double refine_window_s = 0.02;
  double refine_step_s = 0.0005;
  // The instants given by the counters are kept when, for every camera, its frames share the
  // reference's instant numbers and their times differ from the reference's by less than this
  // many frame periods (the bundle refines offsets that small).
  double keep_counter_periods = 1.0;

  Status Check() const;
};

struct CoarseOffsets {
  // False: the dataset was left as it was (fewer than two timed cameras, or counters consistent
  // with the times; `reason` says which).
  bool applied = false;
  // False for a free wand: its motion is no swing, so the frames were regrouped at their stamped
  // times (every offset 0, no correlation); the bundle refines offsets of up to about half a
  // frame period from there.
  bool from_swing = true;
  std::string reason;
  int reference = -1;             // The camera whose clock the offsets are on.
  std::vector<double> offset_ns;  // Per camera: time_ns + offset is on the reference's clock.
  std::vector<double> peak;       // Per camera: the correlation at the peak (1 for the reference).
  double period_ns = 0.0;         // The reference's frame period.
  int num_instants = 0;           // Instants after the regrouping.
  int num_own_instants = 0;       // Frames that got an instant of their own (no reference slot).
  // Cameras too sparse to be calibrated alone (no offset: their frames got instants of their own),
  // one sentence each naming the camera and why.
  std::vector<std::string> set_apart;
};

// Estimates the offsets and regroups `dataset` by time when its instants do not follow the
// times (see the file comment). FailedPrecondition naming the camera when its offset cannot be
// resolved from the motion ("the cameras need a common clock or trigger"); the dataset is then
// unchanged. A camera the 1D method cannot calibrate alone (too few frames) gets no offset: its
// frames keep instants of their own and `set_apart` says so (the reference camera, which has
// the most frames, must calibrate).
StatusOr<CoarseOffsets> AlignCameraClocks(const CoarseOffsetOptions& options, Dataset* dataset);

// Starts the continuous-time model of a problem set up by SetUpContinuousTime (on the dataset
// AlignCameraClocks regrouped) at the coarse offsets: each estimated camera's offset relative to
// the problem's time reference, and every instant's reference time the median of its cameras'
// shifted stamps.
void StartTimeOffsets(const CoarseOffsets& offsets, BundleProblem* problem);

// The normalised cross-correlation of two sampled signals over lags: for each lag L of `lags_s`,
// the Pearson correlation of a(t) with b(t + L), b linearly interpolated at the times of a
// (samples of a whose t + L falls outside b, or in a gap of b longer than max_gap_s, are left
// out); NaN where fewer than min_samples remain. Times in seconds, ascending.
std::vector<double> LaggedCorrelation(const std::vector<double>& ta, const std::vector<double>& a,
                                      const std::vector<double>& tb, const std::vector<double>& b,
                                      const std::vector<double>& lags_s, double max_gap_s,
                                      int min_samples);

// The peaks of a lagged correlation (LaggedCorrelation over `lags_s`): the highest finite
// value, and its strongest rival: the highest local maximum farther than options.distinct_lag_s
// from it that is a hill of its own (between the two the curve dips at least half of
// options.min_peak_margin below the rival). A wobble on the best peak's flank (noise, a gap in a
// camera's frames) is no rival: the flank of a swing's correlation falls only slowly.
struct CorrelationPeaks {
  int best = -1;         // Index of the highest value; -1 when none is finite.
  bool at_edge = false;  // The best is at the end of the lags or next to a NaN (no interior peak).
  int rival = -1;        // -1 when there is none.
  double rival_correlation = -1.0;
};
CorrelationPeaks FindCorrelationPeaks(const std::vector<double>& lags_s,
                                      const std::vector<double>& rho,
                                      const CoarseOffsetOptions& options);

}  // namespace plumb
