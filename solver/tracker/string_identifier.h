// SPDX-License-Identifier: Apache-2.0
// Identification of the beads of one frame: which candidate blobs are beads of the string and
// which index each one has.
//
// The beads are collinear in the image (a rigid string, a straight line through the image of the
// fixed point) and the image position along that line is a 1D projective function of the
// distance from the fixed point, s = (a d + b) / (c d + 1) (the cross ratio of any four beads is
// preserved). The identifier finds collinear sets of candidates, hypothesises index assignments
// from three of their points, predicts every bead from the resulting map, keeps the hypotheses
// that explain the most candidates within the spacing tolerance and refits them on all their
// beads. A missing bead is simply unmatched; the others keep their indices. When several
// assignments explain the frame equally well (uniform spacing with the end beads out of view,
// the direction of a symmetric pattern) the image of the fixed point decides; without it the
// frame is reported ambiguous, with every tied hypothesis, so that the caller can learn the
// fixed point across frames (see tracker.h).
//
// Thread-compatible: pure functions.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "solver/status.h"
#include "solver/tracker/subpixel.h"

namespace plumb::tracker {

// s = (a d + b) / (c d + 1): line coordinate (pixels) of the point at distance d (metres) from
// the fixed point.
struct LineMap {
  double a = 1.0;
  double b = 0.0;
  double c = 0.0;

  double operator()(double d) const { return (a * d + b) / (c * d + 1.0); }
  // The map through three (d, s) pairs; false when they are degenerate.
  static bool FromThree(const double* d, const double* s, LineMap* map);
  // Weighted least squares over n >= 3 pairs (reweighted to the geometric error); false when
  // degenerate. `w` may be null (equal weights).
  static bool Fit(const double* d, const double* s, const double* w, int n, LineMap* map);
};

struct IdentifierOptions {
  // Frames with fewer identified beads are rejected.
  int min_beads = 3;
  // Largest distance of a bead from the fitted image line: collinearity_px plus
  // collinearity_rel times the length of the string in the image (lens distortion bends it).
  double collinearity_px = 1.5;
  double collinearity_rel = 0.006;
  // Largest difference between a bead and its predicted position along the line, as a fraction
  // of the predicted gap to its nearest neighbour bead.
  double spacing_tolerance = 0.2;
  // Beads predicted closer than this in the image are not identified (they merge).
  double min_gap_px = 2.5;
  // Largest run of consecutive missing beads between two seen ones when hypothesising.
  int max_missing_run = 3;
  // Largest perspective foreshortening along the string (ratio of the bead gaps at the two ends)
  // a hypothesis may have.
  double max_foreshortening = 4.0;
  // The predicted image of the fixed point (d = 0) must lie within
  // max(fixed_point_px, fixed_point_rel * string length) of the known one, and within 0.45 of
  // the gap between the fixed point and the nearest bead.
  double fixed_point_px = 6.0;
  double fixed_point_rel = 0.03;
  // Candidates kept when a frame has more (the strongest by quality).
  int max_candidates = 48;
  // A bead's blob area, normalised for its depth along the string (area (1 + c d)^2, where
  // 1 + c d of the 1D map is proportional to the depth), may differ from the median of the
  // string's beads by at most this factor; beyond it the bead merged with a distractor or a
  // neighbour, or is a distractor itself, and is left unassigned. 0 disables the test.
  double max_area_ratio = 2.2;

  Status Check() const;
};

// One assignment of candidates to beads.
struct StringHypothesis {
  std::vector<int> candidate_of_bead;  // One entry per bead: candidate index or -1 (missing).
  int num_matched = 0;
  double spacing_rms = 0.0;  // RMS along-line residual, as a fraction of the local gap.
  double perp_rms_px = 0.0;  // RMS distance of the matched beads from the line, pixels.
  double perp_max_px = 0.0;
  double spacing_max = 0.0;     // Largest |along-line residual| as a fraction of the local gap.
  double spacing_max_px = 0.0;  // The same in pixels.
  LineMap map;
  Eigen::Vector2d line_point{0, 0};  // Image line: line_point + s * line_dir.
  Eigen::Vector2d line_dir{1, 0};
  Eigen::Vector2d fixed_point_image{0, 0};  // Predicted image of the fixed point (d = 0).
  double length_px = 0.0;                   // |image of the last bead - image of the fixed point|.
  double fixed_point_tolerance_px = 0.0;    // See IdentifierOptions::fixed_point_px.

  // The image position of bead k predicted by the map.
  Eigen::Vector2d Predict(double distance_m) const {
    return line_point + map(distance_m) * line_dir;
  }
};

// Most tied hypotheses an Identification lists.
constexpr int kMaxTies = 64;

struct Identification {
  bool success = false;
  std::string message;  // Why it failed, or "ok".
  StringHypothesis best;
  // Every valid hypothesis with best.num_matched beads (best first); more than one means the
  // frame is ambiguous (without a fixed point: the two directions, shifted assignments).
  std::vector<StringHypothesis> ties;
  bool used_fixed_point = false;
};

// Identifies the beads among `candidates`. `distances_m` are the string's bead distances
// (strictly increasing). `fixed_point_image`, when given, is the known image of the fixed point:
// hypotheses that do not predict it are dropped.
Identification IdentifyString(const std::vector<BeadCandidate>& candidates,
                              const std::vector<double>& distances_m,
                              const IdentifierOptions& options,
                              const std::optional<Eigen::Vector2d>& fixed_point_image);

// Checks and refits an assignment made elsewhere (by the frame-to-frame tracker): the assigned
// candidates must be collinear and fit the spacing (and the fixed point when given). On success
// fills `hypothesis` (with the map refit on all assigned beads).
bool VerifyAssignment(const std::vector<BeadCandidate>& candidates,
                      const std::vector<int>& candidate_of_bead,
                      const std::vector<double>& distances_m, const IdentifierOptions& options,
                      const std::optional<Eigen::Vector2d>& fixed_point_image,
                      StringHypothesis* hypothesis);

}  // namespace plumb::tracker
