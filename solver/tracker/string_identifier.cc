// SPDX-License-Identifier: Apache-2.0
// Collinear sets, 1D projective spacing hypotheses and their validation.
#include "solver/tracker/string_identifier.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>

#include "solver/math/statistics.h"

namespace plumb::tracker {
namespace {

// Total-least-squares line through the points `idx` of `c`.
void FitLine(const std::vector<BeadCandidate>& c, const std::vector<int>& idx,
             Eigen::Vector2d* point, Eigen::Vector2d* dir) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int i : idx) mean += c[i].uv;
  mean /= static_cast<double>(idx.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (int i : idx) {
    const Eigen::Vector2d d = c[i].uv - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  Eigen::Vector2d v = es.eigenvectors().col(1);
  // A fixed sign (pointing down the image, or right when horizontal) keeps results reproducible.
  if (v.y() < 0 || (v.y() == 0 && v.x() < 0)) v = -v;
  *point = mean;
  *dir = v.normalized();
}

double PerpDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& point,
                    const Eigen::Vector2d& dir) {
  const Eigen::Vector2d d = p - point;
  return std::fabs(d.x() * dir.y() - d.y() * dir.x());
}

// Everything one evaluation of a hypothesis needs, shared across hypotheses of a line set.
struct Context {
  const std::vector<BeadCandidate>* cands;
  const std::vector<double>* dist;
  const IdentifierOptions* opt;
  const std::optional<Eigen::Vector2d>* fixed;
};

// Predicted gaps of the beads (nearest neighbour along the line) under `map`.
void PredictGaps(const LineMap& map, const std::vector<double>& dist, std::vector<double>* pred,
                 std::vector<double>* gap) {
  const int n = static_cast<int>(dist.size());
  pred->resize(n);
  gap->resize(n);
  for (int k = 0; k < n; ++k) (*pred)[k] = map(dist[k]);
  for (int k = 0; k < n; ++k) {
    double g = 1e300;
    if (k > 0) g = std::min(g, std::fabs((*pred)[k] - (*pred)[k - 1]));
    if (k + 1 < n) g = std::min(g, std::fabs((*pred)[k + 1] - (*pred)[k]));
    if (n == 1) g = std::fabs((*pred)[0] - map(0.0));
    (*gap)[k] = g;
  }
}

// Foreshortening and pole check of a map over [0, d_max].
bool MapPlausible(const LineMap& map, double d_max, double max_foreshortening) {
  const double q = map.c * d_max + 1.0;
  if (!(q > 0) || !std::isfinite(q)) return false;
  const double ratio = q * q;  // Gap at the near end over gap at the far end.
  return ratio <= max_foreshortening && ratio >= 1.0 / max_foreshortening && std::isfinite(map.a) &&
         std::isfinite(map.b);
}

// Matches the beads predicted by `map` to the sorted line coordinates `s` of the set `idx`.
// Returns the number matched; fills candidate_of_bead (candidate indices) and the matched
// along-line residuals normalised by the gap.
int Match(const LineMap& map, const std::vector<double>& s, const std::vector<int>& idx,
          const std::vector<double>& dist, const IdentifierOptions& opt,
          std::vector<int>* candidate_of_bead, std::vector<double>* pred, std::vector<double>* gap,
          bool* merged) {
  PredictGaps(map, dist, pred, gap);
  const int n = static_cast<int>(dist.size());
  candidate_of_bead->assign(n, -1);
  *merged = false;
  int matched = 0;
  for (int k = 0; k < n; ++k) {
    const double p = (*pred)[k];
    const double tol = opt.spacing_tolerance * (*gap)[k];
    auto it = std::lower_bound(s.begin(), s.end(), p);
    int best = -1;
    double best_err = tol;
    if (it != s.end() && std::fabs(*it - p) <= best_err) {
      best = static_cast<int>(it - s.begin());
      best_err = std::fabs(*it - p);
    }
    if (it != s.begin() && std::fabs(*(it - 1) - p) <= best_err) {
      best = static_cast<int>(it - s.begin()) - 1;
    }
    if (best < 0) continue;
    if ((*gap)[k] < opt.min_gap_px) {
      *merged = true;
      continue;
    }
    (*candidate_of_bead)[k] = idx[best];
    ++matched;
  }
  return matched;
}

// Unassigns the beads of `h` whose depth-normalised blob area is off the median of its beads by
// more than `ratio` (see IdentifierOptions::max_area_ratio); true when it unassigned any.
bool DropAreaOutliers(const std::vector<BeadCandidate>& cands, const std::vector<double>& dist,
                      double ratio, StringHypothesis* h) {
  std::vector<double> norm_area;
  const int n = static_cast<int>(dist.size());
  for (int k = 0; k < n; ++k) {
    const int c = h->candidate_of_bead[k];
    if (c < 0) continue;
    if (cands[c].area <= 0) return false;  // Areas not known (candidates made elsewhere).
    const double q = h->map.c * dist[k] + 1.0;
    norm_area.push_back(cands[c].area * q * q);
  }
  if (norm_area.size() < 3) return false;
  const double median = UpperMedian(norm_area);
  bool dropped = false;
  int i = 0;
  for (int k = 0; k < n; ++k) {
    if (h->candidate_of_bead[k] < 0) continue;
    const double a = norm_area[i++];
    if (a > ratio * median || a * ratio < median) {
      h->candidate_of_bead[k] = -1;
      dropped = true;
    }
  }
  return dropped;
}

// Fills the line, map and residuals of `h` from its assignment; false when the assignment is
// not collinear, does not fit the spacing or (when known) the fixed point.
bool Refine(const Context& ctx, StringHypothesis* h) {
  const auto& cands = *ctx.cands;
  const auto& dist = *ctx.dist;
  const IdentifierOptions& opt = *ctx.opt;
  std::vector<int> used;
  std::vector<double> d;
  for (int k = 0; k < static_cast<int>(dist.size()); ++k) {
    if (h->candidate_of_bead[k] >= 0) {
      used.push_back(h->candidate_of_bead[k]);
      d.push_back(dist[k]);
    }
  }
  const int m = static_cast<int>(used.size());
  if (m < 3) return false;
  FitLine(cands, used, &h->line_point, &h->line_dir);
  std::vector<double> s(m);
  for (int i = 0; i < m; ++i) s[i] = (cands[used[i]].uv - h->line_point).dot(h->line_dir);
  // Beads must be in the order of their indices along the line (one direction or the other).
  bool increasing = true, decreasing = true;
  for (int i = 1; i < m; ++i) {
    increasing &= s[i] > s[i - 1];
    decreasing &= s[i] < s[i - 1];
  }
  if (!increasing && !decreasing) return false;
  if (!LineMap::Fit(d.data(), s.data(), nullptr, m, &h->map)) return false;
  if (!MapPlausible(h->map, dist.back(), opt.max_foreshortening)) return false;
  if (opt.max_area_ratio > 0 && DropAreaOutliers(cands, dist, opt.max_area_ratio, h)) {
    return Refine(ctx, h);  // Fewer beads now: fit again.
  }

  std::vector<double> pred, gap;
  PredictGaps(h->map, dist, &pred, &gap);
  const double s0 = h->map(0.0);
  h->length_px = std::fabs(pred.back() - s0);
  double sum2 = 0, max_norm = 0, max_px = 0, perp2 = 0, perp_max = 0;
  int i = 0;
  for (int k = 0; k < static_cast<int>(dist.size()); ++k) {
    if (h->candidate_of_bead[k] < 0) continue;
    if (gap[k] < opt.min_gap_px) return false;
    const double r = (s[i] - pred[k]) / gap[k];
    sum2 += r * r;
    max_norm = std::max(max_norm, std::fabs(r));
    max_px = std::max(max_px, std::fabs(s[i] - pred[k]));
    const double pd = PerpDistance(cands[used[i]].uv, h->line_point, h->line_dir);
    perp2 += pd * pd;
    perp_max = std::max(perp_max, pd);
    ++i;
  }
  h->num_matched = m;
  h->spacing_rms = std::sqrt(sum2 / m);
  h->perp_rms_px = std::sqrt(perp2 / m);
  h->perp_max_px = perp_max;
  h->spacing_max = max_norm;
  h->spacing_max_px = max_px;
  const double extent = std::fabs(s.back() - s.front());
  if (max_norm > opt.spacing_tolerance) return false;
  if (perp_max > opt.collinearity_px + opt.collinearity_rel * extent) return false;

  h->fixed_point_image = h->line_point + s0 * h->line_dir;
  const int first = dist.front() > 0 ? 0 : std::min<int>(1, static_cast<int>(dist.size()) - 1);
  const double gap_f = std::fabs(pred[first] - s0);
  h->fixed_point_tolerance_px =
      std::min(std::max(opt.fixed_point_px, opt.fixed_point_rel * h->length_px), 0.45 * gap_f);
  if (ctx.fixed->has_value()) {
    if ((**ctx.fixed - h->fixed_point_image).norm() > h->fixed_point_tolerance_px) return false;
  }
  return true;
}

bool BetterThan(const StringHypothesis& a, const StringHypothesis& b) {
  if (a.num_matched != b.num_matched) return a.num_matched > b.num_matched;
  return a.spacing_rms + 0.05 * a.perp_rms_px < b.spacing_rms + 0.05 * b.perp_rms_px;
}

// Stage 1 of IdentifyString: the candidates the search looks at, in index order: all of them,
// or the opt.max_candidates strongest (by quality times contrast) when there are more.
std::vector<int> StrongestCandidates(const std::vector<BeadCandidate>& cands, int max_candidates) {
  std::vector<int> order(cands.size());
  std::iota(order.begin(), order.end(), 0);
  if (static_cast<int>(order.size()) > max_candidates) {
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      const double qa = cands[a].quality * cands[a].amplitude;
      const double qb = cands[b].quality * cands[b].amplitude;
      return qa > qb;
    });
    order.resize(max_candidates);
    std::sort(order.begin(), order.end());
  }
  return order;
}

// A collinear set of candidates: its fitted line, its members sorted along the line and their
// line coordinates.
struct LineSet {
  Eigen::Vector2d point{0, 0};
  Eigen::Vector2d dir{1, 0};
  std::vector<int> idx;   // Candidate indices, in the order of s.
  std::vector<double> s;  // Line coordinates, increasing.
};

// Stages 2 and 3 of IdentifyString: the collinear sets through every pair of the candidates
// `order` (each set once) and, on each, the hypotheses of three of its points as three beads
// (each assignment once), refit on all their beads. Keeps the valid hypotheses; a hypothesis
// two beads short of the best so far is not refit.
class HypothesisSearch {
 public:
  HypothesisSearch(const Context& ctx, const std::vector<int>& order) : ctx_(ctx), order_(order) {}

  // Every valid hypothesis found, in the order found.
  std::vector<StringHypothesis> Run() {
    const int m_all = static_cast<int>(order_.size());
    for (int pi = 0; pi < m_all; ++pi) {
      for (int pj = pi + 1; pj < m_all; ++pj) {
        if (GatherSet(order_[pi], order_[pj])) SearchSet();
      }
    }
    return std::move(valid_);
  }

 private:
  // Fills set_ with the candidates near the line through candidates a and b; false when the set
  // is too small or was seen from another pair.
  bool GatherSet(int a_index, int b_index) {
    const auto& cands = *ctx_.cands;
    const IdentifierOptions& opt = *ctx_.opt;
    const Eigen::Vector2d& a = cands[a_index].uv;
    const Eigen::Vector2d& b = cands[b_index].uv;
    const double len = (b - a).norm();
    if (len < opt.min_gap_px) return false;
    const Eigen::Vector2d dir = (b - a) / len;
    // Generous first gather (the string may be long and bent), tightened after the fit.
    uint64_t mask = 0;
    members_.clear();
    for (int q = 0; q < static_cast<int>(order_.size()); ++q) {
      const Eigen::Vector2d& p = cands[order_[q]].uv;
      const double along = std::fabs((p - a).dot(dir));
      const double tol = opt.collinearity_px + opt.collinearity_rel * std::max(len, along);
      if (PerpDistance(p, a, dir) <= tol) {
        mask |= 1ull << q;
        members_.push_back(order_[q]);
      }
    }
    if (static_cast<int>(members_.size()) < opt.min_beads) return false;
    if (!seen_sets_.insert(mask).second) return false;
    FitLine(cands, members_, &set_.point, &set_.dir);
    std::vector<std::pair<double, int>> sorted;
    for (int i : members_) sorted.emplace_back((cands[i].uv - set_.point).dot(set_.dir), i);
    std::sort(sorted.begin(), sorted.end());
    const int m = static_cast<int>(sorted.size());
    set_.s.resize(m);
    set_.idx.assign(m, 0);
    for (int i = 0; i < m; ++i) {
      set_.s[i] = sorted[i].first;
      set_.idx[i] = sorted[i].second;
    }
    return true;
  }

  // Hypotheses on set_: three points of the set (at most two others between neighbours) to three
  // beads (at most max_missing_run missing between neighbours), in both directions.
  void SearchSet() {
    const int m = static_cast<int>(set_.s.size());
    for (int ia = 0; ia < m; ++ia) {
      for (int ib = ia + 1; ib < std::min(m, ia + 4); ++ib) {
        for (int ic = ib + 1; ic < std::min(m, ib + 4); ++ic) {
          const double s3[3] = {set_.s[ia], set_.s[ib], set_.s[ic]};
          SearchBeadTriples(s3);
        }
      }
    }
  }

  void SearchBeadTriples(const double* s3) {
    const std::vector<double>& dist = *ctx_.dist;
    const int n_beads = static_cast<int>(dist.size());
    const int step = ctx_.opt->max_missing_run + 1;
    for (int k0 = 0; k0 < n_beads; ++k0) {
      for (int k1 = k0 + 1; k1 < std::min(n_beads, k0 + step + 1); ++k1) {
        for (int k2 = k1 + 1; k2 < std::min(n_beads, k1 + step + 1); ++k2) {
          const double forward[3] = {dist[k0], dist[k1], dist[k2]};
          const double backward[3] = {dist[k2], dist[k1], dist[k0]};
          TryPoints(forward, s3);
          TryPoints(backward, s3);
        }
      }
    }
  }

  // The hypothesis of the map through (d3[i], s3[i]): matched on set_, gated, refit, rematched.
  void TryPoints(const double* d3, const double* s3) {
    const std::vector<double>& dist = *ctx_.dist;
    const IdentifierOptions& opt = *ctx_.opt;
    LineMap map;
    if (!LineMap::FromThree(d3, s3, &map)) return;
    if (!MapPlausible(map, dist.back(), opt.max_foreshortening)) return;
    bool merged = false;
    const int count = Match(map, set_.s, set_.idx, dist, opt, &assignment_, &pred_, &gap_, &merged);
    if (count < opt.min_beads || count + 1 < best_count_) return;
    if (ctx_.fixed->has_value() && !NearFixedPoint(map)) return;
    if (!seen_assignments_.insert(assignment_).second) return;
    StringHypothesis h;
    h.candidate_of_bead = assignment_;
    if (!Refine(ctx_, &h)) return;
    Rematch(&h);
    best_count_ = std::max(best_count_, h.num_matched);
    valid_.push_back(std::move(h));
  }

  // Cheap, loose gate on the known fixed point before the refit (pred_ holds the map's beads).
  bool NearFixedPoint(const LineMap& map) const {
    const IdentifierOptions& opt = *ctx_.opt;
    const Eigen::Vector2d f = set_.point + map(0.0) * set_.dir;
    const double length = std::fabs(pred_.back() - map(0.0));
    const double loose = 3.0 * std::max(opt.fixed_point_px, opt.fixed_point_rel * length) +
                         0.5 * std::fabs(pred_.front() - map(0.0));
    return (**ctx_.fixed - f).norm() <= loose;
  }

  // Rematches set_ with the refit map of `h` along h's own line: beads the first guess missed
  // join, and the hypothesis is refit once more (kept when it explains at least as many beads).
  void Rematch(StringHypothesis* h) {
    const auto& cands = *ctx_.cands;
    const int m = static_cast<int>(set_.idx.size());
    std::vector<double> s_line(m);
    for (int i = 0; i < m; ++i) {
      s_line[i] = (cands[set_.idx[i]].uv - h->line_point).dot(h->line_dir);
    }
    std::vector<int> sorted_idx = set_.idx;
    std::vector<int> perm(m);
    std::iota(perm.begin(), perm.end(), 0);
    std::sort(perm.begin(), perm.end(), [&](int x, int y) { return s_line[x] < s_line[y]; });
    std::vector<double> s_sorted(m);
    for (int i = 0; i < m; ++i) {
      s_sorted[i] = s_line[perm[i]];
      sorted_idx[i] = set_.idx[perm[i]];
    }
    std::vector<int> again;
    bool merged = false;
    Match(h->map, s_sorted, sorted_idx, *ctx_.dist, *ctx_.opt, &again, &pred_, &gap_, &merged);
    if (again != h->candidate_of_bead) {
      StringHypothesis h2;
      h2.candidate_of_bead = again;
      if (Refine(ctx_, &h2) && h2.num_matched >= h->num_matched) *h = h2;
      seen_assignments_.insert(again);
    }
  }

  const Context& ctx_;
  const std::vector<int>& order_;
  std::set<uint64_t> seen_sets_;
  std::set<std::vector<int>> seen_assignments_;
  std::vector<StringHypothesis> valid_;
  int best_count_ = 0;
  LineSet set_;
  // Scratch of the search.
  std::vector<int> members_;
  std::vector<int> assignment_;
  std::vector<double> pred_, gap_;
};

// Stage 4 of IdentifyString: the unique assignments with the best count (at most kMaxTies, the
// best first) into `result`; success when there is one.
void CollectTies(std::vector<StringHypothesis> valid, bool used_fixed_point,
                 Identification* result) {
  std::sort(valid.begin(), valid.end(), BetterThan);
  std::set<std::vector<int>> tie_keys;
  for (const StringHypothesis& h : valid) {
    if (h.num_matched != valid.front().num_matched) break;
    if (!tie_keys.insert(h.candidate_of_bead).second) continue;
    result->ties.push_back(h);
    if (static_cast<int>(result->ties.size()) >= kMaxTies) break;
  }
  result->best = result->ties.front();
  if (result->ties.size() > 1) {
    result->message = "ambiguous: " + std::to_string(result->ties.size()) +
                      " assignments of the beads fit equally well" +
                      (used_fixed_point ? "" : " (fixed point image not known yet)");
    return;
  }
  result->success = true;
  result->message = "ok";
}

}  // namespace

bool LineMap::FromThree(const double* d, const double* s, LineMap* map) {
  // a d + b - c d s = s.
  Eigen::Matrix3d a;
  Eigen::Vector3d rhs;
  for (int i = 0; i < 3; ++i) {
    a.row(i) << d[i], 1.0, -d[i] * s[i];
    rhs[i] = s[i];
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(a);
  if (!lu.isInvertible()) return false;
  const Eigen::Vector3d x = lu.solve(rhs);
  if (!x.allFinite()) return false;
  *map = LineMap{x[0], x[1], x[2]};
  return true;
}

bool LineMap::Fit(const double* d, const double* s, const double* w, int n, LineMap* map) {
  if (n < 3) return false;
  if (n == 3 && w == nullptr) return FromThree(d, s, map);
  // Centre s for conditioning: s = s' + o.
  double o = 0;
  for (int i = 0; i < n; ++i) o += s[i];
  o /= n;
  LineMap m{1, 0, 0};
  for (int pass = 0; pass < 3; ++pass) {
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      const double si = s[i] - o;
      // Algebraic residual a d + b - c d s - s divided by (c d + 1) is the geometric one.
      const double den = pass == 0 ? 1.0 : (m.c * d[i] + 1.0);
      const double wi = (w ? w[i] : 1.0) / (den * den);
      const Eigen::Vector3d row(d[i], 1.0, -d[i] * si);
      ata += wi * row * row.transpose();
      atb += wi * row * si;
    }
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
    if (ldlt.info() != Eigen::Success) return false;
    const Eigen::Vector3d x = ldlt.solve(atb);
    if (!x.allFinite()) return false;
    m = LineMap{x[0], x[1], x[2]};
    if (!(m.c * d[0] + 1.0 > 0) || !(m.c * d[n - 1] + 1.0 > 0)) break;
  }
  // Undo the centring: s = (a d + b)/(c d + 1) + o = ((a + o c) d + b + o)/(c d + 1).
  *map = LineMap{m.a + o * m.c, m.b + o, m.c};
  return std::isfinite(map->a) && std::isfinite(map->b) && std::isfinite(map->c);
}

Status IdentifierOptions::Check() const {
  if (min_beads < 3) return InvalidArgument("tracker min_beads must be >= 3");
  if (!(collinearity_px > 0)) return InvalidArgument("tracker collinearity_px must be > 0");
  if (!(collinearity_rel >= 0 && collinearity_rel < 0.2)) {
    return InvalidArgument("tracker collinearity_rel must be in [0, 0.2)");
  }
  if (!(spacing_tolerance > 0 && spacing_tolerance < 0.5)) {
    return InvalidArgument("tracker spacing_tolerance must be in (0, 0.5) (fraction of a gap)");
  }
  if (!(min_gap_px >= 0)) return InvalidArgument("tracker min_gap_px must be >= 0");
  if (max_missing_run < 0) return InvalidArgument("tracker max_missing_run must be >= 0");
  if (!(max_foreshortening >= 1.0)) {
    return InvalidArgument("tracker max_foreshortening must be >= 1");
  }
  if (!(fixed_point_px > 0)) return InvalidArgument("tracker fixed_point_px must be > 0");
  if (!(fixed_point_rel >= 0)) return InvalidArgument("tracker fixed_point_rel must be >= 0");
  if (!(max_area_ratio == 0 || max_area_ratio >= 1.2)) {
    return InvalidArgument("tracker max_area_ratio must be 0 (off) or >= 1.2");
  }
  if (max_candidates < 3 || max_candidates > 64) {
    return InvalidArgument("tracker max_candidates must be in [3, 64]");
  }
  return Status::Ok();
}

Identification IdentifyString(const std::vector<BeadCandidate>& candidates,
                              const std::vector<double>& dist, const IdentifierOptions& opt,
                              const std::optional<Eigen::Vector2d>& fixed) {
  Identification result;
  result.used_fixed_point = fixed.has_value();
  if (dist.size() < 3) {
    result.message = "the string needs at least 3 beads to be identified";
    return result;
  }
  const std::vector<int> order = StrongestCandidates(candidates, opt.max_candidates);
  const int m_all = static_cast<int>(order.size());
  if (m_all < opt.min_beads) {
    result.message = "too few blobs (" + std::to_string(m_all) + ") for " +
                     std::to_string(opt.min_beads) + " beads";
    return result;
  }
  const Context ctx{&candidates, &dist, &opt, &fixed};
  std::vector<StringHypothesis> valid = HypothesisSearch(ctx, order).Run();
  if (valid.empty()) {
    result.message = fixed.has_value()
                         ? "no collinear set of blobs fits the bead spacing and the fixed point"
                         : "no collinear set of blobs fits the bead spacing";
    return result;
  }
  CollectTies(std::move(valid), fixed.has_value(), &result);
  return result;
}

bool VerifyAssignment(const std::vector<BeadCandidate>& candidates,
                      const std::vector<int>& candidate_of_bead,
                      const std::vector<double>& distances_m, const IdentifierOptions& options,
                      const std::optional<Eigen::Vector2d>& fixed_point_image,
                      StringHypothesis* hypothesis) {
  int n = 0;
  for (int c : candidate_of_bead) n += c >= 0;
  if (n < options.min_beads) return false;
  // Three beads are always fit exactly by the map: only the fixed point can check them.
  if (n < 4 && !fixed_point_image.has_value()) return false;
  const Context ctx{&candidates, &distances_m, &options, &fixed_point_image};
  StringHypothesis h;
  h.candidate_of_bead = candidate_of_bead;
  if (!Refine(ctx, &h)) return false;
  *hypothesis = std::move(h);
  return true;
}

}  // namespace plumb::tracker
