// SPDX-License-Identifier: Apache-2.0
// Learning, following and re-learning the image of the fixed point across frames.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "solver/logging.h"
#include "solver/math/statistics.h"
#include "solver/tracker/fixed_point_learner_internal.h"

namespace plumb::tracker::internal {
namespace {

constexpr char kLogCategory[] = "solver.tracker";

// Fixed-point samples kept (the oldest are dropped), and recent predictions followed.
constexpr size_t kMaxSamples = 200;
constexpr size_t kMaxRecent = 64;

// The upper median of each coordinate of `points` (not empty).
template <typename Points>
Eigen::Vector2d UpperMedianPoint(const Points& points) {
  std::vector<double> xs, ys;
  for (const auto& p : points) {
    xs.push_back(p.x());
    ys.push_back(p.y());
  }
  return Eigen::Vector2d(UpperMedian(xs), UpperMedian(ys));
}

}  // namespace

FixedPointLearner::FixedPointLearner(const std::vector<double>& distances_m,
                                     const TrackerOptions& options)
    : distances_m_(distances_m), options_(options) {}

void FixedPointLearner::Forget() {
  fixed_point_.reset();
  recent_fixed_points_.clear();
}

void FixedPointLearner::Reset() {
  fixed_point_.reset();
  samples_.clear();
  recent_fixed_points_.clear();
}

void FixedPointLearner::AddSample(const Identification& id) {
  // A few ties per frame (both directions, a shift, three beads of four) still teach the point.
  // A few beads of a uniform string seen far from the fixed point tie in many ways (every
  // shift and gap); up to kMaxTies they still teach it, though less per frame.
  if (id.ties.empty() || static_cast<int>(id.ties.size()) >= kMaxTies) return;
  if (id.best.num_matched < 3) return;
  Sample s;
  double tol = 0;
  for (const StringHypothesis& h : id.ties) {
    s.fixed_points.push_back(h.fixed_point_image);
    s.far_ends.push_back(h.Predict(distances_m_.back()));
    tol = std::max(tol, h.fixed_point_tolerance_px);
  }
  s.tolerance = std::max(tol, 1.0);
  samples_.push_back(std::move(s));
  if (samples_.size() > kMaxSamples) samples_.pop_front();
}

void FixedPointLearner::Follow(const StringHypothesis& h) {
  if (!fixed_point_.has_value()) return;
  recent_fixed_points_.push_back(h.fixed_point_image);
  if (recent_fixed_points_.size() > kMaxRecent) recent_fixed_points_.pop_front();
  if (recent_fixed_points_.size() >= 8 && recent_fixed_points_.size() % 8 == 0) {
    fixed_point_ = UpperMedianPoint(recent_fixed_points_);
  }
}

int FixedPointLearner::Support(const Eigen::Vector2d& c, double tol, std::vector<int>* which,
                               std::vector<Eigen::Vector2d>* points) const {
  int count = 0;
  for (int j = 0; j < static_cast<int>(samples_.size()); ++j) {
    const Sample& s = samples_[j];
    double best = 1e300;
    int best_t = -1;
    for (int t = 0; t < static_cast<int>(s.fixed_points.size()); ++t) {
      const double d = (s.fixed_points[t] - c).norm();
      if (d < best) {
        best = d;
        best_t = t;
      }
    }
    if (best <= std::max(tol, s.tolerance)) {
      ++count;
      if (which) which->push_back(j * kMaxTies + best_t);
      if (points) points->push_back(s.fixed_points[best_t]);
    }
  }
  return count;
}

FixedPointLearner::Vote FixedPointLearner::MostSupported() const {
  // A grid of cells as large as the largest tolerance: every support of a prediction is within
  // the 3 x 3 cells around it.
  const int num_samples = static_cast<int>(samples_.size());
  double cell = 1.0;
  for (const Sample& s : samples_) cell = std::max(cell, s.tolerance);
  struct Prediction {
    Eigen::Vector2d point;
    int sample;
  };
  std::vector<Prediction> predictions;
  std::unordered_map<int64_t, std::vector<int>> grid;
  auto key = [&](int64_t gx, int64_t gy) { return gx * 2000003 + gy; };
  for (int i = 0; i < num_samples; ++i) {
    for (const Eigen::Vector2d& c : samples_[i].fixed_points) {
      if (!c.allFinite() || std::fabs(c.x()) > 1e7 || std::fabs(c.y()) > 1e7) continue;
      grid[key(static_cast<int64_t>(std::floor(c.x() / cell)),
               static_cast<int64_t>(std::floor(c.y() / cell)))]
          .push_back(static_cast<int>(predictions.size()));
      predictions.push_back({c, i});
    }
  }
  Vote best;
  std::vector<int> stamp(num_samples, -1);  // The prediction a sample last counted for.
  for (int p = 0; p < static_cast<int>(predictions.size()); ++p) {
    const Prediction& c = predictions[p];
    const double tol_c = samples_[c.sample].tolerance;
    const int64_t gx = static_cast<int64_t>(std::floor(c.point.x() / cell));
    const int64_t gy = static_cast<int64_t>(std::floor(c.point.y() / cell));
    int count = 0;
    for (int64_t dx = -1; dx <= 1; ++dx) {
      for (int64_t dy = -1; dy <= 1; ++dy) {
        const auto it = grid.find(key(gx + dx, gy + dy));
        if (it == grid.end()) continue;
        for (int q : it->second) {
          const Prediction& o = predictions[q];
          if (stamp[o.sample] == p) continue;
          if ((o.point - c.point).norm() <= std::max(tol_c, samples_[o.sample].tolerance)) {
            stamp[o.sample] = p;
            ++count;
          }
        }
      }
    }
    if (count > best.support) {
      best.support = count;
      best.point = c.point;
      best.tolerance = tol_c;
    }
  }
  return best;
}

bool FixedPointLearner::StringMoved(const std::vector<int>& which, bool final_attempt) const {
  Eigen::Vector2d mean_far = Eigen::Vector2d::Zero();
  for (int w : which) mean_far += samples_[w / kMaxTies].far_ends[w % kMaxTies];
  mean_far /= static_cast<double>(which.size());
  double spread2 = 0;
  std::vector<double> tols;
  for (int w : which) {
    spread2 += (samples_[w / kMaxTies].far_ends[w % kMaxTies] - mean_far).squaredNorm();
    tols.push_back(samples_[w / kMaxTies].tolerance);
  }
  const double spread = std::sqrt(spread2 / which.size());
  if (spread < std::max(5.0, 3.0 * UpperMedian(tols))) {
    if (final_attempt) {
      PLUMB_LOG(kInfo, kLogCategory)
          << "fixed point not learned: the string did not move (far-end spread " << spread
          << " px)";
    }
    return false;
  }
  return true;
}

void FixedPointLearner::Adopt(const Eigen::Vector2d& point, double tolerance,
                              const std::vector<Eigen::Vector2d>& supporting_points) {
  if (!hanging_fixed_point_.has_value() ||
      (*hanging_fixed_point_ - point).norm() >
          std::max(2.0 * options_.identifier.fixed_point_px, 2.0 * tolerance)) {
    ++hanging_;
  }
  hanging_fixed_point_ = point;
  fixed_point_ = point;
  recent_fixed_points_.assign(supporting_points.begin(), supporting_points.end());
  while (recent_fixed_points_.size() > kMaxRecent) recent_fixed_points_.pop_front();
  samples_.clear();
}

bool FixedPointLearner::Learn(bool final_attempt) {
  const int needed = final_attempt ? std::max(3, options_.bootstrap_min_frames / 2)
                                   : options_.bootstrap_min_frames;
  const int num_samples = static_cast<int>(samples_.size());
  if (num_samples < needed) return false;
  auto enough = [&](int support) {
    return support >= needed && support >= options_.bootstrap_support * num_samples;
  };
  const Vote vote = MostSupported();
  if (!enough(vote.support)) return false;
  // Stage 2: refine on the supporting predictions and count the support again.
  std::vector<Eigen::Vector2d> points;
  Support(vote.point, vote.tolerance, nullptr, &points);
  const Eigen::Vector2d refined = UpperMedianPoint(points);
  points.clear();
  std::vector<int> which;
  const int count = Support(refined, vote.tolerance, &which, &points);
  if (!enough(count)) return false;
  if (!StringMoved(which, final_attempt)) return false;
  Adopt(refined, vote.tolerance, points);
  PLUMB_LOG(kInfo, kLogCategory) << "fixed point image learned at (" << refined.x() << ", "
                                 << refined.y() << ") from " << count << " of " << num_samples
                                 << " frames";
  return true;
}

}  // namespace plumb::tracker::internal
