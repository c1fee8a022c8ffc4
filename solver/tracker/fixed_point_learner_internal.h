// SPDX-License-Identifier: Apache-2.0
// Internal to the tracker (not part of the public API): learning the image of the fixed point
// across frames (see tracker.h), following it once known, and counting the hangings.
//
// Every tied assignment of a frame predicts a fixed point; only the true one is static across
// frames. Learn() votes for the prediction most frames agree on (within their tolerances),
// refines it by the median of its supporters, and accepts it only if the string was seen
// moving (else every point of a still string would look static).
//
// Not thread-safe: one per tracker.
#pragma once

#include <Eigen/Core>
#include <deque>
#include <optional>
#include <vector>

#include "solver/tracker/string_identifier.h"
#include "solver/tracker/tracker.h"

namespace plumb::tracker::internal {

class FixedPointLearner {
 public:
  FixedPointLearner(const std::vector<double>& distances_m, const TrackerOptions& options);

  // The current image of the fixed point, when known.
  const std::optional<Eigen::Vector2d>& fixed_point() const { return fixed_point_; }
  // Index of the current hanging (-1 before the first fixed point): it grows each time a point
  // is learned away from the previous one.
  int hanging() const { return hanging_; }

  // Adds the fixed points predicted by the tied assignments of one frame (none when the frame
  // has too few beads or too many ties to teach anything).
  void AddSample(const Identification& id);
  int num_samples() const { return static_cast<int>(samples_.size()); }
  void ClearSamples() { samples_.clear(); }

  // Learns the fixed point from the samples; `final_attempt` (end of the recording) accepts
  // fewer frames and says why it failed. On success the samples are cleared.
  bool Learn(bool final_attempt);
  // An accepted frame's prediction: the known point follows the median of the recent ones (it
  // does not move, but the first estimate came from fewer frames).
  void Follow(const StringHypothesis& h);
  // Forgets the point (the string no longer passes through it); the samples are kept.
  void Forget();
  // Forgets the point and the samples.
  void Reset();

 private:
  // One frame's fixed-point predictions (one per tied assignment), with the tolerance of the
  // frame and the predicted far end of each assignment's string.
  struct Sample {
    std::vector<Eigen::Vector2d> fixed_points;
    std::vector<Eigen::Vector2d> far_ends;
    double tolerance = 0;
  };
  // A prediction that the vote found, with its tolerance and the samples that agree with it.
  struct Vote {
    Eigen::Vector2d point{0, 0};
    double tolerance = 0;
    int support = 0;
  };

  // The samples with a prediction within max(tol, their tolerance) of `c`: their number, and
  // (when not null) their nearest prediction as sample * kMaxTies + tie, and its position.
  int Support(const Eigen::Vector2d& c, double tol, std::vector<int>* which,
              std::vector<Eigen::Vector2d>* points) const;
  // Stage 1: the prediction with the most support.
  Vote MostSupported() const;
  // Stage 3: the far ends of the supporting assignments `which` spread well beyond their
  // tolerance: the string moved.
  bool StringMoved(const std::vector<int>& which, bool final_attempt) const;
  // Stage 4: the learned point becomes the fixed point (a new hanging unless it is where the
  // last one was).
  void Adopt(const Eigen::Vector2d& point, double tolerance,
             const std::vector<Eigen::Vector2d>& supporting_points);

  std::vector<double> distances_m_;
  TrackerOptions options_;
  std::optional<Eigen::Vector2d> fixed_point_;
  std::deque<Sample> samples_;
  std::deque<Eigen::Vector2d> recent_fixed_points_;
  int hanging_ = -1;
  std::optional<Eigen::Vector2d> hanging_fixed_point_;
};

}  // namespace plumb::tracker::internal
