// SPDX-License-Identifier: Apache-2.0
// Initial values of the network bundle: per-camera 1D solves, pairwise absolute orientation,
// maximum spanning tree, fixed points and directions, and DLT resection for the rest.
#include "solver/network/network_init.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "solver/logging.h"
#include "solver/math/parallel.h"
#include "solver/math/statistics.h"
#include "solver/network/absolute_orientation.h"

namespace plumb {
namespace {

// Largest distance of a bead from the line through the other beads of the instant (leave one
// out), pixels; 0 for fewer than three beads.
double CollinearityError(const StringObservation& o) {
  const size_t n = o.uv.size();
  if (n < 3) return 0.0;
  double worst = 0.0;
  std::vector<Eigen::Vector2d> others;
  for (size_t k = 0; k < n; ++k) {
    others.clear();
    for (size_t j = 0; j < n; ++j) {
      if (j != k) others.push_back(o.uv[j]);
    }
    ImageLine line;
    if (!FitImageLine(others, &line)) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, std::abs(line.Distance(o.uv[k])));
  }
  return worst;
}

// Keeps the instants whose beads are collinear (see NetworkInitOptions); returns how many were
// dropped.
int KeepCollinearInstants(const NetworkInitOptions& options, Zhang1dInput* input) {
  std::vector<double> err(input->observations.size());
  std::vector<double> checked;
  for (size_t k = 0; k < err.size(); ++k) {
    err[k] = CollinearityError(input->observations[k]);
    if (input->observations[k].uv.size() >= 3 && std::isfinite(err[k])) checked.push_back(err[k]);
  }
  if (static_cast<int>(checked.size()) < options.min_checked_instants) return 0;
  const double limit = std::max(options.collinearity_min_px,
                                options.collinearity_ratio * UpperMedian(std::move(checked)));
  std::vector<StringObservation> kept;
  int dropped = 0;
  for (size_t k = 0; k < err.size(); ++k) {
    if (input->observations[k].uv.size() >= 3 && err[k] <= limit) {
      kept.push_back(std::move(input->observations[k]));
    } else {
      ++dropped;
    }
  }
  input->observations = std::move(kept);
  return dropped;
}

// Smallest power of two >= x (x >= 1).
int PowerOfTwoAtLeast(double x) {
  int p = 1;
  while (p < x) p *= 2;
  return p;
}

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int a) { return parent[a] == a ? a : parent[a] = Find(parent[a]); }
  bool Union(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return false;
    parent[a] = b;
    return true;
  }
};

// The shared reconstructed instants of cameras a and b and the spread of their directions.
OverlapEdge PairOverlap(const CameraInit& a, const CameraInit& b, int ia, int ib) {
  OverlapEdge edge;
  edge.camera_a = ia;
  edge.camera_b = ib;
  std::unordered_map<int64_t, int> index_b;
  for (size_t k = 0; k < b.instants.size(); ++k) {
    index_b[b.instants[k].value()] = static_cast<int>(k);
  }
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < a.instants.size(); ++k) {
    if (index_b.count(a.instants[k].value()) == 0) continue;
    ++edge.shared_instants;
    scatter += a.directions_in_cam[k] * a.directions_in_cam[k].transpose();
  }
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(scatter).singularValues();
  edge.direction_spread = sv(0) > 0.0 ? std::sqrt(sv(1) / sv(0)) : 0.0;
  return edge;
}

// Why the 1D method failed on a camera. Zhang1dSummary reports its verdict as a sentence only;
// this is the one place that turns it into a kind, until the summary carries the kind itself.
NetworkFailureKind StartFailureKind(const Zhang1dSummary& summary) {
  return summary.message.find("one plane") != std::string::npos
             ? NetworkFailureKind::kPlanarSwing
             : NetworkFailureKind::kCameraUndetermined;
}

}  // namespace

Status NetworkInitOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(zhang.Check());
  if (max_instants_per_camera < 0) {
    return InvalidArgument("NetworkInitOptions.max_instants_per_camera must be >= 0");
  }
  if (min_shared_instants < 2) {
    return InvalidArgument("NetworkInitOptions.min_shared_instants must be >= 2");
  }
  if (!(min_direction_spread >= 0.0 && min_direction_spread < 1.0)) {
    return InvalidArgument("NetworkInitOptions.min_direction_spread must be in [0, 1)");
  }
  if (!(alignment_outlier_ratio > 1.0)) {
    return InvalidArgument("NetworkInitOptions.alignment_outlier_ratio must be > 1");
  }
  if (!(collinearity_min_px > 0.0) || !(collinearity_ratio > 1.0) || min_checked_instants < 0) {
    return InvalidArgument(
        "NetworkInitOptions: collinearity_min_px must be > 0, collinearity_ratio > 1 and "
        "min_checked_instants >= 0");
  }
  if (num_threads < 0) return InvalidArgument("NetworkInitOptions.num_threads must be >= 0");
  return Status::Ok();
}

void EstimateDirectionsFromRays(BundleProblem* problem) {
  const int ni = static_cast<int>(problem->instants.size());
  std::vector<Eigen::Matrix3d> a(ni, Eigen::Matrix3d::Zero());
  std::vector<Eigen::Vector3d> b(ni, Eigen::Vector3d::Zero());
  std::vector<int> count(ni, 0);
  std::vector<Eigen::Vector3d> centers(problem->cameras.size());
  std::vector<Eigen::Matrix3d> world_from_cam(problem->cameras.size());
  for (size_t c = 0; c < problem->cameras.size(); ++c) {
    world_from_cam[c] = problem->cameras[c].cam_from_world.RotationMatrix().transpose();
    centers[c] = -(world_from_cam[c] * problem->cameras[c].cam_from_world.translation);
  }
  for (const BundleObservation& o : problem->observations) {
    const BundleCamera& cam = problem->cameras[o.camera];
    if (!cam.active || problem->InstantIsFree(o.instant)) continue;
    const double d = problem->bead_distances_m[o.bead];
    if (d == 0.0) continue;
    Eigen::Vector2d normalized;
    if (!cam.intrinsics.Unproject(o.uv, &normalized)) continue;
    const Eigen::Vector3d u =
        (world_from_cam[o.camera] * Eigen::Vector3d(normalized.x(), normalized.y(), 1.0))
            .normalized();
    const Eigen::Matrix3d proj = Eigen::Matrix3d::Identity() - u * u.transpose();
    const Eigen::Vector3d& fp = problem->fixed_points[problem->instants[o.instant].hanging];
    // (I - u u^T) (fp + d n - C) = 0 for the bead on the ray.
    a[o.instant] += d * d * proj;
    b[o.instant] -= d * proj * (fp - centers[o.camera]);
    ++count[o.instant];
  }
  for (int i = 0; i < ni; ++i) {
    if (count[i] == 0) continue;
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(a[i], Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector3d& sv = svd.singularValues();
    if (!(sv(2) > 1e-9 * sv(0))) continue;
    const Eigen::Vector3d n = svd.solve(b[i]);
    if (n.allFinite() && n.norm() > 1e-9) problem->instants[i].direction = n.normalized();
  }
}

StatusOr<BundleCamera> ResectCamera(const std::vector<Eigen::Vector3d>& points_in_world,
                                    const std::vector<Eigen::Vector2d>& pixels) {
  const int n = static_cast<int>(points_in_world.size());
  if (n != static_cast<int>(pixels.size())) return InvalidArgument("resection: size mismatch");
  if (n < 6) {
    return FailedPrecondition("resection needs at least 6 points, got " + std::to_string(n));
  }
  // Hartley normalization of both sets.
  Eigen::Vector3d mean3 = Eigen::Vector3d::Zero();
  Eigen::Vector2d mean2 = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    mean3 += points_in_world[i];
    mean2 += pixels[i];
  }
  mean3 /= n;
  mean2 /= n;
  double s3 = 0.0, s2 = 0.0;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d d3 = points_in_world[i] - mean3;
    s3 += d3.norm();
    s2 += (pixels[i] - mean2).norm();
    scatter += d3 * d3.transpose();
  }
  s3 = std::sqrt(3.0) * n / s3;
  s2 = std::sqrt(2.0) * n / s2;
  const Eigen::Vector3d spread = Eigen::JacobiSVD<Eigen::Matrix3d>(scatter).singularValues();
  if (!(spread(2) > 1e-4 * spread(0))) {
    return FailedPrecondition("resection: the 3D points are (nearly) coplanar");
  }
  Eigen::MatrixXd a(2 * n, 12);
  a.setZero();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d x = (points_in_world[i] - mean3) * s3;
    const Eigen::Vector2d u = (pixels[i] - mean2) * s2;
    const Eigen::Vector4d xh(x.x(), x.y(), x.z(), 1.0);
    a.block<1, 4>(2 * i, 0) = xh.transpose();
    a.block<1, 4>(2 * i, 8) = -u.x() * xh.transpose();
    a.block<1, 4>(2 * i + 1, 4) = xh.transpose();
    a.block<1, 4>(2 * i + 1, 8) = -u.y() * xh.transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd p = svd.matrixV().col(11);
  Eigen::Matrix<double, 3, 4> pn;
  pn << p.segment<4>(0).transpose(), p.segment<4>(4).transpose(), p.segment<4>(8).transpose();
  // Undo the normalizations: P = T2^-1 Pn T3.
  Eigen::Matrix3d t2_inv = Eigen::Matrix3d::Identity();
  t2_inv(0, 0) = t2_inv(1, 1) = 1.0 / s2;
  t2_inv.block<2, 1>(0, 2) = mean2;
  Eigen::Matrix4d t3 = Eigen::Matrix4d::Identity();
  t3.block<3, 3>(0, 0) *= s3;
  t3.block<3, 1>(0, 3) = -s3 * mean3;
  Eigen::Matrix<double, 3, 4> pm = t2_inv * pn * t3;
  // P ~ K [R | t] with the points in front: flip the overall sign if needed.
  const Eigen::Vector4d mean_h(mean3.x(), mean3.y(), mean3.z(), 1.0);
  if (pm.row(2).dot(mean_h) < 0.0) pm = -pm;
  Eigen::Matrix3d m = pm.leftCols<3>();
  if (m.determinant() < 0.0) {
    return FailedPrecondition("resection: the DLT solution is not a camera (negative determinant)");
  }
  // RQ decomposition M = K R through a QR of the flipped transpose.
  Eigen::Matrix3d flip = Eigen::Matrix3d::Zero();
  flip(0, 2) = flip(1, 1) = flip(2, 0) = 1.0;
  const Eigen::HouseholderQR<Eigen::Matrix3d> qr((flip * m).transpose());
  const Eigen::Matrix3d q = qr.householderQ();
  const Eigen::Matrix3d r = qr.matrixQR().triangularView<Eigen::Upper>();
  Eigen::Matrix3d k = flip * r.transpose() * flip;
  Eigen::Matrix3d rot = flip * q.transpose();
  for (int i = 0; i < 3; ++i) {
    if (k(i, i) < 0.0) {
      k.col(i) = -k.col(i);
      rot.row(i) = -rot.row(i);
    }
  }
  if (rot.determinant() < 0.0) return FailedPrecondition("resection: improper rotation");
  const Eigen::Vector3d t = k.inverse() * pm.col(3);
  k /= k(2, 2);
  if (!(k(0, 0) > 0.0) || !(k(1, 1) > 0.0) || !k.allFinite() || !t.allFinite()) {
    return FailedPrecondition("resection: the DLT solution has no positive focal lengths");
  }
  BundleCamera cam;
  cam.intrinsics = CameraIntrinsics::FromK(k);
  cam.cam_from_world = Rigid3d(Eigen::Quaterniond(rot).normalized(), t);
  cam.active = true;
  return cam;
}

namespace {

// The global order of the instants (so that every camera's subset is chosen from the same
// instants) and the hanging of each. Read-only once built: the parallel stages share it.
struct InstantTable {
  std::map<int64_t, int> rank;
  std::unordered_map<int64_t, HangingId> hanging;

  explicit InstantTable(const Dataset& dataset) {
    for (const BeadPoint& p : dataset.points) rank.emplace(p.instant.value(), 0);
    int r = 0;
    for (auto& [id, value] : rank) value = r++;
    for (const BeadPoint& p : dataset.points) hanging.emplace(p.instant.value(), p.hanging);
  }
};

// Keeps a regular subset of at most max_instants_per_camera instants (every 2^k-th in the global
// order, the same in every camera).
void SubsampleInstants(const NetworkInitOptions& options, const InstantTable& instants,
                       Zhang1dInput* input) {
  const int available = static_cast<int>(input->observations.size());
  if (options.max_instants_per_camera <= 0 || available <= options.max_instants_per_camera) return;
  const int stride =
      PowerOfTwoAtLeast(static_cast<double>(available) / options.max_instants_per_camera);
  std::vector<StringObservation> kept;
  for (StringObservation& o : input->observations) {
    if (instants.rank.at(o.instant.value()) % stride == 0) kept.push_back(std::move(o));
  }
  input->observations = std::move(kept);
}

// Step 1 for camera c: its 1D calibration and reconstruction. An error only for a dataset that
// the camera's 1D input cannot be built from; a camera the 1D method cannot calibrate is
// reported in `init`.
Status StartCamera(const Dataset& dataset, int c, const InstantTable& instants,
                   const NetworkInitOptions& options, CameraInit* init) {
  PLUMB_ASSIGN_OR_RETURN(Zhang1dInput input, Zhang1dInput::FromDataset(dataset, CameraIndex(c)));
  init->num_instants_seen = static_cast<int>(input.observations.size());
  KeepCollinearInstants(options, &input);
  SubsampleInstants(options, instants, &input);
  Zhang1dOptions zo = options.zhang;
  zo.num_threads = 1;
  StatusOr<Zhang1dResult> result = CalibrateZhang1d(input, zo);
  if (!result.ok()) {
    init->message = result.status().message();
    init->failure = NetworkFailure::FromStatus(result.status()).kind;
    return Status::Ok();
  }
  init->calibrated = result->summary.success;
  init->message = result->summary.message;
  if (!init->calibrated) {
    init->failure = StartFailureKind(result->summary);
    return Status::Ok();
  }
  init->intrinsics = result->state.intrinsics;
  init->hangings = result->hangings;
  init->fixed_points_in_cam = result->state.fixed_points_in_cam;
  init->rms_px = result->rms_px;
  for (size_t k = 0; k < input.observations.size(); ++k) {
    if (!result->used.empty() && !result->used[k]) continue;
    const Eigen::Vector3d& n = result->state.directions_in_cam[k];
    if (!(n.norm() > 0.5)) continue;
    init->instants.push_back(input.observations[k].instant);
    init->directions_in_cam.push_back(n.normalized());
  }
  return Status::Ok();
}

// Step 1: every camera alone, on `threads` threads. Fails when a camera's input cannot be built
// or no camera could be calibrated.
NetworkFailure StartCameras(const Dataset& dataset, const InstantTable& instants,
                            const NetworkInitOptions& options, int threads,
                            std::vector<CameraInit>* cameras, int* num_calibrated) {
  const int nc = dataset.rig.NumCameras();
  cameras->assign(nc, CameraInit());
  std::vector<Status> errors(nc);
  ParallelFor(nc, threads, [&](int c) {
    errors[c] = StartCamera(dataset, c, instants, options, &(*cameras)[c]);
  });
  for (int c = 0; c < nc; ++c) {
    if (!errors[c].ok()) {
      return NetworkFailure::FromStatus(
          errors[c].WithContext("camera '" + dataset.rig.cameras[c].id + "'"), c);
    }
  }
  *num_calibrated = 0;
  bool planar = false;
  std::ostringstream failures;
  for (int c = 0; c < nc; ++c) {
    const CameraInit& init = (*cameras)[c];
    if (init.calibrated) {
      ++*num_calibrated;
    } else if (init.num_instants_seen > 0) {
      failures << (failures.tellp() > 0 ? "; " : "") << "camera '" << dataset.rig.cameras[c].id
               << "': " << init.message;
      planar |= init.failure == NetworkFailureKind::kPlanarSwing;
    }
  }
  if (*num_calibrated > 0) return NetworkFailure();
  return NetworkFailure{
      planar ? NetworkFailureKind::kPlanarSwing : NetworkFailureKind::kNoCameraStarted, -1,
      FailedPrecondition("no camera could be calibrated on its own, so the network has no "
                         "initial values: " +
                         failures.str())};
}

// The bead positions of the instants that two cameras both reconstructed, in each camera's
// frame, a block of one point per bead distance per instant.
struct PairPoints {
  std::vector<Eigen::Vector3d> in_a, in_b;
  std::vector<int> instant_of_point;  // Index of the shared instant, 0..num_instants-1.
  int num_instants = 0;
};

PairPoints SharedBeadPositions(const CameraInit& a, const CameraInit& b,
                               const InstantTable& instants, const std::vector<double>& distances) {
  std::unordered_map<int64_t, int> index_b;
  for (size_t k = 0; k < b.instants.size(); ++k) {
    index_b[b.instants[k].value()] = static_cast<int>(k);
  }
  auto fixed_point = [&](const CameraInit& c, int64_t instant) -> const Eigen::Vector3d* {
    const HangingId h = instants.hanging.at(instant);
    for (size_t k = 0; k < c.hangings.size(); ++k) {
      if (c.hangings[k] == h) return &c.fixed_points_in_cam[k];
    }
    return nullptr;
  };
  PairPoints points;
  for (size_t ka = 0; ka < a.instants.size(); ++ka) {
    const int64_t id = a.instants[ka].value();
    auto it = index_b.find(id);
    if (it == index_b.end()) continue;
    const Eigen::Vector3d* fa = fixed_point(a, id);
    const Eigen::Vector3d* fb = fixed_point(b, id);
    if (fa == nullptr || fb == nullptr) continue;
    for (double d : distances) {
      points.in_a.push_back(*fa + d * a.directions_in_cam[ka]);
      points.in_b.push_back(*fb + d * b.directions_in_cam[it->second]);
      points.instant_of_point.push_back(points.num_instants);
    }
    ++points.num_instants;
  }
  return points;
}

// Absolute orientation of the pair, refitted twice without the instants whose reconstructions
// disagree (outliers of either camera); `weights` ends as 1 for the points kept, 0 otherwise.
StatusOr<AbsoluteOrientation> RobustPairAlignment(const PairPoints& points, int beads_per_instant,
                                                  const NetworkInitOptions& options,
                                                  std::vector<double>* weights) {
  weights->assign(points.in_a.size(), 1.0);
  StatusOr<AbsoluteOrientation> fit =
      EstimateAbsoluteOrientation(points.in_a, points.in_b, *weights);
  if (!fit.ok()) return fit;
  for (int round = 0; round < 2; ++round) {
    std::vector<double> err(points.num_instants, 0.0);
    for (size_t p = 0; p < points.in_a.size(); ++p) {
      err[points.instant_of_point[p]] +=
          (points.in_b[p] - fit->b_from_a * points.in_a[p]).squaredNorm();
    }
    const double median = UpperMedian(err);
    const double limit =
        std::max(options.alignment_outlier_ratio * options.alignment_outlier_ratio * median,
                 1e-4 * beads_per_instant);
    for (size_t p = 0; p < points.in_a.size(); ++p) {
      (*weights)[p] = err[points.instant_of_point[p]] <= limit;
    }
    StatusOr<AbsoluteOrientation> refit =
        EstimateAbsoluteOrientation(points.in_a, points.in_b, *weights);
    if (!refit.ok()) break;
    fit = refit;
  }
  return fit;
}

// Step 2 for one pair of calibrated cameras: their overlap and, when it is large and spread
// enough, their relative pose.
OverlapEdge AlignCameraPair(const std::vector<CameraInit>& cameras, int ia, int ib,
                            const InstantTable& instants, const std::vector<double>& distances,
                            const NetworkInitOptions& options) {
  OverlapEdge edge = PairOverlap(cameras[ia], cameras[ib], ia, ib);
  if (edge.shared_instants < options.min_shared_instants ||
      edge.direction_spread < options.min_direction_spread) {
    return edge;
  }
  const PairPoints points = SharedBeadPositions(cameras[ia], cameras[ib], instants, distances);
  const int beads = static_cast<int>(distances.size());
  std::vector<double> weights;
  StatusOr<AbsoluteOrientation> fit = RobustPairAlignment(points, beads, options, &weights);
  if (!fit.ok()) return edge;
  int aligned = 0;
  for (size_t p = 0; p < weights.size(); p += beads) aligned += weights[p] > 0.0;
  edge.aligned_instants = aligned;
  edge.b_from_a = fit->b_from_a;
  edge.rms_m = fit->rms;
  edge.usable = aligned >= options.min_shared_instants;
  edge.weight = edge.usable ? aligned * edge.direction_spread : 0.0;
  return edge;
}

// Step 2: the overlap graph, one edge per pair of calibrated cameras, on `threads` threads.
std::vector<OverlapEdge> AlignCameraPairs(const Dataset& dataset,
                                          const std::vector<CameraInit>& cameras,
                                          const InstantTable& instants,
                                          const NetworkInitOptions& options, int threads) {
  const int nc = static_cast<int>(cameras.size());
  std::vector<std::pair<int, int>> pairs;
  for (int a = 0; a < nc; ++a) {
    for (int b = a + 1; b < nc; ++b) {
      if (cameras[a].calibrated && cameras[b].calibrated) pairs.push_back({a, b});
    }
  }
  std::vector<OverlapEdge> edges(pairs.size());
  ParallelFor(static_cast<int>(pairs.size()), threads, [&](int e) {
    edges[e] = AlignCameraPair(cameras, pairs[e].first, pairs[e].second, instants,
                               dataset.rig.string.bead_distances_m, options);
  });
  return edges;
}

// Step 3: the poses of the cameras of the largest component of the maximum spanning forest,
// chained from its root.
struct PoseTree {
  int root = -1;
  std::vector<int> parent;  // -1 for the root and the unposed.
  std::vector<bool> posed;
  std::vector<Rigid3d> cam_from_root;
  std::vector<std::vector<std::pair<int, int>>> adjacency;  // Per camera: neighbour, edge index.
};

// The maximum spanning forest of the usable edges (Kruskal); returns the component of each
// camera through `components`.
void MaximumSpanningForest(const std::vector<OverlapEdge>& edges, UnionFind* components,
                           PoseTree* tree) {
  std::vector<int> order(edges.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int x, int y) { return edges[x].weight > edges[y].weight; });
  for (int e : order) {
    if (!edges[e].usable) continue;
    if (components->Union(edges[e].camera_a, edges[e].camera_b)) {
      tree->adjacency[edges[e].camera_a].push_back({edges[e].camera_b, e});
      tree->adjacency[edges[e].camera_b].push_back({edges[e].camera_a, e});
    }
  }
}

// The root: in the component with most calibrated cameras (ties: most beads seen), the camera
// with the strongest links (ties: lowest index).
int ChooseRoot(const Dataset& dataset, const std::vector<CameraInit>& cameras,
               const std::vector<OverlapEdge>& edges, UnionFind* components) {
  const int nc = static_cast<int>(cameras.size());
  std::map<int, std::pair<int, int64_t>> component_size;  // root -> (cameras, beads seen)
  std::vector<int64_t> beads_seen(nc, 0);
  for (const BeadPoint& p : dataset.points) ++beads_seen[p.camera.value()];
  for (int c = 0; c < nc; ++c) {
    if (!cameras[c].calibrated) continue;
    auto& entry = component_size[components->Find(c)];
    entry.first += 1;
    entry.second += beads_seen[c];
  }
  int best_component = -1;
  std::pair<int, int64_t> best_size{-1, -1};
  for (const auto& [root, size] : component_size) {
    if (size > best_size) {
      best_size = size;
      best_component = root;
    }
  }
  int root = -1;
  double best_strength = -1.0;
  for (int c = 0; c < nc; ++c) {
    if (!cameras[c].calibrated || components->Find(c) != best_component) continue;
    double strength = 0.0;
    for (const OverlapEdge& e : edges) {
      if (e.camera_a == c || e.camera_b == c) strength += e.weight;
    }
    if (strength > best_strength) {
      best_strength = strength;
      root = c;
    }
  }
  return root;
}

// Poses every camera of the root's tree by chaining the edges' relative poses (breadth first).
void ChainPoses(const std::vector<OverlapEdge>& edges, PoseTree* tree) {
  std::vector<int> queue = {tree->root};
  tree->posed[tree->root] = true;
  for (size_t q = 0; q < queue.size(); ++q) {
    const int p = queue[q];
    for (const auto& [child, e] : tree->adjacency[p]) {
      if (tree->posed[child]) continue;
      const OverlapEdge& edge = edges[e];
      // child_from_parent from the edge (b_from_a with a, b in index order).
      const Rigid3d child_from_parent =
          edge.camera_a == p ? edge.b_from_a : edge.b_from_a.Inverse();
      tree->cam_from_root[child] = child_from_parent * tree->cam_from_root[p];
      tree->parent[child] = p;
      tree->posed[child] = true;
      queue.push_back(child);
    }
  }
}

PoseTree BuildPoseTree(const Dataset& dataset, const std::vector<CameraInit>& cameras,
                       const std::vector<OverlapEdge>& edges) {
  const int nc = static_cast<int>(cameras.size());
  PoseTree tree;
  tree.parent.assign(nc, -1);
  tree.posed.assign(nc, false);
  tree.cam_from_root.assign(nc, Rigid3d());
  tree.adjacency.assign(nc, {});
  UnionFind components(nc);
  MaximumSpanningForest(edges, &components, &tree);
  tree.root = ChooseRoot(dataset, cameras, edges, &components);
  ChainPoses(edges, &tree);
  return tree;
}

// Step 4, fixed points: the mean over the posed cameras of each camera's fixed point, in the
// root's frame.
void AverageFixedPoints(const std::vector<CameraInit>& cameras, const PoseTree& tree,
                        BundleProblem* problem) {
  std::vector<Eigen::Vector3d> sum(problem->fixed_points.size(), Eigen::Vector3d::Zero());
  std::vector<int> count(problem->fixed_points.size(), 0);
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (!tree.posed[c]) continue;
    const Rigid3d root_from_cam = tree.cam_from_root[c].Inverse();
    for (size_t k = 0; k < cameras[c].hangings.size(); ++k) {
      for (size_t h = 0; h < problem->hanging_ids.size(); ++h) {
        if (problem->hanging_ids[h] == cameras[c].hangings[k]) {
          sum[h] += root_from_cam * cameras[c].fixed_points_in_cam[k];
          ++count[h];
        }
      }
    }
  }
  for (size_t h = 0; h < problem->fixed_points.size(); ++h) {
    if (count[h] > 0) problem->fixed_points[h] = sum[h] / count[h];
  }
}

// Step 4, directions: the mean of the posed cameras' reconstructions, rotated into the root
// frame.
void AverageDirections(const std::vector<CameraInit>& cameras, const PoseTree& tree,
                       BundleProblem* problem) {
  std::unordered_map<int64_t, int> instant_index;
  for (size_t i = 0; i < problem->instants.size(); ++i) {
    instant_index[problem->instants[i].id.value()] = static_cast<int>(i);
  }
  std::vector<Eigen::Vector3d> dir_sum(problem->instants.size(), Eigen::Vector3d::Zero());
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (!tree.posed[c]) continue;
    const Eigen::Matrix3d root_from_cam = tree.cam_from_root[c].RotationMatrix().transpose();
    for (size_t k = 0; k < cameras[c].instants.size(); ++k) {
      dir_sum[instant_index[cameras[c].instants[k].value()]] +=
          root_from_cam * cameras[c].directions_in_cam[k];
    }
  }
  for (size_t i = 0; i < problem->instants.size(); ++i) {
    if (dir_sum[i].norm() > 1e-9) problem->instants[i].direction = dir_sum[i].normalized();
  }
}

// Step 4: the bundle problem in the root's frame, posed cameras active; the directions first
// from the per-camera reconstructions, then re-estimated from the rays of every posed camera.
BundleProblem InitialBundleProblem(const Dataset& dataset, const std::vector<CameraInit>& cameras,
                                   const PoseTree& tree) {
  BundleProblem problem = BundleProblemFromDataset(dataset);
  for (size_t c = 0; c < cameras.size(); ++c) {
    problem.cameras[c].active = tree.posed[c];
    if (tree.posed[c]) {
      problem.cameras[c].intrinsics = cameras[c].intrinsics;
      problem.cameras[c].cam_from_world = tree.cam_from_root[c];
    }
  }
  AverageFixedPoints(cameras, tree, &problem);
  AverageDirections(cameras, tree, &problem);
  EstimateDirectionsFromRays(&problem);
  return problem;
}

}  // namespace

NetworkStatusOr<NetworkInitResult> InitializeNetwork(const Dataset& dataset,
                                                     const NetworkInitOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  const int nc = dataset.rig.NumCameras();
  const int threads = ResolveNumThreads(options.num_threads);
  auto progress = [&](const std::string& s) {
    if (options.progress) options.progress(s);
  };
  NetworkInitResult out;
  const InstantTable instants(dataset);

  progress("initialization: calibrating " + std::to_string(nc) + " cameras one by one");
  int num_calibrated = 0;
  NetworkFailure failure =
      StartCameras(dataset, instants, options, threads, &out.cameras, &num_calibrated);
  if (!failure.ok()) return failure;
  out.summary.iterations = nc;

  progress("initialization: aligning camera pairs");
  out.edges = AlignCameraPairs(dataset, out.cameras, instants, options, threads);

  const PoseTree tree = BuildPoseTree(dataset, out.cameras, out.edges);
  out.root = tree.root;
  out.parent = tree.parent;
  out.posed = tree.posed;
  for (int c = 0; c < nc; ++c) {
    if (out.cameras[c].calibrated && !out.posed[c]) {
      out.warnings.push_back("camera '" + dataset.rig.cameras[c].id +
                             "' was calibrated alone but shares too few reconstructed instants "
                             "with the cameras of the main group to be posed from them");
    }
  }

  out.problem = InitialBundleProblem(dataset, out.cameras, tree);

  int posed = 0;
  for (bool p : out.posed) posed += p ? 1 : 0;
  out.summary.success = true;
  std::ostringstream msg;
  msg << "initialization: " << num_calibrated << " of " << nc << " cameras calibrated alone, "
      << posed << " posed from camera '" << dataset.rig.cameras[out.root].id << "'";
  out.summary.message = msg.str();
  progress(out.summary.message);
  return out;
}

}  // namespace plumb
