// SPDX-License-Identifier: Apache-2.0
// Internal to the tracker (not part of the public API): the tracked mode of BeadTracker, which
// follows the beads of an identified string from frame to frame in small search squares.
//
// Per frame: predict each bead seen in the last frame (constant acceleration from three
// positions, constant velocity from two), take the blob nearest the prediction in its square,
// drop beads that merged, verify the assignment against the spacing and the fixed point, then
// search the beads missing from the last frame where this frame's string puts them.
//
// Not thread-safe: one per tracker.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "solver/tracker/candidate_detector_internal.h"
#include "solver/tracker/string_identifier.h"
#include "solver/tracker/tracker.h"

namespace plumb::tracker::internal {

class RoiTracker {
 public:
  RoiTracker(const std::vector<double>& distances_m, const TrackerOptions& options);

  // True when the last frame's string was identified (there are beads to follow).
  bool tracking() const { return tracking_; }

  // Searches `plane` at `threshold` around the beads of the last frame. On success fills
  // `candidates` with the beads found and `hypothesis` with their verified assignment (against
  // `fixed_point` when given); false when the string was not found this way.
  bool Track(const Plane& plane, int threshold, const std::optional<Eigen::Vector2d>& fixed_point,
             CandidateDetector* detector, std::vector<BeadCandidate>* candidates,
             StringHypothesis* hypothesis) const;

  // The frame's string was identified as `h` over `candidates`: its beads continue the tracks.
  void Update(const std::vector<BeadCandidate>& candidates, const StringHypothesis& h);
  // The frame's string was not identified: no track continues.
  void Miss();

 private:
  struct BeadTrack {
    int history = 0;  // Consecutive frames identified (up to 3 positions kept).
    Eigen::Vector2d last{0, 0};
    Eigen::Vector2d before{0, 0};
    Eigen::Vector2d before2{0, 0};
    double radius = 2.0;
    int area = 0;
    bool seen_last() const { return history >= 1; }
  };
  // Where to look for a bead: the square of half side `half` around `pred`, accepting a blob
  // within `accept` of it and of an area within roi_area_ratio of `area` (0 = unknown).
  struct SearchSquare {
    Eigen::Vector2d pred{0, 0};
    double half = 0;
    double accept = 0;
    int area = 0;
  };
  // What every search of one frame uses.
  struct FrameSearch {
    const Plane* plane;
    int threshold;
    CandidateDetector* detector;
  };

  SearchSquare Predict(const BeadTrack& track) const;
  bool Search(const FrameSearch& frame, const SearchSquare& square, BeadCandidate* out) const;
  // Stage 1: every bead seen in the last frame, in its predicted square; returns the mean
  // radius of those beads (2 px when there are none).
  double SearchTrackedBeads(const FrameSearch& frame, std::vector<BeadCandidate>* candidates,
                            std::vector<int>* assignment) const;
  // Stage 2: two beads on one blob merged; neither is trustworthy.
  static void DropMergedBeads(const std::vector<BeadCandidate>& candidates,
                              std::vector<int>* assignment);
  // Stage 4 (after the verification): the beads missing from the last frame, searched where
  // the string of `h` puts them for a blob of the area its other beads predict (a distractor
  // there is rarely of that size); kept when the extended assignment verifies too.
  void AddMissingBeads(const FrameSearch& frame, const std::optional<Eigen::Vector2d>& fixed_point,
                       double mean_radius, const std::vector<int>& assignment,
                       std::vector<BeadCandidate>* candidates, StringHypothesis* h) const;

  std::vector<double> distances_m_;
  TrackerOptions options_;
  std::vector<BeadTrack> tracks_;
  bool tracking_ = false;
};

}  // namespace plumb::tracker::internal
