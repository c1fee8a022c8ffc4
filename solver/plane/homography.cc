// SPDX-License-Identifier: Apache-2.0
// Normalized DLT and ML refinement of a plane-to-image homography (seed appendix 2.8).
#include "solver/plane/homography.h"

#include <ceres/ceres.h>
#include <ceres/sphere_manifold.h>

#include <Eigen/LU>
#include <cmath>

#include "solver/math/geometry.h"

namespace plumb {
namespace {

// The 2n x 9 system L x = 0 of appendix 2.8 (x = the rows of H stacked): each correspondence
// gives [M^T 0 -u M^T; 0 M^T -v M^T] x = 0 with M = (X, Y, 1).
Eigen::MatrixXd DltSystem(const std::vector<Eigen::Vector2d>& board,
                          const std::vector<Eigen::Vector2d>& image) {
  Eigen::MatrixXd l = Eigen::MatrixXd::Zero(2 * board.size(), 9);
  for (size_t i = 0; i < board.size(); ++i) {
    const Eigen::RowVector3d m(board[i].x(), board[i].y(), 1.0);
    l.block<1, 3>(2 * i, 0) = m;
    l.block<1, 3>(2 * i, 6) = -image[i].x() * m;
    l.block<1, 3>(2 * i + 1, 3) = m;
    l.block<1, 3>(2 * i + 1, 6) = -image[i].y() * m;
  }
  return l;
}

std::vector<Eigen::Vector2d> Transform(const Eigen::Matrix3d& t,
                                       const std::vector<Eigen::Vector2d>& points) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(points.size());
  for (const auto& p : points) out.push_back((t * p.homogeneous()).hnormalized());
  return out;
}

Eigen::Matrix3d Canonical(Eigen::Matrix3d h) {
  h /= h.norm();
  if (h(2, 2) < 0.0) h = -h;
  return h;
}

double SquaredError(const Eigen::Matrix3d& h, const std::vector<Eigen::Vector2d>& board,
                    const std::vector<Eigen::Vector2d>& image) {
  double sum = 0.0;
  for (size_t i = 0; i < board.size(); ++i) {
    sum += (ApplyHomography(h, board[i]) - image[i]).squaredNorm();
  }
  return sum;
}

Status ValidateInput(const std::vector<Eigen::Vector2d>& board,
                     const std::vector<Eigen::Vector2d>& image) {
  if (board.size() != image.size()) {
    return InvalidArgument("homography: " + std::to_string(board.size()) + " board points but " +
                           std::to_string(image.size()) + " image points");
  }
  if (board.size() < 4) {
    return InvalidArgument("homography: needs at least 4 correspondences, got " +
                           std::to_string(board.size()));
  }
  for (size_t i = 0; i < board.size(); ++i) {
    if (!board[i].allFinite() || !image[i].allFinite()) {
      return InvalidArgument("homography: correspondence " + std::to_string(i) + " is not finite");
    }
  }
  return Status::Ok();
}

// The ML refinement of `h` (appendix 2.8 with Lambda = sigma^2 I).
void Refine(const std::vector<Eigen::Vector2d>& board, const std::vector<Eigen::Vector2d>& image,
            const HomographyOptions& options, HomographyResult* result) {
  Eigen::Matrix<double, 9, 1> x;
  for (int r = 0; r < 3; ++r) x.segment<3>(3 * r) = result->image_from_board.row(r).transpose();
  ceres::Problem problem;
  for (size_t i = 0; i < board.size(); ++i) {
    problem.AddResidualBlock(HomographyReprojectionError::Create(board[i], image[i]), nullptr,
                             x.data());
  }
  problem.SetManifold(x.data(), new ceres::SphereManifold<9>());
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.gradient_tolerance = 1e-16;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  result->summary.iterations = static_cast<int>(summary.iterations.size()) - 1;
  if (!summary.IsSolutionUsable()) {
    result->summary.message = "the DLT homography (refinement failed: " + summary.message + ")";
    return;
  }
  Eigen::Matrix3d h;
  for (int r = 0; r < 3; ++r) h.row(r) = x.segment<3>(3 * r).transpose();
  result->image_from_board = Canonical(h);
  result->summary.final_cost = summary.final_cost;
}

}  // namespace

Status HomographyOptions::Check() const {
  if (max_iterations < 0) return InvalidArgument("homography.max_iterations must be >= 0");
  if (!(function_tolerance >= 0.0) || !(parameter_tolerance >= 0.0)) {
    return InvalidArgument("homography tolerances must be >= 0");
  }
  if (!(min_singular_ratio >= 0.0 && min_singular_ratio < 1.0)) {
    return InvalidArgument("homography.min_singular_ratio must be in [0, 1)");
  }
  return Status::Ok();
}

Eigen::Vector2d ApplyHomography(const Eigen::Matrix3d& h, const Eigen::Vector2d& board_point) {
  return (h * board_point.homogeneous()).hnormalized();
}

StatusOr<HomographyResult> EstimateHomography(const std::vector<Eigen::Vector2d>& board_points,
                                              const std::vector<Eigen::Vector2d>& image_points,
                                              const HomographyOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(ValidateInput(board_points, image_points));
  const Eigen::Matrix3d tb =
      options.normalize ? NormalizingSimilarity2d(board_points) : Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d ti =
      options.normalize ? NormalizingSimilarity2d(image_points) : Eigen::Matrix3d::Identity();
  const NullVector nv = SmallestRightSingularVector(
      DltSystem(Transform(tb, board_points), Transform(ti, image_points)));
  HomographyResult result;
  result.dlt_singular_values = nv.relative_singular_values;
  // One null direction is H; a second (a tiny 8th singular value) means the points leave H
  // undetermined: they lie on one line (or coincide).
  if (!(nv.relative_singular_values(7) > options.min_singular_ratio)) {
    return FailedPrecondition(
        "homography: the points do not determine it (the board points lie on one line or "
        "coincide)");
  }
  Eigen::Matrix3d hn;
  for (int r = 0; r < 3; ++r) hn.row(r) = nv.x.segment<3>(3 * r).transpose();
  // H = T_image^-1 H_normalized T_board.
  result.image_from_board = Canonical(ti.inverse() * hn * tb);
  result.summary.initial_cost =
      0.5 * SquaredError(result.image_from_board, board_points, image_points);
  result.summary.final_cost = result.summary.initial_cost;
  result.summary.message = "normalized DLT";
  if (options.refine) {
    result.summary.message = "normalized DLT + ML refinement";
    Refine(board_points, image_points, options, &result);
  }
  // Per point, as everywhere in plumb: sqrt(mean(dx^2 + dy^2)); final_cost is half the sum.
  result.rms_px = std::sqrt(2.0 * result.summary.final_cost / board_points.size());
  result.summary.success = result.image_from_board.allFinite();
  return result;
}

}  // namespace plumb
