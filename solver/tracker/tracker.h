// SPDX-License-Identifier: Apache-2.0
// The bead tracker: turns one camera's frames into BeadObservations (which beads of the string
// are visible, where to a fraction of a pixel, and their index along the string).
//
// Per frame: the score plane (score_image.h) -> blobs (blob_detector.h) -> subpixel candidates
// (subpixel.h) -> identified beads (string_identifier.h). Once the string has been identified,
// the next frame is searched only in small regions around each bead's predicted position
// (constant-velocity prediction, the string's 1D map for beads that were missing), verified
// against the spacing and the fixed point, with full-frame detection as the fallback.
//
// The image of the fixed point is not known at the start. Every line of the string passes
// through it and it is the one point of the string's extension that does not move, so the
// tracker learns it across frames: while it is unknown, frames are buffered (only their
// candidates, not their pixels) and each contributes the fixed-point positions predicted by the
// assignments that fit it (both directions of a symmetric pattern, shifted assignments of a
// uniform one); the static cluster among them, with the string seen moving, is the fixed point.
// Then the buffered frames are identified with it and released in order. A string that never
// moves cannot teach it: after `bootstrap_max_frames` frames the tracker falls back to the
// `fallback_direction` prior (index 0 at the top of the image) for patterns that are unique but
// for their direction, and drops ambiguous frames. When the string is re-hung (its lines stop
// passing through the learned point) the frames from the first one that misses it are held, the
// new point is learned from them and they are identified with it: the change costs no frame.
// Each fixed point away from the previous one starts a new hanging (TrackerSummary).
//
// One BeadTracker per camera; not thread-safe (call it from the camera's thread).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "solver/dataset.h"
#include "solver/frame.h"
#include "solver/observation.h"
#include "solver/status.h"
#include "solver/tracker/blob_detector.h"
#include "solver/tracker/score_image.h"
#include "solver/tracker/string_identifier.h"
#include "solver/tracker/subpixel.h"

namespace plumb::tracker {

enum class FallbackDirection {
  kIndexZeroUp,    // Bead 0 (nearest the fixed point) is the end with the smaller v.
  kIndexZeroDown,  // Bead 0 is the end with the larger v (a camera mounted upside down).
  kNone,           // Never guess: frames that only the fixed point could resolve are dropped.
};
const char* FallbackDirectionName(FallbackDirection direction);
StatusOr<FallbackDirection> ParseFallbackDirection(const std::string& name);  // up|down|none

struct TrackerOptions {
  ScoreOptions score;
  DetectorOptions detector;
  LocalizerOptions localizer;
  IdentifierOptions identifier;

  // Search the predicted regions of the beads before detecting on the whole frame.
  bool enable_tracking = true;
  // Half side of a bead's search square: roi_min_half_px + roi_radius_factor * bead radius +
  // roi_motion_factor * |predicted motion since the last frame|, at most roi_max_half_px.
  double roi_min_half_px = 5.0;
  double roi_radius_factor = 2.0;
  double roi_motion_factor = 0.75;
  double roi_max_half_px = 80.0;
  // A bead found in its search square is accepted only within roi_accept_px + 2 |acceleration|
  // of its (constant-acceleration) prediction, and with a blob area within
  // [1 / roi_area_ratio, roi_area_ratio] of its last one (else it merged with something or was
  // cut): a distractor next to a hidden bead must not take its place.
  double roi_accept_px = 3.0;
  double roi_area_ratio = 1.6;

  // Fixed-point learning: frames with a usable string needed, the share of them that must
  // agree on one static point, and the buffer size after which the fallback is used.
  int bootstrap_min_frames = 12;
  double bootstrap_support = 0.6;
  int bootstrap_max_frames = 300;
  FallbackDirection fallback_direction = FallbackDirection::kIndexZeroUp;
  // Re-hung string: frames whose string fits its spacing but misses the learned fixed point are
  // held (with every later frame) and the new fixed point is learned from them as at the start
  // (bootstrap_min_frames, bootstrap_support); a frame through the old point releases them.
  // After this many such frames without a new point, the old one is forgotten.
  int relearn_after_frames = 25;

  Status Check() const;
};

// What happened to one frame.
struct FrameReport {
  enum class Mode { kTracked, kFullFrame, kBootstrap, kFallback };
  Mode mode = Mode::kFullFrame;
  bool success = false;  // The string was identified.
  std::string message;   // "ok" or why not.
  int num_blobs = 0;     // Blobs that passed the detector's filters (full-frame mode).
  int num_candidates = 0;
  int num_identified = 0;
  int threshold = 0;
  double spacing_rms = 0.0;  // Of the accepted assignment (fraction of a gap).
  double perp_rms_px = 0.0;
};
const char* FrameModeName(FrameReport::Mode mode);

struct TrackerSummary {
  bool success = false;  // At least one frame identified.
  std::string message;
  int64_t frames = 0;
  int64_t frames_identified = 0;
  int64_t frames_tracked = 0;     // Identified in ROI mode.
  int64_t frames_full_frame = 0;  // Needed a full-frame detection.
  int64_t frames_ambiguous = 0;   // A string was seen but its indices were not certain.
  int64_t frames_no_string = 0;   // No collinear set fitting the spacing.
  int64_t frames_fallback = 0;    // Identified with the direction prior.
  int64_t beads_reported = 0;
  int fixed_point_learned = 0;  // Times the fixed point was (re)learned.
  std::optional<Eigen::Vector2d> fixed_point_image;
  // Hangings: identified frames belong to hanging 0 until the frame sequence
  // hanging_starts[0], then to hanging 1 until hanging_starts[1], ... A hanging starts at the
  // first frame identified with a newly learned fixed point that is away from the previous one
  // (a fixed point learned again at the same place, after the string was lost, is the same
  // hanging). HangingOf() applies it.
  std::vector<uint64_t> hanging_starts;
  int HangingOf(uint64_t frame_sequence) const {
    int h = 0;
    while (h < static_cast<int>(hanging_starts.size()) && hanging_starts[h] <= frame_sequence) ++h;
    return h;
  }
};

// Detection without identification: the localised bead candidates of one image (for users who
// identify beads themselves, and for tests). `threshold` receives the threshold used.
class FrameDetector {
 public:
  explicit FrameDetector(const TrackerOptions& options);
  StatusOr<std::vector<BeadCandidate>> Detect(const ImageView& image, int* threshold = nullptr);

 private:
  friend class BeadTracker;
  Status MakePlane(const ImageView& image, Plane* plane);
  // Candidates of `plane` inside `roi` at `threshold`.
  Status DetectIn(const Plane& plane, const Rect& roi, int threshold,
                  std::vector<BeadCandidate>* out, int* num_blobs);
  // Only the blob of `roi` whose centroid is nearest `near`, localised (tracking mode: the other
  // blobs of the square are not localised at all). False when there is none.
  bool DetectNearest(const Plane& plane, const Rect& roi, int threshold,
                     const Eigen::Vector2d& near, BeadCandidate* out);
  // The background noise of the current frame (for the localiser's edge test).
  void SetFrameNoise(double noise) { options_.localizer.frame_noise = noise; }

  TrackerOptions options_;
  BlobDetector detector_;
  std::vector<uint8_t> buffer_;
  std::vector<Blob> blobs_;
};

class BeadTracker {
 public:
  // Validates the string (>= 3 beads, distances strictly increasing) and the options.
  static StatusOr<std::unique_ptr<BeadTracker>> Create(const BeadString& string,
                                                       const TrackerOptions& options = {});

  // Tracks one frame. Appends to `ready` the observations that are final, in frame order: at
  // once when the fixed point is known, after the bootstrap otherwise (see above). Every frame
  // given here yields exactly one observation (empty when its string was not identified).
  // Bad input (empty frame, short stride, unsupported format) returns InvalidArgument naming the
  // problem; that frame yields nothing and the tracker's state is unchanged.
  Status Process(const Frame& frame, std::vector<BeadObservation>* ready);
  // Releases every buffered frame (end of a recording): learns the fixed point from what was
  // seen when possible, else uses the fallback.
  void Flush(std::vector<BeadObservation>* ready);

  const TrackerSummary& summary() const { return summary_; }
  // The report of the frame last given to Process().
  const FrameReport& last_report() const { return last_report_; }
  std::optional<Eigen::Vector2d> fixed_point_image() const { return fixed_point_; }
  const TrackerOptions& options() const { return options_; }
  // Forgets the fixed point and the tracks (a new hanging, a moved camera).
  void Reset();

 private:
  BeadTracker(const BeadString& string, const TrackerOptions& options);

  struct Pending {
    BeadObservation observation;  // Metadata; beads filled when resolved.
    std::vector<BeadCandidate> candidates;
    FrameReport report;
  };
  struct BeadTrack {
    int history = 0;  // Consecutive frames identified (up to 3 positions kept).
    Eigen::Vector2d last{0, 0};
    Eigen::Vector2d before{0, 0};
    Eigen::Vector2d before2{0, 0};
    double radius = 2.0;
    int area = 0;
    bool seen_last() const { return history >= 1; }
  };

  bool TryTrack(const Plane& plane, std::vector<BeadCandidate>* candidates,
                StringHypothesis* hypothesis);
  void Accept(const std::vector<BeadCandidate>& candidates, const StringHypothesis& h,
              BeadObservation* observation);
  void MissTracks();
  void AddSample(const Identification& id);
  bool LearnFixedPoint(bool final_attempt);
  void ResolvePending(bool use_fallback, std::vector<BeadObservation>* ready);
  void Emit(Pending* pending, std::vector<BeadObservation>* ready);
  bool FallbackPick(const Identification& id, StringHypothesis* pick) const;

  BeadString string_;
  TrackerOptions options_;
  FrameDetector detector_;
  TrackerSummary summary_;
  FrameReport last_report_;
  int width_ = 0;
  int height_ = 0;
  int threshold_ = 0;  // Of the last full-frame detection.
  std::optional<Eigen::Vector2d> fixed_point_;
  std::vector<BeadTrack> tracks_;
  bool tracking_ = false;  // The previous frame was identified.
  StringHypothesis last_hypothesis_;
  std::deque<Pending> pending_;
  // Fixed-point samples: the predicted fixed points of each usable frame's tied assignments,
  // with their tolerance and the predicted far end of the string.
  struct Sample {
    std::vector<Eigen::Vector2d> fixed_points;
    std::vector<Eigen::Vector2d> far_ends;
    double tolerance = 0;
  };
  std::deque<Sample> samples_;
  int frames_since_learn_attempt_ = 0;
  std::deque<Eigen::Vector2d> recent_fixed_points_;
  int misses_fixed_point_ = 0;
  int hanging_ = -1;  // Index of the current hanging (-1 before the first fixed point).
  std::optional<Eigen::Vector2d> hanging_fixed_point_;
};

}  // namespace plumb::tracker
