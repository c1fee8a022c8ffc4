// SPDX-License-Identifier: Apache-2.0
// Frame-to-frame tracking of identified beads in search squares around their predictions.
#include <algorithm>
#include <cmath>

#include "solver/math/statistics.h"
#include "solver/tracker/roi_tracker_internal.h"

namespace plumb::tracker::internal {

RoiTracker::RoiTracker(const std::vector<double>& distances_m, const TrackerOptions& options)
    : distances_m_(distances_m), options_(options), tracks_(distances_m.size()) {}

void RoiTracker::Miss() {
  tracking_ = false;
  for (BeadTrack& t : tracks_) t.history = 0;
}

void RoiTracker::Update(const std::vector<BeadCandidate>& candidates, const StringHypothesis& h) {
  for (int k = 0; k < static_cast<int>(tracks_.size()); ++k) {
    BeadTrack& t = tracks_[k];
    const int c = h.candidate_of_bead[k];
    if (c < 0) {
      t.history = 0;
      continue;
    }
    const BeadCandidate& cand = candidates[c];
    t.before2 = t.before;
    t.before = t.last;
    t.last = cand.uv;
    t.history = std::min(t.history + 1, 3);
    t.radius = cand.radius_px;
    t.area = cand.area;
  }
  tracking_ = true;
}

RoiTracker::SearchSquare RoiTracker::Predict(const BeadTrack& t) const {
  // Constant acceleration from three positions, constant velocity from two.
  Eigen::Vector2d motion = Eigen::Vector2d::Zero();
  Eigen::Vector2d accel = Eigen::Vector2d::Zero();
  if (t.history >= 2) motion = t.last - t.before;
  if (t.history >= 3) accel = t.last - 2.0 * t.before + t.before2;
  SearchSquare square;
  square.pred = t.last + motion + accel;
  square.area = t.area;
  square.half = std::clamp(options_.roi_min_half_px + options_.roi_radius_factor * t.radius +
                               options_.roi_motion_factor * motion.norm(),
                           options_.roi_min_half_px, options_.roi_max_half_px);
  // Without an acceleration estimate the prediction is only as good as the motion is steady.
  square.accept = t.history >= 3
                      ? std::min(square.half, options_.roi_accept_px + 2.0 * accel.norm())
                      : square.half;
  // With one, a blob farther than `accept` is refused anyway: the square only needs to hold
  // the whole of a bead centred within it (the blob's extent plus blur).
  if (t.history >= 3) {
    square.half = std::max(
        options_.roi_min_half_px,
        std::min(square.half, square.accept + options_.roi_radius_factor * t.radius + 2.0));
  }
  return square;
}

bool RoiTracker::Search(const FrameSearch& frame, const SearchSquare& square,
                        BeadCandidate* out) const {
  const Eigen::Vector2d& pred = square.pred;
  const double half = square.half;
  const Rect roi{static_cast<int>(std::floor(pred.x() - half)),
                 static_cast<int>(std::floor(pred.y() - half)),
                 static_cast<int>(std::ceil(pred.x() + half)) + 1,
                 static_cast<int>(std::ceil(pred.y() + half)) + 1};
  BeadCandidate c;
  if (!frame.detector->DetectNearest(*frame.plane, roi, frame.threshold, pred, &c)) return false;
  if ((c.uv - pred).norm() >= square.accept) return false;
  const int area = square.area;
  if (area > 0 &&
      (c.area > options_.roi_area_ratio * area || c.area * options_.roi_area_ratio < area)) {
    return false;
  }
  *out = c;
  return true;
}

double RoiTracker::SearchTrackedBeads(const FrameSearch& frame,
                                      std::vector<BeadCandidate>* candidates,
                                      std::vector<int>* assignment) const {
  double radius_sum = 0;
  int radius_n = 0;
  for (int k = 0; k < static_cast<int>(tracks_.size()); ++k) {
    const BeadTrack& t = tracks_[k];
    if (!t.seen_last()) continue;
    BeadCandidate c;
    if (Search(frame, Predict(t), &c)) {
      (*assignment)[k] = static_cast<int>(candidates->size());
      candidates->push_back(c);
    }
    radius_sum += t.radius;
    ++radius_n;
  }
  return radius_n > 0 ? radius_sum / radius_n : 2.0;
}

void RoiTracker::DropMergedBeads(const std::vector<BeadCandidate>& candidates,
                                 std::vector<int>* assignment) {
  std::vector<int>& a = *assignment;
  const int n = static_cast<int>(a.size());
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (a[i] >= 0 && a[j] >= 0 && (candidates[a[i]].uv - candidates[a[j]].uv).norm() < 0.5) {
        a[i] = a[j] = -1;
      }
    }
  }
}

void RoiTracker::AddMissingBeads(const FrameSearch& frame,
                                 const std::optional<Eigen::Vector2d>& fixed_point,
                                 double mean_radius, const std::vector<int>& assignment,
                                 std::vector<BeadCandidate>* candidates,
                                 StringHypothesis* h) const {
  const int n = static_cast<int>(distances_m_.size());
  std::vector<double> norm_area;
  for (int k = 0; k < n; ++k) {
    if (h->candidate_of_bead[k] < 0) continue;
    const double q = h->map.c * distances_m_[k] + 1.0;
    norm_area.push_back((*candidates)[h->candidate_of_bead[k]].area * q * q);
  }
  const double median_area = norm_area.empty() ? 0.0 : UpperMedian(std::move(norm_area));
  const double half = options_.roi_min_half_px + options_.roi_radius_factor * mean_radius;
  std::vector<int> extended = assignment;
  std::vector<BeadCandidate> extended_candidates = *candidates;
  bool added = false;
  for (int k = 0; k < n; ++k) {
    if (assignment[k] >= 0) continue;
    SearchSquare square;
    square.pred = h->Predict(distances_m_[k]);
    const Eigen::Vector2d& pred = square.pred;
    if (pred.x() < -half || pred.y() < -half || pred.x() > frame.plane->width + half ||
        pred.y() > frame.plane->height + half) {
      continue;
    }
    const double q = h->map.c * distances_m_[k] + 1.0;
    square.half = half;
    square.accept = options_.roi_accept_px + 0.01 * h->length_px;
    square.area = static_cast<int>(std::lround(median_area / (q * q)));
    BeadCandidate c;
    if (!Search(frame, square, &c)) continue;
    bool duplicate = false;
    for (const BeadCandidate& other : extended_candidates) {
      duplicate |= (other.uv - c.uv).norm() < 0.5;
    }
    if (duplicate) continue;
    extended[k] = static_cast<int>(extended_candidates.size());
    extended_candidates.push_back(c);
    added = true;
  }
  if (!added) return;
  StringHypothesis h2;
  if (VerifyAssignment(extended_candidates, extended, distances_m_, options_.identifier,
                       fixed_point, &h2)) {
    *candidates = std::move(extended_candidates);
    *h = std::move(h2);
  }
}

bool RoiTracker::Track(const Plane& plane, int threshold,
                       const std::optional<Eigen::Vector2d>& fixed_point,
                       CandidateDetector* detector, std::vector<BeadCandidate>* candidates,
                       StringHypothesis* hypothesis) const {
  const FrameSearch frame{&plane, threshold, detector};
  candidates->clear();
  std::vector<int> assignment(tracks_.size(), -1);
  const double mean_radius = SearchTrackedBeads(frame, candidates, &assignment);
  DropMergedBeads(*candidates, &assignment);
  // Stage 3: the assignment must fit the spacing and the fixed point.
  StringHypothesis h;
  if (!VerifyAssignment(*candidates, assignment, distances_m_, options_.identifier, fixed_point,
                        &h)) {
    return false;
  }
  AddMissingBeads(frame, fixed_point, mean_radius, assignment, candidates, &h);
  *hypothesis = std::move(h);
  return true;
}

}  // namespace plumb::tracker::internal
