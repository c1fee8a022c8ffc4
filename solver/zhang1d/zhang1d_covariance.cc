// SPDX-License-Identifier: Apache-2.0
// The Schur-reduced covariance of the 1D calibration (see
// zhang1d_covariance.h).
#include "solver/zhang1d/zhang1d_covariance.h"

#include <ceres/ceres.h>
#include <ceres/sphere_manifold.h>
#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <array>
#include <cmath>
#include <memory>

#include "solver/math/information.h"
#include "solver/zhang1d/bead_reprojection.h"
#include "solver/zhang1d/string_reprojection_cost.h"

namespace plumb {
namespace {

using JacobianIntrinsics = Eigen::Matrix<double, 2, 5, Eigen::RowMajor>;
using Jacobian3 = Eigen::Matrix<double, 2, 3, Eigen::RowMajor>;

// The information of one instant. Only the camera block (intrinsics,
// distortion) and the instant's fixed point have Jacobians besides its
// direction: they are accumulated in a local block of at most 13 columns, from
// which the direction is eliminated.
class InstantInformation {
 public:
  using Local = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 13, 13>;

  InstantInformation(const Eigen::MatrixXd& intrinsics_basis,
                     const Eigen::MatrixXd& distortion_basis)
      : bi_(intrinsics_basis),
        bd_(distortion_basis),
        ni_(static_cast<int>(bi_.cols())),
        nd_(static_cast<int>(bd_.cols())),
        u_(ni_ + nd_ + 3, ni_ + nd_ + 3),
        w_(ni_ + nd_ + 3, 2),
        jl_(2, ni_ + nd_ + 3) {}

  // Starts an instant whose unit direction is `direction`.
  void Reset(const Eigen::Vector3d& direction) {
    sphere_.PlusJacobian(direction.data(), pj_.data());
    u_.setZero();
    w_.setZero();
    v_.setZero();
  }

  // The Jacobian rows of one bead (j_dist: null without distortion).
  void AddBead(const JacobianIntrinsics& j_intr, const JacobianIntrinsics* j_dist,
               const Jacobian3& j_fp, const Jacobian3& j_dir) {
    jl_.leftCols(ni_) = j_intr * bi_;
    if (nd_ > 0 && j_dist != nullptr) jl_.middleCols(ni_, nd_) = *j_dist * bd_;
    jl_.rightCols(3) = j_fp;
    const Eigen::Matrix2d jd = j_dir * pj_;
    u_.noalias() += jl_.transpose() * jl_;
    w_.noalias() += jl_.transpose() * jd;
    v_.noalias() += jd.transpose() * jd;
  }

  // U - W V^-1 W^T over [camera | fixed point]; a direction the beads do not
  // fix carries no information on the rest (then U alone).
  Local Reduced() const {
    Local reduced = u_;
    const Eigen::LDLT<Eigen::Matrix2d> v_ldlt(v_);
    if (v_ldlt.info() == Eigen::Success && v_.determinant() > 1e-12 * v_.squaredNorm()) {
      reduced.noalias() -= w_ * v_ldlt.solve(w_.transpose());
    }
    return reduced;
  }

 private:
  const Eigen::MatrixXd& bi_;
  const Eigen::MatrixXd& bd_;
  const int ni_;
  const int nd_;
  ceres::SphereManifold<3> sphere_;
  Eigen::Matrix<double, 3, 2, Eigen::RowMajor> pj_;
  Local u_;
  Eigen::Matrix<double, Eigen::Dynamic, 2, 0, 13, 2> w_;
  Eigen::Matrix2d v_ = Eigen::Matrix2d::Zero();
  Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, 13> jl_;
};

// What the instants' evaluations read, and buffers they reuse.
struct EvaluationContext {
  const Zhang1dInput& input;
  const Zhang1dState& state;
  const std::vector<std::vector<bool>>& inlier;
  std::array<double, kNumIntrinsicParams> intrinsics;
  std::array<double, kNumDistortionParams> distortion;
  std::vector<Eigen::Vector2d> px = {};
  std::vector<double> dist = {}, res = {}, jac_i = {}, jac_fp = {}, jac_dir = {};
};

Status BehindTheCamera(const StringObservation& o) {
  return FailedPrecondition("instant " + std::to_string(o.instant.value()) +
                            ": a bead is not in front of the camera");
}

// The inlier beads of instant i through the analytic per-instant cost (no
// distortion); the number of beads.
StatusOr<int> AddPinholeBeads(size_t i, const Eigen::Vector3d& fp, const Eigen::Vector3d& dir,
                              EvaluationContext* ctx, InstantInformation* info) {
  const StringObservation& o = ctx->input.observations[i];
  ctx->px.clear();
  ctx->dist.clear();
  for (size_t k = 0; k < o.beads.size(); ++k) {
    if (!ctx->inlier.empty() && !ctx->inlier[i][k]) continue;
    ctx->px.push_back(o.uv[k]);
    ctx->dist.push_back(ctx->input.string.bead_distances_m[o.beads[k]]);
  }
  const int beads = static_cast<int>(ctx->px.size());
  if (beads == 0) return 0;
  const StringReprojectionCost cost(ctx->px, ctx->dist);
  ctx->res.resize(2 * beads);
  ctx->jac_i.resize(2 * beads * 5);
  ctx->jac_fp.resize(2 * beads * 3);
  ctx->jac_dir.resize(2 * beads * 3);
  const double* blocks[] = {ctx->intrinsics.data(), fp.data(), dir.data()};
  double* jac[] = {ctx->jac_i.data(), ctx->jac_fp.data(), ctx->jac_dir.data()};
  if (!cost.Evaluate(blocks, ctx->res.data(), jac)) return BehindTheCamera(o);
  for (int b = 0; b < beads; ++b) {
    info->AddBead(Eigen::Map<const JacobianIntrinsics>(&ctx->jac_i[10 * b]), nullptr,
                  Eigen::Map<const Jacobian3>(&ctx->jac_fp[6 * b]),
                  Eigen::Map<const Jacobian3>(&ctx->jac_dir[6 * b]));
  }
  return beads;
}

// The inlier beads of instant i one by one through the autodiff cost with
// distortion.
StatusOr<int> AddDistortedBeads(size_t i, const Eigen::Vector3d& fp, const Eigen::Vector3d& dir,
                                const EvaluationContext& ctx, InstantInformation* info) {
  const StringObservation& o = ctx.input.observations[i];
  int beads = 0;
  for (size_t k = 0; k < o.beads.size(); ++k) {
    if (!ctx.inlier.empty() && !ctx.inlier[i][k]) continue;
    std::unique_ptr<ceres::CostFunction> cost(CreateBeadReprojectionCost(
        o.uv[k], ctx.input.string.bead_distances_m[o.beads[k]], true, false));
    JacobianIntrinsics j_intr, j_dist;
    Jacobian3 j_fp, j_dir;
    double residuals[2];
    const double* blocks[] = {ctx.intrinsics.data(), ctx.distortion.data(), fp.data(), dir.data()};
    double* jac[] = {j_intr.data(), j_dist.data(), j_fp.data(), j_dir.data()};
    if (!cost->Evaluate(blocks, residuals, jac)) return BehindTheCamera(o);
    info->AddBead(j_intr, &j_dist, j_fp, j_dir);
    ++beads;
  }
  return beads;
}

// The Schur-reduced information of [camera | fixed points] of every instant
// taken.
struct ReducedInformation {
  Eigen::MatrixXd matrix;
  int num_residuals = 0;
  int num_instants = 0;
};

StatusOr<ReducedInformation> AccumulateReducedInformation(
    const Zhang1dInput& input, const Zhang1dProblem& problem, const Zhang1dState& state,
    const Zhang1dParameterization& param, const std::vector<bool>& use,
    const std::vector<std::vector<bool>>& inlier) {
  const Eigen::MatrixXd bi = param.IntrinsicsBasis();
  const Eigen::MatrixXd bd = param.DistortionBasis();
  const int nc = static_cast<int>(bi.cols() + bd.cols());
  const int g = nc + 3 * static_cast<int>(problem.hangings.size());
  EvaluationContext ctx{input, state, inlier, state.intrinsics.IntrinsicParams(),
                        state.intrinsics.dist};
  ReducedInformation out;
  out.matrix = Eigen::MatrixXd::Zero(g, g);
  Eigen::MatrixXd& s = out.matrix;
  InstantInformation info(bi, bd);
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!problem.Takes(use, i)) continue;
    const int hi = problem.hanging_index[i];
    const Eigen::Vector3d& fp = state.fixed_points_in_cam[hi];
    const Eigen::Vector3d dir = state.directions_in_cam[i].normalized();
    info.Reset(dir);
    PLUMB_ASSIGN_OR_RETURN(const int beads, param.AnyDistortion()
                                                ? AddDistortedBeads(i, fp, dir, ctx, &info)
                                                : AddPinholeBeads(i, fp, dir, &ctx, &info));
    if (beads == 0) continue;
    out.num_residuals += 2 * beads;
    ++out.num_instants;
    // Scatter the local block [camera | fixed point hi] into the reduced
    // matrix.
    const InstantInformation::Local reduced = info.Reduced();
    const int fp_col = nc + 3 * hi;
    s.topLeftCorner(nc, nc) += reduced.topLeftCorner(nc, nc);
    s.block(0, fp_col, nc, 3) += reduced.topRightCorner(nc, 3);
    s.block(fp_col, 0, 3, nc) += reduced.bottomLeftCorner(3, nc);
    s.block(fp_col, fp_col, 3, 3) += reduced.bottomRightCorner(3, 3);
  }
  return out;
}

}  // namespace

Status ReducedCovarianceOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(parameterization.Check());
  if (!(sigma_px >= 0.0)) return InvalidArgument("sigma_px must be >= 0");
  return Status::Ok();
}

StatusOr<Zhang1dCovariance> ComputeReducedCovariance(const Zhang1dInput& input,
                                                     const Zhang1dProblem& problem,
                                                     const Zhang1dState& state,
                                                     const ReducedCovarianceOptions& options,
                                                     const std::vector<bool>& use,
                                                     const std::vector<std::vector<bool>>& inlier) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  if (state.fixed_points_in_cam.size() != problem.hangings.size() ||
      state.directions_in_cam.size() != input.observations.size()) {
    return InvalidArgument("the state does not match the observations");
  }
  const Zhang1dParameterization& param = options.parameterization;
  PLUMB_ASSIGN_OR_RETURN(const ReducedInformation info,
                         AccumulateReducedInformation(input, problem, state, param, use, inlier));
  const Eigen::MatrixXd bi = param.IntrinsicsBasis();
  const Eigen::MatrixXd bd = param.DistortionBasis();
  const int ni = static_cast<int>(bi.cols());
  const int nd = static_cast<int>(bd.cols());
  Zhang1dCovariance out;
  out.num_residuals = info.num_residuals;
  out.num_parameters = static_cast<int>(info.matrix.rows()) + 2 * info.num_instants;
  const InformationInverse inverse =
      InvertInformation(info.matrix, options.sigma_px * options.sigma_px,
                        /*min_reciprocal_condition=*/0.0);
  out.reciprocal_condition = inverse.reciprocal_condition;
  if (inverse.outcome == InformationInverse::Outcome::kNoInformation) {
    return FailedPrecondition(
        "a parameter has no information at all (a "
        "hanging or the camera is unobserved)");
  }
  if (inverse.outcome == InformationInverse::Outcome::kSingular) {
    return FailedPrecondition("the reduced information matrix is singular (reciprocal condition " +
                              fmt::format("{:.4g}", out.reciprocal_condition) + ")");
  }
  const Eigen::MatrixXd& cov = inverse.covariance;
  Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(IntrinsicsCovariance::kSize, ni + nd);
  basis.topLeftCorner(kNumIntrinsicParams, ni) = bi;
  if (nd > 0) basis.bottomRightCorner(kNumDistortionParams, nd) = bd;
  out.camera = IntrinsicsCovariance::FromMatrix(basis * cov.topLeftCorner(ni + nd, ni + nd) *
                                                basis.transpose());
  for (size_t h = 0; h < problem.hangings.size(); ++h) {
    const int col = ni + nd + 3 * static_cast<int>(h);
    out.fixed_point_covariance.push_back(cov.block<3, 3>(col, col));
  }
  return out;
}

}  // namespace plumb
