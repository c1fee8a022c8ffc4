// SPDX-License-Identifier: Apache-2.0
// The tracker's detection stage: score plane, threshold, blobs and their localisation.
#include "solver/tracker/candidate_detector_internal.h"

namespace plumb::tracker::internal {

CandidateDetector::CandidateDetector(const ScoreOptions& score, const DetectorOptions& detector,
                                     const LocalizerOptions& localizer)
    : score_(score), localizer_(localizer), detector_(detector) {}

Status CandidateDetector::MakePlane(const ImageView& image, Plane* plane) {
  PLUMB_ASSIGN_OR_RETURN(*plane, MakeScorePlane(image, score_, &buffer_));
  return Status::Ok();
}

Status CandidateDetector::DetectFullFrame(const Plane& plane, std::vector<BeadCandidate>* out,
                                          int* threshold, int* num_blobs) {
  const BackgroundStats background = EstimateBackground(plane);
  localizer_.frame_noise = background.pixel_noise;
  *threshold = ThresholdFor(plane, background, detector_.options());
  return DetectIn(plane, Rect::Of(plane), *threshold, out, num_blobs);
}

Status CandidateDetector::DetectIn(const Plane& plane, const Rect& roi, int threshold,
                                   std::vector<BeadCandidate>* out, int* num_blobs) {
  out->clear();
  *num_blobs = 0;
  PLUMB_RETURN_IF_ERROR(detector_.Detect(plane, roi, threshold, &blobs_));
  *num_blobs = static_cast<int>(blobs_.size());
  for (const Blob& blob : blobs_) {
    BeadCandidate c;
    if (LocalizeBlob(plane, blob, localizer_, &c)) out->push_back(c);
  }
  return Status::Ok();
}

bool CandidateDetector::DetectNearest(const Plane& plane, const Rect& roi, int threshold,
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
  return best != nullptr && LocalizeBlob(plane, *best, localizer_, out);
}

}  // namespace plumb::tracker::internal
