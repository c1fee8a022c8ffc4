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
// A free wand (BeadString motion free, no hanging with a fixed point) has no fixed point to
// learn: every frame is identified on its own on the whole frame from the spacing of its beads
// (the cross ratio for four or more; for three, whose any assignment fits a 1D projective map,
// the direction that needs the least perspective foreshortening, when it is clearly the least),
// and an undecided frame is reported ambiguous. A 2-bead wand (both orders fit any spacing) is
// followed instead: bead 0 is the end nearer the previous frame's bead 0, and a wand not seen
// for a few frames starts again from the direction prior (`fallback_direction`: bead 0 the upper
// or lower end, when the wand is tilted; `none` refuses it). Cameras agree on bead 0 as long as
// each starts upright and follows the wand; one that loses it while it is upside down restarts
// with the other end.
//
// One BeadTracker per camera; not thread-safe (call it from the camera's thread).
#pragma once

#include <Eigen/Core>
#include <cstdint>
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
// identify beads themselves, and for tests). `threshold` receives the threshold used. Not
// thread-safe: one per thread.
class FrameDetector {
 public:
  explicit FrameDetector(const TrackerOptions& options);
  ~FrameDetector();
  FrameDetector(FrameDetector&&) noexcept;
  FrameDetector& operator=(FrameDetector&&) noexcept;

  StatusOr<std::vector<BeadCandidate>> Detect(const ImageView& image, int* threshold = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class BeadTracker {
 public:
  // Validates the string (>= 3 beads, distances strictly increasing) and the options.
  static StatusOr<std::unique_ptr<BeadTracker>> Create(const BeadString& string,
                                                       const TrackerOptions& options = {});
  ~BeadTracker();
  BeadTracker(const BeadTracker&) = delete;
  BeadTracker& operator=(const BeadTracker&) = delete;

  // Tracks one frame. Appends to `ready` the observations that are final, in frame order: at
  // once when the fixed point is known, after the bootstrap otherwise (see above). Every frame
  // given here yields exactly one observation (empty when its string was not identified).
  // Bad input (empty frame, short stride, unsupported format) returns InvalidArgument naming the
  // problem; that frame yields nothing and the tracker's state is unchanged.
  Status Process(const Frame& frame, std::vector<BeadObservation>* ready);
  // Releases every buffered frame (end of a recording): learns the fixed point from what was
  // seen when possible, else uses the fallback.
  void Flush(std::vector<BeadObservation>* ready);

  const TrackerSummary& summary() const;
  // The report of the frame last given to Process().
  const FrameReport& last_report() const;
  std::optional<Eigen::Vector2d> fixed_point_image() const;
  const TrackerOptions& options() const;
  // Forgets the fixed point and the tracks (a new hanging, a moved camera).
  void Reset();

 private:
  class Impl;
  explicit BeadTracker(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace plumb::tracker
