// SPDX-License-Identifier: Apache-2.0
// Reduced Fisher information of the network bundle (directions eliminated per instant) and its
// inverse.
#include "solver/network/network_covariance.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "solver/math/geometry.h"
#include "solver/math/parallel.h"
#include "solver/network/network_bead_cost.h"

namespace plumb {
namespace {

using Mat16 = Eigen::Matrix<double, kNumCameraParams, kNumCameraParams>;
// The eliminated parameters of one instant: its direction's tangent (2), then for a free wand its
// origin (3); the first 2 or 5 columns are used.
constexpr int kMaxInstantParams = 5;
using Mat16xE = Eigen::Matrix<double, kNumCameraParams, kMaxInstantParams>;
using Mat2xE = Eigen::Matrix<double, 2, kMaxInstantParams>;

// Number of entries of the full layout: 16 per camera, 3 per fixed point, and under the
// continuous-time model 2 per camera (time offset, line delay) after them.
int FullLayoutSize(const BundleProblem& p) {
  const int nc = static_cast<int>(p.cameras.size());
  return kNumCameraParams * nc + 3 * static_cast<int>(p.fixed_points.size()) +
         (p.continuous_time ? kNumTimeParams * nc : 0);
}

int TimeOffset(const BundleProblem& p, int camera) {
  return kNumCameraParams * static_cast<int>(p.cameras.size()) +
         3 * static_cast<int>(p.fixed_points.size()) + kNumTimeParams * camera;
}

// The Jacobians of one bead's pixel with respect to the direction's tangent (2x2; for a free
// wand followed by its origin, 2x3) and, under the continuous-time model, the camera's time
// parameters (2x2, per ns and per ns/row), from d pixel / d bead; `tangent` spans the tangent
// plane at the instant's direction.
void DirectionAndTimeJacobians(const BundleProblem& p, const BundleObservation& o,
                               const Eigen::Matrix<double, 2, 3>& j_bead,
                               const Eigen::Matrix<double, 3, 2>& tangent, Mat2xE* j_e,
                               Eigen::Matrix2d* j_time) {
  const double d = p.bead_distances_m[o.bead];
  j_e->setZero();
  if (p.InstantIsFree(o.instant)) j_e->rightCols<3>() = j_bead;
  if (!p.continuous_time) {
    j_e->leftCols<2>() = d * j_bead * tangent;
    j_time->setZero();
    return;
  }
  const BundleInstant& in = p.instants[o.instant];
  Eigen::Matrix3d d_dir;
  Eigen::Vector3d d_tau, d_tau_origin;  // A free wand's origin moves too.
  MovedDirection(in.direction, in.Motion().data(), p.ObservationDelay(o), &d_dir, &d_tau);
  p.OriginAt(o, &d_tau_origin);
  j_e->leftCols<2>() = d * j_bead * d_dir * tangent;
  const bool timed = o.time_ns >= 0 && in.reference_time_ns >= 0;
  const Eigen::Vector2d per_ns =
      timed ? Eigen::Vector2d(1e-9 * j_bead * (d * d_tau + d_tau_origin)) : Eigen::Vector2d::Zero();
  j_time->col(0) = per_ns;
  j_time->col(1) = o.uv.y() * per_ns;
}

// Accumulates, for the instants [begin, end), the information of all 16 parameters of every
// camera and the 3 of every fixed point (the "full" layout: camera c at 16 c, hanging h at
// 16 nc + 3 h, then the time parameters, see FullLayoutSize) with the directions eliminated,
// into the lower triangle of `s`.
// The sums of one camera's beads at one instant.
struct View {
  int camera;
  Mat16xE w;                                     // J_cam^T J_e
  Mat16 u;                                       // J_cam^T J_cam
  Eigen::Matrix<double, 3, kNumCameraParams> c;  // J_fp^T J_cam
  // Continuous time: J_time^T J_e, J_time^T J_time, J_time^T J_cam, J_time^T J_fp.
  Mat2xE wt;
  Eigen::Matrix2d ut;
  Eigen::Matrix<double, 2, kNumCameraParams> tc;
  Eigen::Matrix<double, 2, 3> tf;

  // Adds the blocks that do not involve the direction to the lower triangle of `s`;
  // fp_offset -1: a free wand's instant (no fixed point).
  void AddTo(const BundleProblem& p, int fp_offset, Eigen::MatrixXd* s) const {
    const int co = kNumCameraParams * camera;
    s->block<kNumCameraParams, kNumCameraParams>(co, co) += u;
    // Fixed point rows come after every camera: the lower triangle holds (fp, camera).
    if (fp_offset >= 0) s->block<3, kNumCameraParams>(fp_offset, co) += c;
    if (!p.continuous_time) return;
    // Time rows come after the fixed points.
    const int to = TimeOffset(p, camera);
    s->block<2, 2>(to, to) += ut;
    s->block<2, kNumCameraParams>(to, co) += tc;
    if (fp_offset >= 0) s->block<2, 3>(to, fp_offset) += tf;
  }
};

// L with L L^T = V^-1 (a pseudo-inverse: eigenvalues below 1e-12 of the largest are dropped).
template <int N>
Eigen::Matrix<double, N, N> InverseSqrt(const Eigen::Matrix<double, N, N>& v) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> eig(v);
  Eigen::Matrix<double, N, N> l = Eigen::Matrix<double, N, N>::Zero();
  const double vmax = eig.eigenvalues().maxCoeff();
  for (int k = 0; k < N; ++k) {
    const double lambda = eig.eigenvalues()[k];
    if (lambda > 1e-12 * vmax && lambda > 0.0) {
      l.col(k) = eig.eigenvectors().col(k) / std::sqrt(lambda);
    }
  }
  return l;
}

void AccumulateInstants(const BundleProblem& p, const std::vector<std::vector<int>>& by_instant,
                        int begin, int end, Eigen::MatrixXd* s, double* sum_sq) {
  const int nc = static_cast<int>(p.cameras.size());
  std::vector<View> views;
  std::vector<int> view_of_camera(nc, -1);
  constexpr int kBatch = 64;
  Eigen::MatrixXd z =
      Eigen::MatrixXd::Zero(s->rows(), (p.AnyFree() ? kMaxInstantParams : 2) * kBatch);
  int used_cols = 0;
  auto flush = [&]() {
    if (used_cols == 0) return;
    s->selfadjointView<Eigen::Lower>().rankUpdate(z.leftCols(used_cols), -1.0);
    z.leftCols(used_cols).setZero();
    used_cols = 0;
  };
  for (int i = begin; i < end; ++i) {
    const std::vector<int>& obs_list = by_instant[i];
    if (obs_list.empty()) continue;
    const BundleInstant& in = p.instants[i];
    const bool free_wand = p.IsFree(in.hanging);
    const int ne = free_wand ? kMaxInstantParams : 2;  // Eliminated parameters.
    const int fp_offset = free_wand ? -1 : kNumCameraParams * nc + 3 * in.hanging;
    Eigen::Vector3d b1, b2;
    TangentBasis(in.direction, &b1, &b2);
    Eigen::Matrix<double, 3, 2> tangent;
    tangent << b1, b2;
    Eigen::Matrix<double, kMaxInstantParams, kMaxInstantParams> v;
    v.setZero();
    Eigen::Matrix<double, 3, kMaxInstantParams> w_fp;
    w_fp.setZero();
    Eigen::Matrix3d u_fp = Eigen::Matrix3d::Zero();
    views.clear();
    for (int j : obs_list) {
      const BundleObservation& o = p.observations[j];
      const BundleCamera& cam = p.cameras[o.camera];
      const double d = p.bead_distances_m[o.bead];
      const Eigen::Vector3d bead = p.OriginAt(o) + d * p.DirectionAt(o);
      const Eigen::Matrix3d r = cam.cam_from_world.RotationMatrix();
      const Eigen::Vector3d rotated = r * bead;
      const Eigen::Vector3d x_cam = rotated + cam.cam_from_world.translation;
      const auto intr = cam.intrinsics.IntrinsicParams();
      double pixel[2];
      Eigen::Matrix<double, 2, 5, Eigen::RowMajor> d_intr, d_dist;
      Eigen::Matrix<double, 2, 3, Eigen::RowMajor> d_point;
      if (!ProjectWithJacobians(intr.data(), cam.intrinsics.dist.data(), x_cam.data(), pixel,
                                &d_intr, &d_dist, &d_point)) {
        continue;
      }
      *sum_sq += (Eigen::Vector2d(pixel[0], pixel[1]) - o.uv).squaredNorm();
      Eigen::Matrix<double, 2, kNumCameraParams> j_cam;
      j_cam.block<2, 5>(0, kParamFx) = d_intr;
      j_cam.block<2, 5>(0, kParamK1) = d_dist;
      j_cam.block<2, 3>(0, kParamRx) = -d_point * CrossProductMatrix(rotated);
      j_cam.block<2, 3>(0, kParamTx) = d_point;
      const Eigen::Matrix<double, 2, 3> j_fp = d_point * r;
      Mat2xE j_e;
      Eigen::Matrix2d j_time;
      DirectionAndTimeJacobians(p, o, j_fp, tangent, &j_e, &j_time);
      v += j_e.transpose() * j_e;
      w_fp += j_fp.transpose() * j_e;
      u_fp += j_fp.transpose() * j_fp;
      int& vi = view_of_camera[o.camera];
      if (vi < 0) {
        vi = static_cast<int>(views.size());
        views.push_back({o.camera, Mat16xE::Zero(), Mat16::Zero(),
                         Eigen::Matrix<double, 3, kNumCameraParams>::Zero(), Mat2xE::Zero(),
                         Eigen::Matrix2d::Zero(),
                         Eigen::Matrix<double, 2, kNumCameraParams>::Zero(),
                         Eigen::Matrix<double, 2, 3>::Zero()});
      }
      View& view = views[vi];
      view.w.noalias() += j_cam.transpose() * j_e;
      view.u.noalias() += j_cam.transpose() * j_cam;
      view.c.noalias() += j_fp.transpose() * j_cam;
      if (p.continuous_time) {
        view.wt.noalias() += j_time.transpose() * j_e;
        view.ut.noalias() += j_time.transpose() * j_time;
        view.tc.noalias() += j_time.transpose() * j_cam;
        view.tf.noalias() += j_time.transpose() * j_fp;
      }
    }
    for (const View& view : views) view.AddTo(p, fp_offset, s);
    if (fp_offset >= 0) s->block<3, 3>(fp_offset, fp_offset) += u_fp;
    // Eliminate the direction (and a wand's origin): S -= W V^-1 W^T = Z Z^T with Z = W L,
    // V^-1 = L L^T (a pseudo-inverse when V is singular). The Z of many instants are stacked and
    // applied in one symmetric rank-k update, which runs at matrix-multiply speed.
    if (used_cols + ne > z.cols()) flush();
    const int col = used_cols;
    if (free_wand) {
      const Eigen::Matrix<double, kMaxInstantParams, kMaxInstantParams> l = InverseSqrt(v);
      for (const View& view : views) {
        z.block<kNumCameraParams, kMaxInstantParams>(kNumCameraParams * view.camera, col) =
            view.w * l;
        if (p.continuous_time) {
          z.block<2, kMaxInstantParams>(TimeOffset(p, view.camera), col) = view.wt * l;
        }
      }
    } else {
      const Eigen::Matrix2d l = InverseSqrt(Eigen::Matrix2d(v.topLeftCorner<2, 2>()));
      z.block<3, 2>(fp_offset, col) = w_fp.leftCols<2>() * l;
      for (const View& view : views) {
        z.block<kNumCameraParams, 2>(kNumCameraParams * view.camera, col) =
            view.w.leftCols<2>() * l;
        if (p.continuous_time) {
          z.block<2, 2>(TimeOffset(p, view.camera), col) = view.wt.leftCols<2>() * l;
        }
      }
    }
    used_cols += ne;
    if (used_cols == z.cols()) flush();
    for (const View& view : views) view_of_camera[view.camera] = -1;
  }
  flush();
}

// The inlier observations of active cameras grouped by instant, and how many beads and instants
// they hold.
struct InlierViews {
  std::vector<std::vector<int>> by_instant;
  std::vector<char> camera_used, hanging_used;
  int num_beads = 0;
  int num_instants = 0;
  int num_wand_instants = 0;  // Of a free wand (5 eliminated parameters, not 2).

  explicit InlierViews(const BundleProblem& problem)
      : by_instant(problem.instants.size()),
        camera_used(problem.cameras.size(), 0),
        hanging_used(problem.fixed_points.size(), 0) {
    for (size_t j = 0; j < problem.observations.size(); ++j) {
      const BundleObservation& o = problem.observations[j];
      if (!o.inlier || !problem.cameras[o.camera].active) continue;
      by_instant[o.instant].push_back(static_cast<int>(j));
      camera_used[o.camera] = 1;
      if (!problem.InstantIsFree(o.instant)) hanging_used[problem.instants[o.instant].hanging] = 1;
      ++num_beads;
    }
    for (size_t i = 0; i < by_instant.size(); ++i) {
      if (by_instant[i].empty()) continue;
      ++num_instants;
      if (problem.InstantIsFree(static_cast<int>(i))) ++num_wand_instants;
    }
  }
};

// Numbers the free parameters (camera_index, fixed_point_index of `out`) of the cameras and
// hangings with inliers; returns how many there are.
int NumberFreeParameters(const BundleParameterization& par, const BundleProblem& problem,
                         const InlierViews& views, NetworkCovariance* out) {
  const int nc = static_cast<int>(views.camera_used.size());
  out->camera_index.assign(nc, {});
  int n = 0;
  for (int c = 0; c < nc; ++c) {
    out->camera_index[c].fill(-1);
    if (!views.camera_used[c]) continue;
    auto& idx = out->camera_index[c];
    if (par.estimate_intrinsics) {
      for (int k : {kParamFx, kParamFy, kParamCx, kParamCy}) idx[k] = n++;
    }
    if (par.estimate_skew) idx[kParamSkew] = n++;
    for (int k = 0; k < 5; ++k) {
      if (par.estimate_distortion[k]) idx[kParamK1 + k] = n++;
    }
    if (c != par.gauge_camera) {
      for (int k = kParamRx; k <= kParamTz; ++k) idx[k] = n++;
    }
  }
  out->fixed_point_index.assign(views.hanging_used.size(), {-1, -1, -1});
  for (size_t h = 0; h < views.hanging_used.size(); ++h) {
    if (!views.hanging_used[h]) continue;
    for (int k = 0; k < 3; ++k) out->fixed_point_index[h][k] = n++;
  }
  out->time_index.assign(nc, {-1, -1});
  for (int c = 0; c < nc && problem.continuous_time; ++c) {
    if (!views.camera_used[c]) continue;
    const BundleCamera& cam = problem.cameras[c];
    if (cam.estimate_time_offset) out->time_index[c][kParamTimeOffset] = n++;
    if (cam.estimate_line_delay) out->time_index[c][kParamLineDelay] = n++;
  }
  return n;
}

// The information of every parameter in the full layout (see AccumulateInstants), summed per
// chunk of instants in parallel, and the sum of squared residuals.
struct FullInformation {
  Eigen::MatrixXd matrix;  // Symmetric.
  double sum_sq = 0.0;
};

FullInformation AccumulateInformation(const BundleProblem& problem, const InlierViews& views,
                                      int num_threads) {
  const int ni = static_cast<int>(problem.instants.size());
  const int n_full = FullLayoutSize(problem);
  // One chunk of instants per thread, summed per chunk: the sum depends on the thread count
  // (as any parallel sum does), never on the schedule.
  const int threads = NumChunks(ni, num_threads, 64);
  std::vector<Eigen::MatrixXd> partial(threads, Eigen::MatrixXd::Zero(n_full, n_full));
  std::vector<double> partial_sq(threads, 0.0);
  ParallelForChunks(ni, threads, [&](int t, int begin, int end) {
    AccumulateInstants(problem, views.by_instant, begin, end, &partial[t], &partial_sq[t]);
  });
  for (int t = 1; t < threads; ++t) partial[0] += partial[t];
  FullInformation info;
  for (double x : partial_sq) info.sum_sq += x;
  info.matrix = partial[0].selfadjointView<Eigen::Lower>();
  return info;
}

// What the free parameter with a given index is: parameter `param` (CameraParam) of `camera`,
// or (camera -1) coordinate `param` of the fixed point of `hanging`.
struct ParameterOwner {
  int camera = -1;
  int hanging = -1;
  int param = 0;
  int full_index = 0;  // In the full layout.
};

std::vector<ParameterOwner> ParameterOwners(const BundleProblem& problem,
                                            const NetworkCovariance& out, int n) {
  const int nc = static_cast<int>(out.camera_index.size());
  std::vector<ParameterOwner> owners(n);
  for (int c = 0; c < nc; ++c) {
    for (int k = 0; k < kNumCameraParams; ++k) {
      const int a = out.camera_index[c][k];
      if (a >= 0) owners[a] = {c, -1, k, kNumCameraParams * c + k};
    }
  }
  for (size_t h = 0; h < out.fixed_point_index.size(); ++h) {
    for (int k = 0; k < 3; ++k) {
      const int a = out.fixed_point_index[h][k];
      if (a >= 0) {
        owners[a] = {-1, static_cast<int>(h), k,
                     kNumCameraParams * nc + 3 * static_cast<int>(h) + k};
      }
    }
  }
  for (int c = 0; c < static_cast<int>(out.time_index.size()); ++c) {
    for (int k = 0; k < kNumTimeParams; ++k) {
      const int a = out.time_index[c][k];
      if (a >= 0) owners[a] = {c, -1, kNumCameraParams + k, TimeOffset(problem, c) + k};
    }
  }
  return owners;
}

// The noise level: the given one, or the one the residuals show.
NetworkStatusOr<double> NoiseLevel(const NetworkCovarianceOptions& options,
                                   const NetworkCovariance& out, double sum_sq) {
  if (options.sigma_px > 0.0) return options.sigma_px;
  const int dof = out.num_residuals - out.num_parameters;
  if (dof <= 0) {
    return NetworkFailure{
        NetworkFailureKind::kUndetermined, -1,
        FailedPrecondition("covariance: " + std::to_string(out.num_residuals) + " residuals for " +
                           std::to_string(out.num_parameters) +
                           " parameters leave no degree of freedom to estimate the noise")};
  }
  return std::sqrt(sum_sq / dof);
}

// The first parameter that no observation constrains (a zero diagonal), as a failure naming it.
NetworkFailure UnconstrainedParameter(const Eigen::VectorXd& scale,
                                      const std::vector<ParameterOwner>& owners,
                                      const std::vector<std::string>& names) {
  for (int a = 0; a < scale.size(); ++a) {
    if (scale[a] != 0.0) continue;
    if (owners[a].camera < 0) {
      return NetworkFailure{
          NetworkFailureKind::kUndetermined, -1,
          FailedPrecondition("covariance: the data do not constrain a fixed point")};
    }
    const int c = owners[a].camera;
    return NetworkFailure{NetworkFailureKind::kCameraUndetermined, c,
                          FailedPrecondition("covariance: the data do not constrain " +
                                             std::string(CameraParamName(owners[a].param)) +
                                             " of camera " + QuotedCameraName(names, c))};
  }
  return NetworkFailure();
}

// The undetermined combination (the eigenvector of the smallest eigenvalue) as a failure naming
// its largest terms, at most four; its camera is that of the first camera parameter named.
NetworkFailure UndeterminedCombination(const Eigen::VectorXd& null, double relative_eigenvalue,
                                       const std::vector<ParameterOwner>& owners,
                                       const std::vector<std::string>& names) {
  const int n = static_cast<int>(null.size());
  std::vector<std::pair<double, int>> weight;
  weight.reserve(static_cast<size_t>(n));
  for (int a = 0; a < n; ++a) weight.push_back({std::abs(null[a]), a});
  std::sort(weight.rbegin(), weight.rend());
  std::ostringstream terms;
  int first_camera = -1;
  for (int q = 0; q < std::min(n, 4); ++q) {
    if (weight[q].first < 0.1) break;
    const ParameterOwner& owner = owners[weight[q].second];
    terms << (q ? ", " : "");
    if (owner.camera < 0) {
      terms << "a fixed point coordinate";
      continue;
    }
    terms << CameraParamName(owner.param) << " of camera " << QuotedCameraName(names, owner.camera);
    if (first_camera < 0) first_camera = owner.camera;
  }
  return NetworkFailure{
      first_camera >= 0 ? NetworkFailureKind::kCameraUndetermined
                        : NetworkFailureKind::kUndetermined,
      first_camera,
      FailedPrecondition(
          "covariance: the data do not determine the parameters (relative eigenvalue " +
          std::to_string(relative_eigenvalue) + "); the undetermined combination involves " +
          terms.str())};
}

// Inverts the information `s` (free parameters) through the eigen-decomposition of its
// Jacobi-scaled form, refusing combinations the data do not determine; fills `out`'s
// covariance, information and condition number.
NetworkFailure InvertInformation(const Eigen::MatrixXd& s, double sigma_px,
                                 const NetworkCovarianceOptions& options,
                                 const std::vector<ParameterOwner>& owners,
                                 NetworkCovariance* out) {
  const int n = static_cast<int>(s.rows());
  const double inv_var = 1.0 / (sigma_px * sigma_px);
  Eigen::VectorXd scale(n);
  for (int a = 0; a < n; ++a) scale[a] = s(a, a) > 0.0 ? 1.0 / std::sqrt(s(a, a)) : 0.0;
  NetworkFailure unconstrained = UnconstrainedParameter(scale, owners, options.camera_names);
  if (!unconstrained.ok()) return unconstrained;
  const Eigen::MatrixXd scaled = scale.asDiagonal() * s * scale.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(scaled);
  if (eig.info() != Eigen::Success) {
    return NetworkFailure::FromStatus(Internal("covariance: eigen-decomposition failed"));
  }
  const double lmin = eig.eigenvalues()[0], lmax = eig.eigenvalues()[n - 1];
  out->condition_number = lmin > 0.0 ? lmax / lmin : std::numeric_limits<double>::infinity();
  if (!(lmin > options.min_relative_eigenvalue * lmax)) {
    return UndeterminedCombination(eig.eigenvectors().col(0), lmin / lmax, owners,
                                   options.camera_names);
  }
  const Eigen::MatrixXd scaled_inv = eig.eigenvectors() *
                                     eig.eigenvalues().cwiseInverse().asDiagonal() *
                                     eig.eigenvectors().transpose();
  out->information = s * inv_var;
  out->covariance = scale.asDiagonal() * scaled_inv * scale.asDiagonal() / inv_var;
  return NetworkFailure();
}

}  // namespace

const char* CameraParamName(int param) {
  static const char* const kPoseNames[6] = {"rx", "ry", "rz", "tx", "ty", "tz"};
  if (param == kNumCameraParams + kParamTimeOffset) return "time_offset";
  if (param == kNumCameraParams + kParamLineDelay) return "line_delay";
  if (param < 0 || param >= kNumCameraParams) return "?";
  if (param < kNumIntrinsicParams) return kIntrinsicParamNames[param];
  param -= kNumIntrinsicParams;
  if (param < kNumDistortionParams) return kDistortionParamNames[param];
  return kPoseNames[param - kNumDistortionParams];
}

Status NetworkCovarianceOptions::Check(int num_cameras) const {
  PLUMB_RETURN_IF_ERROR(parameterization.Check(num_cameras));
  if (!(sigma_px >= 0.0) || !std::isfinite(sigma_px)) {
    return InvalidArgument("NetworkCovarianceOptions.sigma_px must be >= 0");
  }
  if (!(min_relative_eigenvalue > 0.0) || !(min_relative_eigenvalue < 1.0)) {
    return InvalidArgument("NetworkCovarianceOptions.min_relative_eigenvalue must be in (0, 1)");
  }
  if (num_threads < 0) return InvalidArgument("NetworkCovarianceOptions.num_threads must be >= 0");
  return Status::Ok();
}

double NetworkCovariance::StdDev(int camera, int param) const {
  const int g = camera_index[camera][param];
  return g < 0 ? 0.0 : std::sqrt(std::max(0.0, covariance(g, g)));
}

double NetworkCovariance::TimeStdDev(int camera, int param) const {
  if (camera < 0 || camera >= static_cast<int>(time_index.size())) return 0.0;
  const int g = time_index[camera][param];
  return g < 0 ? 0.0 : std::sqrt(std::max(0.0, covariance(g, g)));
}

Eigen::Matrix<double, kNumCameraParams, kNumCameraParams> NetworkCovariance::CameraCovariance(
    int camera) const {
  Eigen::Matrix<double, kNumCameraParams, kNumCameraParams> c;
  c.setZero();
  for (int a = 0; a < kNumCameraParams; ++a) {
    for (int b = 0; b < kNumCameraParams; ++b) {
      const int ga = camera_index[camera][a], gb = camera_index[camera][b];
      if (ga >= 0 && gb >= 0) c(a, b) = covariance(ga, gb);
    }
  }
  return c;
}

Eigen::Matrix<double, 6, 6> NetworkCovariance::PoseCovariance(int camera) const {
  return CameraCovariance(camera).block<6, 6>(kParamRx, kParamRx);
}

Eigen::Matrix3d NetworkCovariance::FixedPointCovariance(int hanging) const {
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      const int ga = fixed_point_index[hanging][a], gb = fixed_point_index[hanging][b];
      if (ga >= 0 && gb >= 0) c(a, b) = covariance(ga, gb);
    }
  }
  return c;
}

Eigen::MatrixXd FullLayoutInformation(const BundleProblem& problem, int num_threads) {
  return AccumulateInformation(problem, InlierViews(problem), num_threads).matrix;
}

NetworkStatusOr<NetworkCovariance> ComputeNetworkCovariance(
    const BundleProblem& problem, const NetworkCovarianceOptions& options) {
  PLUMB_RETURN_IF_ERROR(problem.Check());
  PLUMB_RETURN_IF_ERROR(options.Check(static_cast<int>(problem.cameras.size())));
  const InlierViews views(problem);
  if (views.num_beads == 0) {
    return NetworkFailure{NetworkFailureKind::kUndetermined, -1,
                          FailedPrecondition("covariance: no inlier observation")};
  }
  NetworkCovariance out;
  const int n = NumberFreeParameters(options.parameterization, problem, views, &out);
  out.num_residuals = 2 * views.num_beads;
  out.num_parameters = n + 2 * views.num_instants + 3 * views.num_wand_instants;
  if (n == 0) {
    return NetworkFailure{NetworkFailureKind::kUndetermined, -1,
                          FailedPrecondition("covariance: no free parameter")};
  }

  // Accumulate in parallel over instants in the full layout, then keep the free parameters.
  const FullInformation full = AccumulateInformation(problem, views, options.num_threads);
  const std::vector<ParameterOwner> owners = ParameterOwners(problem, out, n);
  Eigen::MatrixXd s(n, n);
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) s(a, b) = full.matrix(owners[a].full_index, owners[b].full_index);
  }
  NetworkStatusOr<double> sigma = NoiseLevel(options, out, full.sum_sq);
  if (!sigma.ok()) return sigma.failure();
  out.sigma_px = *sigma;
  NetworkFailure failure = InvertInformation(s, out.sigma_px, options, owners, &out);
  if (!failure.ok()) return failure;
  return out;
}

}  // namespace plumb
