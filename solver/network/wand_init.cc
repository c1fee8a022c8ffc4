// SPDX-License-Identifier: Apache-2.0
// Initial values from a free-moving wand: collinearity check, focal length guess, pairwise
// essential matrices with metric scale, spanning tree, triangulation and wand fits.
#include "solver/network/wand_init.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "solver/math/statistics.h"
#include "solver/zhang1d/fixed_point.h"

namespace plumb {
namespace {

// Per camera: instant index -> the indices of its observations at that instant.
using ViewIndex = std::vector<std::map<int, std::vector<int>>>;

ViewIndex IndexViews(const BundleProblem& p) {
  ViewIndex views(p.cameras.size());
  for (size_t j = 0; j < p.observations.size(); ++j) {
    const BundleObservation& o = p.observations[j];
    views[o.camera][o.instant].push_back(static_cast<int>(j));
  }
  return views;
}

void Progress(const WandInitOptions& options, const std::string& message) {
  if (options.progress) options.progress(message);
}

// What the stages share.
struct WandState {
  const Dataset& dataset;
  BundleProblem problem;
  std::vector<std::string> names;
  std::vector<std::string> warnings;
  std::vector<CameraIntrinsics> guess;  // Intrinsics guesses (pinhole).

  explicit WandState(const Dataset& d) : dataset(d), problem(BundleProblemFromDataset(d)) {
    for (const CameraInfo& c : d.rig.cameras) names.push_back(c.id);
  }
  int NumCameras() const { return static_cast<int>(names.size()); }
};

// Largest distance of a view's beads from the total-least-squares line through all of them.
double LineDistance(const BundleProblem& p, const std::vector<int>& members) {
  std::vector<Eigen::Vector2d> uv;
  uv.reserve(members.size());
  for (int j : members) uv.push_back(p.observations[j].uv);
  ImageLine line;
  if (!FitImageLine(uv, &line)) return std::numeric_limits<double>::infinity();
  double worst = 0.0;
  for (const Eigen::Vector2d& m : uv) worst = std::max(worst, std::abs(line.Distance(m)));
  return worst;
}

// Stage 1: leaves out the views (three or more beads) that are not on an image line; refuses a
// camera where that is systematic.
Status CheckWandCollinearity(const WandInitOptions& options, WandState* state) {
  BundleProblem& p = state->problem;
  const ViewIndex views = IndexViews(p);
  std::vector<char> keep(p.observations.size(), 1);
  for (int c = 0; c < state->NumCameras(); ++c) {
    std::vector<std::pair<int, double>> checked;  // Instant, distance.
    for (const auto& [instant, members] : views[c]) {
      if (members.size() >= 3) checked.push_back({instant, LineDistance(p, members)});
    }
    if (checked.empty()) continue;
    std::vector<double> finite;
    for (const auto& [i, e] : checked) {
      if (std::isfinite(e)) finite.push_back(e);
    }
    const double median = finite.empty() ? 0.0 : UpperMedian(finite);
    const double limit =
        std::max(options.collinearity_min_px,
                 options.collinearity_ratio * std::min(median, options.collinearity_max_median_px));
    int bad = 0;
    double worst = 0.0;
    for (const auto& [instant, e] : checked) {
      if (e <= limit) continue;
      ++bad;
      worst = std::max(worst, e);
      for (int j : views[c].at(instant)) keep[j] = 0;
    }
    if (bad == 0) continue;
    const int n = static_cast<int>(checked.size());
    const std::string counts = fmt::format(
        "the beads are not on an image line (farther than {:.1f} px, worst {:.1f} px) in {} of "
        "its {} views with three or more beads",
        limit, worst, bad, n);
    if (n >= 10 && bad > options.max_noncollinear_fraction * n) {
      return InvalidArgument("camera '" + state->names[c] + "': " + counts +
                             ": a wand's beads are collinear; check the bead identities (OBS.csv "
                             "bead) and string.motion");
    }
    state->warnings.push_back("camera '" + state->names[c] + "': " + counts +
                              "; those views are left out");
  }
  std::vector<BundleObservation> kept;
  for (size_t j = 0; j < p.observations.size(); ++j) {
    if (keep[j]) kept.push_back(p.observations[j]);
  }
  p.observations = std::move(kept);
  return Status::Ok();
}

// The beads seen by both cameras of a pair, normalized with the intrinsics guesses, grouped by
// instant (only instants with at least two common beads).
struct PairData {
  int a = 0, b = 0;
  std::vector<cv::Point2d> xa, xb;
  std::vector<int> bead;           // Parallel to xa, xb.
  std::vector<int> instant_begin;  // Start of each instant's run in xa; one past the end last.
  int NumInstants() const { return static_cast<int>(instant_begin.size()) - 1; }
};

PairData SharedBeads(const WandState& state, const ViewIndex& views, int a, int b,
                     int max_instants) {
  PairData data;
  data.a = a;
  data.b = b;
  std::vector<std::pair<const std::vector<int>*, const std::vector<int>*>> shared;
  for (const auto& [instant, members_a] : views[a]) {
    auto it = views[b].find(instant);
    if (it != views[b].end() && members_a.size() >= 2 && it->second.size() >= 2) {
      shared.push_back({&members_a, &it->second});
    }
  }
  const size_t stride = max_instants > 0 && shared.size() > static_cast<size_t>(max_instants)
                            ? (shared.size() + static_cast<size_t>(max_instants) - 1) /
                                  static_cast<size_t>(max_instants)
                            : 1;
  const BundleProblem& p = state.problem;
  auto normalized = [&](int c, const Eigen::Vector2d& uv) {
    const CameraIntrinsics& k = state.guess[c];
    return cv::Point2d((uv.x() - k.cx) / k.fx, (uv.y() - k.cy) / k.fy);
  };
  for (size_t s = 0; s < shared.size(); s += stride) {
    const size_t begin = data.xa.size();
    for (int ja : *shared[s].first) {
      for (int jb : *shared[s].second) {
        if (p.observations[ja].bead != p.observations[jb].bead) continue;
        data.xa.push_back(normalized(a, p.observations[ja].uv));
        data.xb.push_back(normalized(b, p.observations[jb].uv));
        data.bead.push_back(p.observations[ja].bead);
      }
    }
    if (data.xa.size() - begin < 2) {
      data.xa.resize(begin);
      data.xb.resize(begin);
      data.bead.resize(begin);
      continue;
    }
    data.instant_begin.push_back(static_cast<int>(begin));
  }
  data.instant_begin.push_back(static_cast<int>(data.xa.size()));
  return data;
}

// Linear triangulation of one point from normalized observations in several cameras.
bool TriangulatePoint(const std::vector<Rigid3d>& cam_from_world,
                      const std::vector<Eigen::Vector2d>& x, Eigen::Vector3d* point) {
  const int n = static_cast<int>(x.size());
  if (n < 2) return false;
  Eigen::MatrixXd a(2 * n, 4);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Matrix<double, 3, 4> m = cam_from_world[k].Matrix();
    a.row(2 * k) = x[k].x() * m.row(2) - m.row(0);
    a.row(2 * k + 1) = x[k].y() * m.row(2) - m.row(1);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (!(std::abs(h(3)) > 1e-12)) return false;
  *point = h.head<3>() / h(3);
  for (const Rigid3d& cam : cam_from_world) {
    if (!((cam * *point).z() > 0.0)) return false;
  }
  return point->allFinite();
}

// A pair's relative pose (b_from_a, metric) and how well the wand's length is reproduced.
struct PairPose {
  bool ok = false;
  Rigid3d b_from_a;
  int inliers = 0;
  int instants = 0;     // Instants whose scale was measured.
  double spread = 1e9;  // Median |ratio / median ratio - 1| of the per-instant scales.
};

PairPose EstimatePairPose(const PairData& data, const std::vector<double>& distances,
                          double threshold) {
  PairPose pose;
  if (data.NumInstants() < 5 || data.xa.size() < 8) return pose;
  cv::setRNGSeed(12345);  // RANSAC draws: the same data give the same start.
  cv::Mat mask;
  const cv::Mat identity = cv::Mat::eye(3, 3, CV_64F);
  const cv::Mat e =
      cv::findEssentialMat(data.xa, data.xb, identity, cv::RANSAC, 0.999, threshold, mask);
  if (e.rows != 3 || e.cols != 3) return pose;
  cv::Mat r, t;
  pose.inliers = cv::recoverPose(e, data.xa, data.xb, identity, r, t, mask);
  if (pose.inliers < 8) return pose;
  Eigen::Matrix3d rot;
  Eigen::Vector3d tr;
  for (int i = 0; i < 3; ++i) {
    tr(i) = t.at<double>(i);
    for (int j = 0; j < 3; ++j) rot(i, j) = r.at<double>(i, j);
  }
  const std::vector<Rigid3d> cams = {Rigid3d(), Rigid3d(Eigen::Quaterniond(rot), tr)};
  // Per instant: known over reconstructed distance between its first and last common bead.
  std::vector<double> ratio;
  for (int k = 0; k < data.NumInstants(); ++k) {
    const int lo = data.instant_begin[k], hi = data.instant_begin[k + 1] - 1;
    Eigen::Vector3d p_lo, p_hi;
    auto view = [&](int q) {
      return std::vector<Eigen::Vector2d>{{data.xa[q].x, data.xa[q].y},
                                          {data.xb[q].x, data.xb[q].y}};
    };
    if (!TriangulatePoint(cams, view(lo), &p_lo) || !TriangulatePoint(cams, view(hi), &p_hi)) {
      continue;
    }
    const double known = std::abs(distances[data.bead[hi]] - distances[data.bead[lo]]);
    const double seen = (p_hi - p_lo).norm();
    if (seen > 0.0 && known > 0.0) ratio.push_back(known / seen);
  }
  pose.instants = static_cast<int>(ratio.size());
  if (pose.instants < 5) return pose;
  const double scale = Median(ratio);
  std::vector<double> dev;
  dev.reserve(ratio.size());
  for (double q : ratio) dev.push_back(std::abs(q / scale - 1.0));
  pose.spread = Median(dev);
  pose.b_from_a = Rigid3d(Eigen::Quaterniond(rot).normalized(), scale * tr);
  pose.ok = std::isfinite(scale) && scale > 0.0;
  return pose;
}

// Pinhole guess of camera c: principal point at the image centre, fx = fy = factor x the larger
// side.
void SetCameraFocalGuess(int c, double factor, WandState* state) {
  const CameraInfo& info = state->dataset.rig.cameras[c];
  CameraIntrinsics& k = state->guess[c];
  k = CameraIntrinsics();
  k.fx = k.fy = factor * std::max(info.width, info.height);
  k.cx = 0.5 * (info.width - 1);
  k.cy = 0.5 * (info.height - 1);
  k.skew = 0.0;
}

void SetFocalGuess(double factor, WandState* state) {
  state->guess.assign(state->NumCameras(), CameraIntrinsics());
  for (int c = 0; c < state->NumCameras(); ++c) SetCameraFocalGuess(c, factor, state);
}

double FocalFactor(int c, const WandState& state) {
  const CameraInfo& info = state.dataset.rig.cameras[c];
  return state.guess[c].fx / std::max(info.width, info.height);
}

// The linked pairs: shared instants per pair.
std::vector<std::pair<int, std::pair<int, int>>> CandidatePairs(const WandState& state,
                                                                const ViewIndex& views,
                                                                int min_shared) {
  std::vector<std::pair<int, std::pair<int, int>>> pairs;  // (shared, (a, b)), best first.
  for (int a = 0; a < state.NumCameras(); ++a) {
    for (int b = a + 1; b < state.NumCameras(); ++b) {
      int shared = 0;
      for (const auto& [instant, members] : views[a]) {
        auto it = views[b].find(instant);
        shared += it != views[b].end() && members.size() >= 2 && it->second.size() >= 2;
      }
      if (shared >= min_shared) pairs.push_back({shared, {a, b}});
    }
  }
  std::sort(pairs.rbegin(), pairs.rend());
  return pairs;
}

// How constant the pair (a, b) reconstructs the wand's length at the current guesses (the median
// relative deviation of the per-instant scales; 1e9 when it cannot be posed).
double PairSpread(const WandInitOptions& options, const ViewIndex& views, int a, int b,
                  const WandState& state, int max_instants = 150) {
  const PairData data = SharedBeads(state, views, a, b, max_instants);
  const double focal = std::sqrt(state.guess[a].fx * state.guess[b].fx);
  const PairPose pose =
      EstimatePairPose(data, state.problem.bead_distances_m, options.ransac_threshold_px / focal);
  return pose.ok ? pose.spread : 1e9;
}

// The minimum of cost(factor) over a geometric grid of `steps` values in [lo, hi], refined by a
// golden-section search on log(factor) between the best value's neighbours.
double SearchFactor(const std::function<double(double)>& cost, double lo_factor, double hi_factor,
                    int steps) {
  const double step = std::pow(hi_factor / lo_factor, 1.0 / (steps - 1));
  int best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int k = 0; k < steps; ++k) {
    const double c = cost(lo_factor * std::pow(step, k));
    if (c < best_cost) {
      best_cost = c;
      best = k;
    }
  }
  double lo = std::log(lo_factor) + (best - 1) * std::log(step);
  double hi = lo + 2.0 * std::log(step);
  constexpr double kGolden = 0.6180339887498949;
  double x1 = hi - kGolden * (hi - lo), x2 = lo + kGolden * (hi - lo);
  double c1 = cost(std::exp(x1)), c2 = cost(std::exp(x2));
  for (int it = 0; it < 12; ++it) {
    if (c1 < c2) {
      hi = x2;
      x2 = x1;
      c2 = c1;
      x1 = hi - kGolden * (hi - lo);
      c1 = cost(std::exp(x1));
    } else {
      lo = x1;
      x1 = x2;
      c1 = c2;
      x2 = lo + kGolden * (hi - lo);
      c2 = cost(std::exp(x2));
    }
  }
  return std::exp(0.5 * (lo + hi));
}

// Stage 2: the focal length factor, shared by every camera, whose reconstruction of the strongest
// pair keeps the wand's length most constant.
double GuessFocalLength(const WandInitOptions& options, int a, int b, WandState* state) {
  const ViewIndex views = IndexViews(state->problem);
  const double factor = SearchFactor(
      [&](double f) {
        SetFocalGuess(f, state);
        return PairSpread(options, views, a, b, *state);
      },
      options.min_focal_factor, options.max_focal_factor, options.focal_steps);
  SetFocalGuess(factor, state);
  return factor;
}

// Stage 2b, each camera's own focal length (a room may mix wide and narrow lenses): a camera
// whose strongest pair, at the shared guess, reconstructs the wand's length less constantly than
// kOwnFocalSpreadRatio x the strongest pair of all (+ kOwnFocalSpreadFloor) gets its own factor,
// within [1/r, r] x the shared one (r = per_camera_focal_range), the one that keeps the wand's
// length most constant in that pair, the partner's guess held (kept only when better). The search
// uses `per_camera_focal_instants` instants of the pair. `rounds` passes. Returns the cameras
// whose guess changed by more than 5 %.
constexpr double kOwnFocalSpreadRatio = 2.0;
constexpr double kOwnFocalSpreadFloor = 0.002;

int RefineFocalPerCamera(const WandInitOptions& options,
                         const std::vector<std::pair<int, std::pair<int, int>>>& pairs,
                         WandState* state) {
  const ViewIndex views = IndexViews(state->problem);
  const int nc = state->NumCameras();
  const int n = options.per_camera_focal_instants;
  std::vector<int> partner(nc, -1);
  for (const auto& [shared, ab] : pairs) {  // Best first: the first pair of a camera is its best.
    if (partner[ab.first] < 0) partner[ab.first] = ab.second;
    if (partner[ab.second] < 0) partner[ab.second] = ab.first;
  }
  const double reference =
      PairSpread(options, views, pairs[0].second.first, pairs[0].second.second, *state, n);
  const std::vector<CameraIntrinsics> start = state->guess;
  for (int round = 0; round < options.per_camera_focal_rounds; ++round) {
    for (int c = 0; c < nc; ++c) {
      if (partner[c] < 0) continue;
      const double current = FocalFactor(c, *state);
      const double current_cost = PairSpread(options, views, c, partner[c], *state, n);
      if (current_cost <= kOwnFocalSpreadRatio * reference + kOwnFocalSpreadFloor) continue;
      const double r = options.per_camera_focal_range;
      const double factor = SearchFactor(
          [&](double f) {
            SetCameraFocalGuess(c, f, state);
            return PairSpread(options, views, c, partner[c], *state, n);
          },
          current / r, current * r, options.per_camera_focal_steps);
      SetCameraFocalGuess(c, factor, state);
      if (!(PairSpread(options, views, c, partner[c], *state, n) < current_cost)) {
        SetCameraFocalGuess(c, current, state);
      }
    }
  }
  int changed = 0;
  for (int c = 0; c < nc; ++c) changed += std::abs(state->guess[c].fx / start[c].fx - 1.0) > 0.05;
  return changed;
}

// Stage 4: a maximum spanning tree (Prim) of the usable edges from the lowest-index camera of
// the largest component; cam_from_root of the posed cameras.
struct Tree {
  int root = -1;
  std::vector<int> parent;
  std::vector<bool> posed;
  std::vector<Rigid3d> cam_from_root;
};

Tree SpanningTree(int nc, const std::vector<OverlapEdge>& edges) {
  Tree best;
  std::vector<bool> visited(nc, false);
  for (int start = 0; start < nc; ++start) {
    if (visited[start]) continue;
    Tree tree;
    tree.root = start;
    tree.parent.assign(nc, -1);
    tree.posed.assign(nc, false);
    tree.cam_from_root.assign(nc, Rigid3d());
    tree.posed[start] = visited[start] = true;
    for (;;) {
      const OverlapEdge* pick = nullptr;
      for (const OverlapEdge& e : edges) {
        if (e.usable && tree.posed[e.camera_a] != tree.posed[e.camera_b] &&
            (pick == nullptr || e.weight > pick->weight)) {
          pick = &e;
        }
      }
      if (pick == nullptr) break;
      const bool a_in = tree.posed[pick->camera_a];
      const int from = a_in ? pick->camera_a : pick->camera_b;
      const int to = a_in ? pick->camera_b : pick->camera_a;
      const Rigid3d to_from = a_in ? pick->b_from_a : pick->b_from_a.Inverse();
      tree.cam_from_root[to] = to_from * tree.cam_from_root[from];
      tree.parent[to] = from;
      tree.posed[to] = visited[to] = true;
    }
    const auto size = [](const Tree& t) {
      return std::count(t.posed.begin(), t.posed.end(), true);
    };
    if (best.root < 0 || size(tree) > size(best)) best = tree;
  }
  return best;
}

// Stage 5: every instant seen by two or more posed cameras triangulated, its wand (origin and
// direction) fitted to the bead distances; a fixed hanging's fixed point is the median of its
// instants' origins. Observations of wand instants seen by fewer than two posed cameras are
// dropped; returns how many instants were.
int FitInstants(const Tree& tree, WandState* state) {
  BundleProblem& p = state->problem;
  const int ni = static_cast<int>(p.instants.size());
  std::vector<std::map<int, std::vector<int>>> beads(ni);  // Instant: bead -> observations.
  for (size_t j = 0; j < p.observations.size(); ++j) {
    const BundleObservation& o = p.observations[j];
    if (tree.posed[o.camera]) beads[o.instant][o.bead].push_back(static_cast<int>(j));
  }
  std::vector<char> fitted(ni, 0);
  std::vector<std::vector<Eigen::Vector3d>> origins(p.fixed_points.size());
  for (int i = 0; i < ni; ++i) {
    // Least squares o + d u = X over the triangulated beads.
    Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
    Eigen::Matrix<double, 2, 3> atx = Eigen::Matrix<double, 2, 3>::Zero();
    int n = 0;
    for (const auto& [bead, members] : beads[i]) {
      std::vector<Rigid3d> cams;
      std::vector<Eigen::Vector2d> x;
      for (int j : members) {
        const BundleObservation& o = p.observations[j];
        const CameraIntrinsics& k = state->guess[o.camera];
        cams.push_back(tree.cam_from_root[o.camera]);
        x.emplace_back((o.uv.x() - k.cx) / k.fx, (o.uv.y() - k.cy) / k.fy);
      }
      Eigen::Vector3d point;
      if (!TriangulatePoint(cams, x, &point)) continue;
      const double d = p.bead_distances_m[bead];
      const Eigen::Vector2d row(1.0, d);
      ata += row * row.transpose();
      atx += row * point.transpose();
      ++n;
    }
    if (n < 2 || !(std::abs(ata.determinant()) > 1e-12)) continue;
    const Eigen::Matrix<double, 2, 3> sol = ata.ldlt().solve(atx);
    const Eigen::Vector3d u = sol.row(1).transpose();
    if (!(u.norm() > 1e-9) || !sol.allFinite()) continue;
    BundleInstant& in = p.instants[i];
    in.direction = u.normalized();
    in.origin = sol.row(0).transpose();
    fitted[i] = 1;
    if (!p.IsFree(in.hanging)) origins[in.hanging].push_back(in.origin);
  }
  for (size_t h = 0; h < origins.size(); ++h) {
    if (origins[h].empty()) continue;
    for (int k = 0; k < 3; ++k) {
      std::vector<double> v;
      for (const Eigen::Vector3d& o : origins[h]) v.push_back(o[k]);
      p.fixed_points[h][k] = Median(v);
    }
  }
  std::vector<BundleObservation> kept;
  int dropped = 0;
  std::vector<char> counted(ni, 0);
  for (const BundleObservation& o : p.observations) {
    if (p.InstantIsFree(o.instant) && !fitted[o.instant]) {
      if (!counted[o.instant]) ++dropped;
      counted[o.instant] = 1;
      continue;
    }
    kept.push_back(o);
  }
  p.observations = std::move(kept);
  return dropped;
}

// The relative poses of the linked pairs (stage 3) as overlap edges.
std::vector<OverlapEdge> PairEdges(const WandInitOptions& options, const WandState& state,
                                   const std::vector<std::pair<int, std::pair<int, int>>>& pairs) {
  const ViewIndex views = IndexViews(state.problem);
  std::vector<OverlapEdge> edges;
  for (const auto& [shared, ab] : pairs) {
    const auto [a, b] = ab;
    const PairData data = SharedBeads(state, views, a, b, options.max_pair_instants);
    const double focal = std::sqrt(state.guess[a].fx * state.guess[b].fx);
    const PairPose pose =
        EstimatePairPose(data, state.problem.bead_distances_m, options.ransac_threshold_px / focal);
    OverlapEdge e;
    e.camera_a = a;
    e.camera_b = b;
    e.shared_instants = shared;
    e.aligned_instants = pose.instants;
    e.b_from_a = pose.b_from_a;
    e.usable = pose.ok && pose.spread < 0.2;
    e.weight = e.usable ? pose.inliers : 0.0;
    e.rms_m = pose.spread;
    edges.push_back(e);
  }
  return edges;
}

// "'c3', 'c5'": the cameras not in the tree.
std::string UnlinkedCameras(const WandState& state, const Tree& tree) {
  std::ostringstream os;
  int n = 0;
  for (int c = 0; c < state.NumCameras(); ++c) {
    if (!tree.posed[c]) os << (n++ ? ", '" : "'") << state.names[c] << "'";
  }
  return os.str();
}

}  // namespace

Status WandInitOptions::Check() const {
  if (min_shared_instants < 5) {
    return InvalidArgument("WandInitOptions.min_shared_instants must be >= 5");
  }
  if (max_pair_instants < 0 || !(ransac_threshold_px > 0.0)) {
    return InvalidArgument(
        "WandInitOptions: max_pair_instants must be >= 0 and ransac_threshold_px > 0");
  }
  if (!(min_focal_factor > 0.0) || !(max_focal_factor > min_focal_factor) || focal_steps < 3) {
    return InvalidArgument(
        "WandInitOptions: 0 < min_focal_factor < max_focal_factor and focal_steps >= 3 are "
        "needed");
  }
  if (per_camera_focal_rounds < 0 || !(per_camera_focal_range > 1.0) ||
      per_camera_focal_steps < 3 || per_camera_focal_instants < 10) {
    return InvalidArgument(
        "WandInitOptions: per_camera_focal_rounds >= 0, per_camera_focal_range > 1, "
        "per_camera_focal_steps >= 3 and per_camera_focal_instants >= 10 are needed");
  }
  if (!(collinearity_min_px > 0.0) || !(collinearity_ratio > 1.0) ||
      !(collinearity_max_median_px > 0.0) ||
      !(max_noncollinear_fraction > 0.0 && max_noncollinear_fraction <= 1.0)) {
    return InvalidArgument(
        "WandInitOptions: collinearity_min_px > 0, collinearity_ratio > 1, "
        "collinearity_max_median_px > 0 and max_noncollinear_fraction in (0, 1] are needed");
  }
  return Status::Ok();
}

NetworkStatusOr<NetworkInitResult> InitializeWandNetwork(const Dataset& dataset,
                                                         const WandInitOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  WandState state(dataset);
  PLUMB_RETURN_IF_ERROR(CheckWandCollinearity(options, &state));
  const int nc = state.NumCameras();
  const auto pairs = CandidatePairs(state, IndexViews(state.problem), options.min_shared_instants);
  NetworkInitResult result;
  result.cameras.assign(nc, CameraInit());
  if (pairs.empty()) {
    return NetworkFailure{
        NetworkFailureKind::kNoCameraStarted, -1,
        FailedPrecondition(fmt::format(
            "free wand: no camera pair shares {} or more instants with two or more beads seen "
            "by both, so no camera is linked to another (a camera cannot be calibrated alone "
            "from a free wand)",
            options.min_shared_instants))};
  }
  Progress(options, "wand: focal length guess from cameras '" + state.names[pairs[0].second.first] +
                        "' and '" + state.names[pairs[0].second.second] + "'");
  const double factor =
      GuessFocalLength(options, pairs[0].second.first, pairs[0].second.second, &state);
  const int refined =
      options.per_camera_focal_rounds > 0 ? RefineFocalPerCamera(options, pairs, &state) : 0;
  Progress(options, fmt::format("wand: focal length guess {:.2f} x the image size ({} cameras "
                                "their own); relative poses of {} camera pairs",
                                factor, refined, pairs.size()));
  result.edges = PairEdges(options, state, pairs);
  const Tree tree = SpanningTree(nc, result.edges);
  const int num_posed = static_cast<int>(std::count(tree.posed.begin(), tree.posed.end(), true));
  if (num_posed < 2) {
    return NetworkFailure{NetworkFailureKind::kNoCameraStarted, -1,
                          FailedPrecondition("free wand: no camera pair could be posed from its "
                                             "shared wand instants (essential matrix); cameras " +
                                             UnlinkedCameras(state, tree) + " are not linked")};
  }
  if (num_posed < nc) {
    state.warnings.push_back("free wand: cameras " + UnlinkedCameras(state, tree) +
                             " are not linked to camera '" + state.names[tree.root] +
                             "' by enough shared wand instants (" +
                             std::to_string(options.min_shared_instants) + " needed per pair)");
  }
  const ViewIndex views = IndexViews(state.problem);  // Before the unused instants go.
  const int dropped = FitInstants(tree, &state);
  if (dropped > 0) {
    state.warnings.push_back(
        fmt::format("free wand: {} instants seen by fewer than two calibrated cameras are left "
                    "out (one view of a wand tells nothing about the camera)",
                    dropped));
  }
  BundleProblem& p = state.problem;
  for (int c = 0; c < nc; ++c) {
    BundleCamera& cam = p.cameras[c];
    CameraInit& start = result.cameras[c];
    cam.intrinsics = state.guess[c];
    cam.cam_from_world = tree.cam_from_root[c];
    cam.active = tree.posed[c];
    start.calibrated = tree.posed[c];
    start.intrinsics = state.guess[c];
    start.num_instants_seen = static_cast<int>(views[c].size());
    start.message =
        tree.posed[c]
            ? fmt::format("posed from the wand (focal length guess {:.0f} px)", state.guess[c].fx)
            : "it shares too few wand instants with the linked cameras (essential "
              "matrix)";
    start.failure =
        tree.posed[c] ? NetworkFailureKind::kNone : NetworkFailureKind::kCameraUndetermined;
  }
  result.root = tree.root;
  result.parent = tree.parent;
  result.posed = tree.posed;
  result.problem = std::move(p);
  result.warnings = std::move(state.warnings);
  result.summary.success = true;
  result.summary.message = fmt::format(
      "free wand: {} of {} cameras posed from {} camera pairs, focal length guess {:.2f} x the "
      "image size ({} cameras their own)",
      num_posed, nc, pairs.size(), factor, refined);
  return result;
}

}  // namespace plumb
