// SPDX-License-Identifier: Apache-2.0
// The bead tracker: ROI tracking, full-frame fallback, fixed-point learning and the bootstrap
// buffer.
#include "solver/tracker/tracker.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <unordered_map>

#include "solver/io/text_file.h"
#include "solver/logging.h"
#include "solver/math/statistics.h"

namespace plumb::tracker {
namespace {

constexpr char kLogCategory[] = "solver.tracker";

}  // namespace

const char* FallbackDirectionName(FallbackDirection direction) {
  switch (direction) {
    case FallbackDirection::kIndexZeroUp:
      return "up";
    case FallbackDirection::kIndexZeroDown:
      return "down";
    case FallbackDirection::kNone:
      return "none";
  }
  return "?";
}

StatusOr<FallbackDirection> ParseFallbackDirection(const std::string& name) {
  const std::string n = io::AsciiLower(name);
  if (n == "up") return FallbackDirection::kIndexZeroUp;
  if (n == "down") return FallbackDirection::kIndexZeroDown;
  if (n == "none") return FallbackDirection::kNone;
  return InvalidArgument("unknown fallback direction '" + name + "' (expected up, down or none)");
}

const char* FrameModeName(FrameReport::Mode mode) {
  switch (mode) {
    case FrameReport::Mode::kTracked:
      return "tracked";
    case FrameReport::Mode::kFullFrame:
      return "full_frame";
    case FrameReport::Mode::kBootstrap:
      return "bootstrap";
    case FrameReport::Mode::kFallback:
      return "fallback";
  }
  return "?";
}

Status TrackerOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(score.Check());
  PLUMB_RETURN_IF_ERROR(detector.Check());
  PLUMB_RETURN_IF_ERROR(localizer.Check());
  PLUMB_RETURN_IF_ERROR(identifier.Check());
  if (!(roi_min_half_px >= 2.0)) return InvalidArgument("tracker roi_min_half_px must be >= 2");
  if (!(roi_radius_factor >= 0)) return InvalidArgument("tracker roi_radius_factor must be >= 0");
  if (!(roi_motion_factor >= 0)) return InvalidArgument("tracker roi_motion_factor must be >= 0");
  if (!(roi_max_half_px >= roi_min_half_px)) {
    return InvalidArgument("tracker roi_max_half_px must be >= roi_min_half_px");
  }
  if (bootstrap_min_frames < 2) return InvalidArgument("tracker bootstrap_min_frames must be >= 2");
  if (!(bootstrap_support > 0.0 && bootstrap_support <= 1.0)) {
    return InvalidArgument("tracker bootstrap_support must be in (0, 1]");
  }
  if (bootstrap_max_frames < bootstrap_min_frames) {
    return InvalidArgument("tracker bootstrap_max_frames must be >= bootstrap_min_frames");
  }
  if (relearn_after_frames < 1) return InvalidArgument("tracker relearn_after_frames must be >= 1");
  if (!(roi_accept_px > 0)) return InvalidArgument("tracker roi_accept_px must be > 0");
  if (!(roi_area_ratio >= 1.0)) return InvalidArgument("tracker roi_area_ratio must be >= 1");
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------

FrameDetector::FrameDetector(const TrackerOptions& options)
    : options_(options), detector_(options.detector) {}

Status FrameDetector::MakePlane(const ImageView& image, Plane* plane) {
  PLUMB_ASSIGN_OR_RETURN(*plane, MakeScorePlane(image, options_.score, &buffer_));
  return Status::Ok();
}

Status FrameDetector::DetectIn(const Plane& plane, const Rect& roi, int threshold,
                               std::vector<BeadCandidate>* out, int* num_blobs) {
  out->clear();
  *num_blobs = 0;
  PLUMB_RETURN_IF_ERROR(detector_.Detect(plane, roi, threshold, &blobs_));
  *num_blobs = static_cast<int>(blobs_.size());
  for (const Blob& blob : blobs_) {
    BeadCandidate c;
    if (LocalizeBlob(plane, blob, options_.localizer, &c)) out->push_back(c);
  }
  return Status::Ok();
}

bool FrameDetector::DetectNearest(const Plane& plane, const Rect& roi, int threshold,
                                  const Eigen::Vector2d& near, BeadCandidate* out) {
  if (!detector_.Detect(plane, roi, threshold, &blobs_).ok()) return false;
  const Blob* best = nullptr;
  double best_d = 1e300;
  for (const Blob& b : blobs_) {
    const double d = (b.centroid - near).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = &b;
    }
  }
  return best != nullptr && LocalizeBlob(plane, *best, options_.localizer, out);
}

StatusOr<std::vector<BeadCandidate>> FrameDetector::Detect(const ImageView& image, int* threshold) {
  Plane plane;
  PLUMB_RETURN_IF_ERROR(MakePlane(image, &plane));
  const BackgroundStats background = EstimateBackground(plane);
  options_.localizer.frame_noise = background.pixel_noise;
  const int t = ThresholdFor(plane, background, options_.detector);
  if (threshold) *threshold = t;
  std::vector<BeadCandidate> candidates;
  int num_blobs = 0;
  PLUMB_RETURN_IF_ERROR(DetectIn(plane, Rect::Of(plane), t, &candidates, &num_blobs));
  return candidates;
}

// ---------------------------------------------------------------------------------------------

StatusOr<std::unique_ptr<BeadTracker>> BeadTracker::Create(const BeadString& string,
                                                           const TrackerOptions& options) {
  PLUMB_RETURN_IF_ERROR(string.Check());
  if (string.NumBeads() < 3) {
    return InvalidArgument("the tracker needs a string of at least 3 beads, got " +
                           std::to_string(string.NumBeads()));
  }
  PLUMB_RETURN_IF_ERROR(options.Check());
  return std::unique_ptr<BeadTracker>(new BeadTracker(string, options));
}

BeadTracker::BeadTracker(const BeadString& string, const TrackerOptions& options)
    : string_(string), options_(options), detector_(options) {
  tracks_.resize(string_.NumBeads());
}

void BeadTracker::Reset() {
  fixed_point_.reset();
  samples_.clear();
  recent_fixed_points_.clear();
  misses_fixed_point_ = 0;
  MissTracks();
}

void BeadTracker::MissTracks() {
  tracking_ = false;
  for (BeadTrack& t : tracks_) t.history = 0;
}

void BeadTracker::Accept(const std::vector<BeadCandidate>& candidates, const StringHypothesis& h,
                         BeadObservation* observation) {
  observation->beads.clear();
  for (int k = 0; k < string_.NumBeads(); ++k) {
    BeadTrack& t = tracks_[k];
    const int c = h.candidate_of_bead[k];
    if (c < 0) {
      t.history = 0;
      continue;
    }
    const BeadCandidate& cand = candidates[c];
    DetectedBead bead;
    bead.bead = k;
    bead.uv = cand.uv;
    bead.sigma_px = cand.sigma_px;
    bead.quality = cand.quality;
    observation->beads.push_back(bead);
    t.before2 = t.before;
    t.before = t.last;
    t.last = cand.uv;
    t.history = std::min(t.history + 1, 3);
    t.radius = cand.radius_px;
    t.area = cand.area;
  }
  tracking_ = true;
  last_hypothesis_ = h;
  if (fixed_point_.has_value()) {
    // Follow the fixed point with the median of the recent predictions (it does not move, but
    // the first estimate came from fewer frames).
    recent_fixed_points_.push_back(h.fixed_point_image);
    if (recent_fixed_points_.size() > 64) recent_fixed_points_.pop_front();
    if (recent_fixed_points_.size() >= 8 && recent_fixed_points_.size() % 8 == 0) {
      std::vector<double> xs, ys;
      for (const auto& p : recent_fixed_points_) {
        xs.push_back(p.x());
        ys.push_back(p.y());
      }
      fixed_point_ = Eigen::Vector2d(UpperMedian(xs), UpperMedian(ys));
    }
  }
}

bool BeadTracker::TryTrack(const Plane& plane, std::vector<BeadCandidate>* candidates,
                           StringHypothesis* hypothesis) {
  const int n = string_.NumBeads();
  candidates->clear();
  std::vector<int> assignment(n, -1);
  // The candidate nearest `pred` in its search square, if it is within `accept` of it and its
  // area fits `area` (0 = unknown).
  auto search = [&](const Eigen::Vector2d& pred, double half, double accept, int area,
                    BeadCandidate* out) {
    const Rect roi{static_cast<int>(std::floor(pred.x() - half)),
                   static_cast<int>(std::floor(pred.y() - half)),
                   static_cast<int>(std::ceil(pred.x() + half)) + 1,
                   static_cast<int>(std::ceil(pred.y() + half)) + 1};
    BeadCandidate c;
    if (!detector_.DetectNearest(plane, roi, threshold_, pred, &c)) return false;
    if ((c.uv - pred).norm() >= accept) return false;
    if (area > 0 &&
        (c.area > options_.roi_area_ratio * area || c.area * options_.roi_area_ratio < area)) {
      return false;
    }
    *out = c;
    return true;
  };
  double radius_sum = 0;
  int radius_n = 0;
  for (int k = 0; k < n; ++k) {
    const BeadTrack& t = tracks_[k];
    if (!t.seen_last()) continue;
    // Constant acceleration from three positions, constant velocity from two.
    Eigen::Vector2d motion = Eigen::Vector2d::Zero();
    Eigen::Vector2d accel = Eigen::Vector2d::Zero();
    if (t.history >= 2) motion = t.last - t.before;
    if (t.history >= 3) accel = t.last - 2.0 * t.before + t.before2;
    const Eigen::Vector2d pred = t.last + motion + accel;
    double half = std::clamp(options_.roi_min_half_px + options_.roi_radius_factor * t.radius +
                                 options_.roi_motion_factor * motion.norm(),
                             options_.roi_min_half_px, options_.roi_max_half_px);
    // Without an acceleration estimate the prediction is only as good as the motion is steady.
    const double accept =
        t.history >= 3 ? std::min(half, options_.roi_accept_px + 2.0 * accel.norm()) : half;
    // With one, a blob farther than `accept` is refused anyway: the square only needs to hold
    // the whole of a bead centred within it (the blob's extent plus blur).
    if (t.history >= 3) {
      half = std::max(options_.roi_min_half_px,
                      std::min(half, accept + options_.roi_radius_factor * t.radius + 2.0));
    }
    BeadCandidate c;
    if (search(pred, half, accept, t.area, &c)) {
      assignment[k] = static_cast<int>(candidates->size());
      candidates->push_back(c);
    }
    radius_sum += t.radius;
    ++radius_n;
  }
  // Two beads on one blob: they merged; neither is trustworthy.
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      if (assignment[a] >= 0 && assignment[b] >= 0 &&
          ((*candidates)[assignment[a]].uv - (*candidates)[assignment[b]].uv).norm() < 0.5) {
        assignment[a] = assignment[b] = -1;
      }
    }
  }
  StringHypothesis h;
  if (!VerifyAssignment(*candidates, assignment, string_.bead_distances_m, options_.identifier,
                        fixed_point_, &h)) {
    return false;
  }
  // Beads missing from the last frame: search where this frame's string puts them, for a blob
  // of the area the string's other beads predict (a distractor there is rarely of that size).
  const double r_avg = radius_n > 0 ? radius_sum / radius_n : 2.0;
  std::vector<double> norm_area;
  for (int k = 0; k < n; ++k) {
    if (h.candidate_of_bead[k] < 0) continue;
    const double q = h.map.c * string_.bead_distances_m[k] + 1.0;
    norm_area.push_back((*candidates)[h.candidate_of_bead[k]].area * q * q);
  }
  const double median_area = norm_area.empty() ? 0.0 : UpperMedian(std::move(norm_area));
  const double half = options_.roi_min_half_px + options_.roi_radius_factor * r_avg;
  std::vector<int> extended = assignment;
  std::vector<BeadCandidate> extended_candidates = *candidates;
  bool added = false;
  for (int k = 0; k < n; ++k) {
    if (assignment[k] >= 0) continue;
    const Eigen::Vector2d pred = h.Predict(string_.bead_distances_m[k]);
    if (pred.x() < -half || pred.y() < -half || pred.x() > plane.width + half ||
        pred.y() > plane.height + half) {
      continue;
    }
    const double q = h.map.c * string_.bead_distances_m[k] + 1.0;
    const int expected_area = static_cast<int>(std::lround(median_area / (q * q)));
    BeadCandidate c;
    if (!search(pred, half, options_.roi_accept_px + 0.01 * h.length_px, expected_area, &c)) {
      continue;
    }
    bool duplicate = false;
    for (const BeadCandidate& other : extended_candidates) {
      duplicate |= (other.uv - c.uv).norm() < 0.5;
    }
    if (duplicate) continue;
    extended[k] = static_cast<int>(extended_candidates.size());
    extended_candidates.push_back(c);
    added = true;
  }
  if (added) {
    StringHypothesis h2;
    if (VerifyAssignment(extended_candidates, extended, string_.bead_distances_m,
                         options_.identifier, fixed_point_, &h2)) {
      *candidates = std::move(extended_candidates);
      h = std::move(h2);
    }
  }
  *hypothesis = std::move(h);
  return true;
}

void BeadTracker::AddSample(const Identification& id) {
  // Every tied assignment predicts a fixed point; only the true one is static across frames, so
  // a few ties per frame (both directions, a shift, three beads of four) still teach it.
  // A few beads of a uniform string seen far from the fixed point tie in many ways (every
  // shift and gap); up to kMaxTies they still teach it, though less per frame.
  if (id.ties.empty() || static_cast<int>(id.ties.size()) >= kMaxTies) return;
  if (id.best.num_matched < 3) return;
  Sample s;
  double tol = 0;
  for (const StringHypothesis& h : id.ties) {
    s.fixed_points.push_back(h.fixed_point_image);
    s.far_ends.push_back(h.Predict(string_.bead_distances_m.back()));
    tol = std::max(tol, h.fixed_point_tolerance_px);
  }
  s.tolerance = std::max(tol, 1.0);
  samples_.push_back(std::move(s));
  if (samples_.size() > 200) samples_.pop_front();
}

bool BeadTracker::LearnFixedPoint(bool final_attempt) {
  const int needed = final_attempt ? std::max(3, options_.bootstrap_min_frames / 2)
                                   : options_.bootstrap_min_frames;
  const int num_samples = static_cast<int>(samples_.size());
  if (num_samples < needed) return false;
  // Support of a point: the samples with a predicted fixed point within tolerance of it.
  auto support = [&](const Eigen::Vector2d& c, double tol, std::vector<int>* which,
                     std::vector<Eigen::Vector2d>* points) {
    int count = 0;
    for (int j = 0; j < num_samples; ++j) {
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
  };
  // The prediction with the most support, from a grid of cells as large as the largest
  // tolerance (every support is within the 3 x 3 cells around a point).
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
  int best_count = 0;
  Eigen::Vector2d best_point(0, 0);
  double best_tol = 0;
  std::vector<int> stamp(num_samples, -1);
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
    if (count > best_count) {
      best_count = count;
      best_point = c.point;
      best_tol = tol_c;
    }
  }
  if (best_count < needed || best_count < options_.bootstrap_support * num_samples) return false;
  // Refine on the supporting predictions, then check the string moved: the far ends of the
  // supporting assignments must spread well beyond the tolerance, else every point of a still
  // string would look static.
  std::vector<int> which;
  std::vector<Eigen::Vector2d> points;
  support(best_point, best_tol, nullptr, &points);
  std::vector<double> xs, ys;
  for (const auto& p : points) {
    xs.push_back(p.x());
    ys.push_back(p.y());
  }
  const Eigen::Vector2d refined(UpperMedian(xs), UpperMedian(ys));
  points.clear();
  const int count = support(refined, best_tol, &which, &points);
  if (count < needed || count < options_.bootstrap_support * num_samples) return false;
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
  // A new hanging unless the point is where the last one was (learned again after a gap).
  if (!hanging_fixed_point_.has_value() ||
      (*hanging_fixed_point_ - refined).norm() >
          std::max(2.0 * options_.identifier.fixed_point_px, 2.0 * best_tol)) {
    ++hanging_;
  }
  hanging_fixed_point_ = refined;
  fixed_point_ = refined;
  recent_fixed_points_.assign(points.begin(), points.end());
  while (recent_fixed_points_.size() > 64) recent_fixed_points_.pop_front();
  samples_.clear();
  ++summary_.fixed_point_learned;
  summary_.fixed_point_image = fixed_point_;
  PLUMB_LOG(kInfo, kLogCategory) << "fixed point image learned at (" << refined.x() << ", "
                                 << refined.y() << ") from " << count << " of " << num_samples
                                 << " frames";
  return true;
}

bool BeadTracker::FallbackPick(const Identification& id, StringHypothesis* pick) const {
  if (id.ties.empty()) return false;
  if (id.ties.size() == 1) {
    *pick = id.ties.front();
    return true;
  }
  if (id.ties.size() != 2 || options_.fallback_direction == FallbackDirection::kNone) return false;
  // Only the two directions of one set of candidates.
  std::vector<int> a, b;
  for (int c : id.ties[0].candidate_of_bead) {
    if (c >= 0) a.push_back(c);
  }
  for (int c : id.ties[1].candidate_of_bead) {
    if (c >= 0) b.push_back(c);
  }
  std::reverse(b.begin(), b.end());
  if (a != b) return false;
  const double d0 = string_.bead_distances_m.front();
  const double dn = string_.bead_distances_m.back();
  for (const StringHypothesis& h : id.ties) {
    const bool zero_up = h.Predict(d0).y() < h.Predict(dn).y();
    if (zero_up == (options_.fallback_direction == FallbackDirection::kIndexZeroUp)) {
      *pick = h;
      return true;
    }
  }
  return false;
}

void BeadTracker::Emit(Pending* p, std::vector<BeadObservation>* ready) {
  FrameReport& r = p->report;
  if (r.success) {
    const int hanging = std::max(hanging_, 0);
    while (static_cast<int>(summary_.hanging_starts.size()) < hanging) {
      summary_.hanging_starts.push_back(p->observation.frame_sequence);
    }
    ++summary_.frames_identified;
    summary_.beads_reported += static_cast<int64_t>(p->observation.beads.size());
    if (r.mode == FrameReport::Mode::kTracked) ++summary_.frames_tracked;
    if (r.mode == FrameReport::Mode::kFallback) ++summary_.frames_fallback;
    summary_.success = true;
  } else if (r.message.rfind("ambiguous", 0) == 0) {
    ++summary_.frames_ambiguous;
  } else {
    ++summary_.frames_no_string;
  }
  summary_.message = std::to_string(summary_.frames_identified) + " of " +
                     std::to_string(summary_.frames) + " frames identified";
  ready->push_back(std::move(p->observation));
}

void BeadTracker::ResolvePending(bool use_fallback, std::vector<BeadObservation>* ready) {
  while (!pending_.empty()) {
    Pending p = std::move(pending_.front());
    pending_.pop_front();
    Identification id =
        IdentifyString(p.candidates, string_.bead_distances_m, options_.identifier, fixed_point_);
    StringHypothesis pick;
    bool ok = id.success;
    if (ok) {
      pick = id.best;
      p.report.mode = FrameReport::Mode::kBootstrap;
    } else if (use_fallback && !fixed_point_.has_value() && FallbackPick(id, &pick)) {
      ok = true;
      p.report.mode = FrameReport::Mode::kFallback;
    }
    p.report.success = ok;
    p.report.message = ok ? "ok" : id.message;
    if (ok) {
      Accept(p.candidates, pick, &p.observation);
      p.report.num_identified = pick.num_matched;
      p.report.spacing_rms = pick.spacing_rms;
      p.report.perp_rms_px = pick.perp_rms_px;
    } else {
      MissTracks();
    }
    Emit(&p, ready);
  }
}

Status BeadTracker::Process(const Frame& frame, std::vector<BeadObservation>* ready) {
  Plane plane;
  Status status = detector_.MakePlane(frame.image, &plane);
  if (!status.ok()) {
    return status.WithContext("camera '" + frame.camera_id + "' frame " +
                              std::to_string(frame.sequence));
  }
  if (plane.width != width_ || plane.height != height_) {
    if (width_ != 0) {
      PLUMB_LOG(kWarning, kLogCategory)
          << "camera '" << frame.camera_id << "': image size changed to " << plane.width << "x"
          << plane.height << "; tracker reset";
      ResolvePending(true, ready);
      Reset();
    }
    width_ = plane.width;
    height_ = plane.height;
  }
  ++summary_.frames;
  Pending p;
  p.observation.camera_id = frame.camera_id;
  p.observation.frame_sequence = frame.sequence;
  p.observation.timestamp_ns = frame.timestamp_ns;
  FrameReport& report = p.report;
  const std::vector<double>& dist = string_.bead_distances_m;

  if (options_.enable_tracking && tracking_ && fixed_point_.has_value() && threshold_ > 0) {
    StringHypothesis h;
    if (TryTrack(plane, &p.candidates, &h)) {
      report.mode = FrameReport::Mode::kTracked;
      report.success = true;
      report.message = "ok";
      report.threshold = threshold_;
      report.num_candidates = static_cast<int>(p.candidates.size());
      report.num_identified = h.num_matched;
      report.spacing_rms = h.spacing_rms;
      report.perp_rms_px = h.perp_rms_px;
      Accept(p.candidates, h, &p.observation);
      last_report_ = report;
      Emit(&p, ready);
      return Status::Ok();
    }
  }

  // Full-frame detection.
  ++summary_.frames_full_frame;
  report.mode = FrameReport::Mode::kFullFrame;
  const BackgroundStats background = EstimateBackground(plane);
  detector_.SetFrameNoise(background.pixel_noise);
  threshold_ = ThresholdFor(plane, background, options_.detector);
  report.threshold = threshold_;
  Status detect =
      detector_.DetectIn(plane, Rect::Of(plane), threshold_, &p.candidates, &report.num_blobs);
  if (!detect.ok()) {
    p.candidates.clear();
    report.message = detect.message();
  }
  report.num_candidates = static_cast<int>(p.candidates.size());

  if (fixed_point_.has_value()) {
    Identification id = IdentifyString(p.candidates, dist, options_.identifier, fixed_point_);
    if (id.success) {
      if (!pending_.empty()) {
        // Frames were held as a possible re-hang, but the string passes through the known
        // fixed point again: release them as they are (with the same fixed point).
        samples_.clear();
        ResolvePending(false, ready);
      }
      misses_fixed_point_ = 0;
      report.success = true;
      report.message = "ok";
      report.num_identified = id.best.num_matched;
      report.spacing_rms = id.best.spacing_rms;
      report.perp_rms_px = id.best.perp_rms_px;
      Accept(p.candidates, id.best, &p.observation);
      last_report_ = report;
      Emit(&p, ready);
      return Status::Ok();
    }
    MissTracks();
    if (detect.ok()) report.message = id.message;
    // A string that fits its spacing but not the fixed point may have been re-hung: such frames
    // (and every frame after them, to keep the order) are held while the new fixed point is
    // learned from them, then identified with it; none is lost to the change.
    Identification free = IdentifyString(p.candidates, dist, options_.identifier, std::nullopt);
    const int strong = std::min(string_.NumBeads(), std::max(4, options_.identifier.min_beads));
    const bool suspect =
        !free.ties.empty() && free.ties.size() <= 4 && free.best.num_matched >= strong;
    if (!suspect && pending_.empty()) {
      last_report_ = report;
      Emit(&p, ready);
      return Status::Ok();
    }
    last_report_ = report;
    pending_.push_back(std::move(p));
    if (suspect) {
      AddSample(free);
      ++misses_fixed_point_;
      if (static_cast<int>(samples_.size()) >= options_.bootstrap_min_frames &&
          ++frames_since_learn_attempt_ >= 2) {
        frames_since_learn_attempt_ = 0;
        if (LearnFixedPoint(false)) {
          PLUMB_LOG(kInfo, kLogCategory)
              << "camera '" << frame.camera_id << "': the string was re-hung";
          misses_fixed_point_ = 0;
          ResolvePending(false, ready);
          return Status::Ok();
        }
      }
      if (misses_fixed_point_ >= options_.relearn_after_frames) {
        // Not learned from the frames so far (a string that barely moves): forget the old point
        // and go on as at the start, keeping what was gathered.
        PLUMB_LOG(kWarning, kLogCategory)
            << "camera '" << frame.camera_id << "': the string no longer "
            << "passes through the learned fixed point; learning it again";
        fixed_point_.reset();
        recent_fixed_points_.clear();
        misses_fixed_point_ = 0;
        return Status::Ok();
      }
    }
    if (static_cast<int>(pending_.size()) >= options_.bootstrap_max_frames) {
      samples_.clear();
      misses_fixed_point_ = 0;
      ResolvePending(false, ready);
    }
    return Status::Ok();
  }

  // Bootstrap: buffer the frame until the fixed point is known.
  report.mode = FrameReport::Mode::kBootstrap;
  Identification id = IdentifyString(p.candidates, dist, options_.identifier, std::nullopt);
  if (detect.ok()) report.message = id.message;
  AddSample(id);
  last_report_ = report;
  pending_.push_back(std::move(p));
  if (++frames_since_learn_attempt_ >= 4) {
    frames_since_learn_attempt_ = 0;
    if (LearnFixedPoint(false)) {
      ResolvePending(false, ready);
      return Status::Ok();
    }
  }
  if (static_cast<int>(pending_.size()) >= options_.bootstrap_max_frames) {
    PLUMB_LOG(kWarning, kLogCategory)
        << "camera '" << frame.camera_id << "': fixed point not learned in " << pending_.size()
        << " frames; using the " << FallbackDirectionName(options_.fallback_direction)
        << " direction prior";
    ResolvePending(true, ready);
  }
  return Status::Ok();
}

void BeadTracker::Flush(std::vector<BeadObservation>* ready) {
  if (pending_.empty()) return;
  // At the start, or held as a possible re-hang: learn from what there is.
  if (!fixed_point_.has_value() || !samples_.empty()) LearnFixedPoint(true);
  ResolvePending(true, ready);
}

}  // namespace plumb::tracker
