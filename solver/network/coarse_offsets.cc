// SPDX-License-Identifier: Apache-2.0
#include "solver/network/coarse_offsets.h"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include "solver/math/statistics.h"
#include "solver/network/network_bundle.h"
#include "solver/network/network_init.h"
#include "solver/zhang1d/zhang1d_problem.h"

namespace plumb {
namespace {

// One camera's frames (one per instant), in time order.
struct CameraFrames {
  std::vector<int64_t> instants;
  std::vector<int64_t> times_ns;
  std::vector<int> hangings;
  bool timed = true;  // Every row of the camera has a time_ns.
  double period_ns = 0.0;
  int Size() const { return static_cast<int>(instants.size()); }
};

std::vector<CameraFrames> FramesOf(const Dataset& dataset) {
  const int nc = dataset.rig.NumCameras();
  std::vector<std::map<int64_t, std::pair<int64_t, int>>> by_instant(nc);
  std::vector<CameraFrames> frames(nc);
  for (const BeadPoint& p : dataset.points) {
    const int c = p.camera.value();
    if (p.time_ns < 0) frames[c].timed = false;
    by_instant[c].emplace(p.instant.value(), std::make_pair(p.time_ns, p.hanging.value()));
  }
  for (int c = 0; c < nc; ++c) {
    std::vector<std::pair<int64_t, int64_t>> order;  // (time, instant)
    for (const auto& [instant, th] : by_instant[c]) order.emplace_back(th.first, instant);
    std::sort(order.begin(), order.end());
    CameraFrames& f = frames[c];
    std::vector<double> steps;
    for (const auto& [time, instant] : order) {
      if (!f.times_ns.empty()) steps.push_back(static_cast<double>(time - f.times_ns.back()));
      f.instants.push_back(instant);
      f.times_ns.push_back(time);
      f.hangings.push_back(by_instant[c].at(instant).second);
    }
    if (f.Size() < 2) f.timed = false;
    f.period_ns = steps.empty() ? 0.0 : Median(steps);
    if (!(f.period_ns > 0.0)) f.timed = false;
  }
  return frames;
}

// True when camera c's instants follow the reference's times: most of its frames share the
// reference's instant numbers, at times within `periods` frame periods of the reference's.
bool CountersFollowTimes(const CameraFrames& ref, const CameraFrames& cam, double periods) {
  std::unordered_map<int64_t, int64_t> ref_time;
  for (int i = 0; i < ref.Size(); ++i) ref_time[ref.instants[i]] = ref.times_ns[i];
  std::vector<double> diffs;
  for (int i = 0; i < cam.Size(); ++i) {
    auto it = ref_time.find(cam.instants[i]);
    if (it != ref_time.end()) diffs.push_back(static_cast<double>(cam.times_ns[i] - it->second));
  }
  if (diffs.size() < 0.5 * cam.Size()) return false;
  const double median = Median(diffs);
  if (std::abs(median) > periods * ref.period_ns) return false;
  int close = 0;
  for (double d : diffs) close += std::abs(d - median) < 0.5 * ref.period_ns ? 1 : 0;
  return close >= 0.9 * static_cast<double>(diffs.size());
}

// The string's angular speed seen by camera c alone (rad/s, at the midpoints of consecutive
// frames, seconds from `origin_ns`).
struct SpeedSignal {
  std::vector<double> t_s;
  std::vector<double> speed;
  // The directions (camera frame) at the frames, seconds from `origin_ns`, with their hanging.
  std::vector<double> frame_t_s;
  std::vector<Eigen::Vector3d> frame_direction;
  std::vector<int> frame_hanging;
};

StatusOr<SpeedSignal> AngularSpeed(const CoarseOffsetOptions& options, const Dataset& dataset,
                                   int c, const CameraFrames& frames, int64_t origin_ns) {
  const std::string& id = dataset.rig.cameras[c].id;
  Dataset one;
  one.rig.cameras = {dataset.rig.cameras[c]};
  one.rig.string = dataset.rig.string;
  for (const BeadPoint& p : dataset.points) {
    if (p.camera.value() != c) continue;
    one.points.push_back(p);
    one.points.back().camera = CameraIndex(0);
  }
  PLUMB_ASSIGN_OR_RETURN(Zhang1dInput input, Zhang1dInput::FromDataset(one, CameraIndex(0)));
  const int n = static_cast<int>(input.observations.size());
  if (options.max_start_instants > 0 && n > options.max_start_instants) {
    std::vector<StringObservation> kept;
    kept.reserve(static_cast<size_t>(options.max_start_instants));
    for (int k = 0; k < options.max_start_instants; ++k) {
      kept.push_back(input.observations[static_cast<size_t>(k) * n / options.max_start_instants]);
    }
    input.observations = std::move(kept);
  }
  Zhang1dOptions zo = options.zhang;
  zo.select_distortion = false;
  zo.compute_covariance = false;
  zo.num_threads = 1;
  StatusOr<Zhang1dResult> start = CalibrateZhang1d(input, zo);
  if (!start.ok() || !start->summary.success) {
    return FailedPrecondition(
        "camera '" + id + "': its clock offset cannot be estimated: the 1D method could not " +
        "calibrate it alone (" + (start.ok() ? start->summary.message : start.status().message()) +
        ")");
  }
  // Directions at every frame, in the camera's frame, by rays from the single-camera start.
  BundleProblem p = BundleProblemFromDataset(one);
  p.cameras[0].intrinsics = start->state.intrinsics;
  std::vector<char> known(p.hanging_ids.size(), 0);
  for (size_t h = 0; h < p.hanging_ids.size(); ++h) {
    for (size_t k = 0; k < start->hangings.size(); ++k) {
      if (start->hangings[k] != p.hanging_ids[h]) continue;
      p.fixed_points[h] = start->state.fixed_points_in_cam[k];
      known[h] = 1;
    }
  }
  for (BundleInstant& in : p.instants) in.direction.setZero();
  EstimateDirectionsFromRays(&p);
  std::unordered_map<int64_t, int> index;
  for (size_t i = 0; i < p.instants.size(); ++i) {
    index[p.instants[i].id.value()] = static_cast<int>(i);
  }
  // Over a baseline of about speed_baseline_s (2m frame periods): a single camera's directions
  // are noisy along its line of sight, and the swing's speed changes over a second.
  const int m = std::max(
      1, static_cast<int>(std::lround(0.5e9 * options.speed_baseline_s / frames.period_ns)));
  SpeedSignal s;
  for (int k = 0; k < frames.Size(); ++k) {
    const BundleInstant& in = p.instants[index.at(frames.instants[k])];
    if (!known[in.hanging] || in.direction.norm() < 0.5) continue;
    s.frame_t_s.push_back(1e-9 * static_cast<double>(frames.times_ns[k] - origin_ns));
    s.frame_direction.push_back(in.direction.normalized());
    s.frame_hanging.push_back(in.hanging);
  }
  for (int k = m; k + m < frames.Size(); ++k) {
    const BundleInstant& a = p.instants[index.at(frames.instants[k - m])];
    const BundleInstant& b = p.instants[index.at(frames.instants[k + m])];
    const double dt = 1e-9 * static_cast<double>(frames.times_ns[k + m] - frames.times_ns[k - m]);
    if (a.hanging != b.hanging || !known[a.hanging] || a.direction.norm() < 0.5 ||
        b.direction.norm() < 0.5 || dt > (2 * m + 0.5) * 1e-9 * frames.period_ns) {
      continue;
    }
    const double angle =
        std::atan2(a.direction.cross(b.direction).norm(), a.direction.dot(b.direction));
    s.t_s.push_back(1e-9 * (0.5 * static_cast<double>(frames.times_ns[k - m] - origin_ns) +
                            0.5 * static_cast<double>(frames.times_ns[k + m] - origin_ns)));
    s.speed.push_back(angle / dt);
  }
  return s;
}

// Samples a lag of the correlation needs.
constexpr int kMinCorrelationSamples = 20;

// The offset of `cam` against `ref` (seconds) from the peak of their correlation, or the reason
// it is not distinct.
StatusOr<std::pair<double, double>> CorrelationPeak(const CoarseOffsetOptions& options,
                                                    const SpeedSignal& ref, const SpeedSignal& cam,
                                                    double max_gap_s, const std::string& id,
                                                    const std::string& ref_id) {
  std::vector<double> lags;
  const int half = static_cast<int>(std::ceil(options.max_offset_s / options.lag_step_s));
  for (int k = -half; k <= half; ++k) lags.push_back(k * options.lag_step_s);
  const std::vector<double> rho = LaggedCorrelation(cam.t_s, cam.speed, ref.t_s, ref.speed, lags,
                                                    max_gap_s, kMinCorrelationSamples);
  const CorrelationPeaks peaks = FindCorrelationPeaks(lags, rho, options);
  const int best = peaks.best;
  if (best < 0 && !cam.t_s.empty() && !ref.t_s.empty()) {
    return FailedPrecondition(fmt::format(
        "camera '{}': its clock offset cannot be resolved from the motion: its frames span {:.2f} "
        "to {:.2f} s and the reference camera '{}''s {:.2f} to {:.2f} s (times from the first "
        "frame), but at no offset up to +-{:.2f} s do {} of its frames fall among the "
        "reference's (no gap over {:.0f} ms): the cameras need a common clock or trigger",
        id, cam.t_s.front(), cam.t_s.back(), ref_id, ref.t_s.front(), ref.t_s.back(),
        options.max_offset_s, kMinCorrelationSamples, 1e3 * max_gap_s));
  }
  if (best < 0 || peaks.at_edge || rho[best] < options.min_peak_correlation ||
      peaks.rival_correlation > rho[best] - options.min_peak_margin) {
    const std::string rival =
        peaks.rival < 0
            ? std::string(", no other peak")
            : fmt::format(", the next peak at {:.3f} ({:+.0f} ms from it)", peaks.rival_correlation,
                          1e3 * (lags[peaks.rival] - lags[best]));
    return FailedPrecondition(fmt::format(
        "camera '{}': its clock offset cannot be resolved from the motion (the correlation of "
        "the string's angular speed with the reference camera's over offsets up to +-{:.2f} s "
        "peaks at {:.3f}{}{}; a distinct peak needs >= {:.2f} and a margin of {:.2f}): the "
        "cameras need a common clock or trigger",
        id, options.max_offset_s, best < 0 ? 0.0 : rho[best],
        peaks.at_edge && best >= 0 ? " at the edge of the range" : "", rival,
        options.min_peak_correlation, options.min_peak_margin));
  }
  const double ym = rho[best - 1], y0 = rho[best], yp = rho[best + 1];
  const double den = ym - 2.0 * y0 + yp;
  const double frac = den < 0.0 ? std::clamp(0.5 * (ym - yp) / den, -0.5, 0.5) : 0.0;
  return std::make_pair(lags[best] + frac * options.lag_step_s, y0);
}

// The coarse lag refined by the directions themselves: for lags within refine_window_s of it,
// the reference's directions interpolated at the camera's frame times + lag and the rotation
// that best maps the camera's onto them (Kabsch); the lag of the least misfit (a parabola).
double RefineByAlignment(const CoarseOffsetOptions& options, const SpeedSignal& ref,
                         const SpeedSignal& cam, double lag_s, double max_gap_s) {
  const int half = static_cast<int>(std::ceil(options.refine_window_s / options.refine_step_s));
  std::vector<double> misfit(2 * half + 1, std::nan(""));
  for (int l = -half; l <= half; ++l) {
    const double lag = lag_s + l * options.refine_step_s;
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
    size_t j = 0;
    for (size_t i = 0; i < cam.frame_t_s.size(); ++i) {
      const double t = cam.frame_t_s[i] + lag;
      if (ref.frame_t_s.size() < 2 || t < ref.frame_t_s.front() || t > ref.frame_t_s.back()) {
        continue;
      }
      while (j + 2 < ref.frame_t_s.size() && ref.frame_t_s[j + 1] < t) ++j;
      const double gap = ref.frame_t_s[j + 1] - ref.frame_t_s[j];
      if (gap > max_gap_s || gap <= 0.0 || ref.frame_hanging[j] != ref.frame_hanging[j + 1]) {
        continue;
      }
      const double w = std::clamp((t - ref.frame_t_s[j]) / gap, 0.0, 1.0);
      const Eigen::Vector3d d =
          ((1.0 - w) * ref.frame_direction[j] + w * ref.frame_direction[j + 1]).normalized();
      h += cam.frame_direction[i] * d.transpose();
      pairs.emplace_back(cam.frame_direction[i], d);
    }
    if (pairs.size() < 20) continue;
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d fix = Eigen::Matrix3d::Identity();
    fix(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
    const Eigen::Matrix3d r = svd.matrixV() * fix * svd.matrixU().transpose();
    double sum = 0.0;
    for (const auto& [a, b] : pairs) sum += (r * a - b).squaredNorm();
    misfit[l + half] = sum / static_cast<double>(pairs.size());
  }
  int best = -1;
  for (int k = 0; k < static_cast<int>(misfit.size()); ++k) {
    if (std::isfinite(misfit[k]) && (best < 0 || misfit[k] < misfit[best])) best = k;
  }
  if (best <= 0 || best + 1 >= static_cast<int>(misfit.size()) ||
      !std::isfinite(misfit[best - 1]) || !std::isfinite(misfit[best + 1])) {
    return lag_s;  // No interior minimum: keep the correlation's lag.
  }
  const double ym = misfit[best - 1], y0 = misfit[best], yp = misfit[best + 1];
  const double den = ym - 2.0 * y0 + yp;
  const double frac = den > 0.0 ? std::clamp(0.5 * (ym - yp) / den, -0.5, 0.5) : 0.0;
  return lag_s + (best - half + frac) * options.refine_step_s;
}

// Renumbers every frame's instant by its slot on the reference's frame grid (see the file
// comment); returns the number of frames that got an instant of their own.
int RegroupByTime(const std::vector<CameraFrames>& frames, const CoarseOffsets& offsets,
                  Dataset* dataset) {
  const CameraFrames& ref = frames[offsets.reference];
  const double period = ref.period_ns;
  std::vector<int64_t> ref_slot(ref.Size(), 0);
  for (int i = 1; i < ref.Size(); ++i) {
    const double steps = static_cast<double>(ref.times_ns[i] - ref.times_ns[i - 1]) / period;
    ref_slot[i] = ref_slot[i - 1] + std::max<int64_t>(1, std::llround(steps));
  }
  const int nc = static_cast<int>(frames.size());
  std::vector<std::unordered_map<int64_t, int64_t>> renumber(nc);  // Old instant -> slot.
  std::map<int64_t, int> slot_hanging;
  std::map<std::pair<int, int64_t>, char> taken;  // (camera, slot)
  std::vector<std::pair<int, int64_t>> own;       // (camera, old instant) without a slot.
  for (int i = 0; i < ref.Size(); ++i) slot_hanging[ref_slot[i]] = ref.hangings[i];
  for (int c = 0; c < nc; ++c) {
    const CameraFrames& f = frames[c];
    for (int i = 0; i < f.Size() && f.timed; ++i) {
      int64_t slot = 0;
      if (c == offsets.reference) {
        slot = ref_slot[i];
      } else {
        const double t = static_cast<double>(f.times_ns[i]) + offsets.offset_ns[c];
        auto it = std::lower_bound(ref.times_ns.begin(), ref.times_ns.end(), t,
                                   [](int64_t a, double b) { return static_cast<double>(a) < b; });
        int k = static_cast<int>(it - ref.times_ns.begin());
        if (k == ref.Size() || (k > 0 && t - static_cast<double>(ref.times_ns[k - 1]) <
                                             static_cast<double>(ref.times_ns[k]) - t)) {
          --k;
        }
        slot = ref_slot[k] + std::llround((t - static_cast<double>(ref.times_ns[k])) / period);
      }
      auto [hit, fresh_slot] = slot_hanging.emplace(slot, f.hangings[i]);
      if (hit->second != f.hangings[i] || !taken.emplace(std::make_pair(c, slot), 1).second) {
        own.emplace_back(c, f.instants[i]);
        continue;
      }
      renumber[c][f.instants[i]] = slot;
    }
  }
  const int64_t first = slot_hanging.empty() ? 0 : slot_hanging.begin()->first;
  int64_t next = slot_hanging.empty() ? 0 : slot_hanging.rbegin()->first + 1;
  for (auto& map : renumber) {
    for (auto& [old, slot] : map) slot -= first;
  }
  for (const auto& [c, old] : own) renumber[c][old] = next++ - first;
  // Cameras without (enough) times keep their frames apart: each gets an instant of its own.
  for (BeadPoint& p : dataset->points) {
    auto [it, fresh] = renumber[p.camera.value()].emplace(p.instant.value(), next - first);
    if (fresh) {
      ++next;
      own.emplace_back(p.camera.value(), p.instant.value());
    }
    p.instant = InstantId(it->second);
  }
  return static_cast<int>(own.size());
}

// RegroupByTime, and the counts and flag of `out` that follow from it.
void Regroup(const std::vector<CameraFrames>& frames, CoarseOffsets* out, Dataset* dataset) {
  out->num_own_instants = RegroupByTime(frames, *out, dataset);
  std::map<int64_t, char> instants;
  for (const BeadPoint& p : dataset->points) instants[p.instant.value()] = 1;
  out->num_instants = static_cast<int>(instants.size());
  out->applied = true;
}

}  // namespace

Status CoarseOffsetOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(zhang.Check());
  if (!(max_offset_s > 0.0) || !(lag_step_s > 0.0) || lag_step_s > max_offset_s ||
      !(speed_baseline_s > 0.0) || !(refine_step_s > 0.0) || !(refine_window_s >= 0.0)) {
    return InvalidArgument(
        "CoarseOffsetOptions: need 0 < lag_step_s <= max_offset_s and speed_baseline_s > 0");
  }
  if (!(min_peak_correlation > 0.0 && min_peak_correlation < 1.0) || !(min_peak_margin >= 0.0) ||
      !(distinct_lag_s >= 0.0) || !(keep_counter_periods >= 0.0) || max_start_instants < 0) {
    return InvalidArgument(
        "CoarseOffsetOptions: min_peak_correlation in (0, 1), min_peak_margin, distinct_lag_s, "
        "keep_counter_periods and max_start_instants >= 0");
  }
  return Status::Ok();
}

void StartTimeOffsets(const CoarseOffsets& offsets, BundleProblem* problem) {
  const int ref = problem->time_reference_camera;
  if (!offsets.applied || ref < 0 || std::isnan(offsets.offset_ns[ref])) return;
  std::vector<double> shift(problem->cameras.size(), 0.0);
  for (size_t c = 0; c < problem->cameras.size(); ++c) {
    if (std::isnan(offsets.offset_ns[c])) continue;
    shift[c] = offsets.offset_ns[c] - offsets.offset_ns[ref];
    if (problem->cameras[c].estimate_time_offset) problem->cameras[c].time_offset_ns = shift[c];
  }
  std::vector<std::vector<double>> stamps(problem->instants.size());
  for (const BundleObservation& o : problem->observations) {
    if (o.time_ns < 0) continue;
    const double t = static_cast<double>(o.time_ns) + shift[o.camera];
    std::vector<double>& list = stamps[o.instant];
    if (std::find(list.begin(), list.end(), t) == list.end()) list.push_back(t);
  }
  for (size_t i = 0; i < stamps.size(); ++i) {
    if (stamps[i].empty()) continue;
    std::vector<double>& list = stamps[i];
    std::nth_element(list.begin(), list.begin() + list.size() / 2, list.end());
    problem->instants[i].reference_time_ns = std::llround(list[list.size() / 2]);
  }
}

CorrelationPeaks FindCorrelationPeaks(const std::vector<double>& lags_s,
                                      const std::vector<double>& rho,
                                      const CoarseOffsetOptions& options) {
  CorrelationPeaks out;
  const int n = static_cast<int>(std::min(lags_s.size(), rho.size()));
  for (int k = 0; k < n; ++k) {
    if (std::isfinite(rho[k]) && (out.best < 0 || rho[k] > rho[out.best])) out.best = k;
  }
  if (out.best < 0) return out;
  const int best = out.best;
  out.at_edge =
      best == 0 || best + 1 >= n || !std::isfinite(rho[best - 1]) || !std::isfinite(rho[best + 1]);
  // Walk away from the best peak on either side, keeping the lowest value passed: a local
  // maximum counts as a rival when the curve dipped at least half the margin below it on the
  // way (a hill of its own), not a wobble on the best peak's flank.
  for (int dir : {-1, 1}) {
    double low = rho[best];
    for (int k = best + dir; k - 1 >= 0 && k + 1 < n; k += dir) {
      if (!std::isfinite(rho[k])) continue;
      low = std::min(low, rho[k]);
      const bool local_max = (!std::isfinite(rho[k - 1]) || rho[k] >= rho[k - 1]) &&
                             (!std::isfinite(rho[k + 1]) || rho[k] >= rho[k + 1]);
      if (!local_max || std::abs(lags_s[k] - lags_s[best]) <= options.distinct_lag_s ||
          rho[k] - low < 0.5 * options.min_peak_margin) {
        continue;
      }
      if (out.rival < 0 || rho[k] > out.rival_correlation) {
        out.rival = k;
        out.rival_correlation = rho[k];
      }
    }
  }
  return out;
}

std::vector<double> LaggedCorrelation(const std::vector<double>& ta, const std::vector<double>& a,
                                      const std::vector<double>& tb, const std::vector<double>& b,
                                      const std::vector<double>& lags_s, double max_gap_s,
                                      int min_samples) {
  std::vector<double> out(lags_s.size(), std::nan(""));
  if (tb.size() < 2) return out;
  for (size_t l = 0; l < lags_s.size(); ++l) {
    double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    size_t j = 0;
    for (size_t i = 0; i < ta.size(); ++i) {
      const double t = ta[i] + lags_s[l];
      if (t < tb.front() || t > tb.back()) continue;
      while (j + 2 < tb.size() && tb[j + 1] < t) ++j;
      const double gap = tb[j + 1] - tb[j];
      if (gap > max_gap_s || gap <= 0.0) continue;
      const double w = std::clamp((t - tb[j]) / gap, 0.0, 1.0);
      const double y = (1.0 - w) * b[j] + w * b[j + 1];
      const double x = a[i];
      n += 1;
      sx += x;
      sy += y;
      sxx += x * x;
      syy += y * y;
      sxy += x * y;
    }
    if (n < min_samples) continue;
    const double vx = sxx - sx * sx / n, vy = syy - sy * sy / n;
    if (vx > 0.0 && vy > 0.0) out[l] = (sxy - sx * sy / n) / std::sqrt(vx * vy);
  }
  return out;
}

StatusOr<CoarseOffsets> AlignCameraClocks(const CoarseOffsetOptions& options, Dataset* dataset) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  CoarseOffsets out;
  const int nc = dataset->rig.NumCameras();
  out.offset_ns.assign(nc, std::nan(""));
  out.peak.assign(nc, std::nan(""));
  const std::vector<CameraFrames> frames = FramesOf(*dataset);
  int timed = 0;
  for (int c = 0; c < nc; ++c) {
    if (!frames[c].timed) continue;
    ++timed;
    if (out.reference < 0 || frames[c].Size() > frames[out.reference].Size()) out.reference = c;
  }
  if (timed < 2) {
    out.reason = "fewer than two cameras with timestamps";
    return out;
  }
  const CameraFrames& ref = frames[out.reference];
  out.period_ns = ref.period_ns;
  bool follow = true;
  for (int c = 0; c < nc && follow; ++c) {
    if (frames[c].timed && c != out.reference) {
      follow = CountersFollowTimes(ref, frames[c], options.keep_counter_periods);
    }
  }
  if (follow) {
    out.reason = "the instants follow the cameras' times";
    return out;
  }
  if (dataset->rig.string.AnyFree()) {
    // A free wand's motion is no swing: no single-camera signal to correlate. The frames are
    // regrouped at their stamped times; the bundle's time model refines offsets within about
    // half a frame period of that.
    for (int c = 0; c < nc; ++c) {
      if (frames[c].timed) out.offset_ns[c] = 0.0;
    }
    out.from_swing = false;
    Regroup(frames, &out, dataset);
    out.reason = "the instants did not follow the cameras' times: regrouped by time_ns as stamped";
    return out;
  }
  int64_t origin = ref.times_ns.front();
  for (const CameraFrames& f : frames) {
    if (f.timed) origin = std::min(origin, f.times_ns.front());
  }
  std::vector<SpeedSignal> speeds(nc);
  std::vector<CameraFrames> aligned = frames;  // Cameras set apart lose their times.
  for (int c = 0; c < nc; ++c) {
    if (!frames[c].timed) continue;
    StatusOr<SpeedSignal> speed = AngularSpeed(options, *dataset, c, frames[c], origin);
    if (speed.ok()) {
      speeds[c] = std::move(*speed);
      continue;
    }
    // Too little of this camera to calibrate it alone: without a clock offset its frames have no
    // partner, so it is left out of the grouping (and of the calibration, which names it) rather
    // than the whole room refused. The reference (most frames) is needed by every camera.
    if (c == out.reference) return speed.status();
    out.set_apart.push_back(speed.status().message() +
                            ": its frames are kept apart (left uncalibrated)");
    aligned[c].timed = false;
  }
  const double max_gap_s = 2.5e-9 * ref.period_ns;
  for (int c = 0; c < nc; ++c) {
    if (!aligned[c].timed) continue;
    if (c == out.reference) {
      out.offset_ns[c] = 0.0;
      out.peak[c] = 1.0;
      continue;
    }
    PLUMB_ASSIGN_OR_RETURN(
        const auto peak,
        CorrelationPeak(options, speeds[out.reference], speeds[c], max_gap_s,
                        dataset->rig.cameras[c].id, dataset->rig.cameras[out.reference].id));
    out.offset_ns[c] =
        1e9 * RefineByAlignment(options, speeds[out.reference], speeds[c], peak.first, max_gap_s);
    out.peak[c] = peak.second;
  }
  Regroup(aligned, &out, dataset);
  out.reason = "the instants did not follow the cameras' times: regrouped by time_ns";
  return out;
}

}  // namespace plumb
