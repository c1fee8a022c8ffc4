// SPDX-License-Identifier: Apache-2.0
// Internal to the tracker (not part of the public API): the detection stage that FrameDetector
// and BeadTracker share, from a frame to localised bead candidates.
//
// Not thread-safe: one per tracker (it owns the plane buffer and the blob scratch).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "solver/frame.h"
#include "solver/status.h"
#include "solver/tracker/blob_detector.h"
#include "solver/tracker/score_image.h"
#include "solver/tracker/subpixel.h"

namespace plumb::tracker::internal {

class CandidateDetector {
 public:
  CandidateDetector(const ScoreOptions& score, const DetectorOptions& detector,
                    const LocalizerOptions& localizer);

  // The score plane of `image`; it points into the image or into this detector's buffer and
  // stays valid until the next call.
  Status MakePlane(const ImageView& image, Plane* plane);

  // Full-frame detection: the background of `plane` sets the threshold (returned in
  // `threshold`, also on failure) and the frame noise of the localiser's edge test; then the
  // candidates of the whole plane. `num_blobs` receives the blobs that passed the filters.
  Status DetectFullFrame(const Plane& plane, std::vector<BeadCandidate>* out, int* threshold,
                         int* num_blobs);

  // Candidates of `plane` inside `roi` at `threshold`.
  Status DetectIn(const Plane& plane, const Rect& roi, int threshold,
                  std::vector<BeadCandidate>* out, int* num_blobs);

  // Only the blob of `roi` whose centroid is nearest `near`, localised (tracking mode: the other
  // blobs of the square are not localised at all). False when there is none.
  bool DetectNearest(const Plane& plane, const Rect& roi, int threshold,
                     const Eigen::Vector2d& near, BeadCandidate* out);

 private:
  ScoreOptions score_;
  LocalizerOptions localizer_;  // frame_noise: of the last full frame.
  BlobDetector detector_;
  std::vector<uint8_t> buffer_;
  std::vector<Blob> blobs_;
};

}  // namespace plumb::tracker::internal
