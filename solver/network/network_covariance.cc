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
using Mat16x2 = Eigen::Matrix<double, kNumCameraParams, 2>;

// Accumulates, for the instants [begin, end), the information of all 16 parameters of every
// camera and the 3 of every fixed point (the "full" layout: camera c at 16 c, hanging h at
// 16 nc + 3 h) with the directions eliminated, into the lower triangle of `s`.
void AccumulateInstants(const BundleProblem& p, const std::vector<std::vector<int>>& by_instant,
                        int begin, int end, Eigen::MatrixXd* s, double* sum_sq) {
  const int nc = static_cast<int>(p.cameras.size());
  struct View {
    int camera;
    Mat16x2 w;                                     // J_cam^T J_e
    Mat16 u;                                       // J_cam^T J_cam
    Eigen::Matrix<double, 3, kNumCameraParams> c;  // J_fp^T J_cam
  };
  std::vector<View> views;
  std::vector<int> view_of_camera(nc, -1);
  constexpr int kBatch = 64;
  Eigen::MatrixXd z = Eigen::MatrixXd::Zero(s->rows(), 2 * kBatch);
  int batch_used = 0;
  auto flush = [&]() {
    if (batch_used == 0) return;
    s->selfadjointView<Eigen::Lower>().rankUpdate(z.leftCols(2 * batch_used), -1.0);
    z.leftCols(2 * batch_used).setZero();
    batch_used = 0;
  };
  for (int i = begin; i < end; ++i) {
    const std::vector<int>& obs_list = by_instant[i];
    if (obs_list.empty()) continue;
    const BundleInstant& in = p.instants[i];
    const int fp_offset = kNumCameraParams * nc + 3 * in.hanging;
    const Eigen::Vector3d& fp = p.fixed_points[in.hanging];
    Eigen::Vector3d b1, b2;
    TangentBasis(in.direction, &b1, &b2);
    Eigen::Matrix<double, 3, 2> tangent;
    tangent << b1, b2;
    Eigen::Matrix2d v = Eigen::Matrix2d::Zero();
    Eigen::Matrix<double, 3, 2> w_fp = Eigen::Matrix<double, 3, 2>::Zero();
    Eigen::Matrix3d u_fp = Eigen::Matrix3d::Zero();
    views.clear();
    for (int j : obs_list) {
      const BundleObservation& o = p.observations[j];
      const BundleCamera& cam = p.cameras[o.camera];
      const double d = p.bead_distances_m[o.bead];
      const Eigen::Vector3d bead = fp + d * in.direction;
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
      const Eigen::Matrix2d j_e = d * j_fp * tangent;
      v += j_e.transpose() * j_e;
      w_fp += j_fp.transpose() * j_e;
      u_fp += j_fp.transpose() * j_fp;
      int& vi = view_of_camera[o.camera];
      if (vi < 0) {
        vi = static_cast<int>(views.size());
        views.push_back({o.camera, Mat16x2::Zero(), Mat16::Zero(),
                         Eigen::Matrix<double, 3, kNumCameraParams>::Zero()});
      }
      View& view = views[vi];
      view.w.noalias() += j_cam.transpose() * j_e;
      view.u.noalias() += j_cam.transpose() * j_cam;
      view.c.noalias() += j_fp.transpose() * j_cam;
    }
    for (const View& view : views) {
      const int co = kNumCameraParams * view.camera;
      s->block<kNumCameraParams, kNumCameraParams>(co, co) += view.u;
      // Fixed point rows come after every camera: the lower triangle holds (fp, camera).
      s->block<3, kNumCameraParams>(fp_offset, co) += view.c;
    }
    s->block<3, 3>(fp_offset, fp_offset) += u_fp;
    // Eliminate the direction: S -= W V^-1 W^T = Z Z^T with Z = W L, V^-1 = L L^T (a
    // pseudo-inverse when V is singular). The Z of many instants are stacked and applied in one
    // symmetric rank-k update, which runs at matrix-multiply speed.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(v);
    Eigen::Matrix2d l = Eigen::Matrix2d::Zero();
    const double vmax = eig.eigenvalues().maxCoeff();
    for (int k = 0; k < 2; ++k) {
      const double lambda = eig.eigenvalues()[k];
      if (lambda > 1e-12 * vmax && lambda > 0.0) {
        l.col(k) = eig.eigenvectors().col(k) / std::sqrt(lambda);
      }
    }
    const int col = 2 * batch_used;
    z.block<3, 2>(fp_offset, col) = w_fp * l;
    for (const View& view : views) {
      z.block<kNumCameraParams, 2>(kNumCameraParams * view.camera, col) = view.w * l;
    }
    if (++batch_used == kBatch) flush();
    for (const View& view : views) view_of_camera[view.camera] = -1;
  }
  flush();
}

}  // namespace

const char* CameraParamName(int param) {
  static const char* const kPoseNames[6] = {"rx", "ry", "rz", "tx", "ty", "tz"};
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

NetworkStatusOr<NetworkCovariance> ComputeNetworkCovariance(
    const BundleProblem& problem, const NetworkCovarianceOptions& options) {
  PLUMB_RETURN_IF_ERROR(problem.Check());
  const int nc = static_cast<int>(problem.cameras.size());
  PLUMB_RETURN_IF_ERROR(options.Check(nc));
  const BundleParameterization& par = options.parameterization;
  auto camera_name = [&](int c) {
    return c < static_cast<int>(options.camera_names.size()) ? "'" + options.camera_names[c] + "'"
                                                             : std::to_string(c);
  };

  // Which cameras, hangings and instants carry inlier observations.
  std::vector<std::vector<int>> by_instant(problem.instants.size());
  std::vector<char> camera_used(nc, 0), hanging_used(problem.fixed_points.size(), 0);
  int num_beads = 0;
  for (size_t j = 0; j < problem.observations.size(); ++j) {
    const BundleObservation& o = problem.observations[j];
    if (!o.inlier || !problem.cameras[o.camera].active) continue;
    by_instant[o.instant].push_back(static_cast<int>(j));
    camera_used[o.camera] = 1;
    hanging_used[problem.instants[o.instant].hanging] = 1;
    ++num_beads;
  }
  if (num_beads == 0) {
    return NetworkFailure{NetworkFailureKind::kUndetermined, -1,
                          FailedPrecondition("covariance: no inlier observation")};
  }

  NetworkCovariance out;
  out.camera_index.assign(nc, {});
  int n = 0;
  for (int c = 0; c < nc; ++c) {
    out.camera_index[c].fill(-1);
    if (!camera_used[c]) continue;
    auto& idx = out.camera_index[c];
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
  out.fixed_point_index.assign(problem.fixed_points.size(), {-1, -1, -1});
  for (size_t h = 0; h < problem.fixed_points.size(); ++h) {
    if (!hanging_used[h]) continue;
    for (int k = 0; k < 3; ++k) out.fixed_point_index[h][k] = n++;
  }
  int num_instants = 0;
  for (const auto& list : by_instant) num_instants += list.empty() ? 0 : 1;
  out.num_residuals = 2 * num_beads;
  out.num_parameters = n + 2 * num_instants;
  if (n == 0) {
    return NetworkFailure{NetworkFailureKind::kUndetermined, -1,
                          FailedPrecondition("covariance: no free parameter")};
  }

  // Accumulate in parallel over instants in the full layout, then keep the free parameters.
  const int ni = static_cast<int>(problem.instants.size());
  const int n_full = kNumCameraParams * nc + 3 * static_cast<int>(problem.fixed_points.size());
  // One chunk of instants per thread, summed per chunk: the sum depends on the thread count
  // (as any parallel sum does), never on the schedule.
  const int threads = std::max(1, std::min(ResolveNumThreads(options.num_threads), ni / 64 + 1));
  std::vector<Eigen::MatrixXd> partial(threads, Eigen::MatrixXd::Zero(n_full, n_full));
  std::vector<double> partial_sq(threads, 0.0);
  ParallelFor(threads, threads, [&](int t) {
    AccumulateInstants(problem, by_instant, ChunkBegin(ni, t, threads),
                       ChunkBegin(ni, t + 1, threads), &partial[t], &partial_sq[t]);
  });
  for (int t = 1; t < threads; ++t) partial[0] += partial[t];
  double sum_sq = 0.0;
  for (double x : partial_sq) sum_sq += x;
  const Eigen::MatrixXd full = partial[0].selfadjointView<Eigen::Lower>();
  std::vector<int> full_index(n, -1);
  for (int c = 0; c < nc; ++c) {
    for (int k = 0; k < kNumCameraParams; ++k) {
      if (out.camera_index[c][k] >= 0)
        full_index[out.camera_index[c][k]] = kNumCameraParams * c + k;
    }
  }
  for (size_t h = 0; h < problem.fixed_points.size(); ++h) {
    for (int k = 0; k < 3; ++k) {
      if (out.fixed_point_index[h][k] >= 0) {
        full_index[out.fixed_point_index[h][k]] =
            kNumCameraParams * nc + 3 * static_cast<int>(h) + k;
      }
    }
  }
  Eigen::MatrixXd s(n, n);
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) s(a, b) = full(full_index[a], full_index[b]);
  }

  if (options.sigma_px > 0.0) {
    out.sigma_px = options.sigma_px;
  } else {
    const int dof = out.num_residuals - out.num_parameters;
    if (dof <= 0) {
      return NetworkFailure{
          NetworkFailureKind::kUndetermined, -1,
          FailedPrecondition("covariance: " + std::to_string(out.num_residuals) +
                             " residuals for " + std::to_string(out.num_parameters) +
                             " parameters leave no degree of freedom to estimate the noise")};
    }
    out.sigma_px = std::sqrt(sum_sq / dof);
  }
  const double inv_var = 1.0 / (out.sigma_px * out.sigma_px);

  // Jacobi scaling, eigen-decomposition, refusal of undetermined combinations.
  Eigen::VectorXd scale(n);
  for (int a = 0; a < n; ++a) scale[a] = s(a, a) > 0.0 ? 1.0 / std::sqrt(s(a, a)) : 0.0;
  for (int a = 0; a < n; ++a) {
    if (scale[a] == 0.0) {
      // Find the name of the parameter.
      for (int c = 0; c < nc; ++c) {
        for (int k = 0; k < kNumCameraParams; ++k) {
          if (out.camera_index[c][k] == a) {
            return NetworkFailure{NetworkFailureKind::kCameraUndetermined, c,
                                  FailedPrecondition("covariance: the data do not constrain " +
                                                     std::string(CameraParamName(k)) +
                                                     " of camera " + camera_name(c))};
          }
        }
      }
      return NetworkFailure{
          NetworkFailureKind::kUndetermined, -1,
          FailedPrecondition("covariance: the data do not constrain a fixed point")};
    }
  }
  const Eigen::MatrixXd scaled = scale.asDiagonal() * s * scale.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(scaled);
  if (eig.info() != Eigen::Success) return Internal("covariance: eigen-decomposition failed");
  const double lmin = eig.eigenvalues()[0], lmax = eig.eigenvalues()[n - 1];
  out.condition_number = lmin > 0.0 ? lmax / lmin : std::numeric_limits<double>::infinity();
  if (!(lmin > options.min_relative_eigenvalue * lmax)) {
    // Name the parameters that dominate the undetermined combination.
    const Eigen::VectorXd null = eig.eigenvectors().col(0);
    std::vector<std::pair<double, int>> weight;
    for (int a = 0; a < n; ++a) weight.push_back({std::abs(null[a]), a});
    std::sort(weight.rbegin(), weight.rend());
    std::ostringstream names;
    int first_camera = -1;  // The camera of the first camera parameter named.
    for (int q = 0; q < std::min(n, 4); ++q) {
      const int a = weight[q].second;
      if (weight[q].first < 0.1) break;
      bool found = false;
      for (int c = 0; c < nc && !found; ++c) {
        for (int k = 0; k < kNumCameraParams; ++k) {
          if (out.camera_index[c][k] == a) {
            names << (q ? ", " : "") << CameraParamName(k) << " of camera " << camera_name(c);
            if (first_camera < 0) first_camera = c;
            found = true;
            break;
          }
        }
      }
      if (!found) names << (q ? ", " : "") << "a fixed point coordinate";
    }
    return NetworkFailure{
        first_camera >= 0 ? NetworkFailureKind::kCameraUndetermined
                          : NetworkFailureKind::kUndetermined,
        first_camera,
        FailedPrecondition(
            "covariance: the data do not determine the parameters (relative eigenvalue " +
            std::to_string(lmin / lmax) + "); the undetermined combination involves " +
            names.str())};
  }
  const Eigen::MatrixXd scaled_inv = eig.eigenvectors() *
                                     eig.eigenvalues().cwiseInverse().asDiagonal() *
                                     eig.eigenvectors().transpose();
  out.information = s * inv_var;
  out.covariance = scale.asDiagonal() * scaled_inv * scale.asDiagonal() / inv_var;
  return out;
}

}  // namespace plumb
