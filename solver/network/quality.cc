// SPDX-License-Identifier: Apache-2.0
// Quality figures and warnings of a network calibration.
#include "solver/network/quality.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "solver/math/parallel.h"
#include "solver/network/network_failure.h"

namespace plumb {

Status QualityOptions::Check() const {
  if (num_threads < 0) return InvalidArgument("QualityOptions.num_threads must be >= 0");
  if (coverage_cols <= 0 || coverage_rows <= 0) {
    return InvalidArgument("QualityOptions.coverage_cols and coverage_rows must be > 0");
  }
  if (!(min_coverage >= 0.0 && min_coverage <= 1.0)) {
    return InvalidArgument("QualityOptions.min_coverage must be in [0, 1]");
  }
  if (min_instants < 0 || min_shared_instants < 0) {
    return InvalidArgument("QualityOptions.min_instants and min_shared_instants must be >= 0");
  }
  if (!(weak_focal_relative > 0.0) || !(weak_principal_point_px > 0.0) ||
      !(weak_distortion > 0.0) || !(weak_rotation_rad > 0.0) || !(weak_translation_m > 0.0)) {
    return InvalidArgument("QualityOptions weak-parameter thresholds must be > 0");
  }
  if (!(min_planar_spread >= 0.0) || !(min_second_spread >= 0.0)) {
    return InvalidArgument("QualityOptions spread thresholds must be >= 0");
  }
  return triangulation.Check();
}

double GridCoverage(const std::vector<Eigen::Vector2d>& pixels, int width, int height, int cols,
                    int rows) {
  if (width <= 0 || height <= 0 || cols <= 0 || rows <= 0) return 0.0;
  std::vector<char> hit(static_cast<size_t>(cols) * rows, 0);
  for (const Eigen::Vector2d& p : pixels) {
    const int cx = static_cast<int>(std::floor((p.x() + 0.5) * cols / width));
    const int cy = static_cast<int>(std::floor((p.y() + 0.5) * rows / height));
    if (cx < 0 || cy < 0 || cx >= cols || cy >= rows) continue;
    hit[static_cast<size_t>(cy) * cols + cx] = 1;
  }
  int n = 0;
  for (char h : hit) n += h;
  return static_cast<double>(n) / hit.size();
}

BeadSpacingStats MeasureBeadSpacing(const BundleProblem& problem,
                                    const TriangulationOptions& options, int num_threads) {
  BeadSpacingStats stats;
  // Observations per (instant, bead).
  const int nb = static_cast<int>(problem.bead_distances_m.size());
  std::map<std::pair<int, int>, std::vector<int>> groups;
  for (size_t j = 0; j < problem.observations.size(); ++j) {
    const BundleObservation& o = problem.observations[j];
    if (!o.inlier || !problem.cameras[o.camera].active) continue;
    groups[{o.instant, o.bead}].push_back(static_cast<int>(j));
  }
  // Triangulated independently, on `num_threads` threads; each writes only its own slots.
  std::vector<const std::pair<const std::pair<int, int>, std::vector<int>>*> work;
  work.reserve(groups.size());
  for (const auto& g : groups) {
    if (g.second.size() >= 2) work.push_back(&g);
  }
  std::vector<Eigen::Vector3d> result(work.size());
  std::vector<double> rms(work.size(), -1.0);
  auto triangulate = [&](size_t begin, size_t end) {
    std::vector<TriangulationView> views;
    for (size_t w = begin; w < end; ++w) {
      views.clear();
      for (int j : work[w]->second) {
        const BundleObservation& o = problem.observations[j];
        TriangulationView v;
        v.intrinsics = &problem.cameras[o.camera].intrinsics;
        v.cam_from_world = problem.cameras[o.camera].cam_from_world;
        v.pixel = o.uv;
        views.push_back(v);
      }
      StatusOr<TriangulatedPoint> t = TriangulatePoint(views, options);
      if (!t.ok()) continue;
      result[w] = t->point_in_world;
      rms[w] = t->rms_px;
    }
  };
  const int num_work = static_cast<int>(work.size());
  ParallelForChunks(num_work, NumChunks(num_work, num_threads, 256),
                    [&](int, int begin, int end) { triangulate(begin, end); });
  std::map<std::pair<int, int>, Eigen::Vector3d> points;
  double sum_rms = 0.0;
  for (size_t w = 0; w < work.size(); ++w) {
    if (rms[w] < 0.0) {
      ++stats.num_failed;
      continue;
    }
    points.emplace_hint(points.end(), work[w]->first, result[w]);
    sum_rms += rms[w];
    ++stats.num_triangulated;
  }
  if (stats.num_triangulated > 0) {
    stats.mean_triangulation_rms_px = sum_rms / stats.num_triangulated;
  }
  // Consecutive pairs: per pair type, mean and variance of measured / known.
  std::vector<double> sum(nb, 0.0), sum_sq(nb, 0.0);
  std::vector<int> count(nb, 0);
  double err_sum = 0.0, err_sq = 0.0;
  for (const auto& [key, x] : points) {
    const int k = key.second;
    if (k + 1 >= nb) continue;
    auto it = points.find({key.first, k + 1});
    if (it == points.end()) continue;
    const double known = problem.bead_distances_m[k + 1] - problem.bead_distances_m[k];
    const double measured = (it->second - x).norm();
    const double ratio = measured / known;
    sum[k] += ratio;
    sum_sq[k] += ratio * ratio;
    ++count[k];
    err_sum += (measured - known) * 1e3;
    err_sq += (measured - known) * (measured - known) * 1e6;
    ++stats.num_pairs;
  }
  if (stats.num_pairs == 0) return stats;
  double pooled_var = 0.0, ratio_sum = 0.0;
  int pooled_dof = 0;
  for (int k = 0; k < nb; ++k) {
    if (count[k] == 0) continue;
    const double mean = sum[k] / count[k];
    ratio_sum += sum[k];
    if (count[k] > 1) {
      pooled_var += std::max(0.0, sum_sq[k] - count[k] * mean * mean);
      pooled_dof += count[k] - 1;
    }
  }
  stats.std_over_mean_pct = pooled_dof > 0 ? 100.0 * std::sqrt(pooled_var / pooled_dof) : 0.0;
  stats.mean_relative_error_pct = 100.0 * (ratio_sum / stats.num_pairs - 1.0);
  stats.mean_error_mm = err_sum / stats.num_pairs;
  stats.rms_error_mm = std::sqrt(err_sq / stats.num_pairs);
  return stats;
}

namespace {

// Per hanging: the spread (singular values of the 3xN direction matrix over the largest) of the
// directions of the instants marked in `seen`, zero for a hanging with none; `counts` (optional)
// receives how many instants each hanging has.
std::vector<Eigen::Vector3d> SpreadsOf(const BundleProblem& problem, const std::vector<char>& seen,
                                       std::vector<int>* counts = nullptr) {
  std::vector<Eigen::Matrix3d> scatter(problem.fixed_points.size(), Eigen::Matrix3d::Zero());
  std::vector<int> n(problem.fixed_points.size(), 0);
  for (size_t i = 0; i < problem.instants.size(); ++i) {
    if (!seen[i]) continue;
    const BundleInstant& in = problem.instants[i];
    scatter[in.hanging] += in.direction * in.direction.transpose();
    ++n[in.hanging];
  }
  std::vector<Eigen::Vector3d> spread(problem.fixed_points.size(), Eigen::Vector3d::Zero());
  for (size_t h = 0; h < scatter.size(); ++h) {
    if (n[h] == 0) continue;
    Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(scatter[h]).singularValues();
    sv = sv.cwiseMax(0.0).cwiseSqrt();
    if (sv(0) > 0.0) spread[h] = sv / sv(0);
  }
  if (counts != nullptr) *counts = std::move(n);
  return spread;
}

// What the inlier observations of the active cameras show, per camera and per instant.
struct ObservationTally {
  std::vector<double> sum_sq;                        // Per camera, px^2.
  std::vector<std::vector<Eigen::Vector2d>> pixels;  // Per camera.
  std::vector<std::vector<int>> cameras_of_instant;
  std::vector<char> instant_seen;  // cameras_of_instant non-empty.
};

// Counts every camera's inliers and outliers into `report` and tallies the rest.
ObservationTally TallyObservations(const BundleProblem& problem, QualityReport* report) {
  const int nc = static_cast<int>(problem.cameras.size());
  ObservationTally t;
  t.sum_sq.assign(nc, 0.0);
  t.pixels.resize(nc);
  t.cameras_of_instant.resize(problem.instants.size());
  double total_sq = 0.0;
  int total = 0;
  for (const BundleObservation& o : problem.observations) {
    if (!problem.cameras[o.camera].active) continue;
    CameraQuality& q = report->cameras[o.camera];
    if (!o.inlier) {
      ++q.num_outliers;
      continue;
    }
    Eigen::Vector2d r;
    if (!problem.Residual(o, &r)) continue;
    t.sum_sq[o.camera] += r.squaredNorm();
    total_sq += r.squaredNorm();
    ++total;
    ++q.num_observations;
    t.pixels[o.camera].push_back(o.uv);
    auto& list = t.cameras_of_instant[o.instant];
    if (std::find(list.begin(), list.end(), o.camera) == list.end()) list.push_back(o.camera);
  }
  report->rms_px = total > 0 ? std::sqrt(total_sq / total) : 0.0;
  t.instant_seen.assign(problem.instants.size(), 0);
  for (size_t i = 0; i < t.cameras_of_instant.size(); ++i) {
    const auto& list = t.cameras_of_instant[i];
    t.instant_seen[i] = list.empty() ? 0 : 1;
    for (int c : list) {
      ++report->cameras[c].num_instants;
      if (list.size() > 1) ++report->cameras[c].num_shared_instants;
    }
  }
  return t;
}

// The coverage and connection warnings of camera `name`.
void CoverageWarnings(const std::string& name, const QualityOptions& options, CameraQuality* q) {
  if (q->coverage < options.min_coverage) {
    q->warnings.push_back(name + ": weak image coverage, the beads filled " +
                          fmt::format("{:.0f}", 100.0 * q->coverage) +
                          " % of the image grid (fewer than " +
                          fmt::format("{:.0f}", 100.0 * options.min_coverage) +
                          " %): distortion and principal point are poorly constrained");
  }
  if (q->num_instants < options.min_instants) {
    q->warnings.push_back(name + " saw the string at only " + std::to_string(q->num_instants) +
                          " instants");
  }
  if (q->num_shared_instants < options.min_shared_instants) {
    q->warnings.push_back(name + " is weakly connected: it shares only " +
                          std::to_string(q->num_shared_instants) +
                          " instants with the other cameras, so its pose rests on little data");
  }
}

// The parameters of camera c whose standard deviation exceeds its limit, into q (names and a
// warning); returns the camera's weakness score (sum of sd / limit over them, plus the empty
// fraction of its image).
double WeakParameters(int c, const BundleProblem& problem, const NetworkCovariance& covariance,
                      const std::string& name, const QualityOptions& options, CameraQuality* q) {
  const CameraIntrinsics& in = problem.cameras[c].intrinsics;
  double score = 0.0;
  auto check = [&](int p, double limit) {
    const double s = covariance.StdDev(c, p);
    if (s > limit) {
      q->weak_parameters.push_back(CameraParamName(p));
      score += s / limit;
    }
  };
  check(kParamFx, options.weak_focal_relative * in.fx);
  check(kParamFy, options.weak_focal_relative * in.fy);
  check(kParamCx, options.weak_principal_point_px);
  check(kParamCy, options.weak_principal_point_px);
  check(kParamK1, options.weak_distortion);
  check(kParamK2, options.weak_distortion);
  check(kParamP1, 0.1 * options.weak_distortion);
  check(kParamP2, 0.1 * options.weak_distortion);
  check(kParamK3, options.weak_distortion);
  for (int p = kParamRx; p <= kParamRz; ++p) check(p, options.weak_rotation_rad);
  for (int p = kParamTx; p <= kParamTz; ++p) check(p, options.weak_translation_m);
  if (!q->weak_parameters.empty()) {
    std::ostringstream os;
    os << name << ": weakly determined";
    for (size_t k = 0; k < q->weak_parameters.size(); ++k) {
      os << (k ? ", " : " ") << q->weak_parameters[k];
    }
    q->warnings.push_back(os.str());
  }
  return score + (1.0 - q->coverage);
}

// RMS, coverage, warnings and weak parameters of every active camera; returns the weakest camera
// with weak parameters (-1 when none).
int AssessCameras(const BundleProblem& problem, const NetworkCovariance* covariance,
                  const std::vector<std::string>& camera_names,
                  const std::vector<Eigen::Vector2i>& image_sizes, const QualityOptions& options,
                  const ObservationTally& tally, QualityReport* report) {
  int weakest = -1;
  double weakest_score = 0.0;
  for (int c = 0; c < static_cast<int>(problem.cameras.size()); ++c) {
    if (!problem.cameras[c].active) continue;
    CameraQuality& q = report->cameras[c];
    const std::string name = "camera " + QuotedCameraName(camera_names, c);
    q.rms_px = q.num_observations > 0 ? std::sqrt(tally.sum_sq[c] / q.num_observations) : 0.0;
    const Eigen::Vector2i size =
        c < static_cast<int>(image_sizes.size()) ? image_sizes[c] : Eigen::Vector2i(0, 0);
    q.coverage = GridCoverage(tally.pixels[c], size.x(), size.y(), options.coverage_cols,
                              options.coverage_rows);
    CoverageWarnings(name, options, &q);
    if (covariance != nullptr && c < static_cast<int>(covariance->camera_index.size())) {
      const double score = WeakParameters(c, problem, *covariance, name, options, &q);
      if (!q.weak_parameters.empty() && score > weakest_score) {
        weakest_score = score;
        weakest = c;
      }
    }
    for (const std::string& w : q.warnings) report->warnings.push_back(w);
  }
  return weakest;
}

// Degenerate motion per hanging: the spreads of the seen directions, a warning for each hanging
// in which the string hardly moved or swung in one plane, degenerate when all did.
void AssessMotion(const BundleProblem& problem, const std::vector<char>& instant_seen,
                  const QualityOptions& options, QualityReport* report) {
  std::vector<int> counts;
  report->direction_spread = SpreadsOf(problem, instant_seen, &counts);
  int planar = 0, used_hangings = 0;
  for (size_t h = 0; h < counts.size(); ++h) {
    if (counts[h] == 0) continue;
    ++used_hangings;
    const Eigen::Vector3d& spread = report->direction_spread[h];
    const std::string which = "hanging " + (h < problem.hanging_ids.size()
                                                ? std::to_string(problem.hanging_ids[h].value())
                                                : std::to_string(h));
    if (spread(1) < options.min_second_spread) {
      report->warnings.push_back(which + ": the string hardly moved (direction spread " +
                                 fmt::format("{:.3f}", spread(1)) +
                                 "): this hanging adds almost no information");
      ++planar;
    } else if (spread(2) < options.min_planar_spread) {
      report->warnings.push_back(which +
                                 ": the string swung in (nearly) one plane (out-of-plane "
                                 "spread " +
                                 fmt::format("{:.3f}", spread(2)) +
                                 "): a planar swing is degenerate for the 1D method");
      ++planar;
    }
  }
  report->degenerate = used_hangings > 0 && planar == used_hangings;
}

}  // namespace

CameraFit FitOfCamera(const BundleProblem& problem, int c) {
  CameraFit fit;
  for (const BundleObservation& o : problem.observations) {
    if (o.camera != c || o.instant < 0) continue;
    ++fit.beads;
    fit.inliers += o.inlier ? 1 : 0;
  }
  return fit;
}

int PoorlyFittingCamera(const BundleProblem& problem, int keep, double min_fraction,
                        std::string* reason) {
  for (int c = 0; c < static_cast<int>(problem.cameras.size()); ++c) {
    if (c == keep || !problem.cameras[c].active) continue;
    const CameraFit fit = FitOfCamera(problem, c);
    if (fit.beads == 0 ||
        (fit.inliers > 0 && fit.inliers >= min_fraction * static_cast<double>(fit.beads))) {
      continue;
    }
    *reason = fmt::format(
        "only {} of its {} beads fit after the bundle, the others are outliers: its pose or clock "
        "does not fit its observations",
        fit.inliers, fit.beads);
    return c;
  }
  return -1;
}

std::vector<Eigen::Vector3d> DirectionSpreads(const BundleProblem& problem) {
  return SpreadsOf(problem, problem.ObservedInstants());
}

QualityReport AssessQuality(const BundleProblem& problem, const NetworkCovariance* covariance,
                            const std::vector<std::string>& camera_names,
                            const std::vector<Eigen::Vector2i>& image_sizes,
                            const QualityOptions& options) {
  QualityReport report;
  report.cameras.resize(problem.cameras.size());
  const ObservationTally tally = TallyObservations(problem, &report);
  report.weakest_camera =
      AssessCameras(problem, covariance, camera_names, image_sizes, options, tally, &report);
  AssessMotion(problem, tally.instant_seen, options, &report);
  report.spacing = MeasureBeadSpacing(problem, options.triangulation, options.num_threads);
  return report;
}

}  // namespace plumb
