// SPDX-License-Identifier: Apache-2.0
// The bead tracker's per-frame pipeline: tracked mode, full-frame detection, identification with
// the fixed point or the bootstrap buffer, and the re-hang hold.
#include "solver/tracker/tracker.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>

#include "solver/io/text_file.h"
#include "solver/logging.h"
#include "solver/tracker/candidate_detector_internal.h"
#include "solver/tracker/fixed_point_learner_internal.h"
#include "solver/tracker/roi_tracker_internal.h"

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

struct FrameDetector::Impl {
  explicit Impl(const TrackerOptions& o) : detector(o.score, o.detector, o.localizer) {}
  internal::CandidateDetector detector;
};

FrameDetector::FrameDetector(const TrackerOptions& options)
    : impl_(std::make_unique<Impl>(options)) {}
FrameDetector::~FrameDetector() = default;
FrameDetector::FrameDetector(FrameDetector&&) noexcept = default;
FrameDetector& FrameDetector::operator=(FrameDetector&&) noexcept = default;

StatusOr<std::vector<BeadCandidate>> FrameDetector::Detect(const ImageView& image, int* threshold) {
  Plane plane;
  PLUMB_RETURN_IF_ERROR(impl_->detector.MakePlane(image, &plane));
  std::vector<BeadCandidate> candidates;
  int t = 0;
  int num_blobs = 0;
  const Status detected = impl_->detector.DetectFullFrame(plane, &candidates, &t, &num_blobs);
  if (threshold) *threshold = t;
  PLUMB_RETURN_IF_ERROR(detected);
  return candidates;
}

// ---------------------------------------------------------------------------------------------

// The per-frame pipeline of BeadTracker (see tracker.h) and its state. Process() runs, per frame:
//  1. the score plane (CandidateDetector::MakePlane);
//  2. tracked mode, when the last frame was identified: detect, identify and verify in the
//     search squares of its beads (TrackFrame, RoiTracker::Track), then accept;
//  3. else detection on the whole frame (DetectFullFrame);
//  4. identification with the known fixed point (IdentifyWithFixedPoint), holding the frames
//     of a string that looks re-hung while its new fixed point is learned (HoldIfReHung); or,
//     while no fixed point is known, the bootstrap buffer (Bootstrap);
//  5. accepting an identified string (Accept): the observation's beads, the tracks, the fixed
//     point's follow;
//  6. the observations out, in frame order, with the summary's counts (Emit).
class BeadTracker::Impl {
 public:
  Impl(const BeadString& string, const TrackerOptions& options);

  Status Process(const Frame& frame, std::vector<BeadObservation>* ready);
  void Flush(std::vector<BeadObservation>* ready);
  void Reset();

  const TrackerSummary& summary() const { return summary_; }
  const FrameReport& last_report() const { return last_report_; }
  const std::optional<Eigen::Vector2d>& fixed_point() const { return learner_.fixed_point(); }
  const TrackerOptions& options() const { return options_; }

 private:
  // A frame on its way to its observation (held in pending_ until the fixed point is known).
  struct Pending {
    BeadObservation observation;  // Metadata; beads filled when resolved.
    std::vector<BeadCandidate> candidates;
    FrameReport report;
  };

  Identification Identify(const std::vector<BeadCandidate>& candidates,
                          const std::optional<Eigen::Vector2d>& fixed_point) const {
    return IdentifyString(candidates, string_.bead_distances_m, options_.identifier, fixed_point);
  }
  // A new image size resets the tracker (after releasing what it holds).
  void CheckImageSize(const Plane& plane, const std::string& camera_id,
                      std::vector<BeadObservation>* ready);
  bool TrackFrame(const Plane& plane, Pending* p);
  Status DetectFullFrame(const Plane& plane, Pending* p);
  void IdentifyWithFixedPoint(const std::string& camera_id, const Status& detected, Pending* p,
                              std::vector<BeadObservation>* ready);
  void HoldIfReHung(const std::string& camera_id, Pending* p, std::vector<BeadObservation>* ready);
  bool LearnReHung(const std::string& camera_id, const Identification& free,
                   std::vector<BeadObservation>* ready);
  void Bootstrap(const std::string& camera_id, const Status& detected, Pending* p,
                 std::vector<BeadObservation>* ready);
  // Stage 4 for a free wand (no fixed point): identities from the spacing alone.
  void IdentifyWand(const Status& detected, Pending* p, std::vector<BeadObservation>* ready);
  // A 2-bead wand: its ends told apart by continuity (PickTwoBeadWand); fills p->report.
  void IdentifyTwoBeadWand(const Status& detected, Pending* p);
  void Accept(const StringHypothesis& h, Pending* p);
  bool LearnFixedPoint(bool final_attempt);
  // Identifies the held frames (with the fixed point, or with the direction prior when
  // `use_fallback` and none is known) and emits them.
  void ResolvePending(bool use_fallback, std::vector<BeadObservation>* ready);
  void Emit(Pending* p, std::vector<BeadObservation>* ready);

  BeadString string_;
  TrackerOptions options_;
  internal::CandidateDetector detector_;
  internal::RoiTracker roi_;
  internal::FixedPointLearner learner_;
  TrackerSummary summary_;
  FrameReport last_report_;
  int width_ = 0;
  int height_ = 0;
  int threshold_ = 0;  // Of the last full-frame detection.
  std::deque<Pending> pending_;
  int frames_since_learn_attempt_ = 0;
  int misses_fixed_point_ = 0;  // Consecutive held frames that miss the known fixed point.
  // A free wand (RIG.yaml string.motion: free): no fixed point to learn, every frame on its own.
  bool wand_ = false;
  // A 2-bead wand: its ends (bead 0, bead 1) in the last frame identified, and that frame.
  std::optional<std::array<Eigen::Vector2d, 2>> wand_ends_;
  uint64_t wand_ends_sequence_ = 0;
};

namespace {

// Of the tied assignments of a frame without a fixed point, the one the direction prior picks:
// the only one, or of the two directions of one set of candidates the one with bead 0 up
// (kIndexZeroUp) or down. False when the prior cannot decide.
bool PickByDirection(const Identification& id, const std::vector<double>& distances_m,
                     FallbackDirection direction, StringHypothesis* pick) {
  if (id.ties.empty()) return false;
  if (id.ties.size() == 1) {
    *pick = id.ties.front();
    return true;
  }
  if (id.ties.size() != 2 || direction == FallbackDirection::kNone) return false;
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
  const double d0 = distances_m.front();
  const double dn = distances_m.back();
  for (const StringHypothesis& h : id.ties) {
    const bool zero_up = h.Predict(d0).y() < h.Predict(dn).y();
    if (zero_up == (direction == FallbackDirection::kIndexZeroUp)) {
      *pick = h;
      return true;
    }
  }
  return false;
}

// log of a hypothesis' perspective foreshortening along the string: the ratio of the image gap
// per metre at its first and at its last bead (0 for an affine map).
double LogForeshortening(const StringHypothesis& h, const std::vector<double>& distances_m) {
  const double c = h.map.c;
  return 2.0 * std::abs(std::log(
                   std::abs((c * distances_m.front() + 1.0) / (c * distances_m.back() + 1.0))));
}

// A wand's tied assignments (three beads fit any assignment with a 1D projective map; the two
// directions of an asymmetric pattern) decided by the perspective they need: a wand of length
// L at depth Z is foreshortened by about ((Z + L/2) / (Z - L/2))^2, a few tens of percent in a
// room, while the wrong direction of unequal gaps needs the square of their ratio. The least
// foreshortened one is taken when it needs at most kWandMaxLogForeshortening and every other
// needs kWandMinLogMargin more.
constexpr double kWandMaxLogForeshortening = 0.5;
constexpr double kWandMinLogMargin = 0.3;

bool PickWand(const Identification& id, const std::vector<double>& distances_m,
              StringHypothesis* pick) {
  if (id.success && id.ties.size() <= 1) {
    *pick = id.best;
    return true;
  }
  if (id.ties.empty()) return false;
  std::vector<std::pair<double, int>> order;
  for (size_t k = 0; k < id.ties.size(); ++k) {
    order.push_back({LogForeshortening(id.ties[k], distances_m), static_cast<int>(k)});
  }
  std::sort(order.begin(), order.end());
  if (order[0].first > kWandMaxLogForeshortening) return false;
  if (order.size() > 1 && order[1].first < order[0].first + kWandMinLogMargin) return false;
  *pick = id.ties[order[0].second];
  return true;
}

// A 2-bead wand: any spacing fits both orders of two beads, so its ends are told apart by
// continuity: bead 0 is the end nearer the previous frame's bead 0 (identified at most
// kTwoBeadMaxGapFrames frames before) when the other order moves the ends by at least
// kTwoBeadMinMargin x the wand's image length more. With no recent frame, the direction prior
// (tracker.fallback_direction: bead 0 the upper or the lower end) decides when the wand is
// tilted by at least kTwoBeadMinTilt (|dv| / length) from the image rows. Every camera so
// starts with the same end as bead 0 (upright cameras), then follows it as the wand turns over.
constexpr uint64_t kTwoBeadMaxGapFrames = 3;
constexpr double kTwoBeadMinMargin = 0.5;
constexpr double kTwoBeadMinTilt = 0.3;

bool PickTwoBeadWand(const std::vector<BeadCandidate>& candidates,
                     const std::optional<std::array<Eigen::Vector2d, 2>>& previous,
                     FallbackDirection direction, const std::vector<double>& distances_m,
                     StringHypothesis* pick, std::string* why) {
  if (candidates.size() != 2) {
    *why = "a 2-bead wand needs its two beads and nothing else in the frame (" +
           std::to_string(candidates.size()) + " candidates)";
    return false;
  }
  const Eigen::Vector2d a = candidates[0].uv, b = candidates[1].uv;
  const double length = (b - a).norm();
  if (!(length > 0.0)) {
    *why = "the 2-bead wand's beads coincide";
    return false;
  }
  bool a_first = true;
  if (previous) {
    const double keep = ((*previous)[0] - a).norm() + ((*previous)[1] - b).norm();
    const double swap = ((*previous)[0] - b).norm() + ((*previous)[1] - a).norm();
    if (std::abs(keep - swap) < kTwoBeadMinMargin * length) {
      *why = "ambiguous: the 2-bead wand moved too far since the last frame to tell its ends";
      return false;
    }
    a_first = keep < swap;
  } else {
    if (direction == FallbackDirection::kNone) {
      *why =
          "a 2-bead wand's ends look alike: tracker.fallback_direction up or down names bead 0 "
          "in the first frame";
      return false;
    }
    if (std::abs(b.y() - a.y()) < kTwoBeadMinTilt * length) {
      *why = "ambiguous: a 2-bead wand's first frame needs it tilted (bead 0 is its " +
             std::string(direction == FallbackDirection::kIndexZeroUp ? "upper" : "lower") +
             " end)";
      return false;
    }
    a_first = (a.y() < b.y()) == (direction == FallbackDirection::kIndexZeroUp);
  }
  const Eigen::Vector2d p0 = a_first ? a : b, p1 = a_first ? b : a;
  *pick = StringHypothesis();
  pick->candidate_of_bead = a_first ? std::vector<int>{0, 1} : std::vector<int>{1, 0};
  pick->num_matched = 2;
  pick->line_point = p0;
  pick->line_dir = (p1 - p0) / length;
  // Image position along the line from bead 0: a (d - d0).
  pick->map.a = length / (distances_m[1] - distances_m[0]);
  pick->map.b = -pick->map.a * distances_m[0];
  pick->fixed_point_image = pick->Predict(0.0);
  pick->length_px = length;
  return true;
}

}  // namespace

BeadTracker::Impl::Impl(const BeadString& string, const TrackerOptions& options)
    : string_(string),
      options_(options),
      detector_(options.score, options.detector, options.localizer),
      roi_(string.bead_distances_m, options),
      learner_(string.bead_distances_m, options),
      wand_(string.AnyFree() && !string.AnyFixed()) {}

void BeadTracker::Impl::Reset() {
  learner_.Reset();
  misses_fixed_point_ = 0;
  roi_.Miss();
}

Status BeadTracker::Impl::Process(const Frame& frame, std::vector<BeadObservation>* ready) {
  Plane plane;
  Status status = detector_.MakePlane(frame.image, &plane);
  if (!status.ok()) {
    return status.WithContext("camera '" + frame.camera_id + "' frame " +
                              std::to_string(frame.sequence));
  }
  CheckImageSize(plane, frame.camera_id, ready);
  ++summary_.frames;
  Pending p;
  p.observation.camera_id = frame.camera_id;
  p.observation.frame_sequence = frame.sequence;
  p.observation.timestamp_ns = frame.timestamp_ns;
  if (TrackFrame(plane, &p)) {
    last_report_ = p.report;
    Emit(&p, ready);
    return Status::Ok();
  }
  const Status detected = DetectFullFrame(plane, &p);
  if (wand_) {
    IdentifyWand(detected, &p, ready);
  } else if (learner_.fixed_point().has_value()) {
    IdentifyWithFixedPoint(frame.camera_id, detected, &p, ready);
  } else {
    Bootstrap(frame.camera_id, detected, &p, ready);
  }
  return Status::Ok();
}

void BeadTracker::Impl::CheckImageSize(const Plane& plane, const std::string& camera_id,
                                       std::vector<BeadObservation>* ready) {
  if (plane.width == width_ && plane.height == height_) return;
  if (width_ != 0) {
    PLUMB_LOG(kWarning, kLogCategory) << "camera '" << camera_id << "': image size changed to "
                                      << plane.width << "x" << plane.height << "; tracker reset";
    ResolvePending(true, ready);
    Reset();
  }
  width_ = plane.width;
  height_ = plane.height;
}

// Stage 2: the string found again in the search squares of the last frame's beads.
bool BeadTracker::Impl::TrackFrame(const Plane& plane, Pending* p) {
  if (!options_.enable_tracking || !roi_.tracking() || !learner_.fixed_point().has_value() ||
      threshold_ <= 0) {
    return false;
  }
  StringHypothesis h;
  if (!roi_.Track(plane, threshold_, learner_.fixed_point(), &detector_, &p->candidates, &h)) {
    return false;
  }
  p->report.mode = FrameReport::Mode::kTracked;
  p->report.threshold = threshold_;
  p->report.num_candidates = static_cast<int>(p->candidates.size());
  Accept(h, p);
  return true;
}

// Stage 3: the candidates of the whole frame (none, with the reason in the report, when the
// frame is too cluttered).
Status BeadTracker::Impl::DetectFullFrame(const Plane& plane, Pending* p) {
  ++summary_.frames_full_frame;
  FrameReport& report = p->report;
  report.mode = FrameReport::Mode::kFullFrame;
  Status detected =
      detector_.DetectFullFrame(plane, &p->candidates, &threshold_, &report.num_blobs);
  report.threshold = threshold_;
  if (!detected.ok()) {
    p->candidates.clear();
    report.message = detected.message();
  }
  report.num_candidates = static_cast<int>(p->candidates.size());
  return detected;
}

// Stage 4, fixed point known.
void BeadTracker::Impl::IdentifyWithFixedPoint(const std::string& camera_id, const Status& detected,
                                               Pending* p, std::vector<BeadObservation>* ready) {
  Identification id = Identify(p->candidates, learner_.fixed_point());
  if (id.success) {
    if (!pending_.empty()) {
      // Frames were held as a possible re-hang, but the string passes through the known
      // fixed point again: release them as they are (with the same fixed point).
      learner_.ClearSamples();
      ResolvePending(false, ready);
    }
    misses_fixed_point_ = 0;
    Accept(id.best, p);
    last_report_ = p->report;
    Emit(p, ready);
    return;
  }
  roi_.Miss();
  if (detected.ok()) p->report.message = id.message;
  HoldIfReHung(camera_id, p, ready);
}

// A string that fits its spacing but not the fixed point may have been re-hung: such frames
// (and every frame after them, to keep the order) are held while the new fixed point is
// learned from them, then identified with it; none is lost to the change.
void BeadTracker::Impl::HoldIfReHung(const std::string& camera_id, Pending* p,
                                     std::vector<BeadObservation>* ready) {
  const Identification free = Identify(p->candidates, std::nullopt);
  const int strong = std::min(string_.NumBeads(), std::max(4, options_.identifier.min_beads));
  const bool suspect =
      !free.ties.empty() && free.ties.size() <= 4 && free.best.num_matched >= strong;
  last_report_ = p->report;
  if (!suspect && pending_.empty()) {
    Emit(p, ready);
    return;
  }
  pending_.push_back(std::move(*p));
  if (suspect && LearnReHung(camera_id, free, ready)) return;
  if (static_cast<int>(pending_.size()) >= options_.bootstrap_max_frames) {
    learner_.ClearSamples();
    misses_fixed_point_ = 0;
    ResolvePending(false, ready);
  }
}

// Learns the new fixed point of a re-hung string from the held frames; true when the frame is
// done with (the new point was learned, or the old one forgotten).
bool BeadTracker::Impl::LearnReHung(const std::string& camera_id, const Identification& free,
                                    std::vector<BeadObservation>* ready) {
  learner_.AddSample(free);
  ++misses_fixed_point_;
  if (learner_.num_samples() >= options_.bootstrap_min_frames &&
      ++frames_since_learn_attempt_ >= 2) {
    frames_since_learn_attempt_ = 0;
    if (LearnFixedPoint(false)) {
      PLUMB_LOG(kInfo, kLogCategory) << "camera '" << camera_id << "': the string was re-hung";
      misses_fixed_point_ = 0;
      ResolvePending(false, ready);
      return true;
    }
  }
  if (misses_fixed_point_ >= options_.relearn_after_frames) {
    // Not learned from the frames so far (a string that barely moves): forget the old point
    // and go on as at the start, keeping what was gathered.
    PLUMB_LOG(kWarning, kLogCategory)
        << "camera '" << camera_id << "': the string no longer "
        << "passes through the learned fixed point; learning it again";
    learner_.Forget();
    misses_fixed_point_ = 0;
    return true;
  }
  return false;
}

// Stage 4, no fixed point yet: buffer the frame until it is learned (or the buffer is full).
void BeadTracker::Impl::Bootstrap(const std::string& camera_id, const Status& detected, Pending* p,
                                  std::vector<BeadObservation>* ready) {
  p->report.mode = FrameReport::Mode::kBootstrap;
  const Identification id = Identify(p->candidates, std::nullopt);
  if (detected.ok()) p->report.message = id.message;
  learner_.AddSample(id);
  last_report_ = p->report;
  pending_.push_back(std::move(*p));
  if (++frames_since_learn_attempt_ >= 4) {
    frames_since_learn_attempt_ = 0;
    if (LearnFixedPoint(false)) {
      ResolvePending(false, ready);
      return;
    }
  }
  if (static_cast<int>(pending_.size()) >= options_.bootstrap_max_frames) {
    PLUMB_LOG(kWarning, kLogCategory)
        << "camera '" << camera_id << "': fixed point not learned in " << pending_.size()
        << " frames; using the " << FallbackDirectionName(options_.fallback_direction)
        << " direction prior";
    ResolvePending(true, ready);
  }
}

void BeadTracker::Impl::IdentifyWand(const Status& detected, Pending* p,
                                     std::vector<BeadObservation>* ready) {
  if (string_.NumBeads() == 2) {
    IdentifyTwoBeadWand(detected, p);
    last_report_ = p->report;
    Emit(p, ready);
    return;
  }
  const Identification id = Identify(p->candidates, std::nullopt);
  StringHypothesis pick;
  if (PickWand(id, string_.bead_distances_m, &pick)) {
    Accept(pick, p);
  } else {
    p->report.success = false;
    if (detected.ok()) p->report.message = id.message;
    if (detected.ok() && !id.ties.empty()) {
      p->report.message = "ambiguous: the wand's direction is not decided by its spacing";
    }
    roi_.Miss();
  }
  last_report_ = p->report;
  Emit(p, ready);
}

void BeadTracker::Impl::IdentifyTwoBeadWand(const Status& detected, Pending* p) {
  const uint64_t sequence = p->observation.frame_sequence;
  if (wand_ends_ &&
      (sequence < wand_ends_sequence_ || sequence - wand_ends_sequence_ > kTwoBeadMaxGapFrames)) {
    wand_ends_.reset();  // Lost: the prior starts it again.
  }
  StringHypothesis pick;
  std::string why;
  if (detected.ok() && PickTwoBeadWand(p->candidates, wand_ends_, options_.fallback_direction,
                                       string_.bead_distances_m, &pick, &why)) {
    Accept(pick, p);
    wand_ends_ = std::array<Eigen::Vector2d, 2>{p->candidates[pick.candidate_of_bead[0]].uv,
                                                p->candidates[pick.candidate_of_bead[1]].uv};
    wand_ends_sequence_ = sequence;
    return;
  }
  p->report.success = false;
  if (detected.ok()) p->report.message = why;
  roi_.Miss();
}

// Stage 5.
void BeadTracker::Impl::Accept(const StringHypothesis& h, Pending* p) {
  FrameReport& report = p->report;
  report.success = true;
  report.message = "ok";
  report.num_identified = h.num_matched;
  report.spacing_rms = h.spacing_rms;
  report.perp_rms_px = h.perp_rms_px;
  std::vector<DetectedBead>& beads = p->observation.beads;
  beads.clear();
  for (int k = 0; k < string_.NumBeads(); ++k) {
    const int c = h.candidate_of_bead[k];
    if (c < 0) continue;
    const BeadCandidate& cand = p->candidates[c];
    DetectedBead bead;
    bead.bead = k;
    bead.uv = cand.uv;
    bead.sigma_px = cand.sigma_px;
    bead.quality = cand.quality;
    beads.push_back(bead);
  }
  roi_.Update(p->candidates, h);
  learner_.Follow(h);
}

bool BeadTracker::Impl::LearnFixedPoint(bool final_attempt) {
  if (!learner_.Learn(final_attempt)) return false;
  ++summary_.fixed_point_learned;
  summary_.fixed_point_image = learner_.fixed_point();
  return true;
}

void BeadTracker::Impl::ResolvePending(bool use_fallback, std::vector<BeadObservation>* ready) {
  while (!pending_.empty()) {
    Pending p = std::move(pending_.front());
    pending_.pop_front();
    const Identification id = Identify(p.candidates, learner_.fixed_point());
    StringHypothesis pick;
    if (id.success) {
      pick = id.best;
      p.report.mode = FrameReport::Mode::kBootstrap;
    } else if (use_fallback && !learner_.fixed_point().has_value() &&
               PickByDirection(id, string_.bead_distances_m, options_.fallback_direction, &pick)) {
      p.report.mode = FrameReport::Mode::kFallback;
    } else {
      p.report.success = false;
      p.report.message = id.message;
      roi_.Miss();
      Emit(&p, ready);
      continue;
    }
    Accept(pick, &p);
    Emit(&p, ready);
  }
}

// Stage 6.
void BeadTracker::Impl::Emit(Pending* p, std::vector<BeadObservation>* ready) {
  FrameReport& r = p->report;
  if (r.success) {
    const int hanging = std::max(learner_.hanging(), 0);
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

void BeadTracker::Impl::Flush(std::vector<BeadObservation>* ready) {
  if (pending_.empty()) return;
  // At the start, or held as a possible re-hang: learn from what there is.
  if (!learner_.fixed_point().has_value() || learner_.num_samples() > 0) LearnFixedPoint(true);
  ResolvePending(true, ready);
}

// ---------------------------------------------------------------------------------------------

StatusOr<std::unique_ptr<BeadTracker>> BeadTracker::Create(const BeadString& string,
                                                           const TrackerOptions& options) {
  PLUMB_RETURN_IF_ERROR(string.Check());
  const bool wand = string.AnyFree() && !string.AnyFixed();
  if (string.NumBeads() < (wand ? 2 : 3)) {
    return InvalidArgument("the tracker needs a string of at least 3 beads (a free wand 2), got " +
                           std::to_string(string.NumBeads()));
  }

  PLUMB_RETURN_IF_ERROR(options.Check());
  return std::unique_ptr<BeadTracker>(new BeadTracker(std::make_unique<Impl>(string, options)));
}

BeadTracker::BeadTracker(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BeadTracker::~BeadTracker() = default;

Status BeadTracker::Process(const Frame& frame, std::vector<BeadObservation>* ready) {
  return impl_->Process(frame, ready);
}
void BeadTracker::Flush(std::vector<BeadObservation>* ready) { impl_->Flush(ready); }
const TrackerSummary& BeadTracker::summary() const { return impl_->summary(); }
const FrameReport& BeadTracker::last_report() const { return impl_->last_report(); }
std::optional<Eigen::Vector2d> BeadTracker::fixed_point_image() const {
  return impl_->fixed_point();
}
const TrackerOptions& BeadTracker::options() const { return impl_->options(); }
void BeadTracker::Reset() { impl_->Reset(); }

}  // namespace plumb::tracker
