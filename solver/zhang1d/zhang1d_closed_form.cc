// SPDX-License-Identifier: Apache-2.0
// The closed form of the 1D calibration (Zhang (2004), §2.5.3, eqs.
// (2.37)-(2.45); see zhang1d_closed_form.h).
#include "solver/zhang1d/zhang1d_closed_form.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>

#include "solver/math/geometry.h"

namespace plumb {
namespace {

Eigen::Matrix<double, 6, 1> ConicRow(const Eigen::Vector3d& h) {
  Eigen::Matrix<double, 6, 1> v;
  v << h[0] * h[0], 2.0 * h[0] * h[1], h[1] * h[1], 2.0 * h[0] * h[2], 2.0 * h[1] * h[2],
      h[2] * h[2];
  return v;
}

// The linear system of (2.44) on normalized coordinates: one row per instant,
// the unknowns x = z_0^2 [B11 .. B33] and, for every hanging h after the first,
// t_h = z_0^2 / z_h^2.
struct ConicSystem {
  Eigen::Matrix3d to_frame = Eigen::Matrix3d::Identity();  // Pixels -> normalized coordinates.
  double distance_unit = 1.0;                              // Metres per normalized distance.
  Eigen::MatrixXd m;
  Eigen::VectorXd rhs;
  Eigen::MatrixXd v_only;          // The V of (2.44) alone (the rows' first 6 columns).
  std::vector<Eigen::Vector3d> h;  // Per observation (zero where not fitted).
  std::vector<bool> have_h;        // Per observation.
  int num_rows = 0;
};

StatusOr<ConicSystem> BuildConicSystem(const Zhang1dInput& input, const Zhang1dProblem& problem,
                                       const std::vector<Eigen::Vector2d>& fixed_point_images,
                                       const std::vector<bool>& use,
                                       const ClosedFormOptions& options) {
  const size_t num_h = problem.hangings.size();
  // Normalization of the image points and the distances.
  std::vector<Eigen::Vector2d> points;
  std::vector<size_t> rows_of;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!problem.Takes(use, i)) continue;
    rows_of.push_back(i);
    for (int k : problem.moving[i]) points.push_back(input.observations[i].uv[k]);
  }
  for (const auto& a : fixed_point_images) points.push_back(a);
  if (static_cast<int>(rows_of.size()) < kZhang1dMinInstants) {
    return FailedPrecondition(
        "the closed form needs at least " + std::to_string(kZhang1dMinInstants) +
        " instants with two or more moving beads, got " + std::to_string(rows_of.size()));
  }
  ConicSystem sys;
  if (options.normalize) {
    sys.to_frame = NormalizingSimilarity2d(points);
    sys.distance_unit = input.string.bead_distances_m.back();
  }
  std::vector<Eigen::Vector2d> a_frame(num_h);
  for (size_t h = 0; h < num_h; ++h) {
    a_frame[h] = (sys.to_frame * fixed_point_images[h].homogeneous()).hnormalized();
  }

  // Rows of (2.44), one per instant; hangings after the first add an unknown
  // t_h = z_0^2/z_h^2.
  const int num_unknowns = 6 + static_cast<int>(num_h) - 1;
  sys.m.resize(rows_of.size(), num_unknowns);
  sys.rhs.resize(rows_of.size());
  sys.h.assign(input.observations.size(), Eigen::Vector3d::Zero());
  sys.have_h.assign(input.observations.size(), false);
  sys.v_only.resize(rows_of.size(), 6);
  int row = 0;
  for (size_t i : rows_of) {
    const int hi = problem.hanging_index[i];
    Eigen::Vector3d h;
    if (!FitDirectionImage(input, problem, i, sys.to_frame, a_frame[hi], sys.distance_unit, &h)) {
      continue;
    }
    sys.h[i] = h;
    sys.have_h[i] = true;
    sys.m.row(row).setZero();
    sys.m.row(row).head<6>() = ConicRow(h).transpose();
    sys.v_only.row(row) = ConicRow(h).transpose();
    if (hi == 0) {
      sys.rhs[row] = 1.0;
    } else {
      sys.m(row, 6 + hi - 1) = -1.0;
      sys.rhs[row] = 0.0;
    }
    ++row;
  }
  if (row < kZhang1dMinInstants) {
    return FailedPrecondition("only " + std::to_string(row) +
                              " instants give a projective map of the string");
  }
  sys.m.conservativeResize(row, Eigen::NoChange);
  sys.rhs.conservativeResize(row);
  sys.v_only.conservativeResize(row, Eigen::NoChange);
  sys.num_rows = row;
  return sys;
}

// Singular values of V, divided by the largest.
std::array<double, 6> RelativeSingularValues(const Eigen::MatrixXd& v) {
  std::array<double, 6> out{};
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(v.transpose() * v);
  const Eigen::Matrix<double, 6, 1> ev = eig.eigenvalues().cwiseMax(0.0);
  const double top = std::sqrt(ev[5]);
  for (int j = 0; j < 6; ++j) out[j] = top > 0.0 ? std::sqrt(ev[5 - j]) / top : 0.0;
  return out;
}

}  // namespace

Eigen::Matrix3d AbsoluteConic(const CameraIntrinsics& c) {
  // B = A^-T A^-1 with A^-1 = [1/a, -g/(a b), (g v0 - b u0)/(a b); 0, 1/b,
  // -v0/b; 0, 0, 1].
  const double a = c.fx, b = c.fy, g = c.skew, u0 = c.cx, v0 = c.cy;
  const double e = g * v0 - b * u0;
  Eigen::Matrix3d B;
  B(0, 0) = 1.0 / (a * a);
  B(0, 1) = -g / (a * a * b);
  B(1, 1) = g * g / (a * a * b * b) + 1.0 / (b * b);
  B(0, 2) = e / (a * a * b);
  B(1, 2) = -g * e / (a * a * b * b) - v0 / (b * b);
  B(2, 2) = e * e / (a * a * b * b) + v0 * v0 / (b * b) + 1.0;
  B(1, 0) = B(0, 1);
  B(2, 0) = B(0, 2);
  B(2, 1) = B(1, 2);
  return B;
}

StatusOr<CameraIntrinsics> IntrinsicsFromConicVector(const Eigen::Matrix<double, 6, 1>& x,
                                                     double* z_fixed_point) {
  // x = z^2 [B11 B12 B22 B13 B23 B33]. With D = x1 x3 - x2^2 = z^4 / (a^2 b^2):
  //   v0 = (x2 x4 - x1 x5) / D
  //   z^2 = x6 - (x4^2 + v0 (x2 x4 - x1 x5)) / x1
  //   a = sqrt(z^2 / x1),  b = sqrt(z^2 x1 / D)
  //   g = -x2 a^2 b / z^2,  u0 = g v0 / b - x4 a^2 / z^2
  // (Zhang (2004), §2.5.4, prints z instead of z^2 in a, b, g, u0 and g v0 / a
  // for g v0 / b).
  const double x1 = x[0], x2 = x[1], x3 = x[2], x4 = x[3], x5 = x[4], x6 = x[5];
  if (!x.allFinite()) return FailedPrecondition("the closed form gave a non-finite conic");
  if (!(x1 > 0.0)) {
    return FailedPrecondition("the closed form is not real: B11 = 1/fx^2 came out " +
                              fmt::format("{:.4g}", x1) + " (<= 0)");
  }
  const double det2 = x1 * x3 - x2 * x2;
  if (!(det2 > 0.0)) {
    return FailedPrecondition(
        "the closed form is not real: B11 B22 - B12^2 = "
        "1/(fx fy)^2 came out <= 0");
  }
  const double v0 = (x2 * x4 - x1 * x5) / det2;
  const double z2 = x6 - (x4 * x4 + v0 * (x2 * x4 - x1 * x5)) / x1;
  if (!(z2 > 0.0)) {
    return FailedPrecondition(
        "the closed form is not real: the squared depth "
        "of the fixed point came out <= 0");
  }
  const double alpha = std::sqrt(z2 / x1);
  const double beta = std::sqrt(z2 * x1 / det2);
  const double gamma = -x2 * alpha * alpha * beta / z2;
  const double u0 = gamma * v0 / beta - x4 * alpha * alpha / z2;
  CameraIntrinsics c;
  c.fx = alpha;
  c.fy = beta;
  c.skew = gamma;
  c.cx = u0;
  c.cy = v0;
  if (!c.AllFinite()) return FailedPrecondition("the closed form gave non-finite intrinsics");
  if (z_fixed_point != nullptr) *z_fixed_point = std::sqrt(z2);
  return c;
}

bool FitDirectionImage(const Zhang1dInput& input, const Zhang1dProblem& problem, size_t i,
                       const Eigen::Matrix3d& to_frame, const Eigen::Vector2d& a_frame,
                       double distance_unit, Eigen::Vector3d* h) {
  const StringObservation& o = input.observations[i];
  std::vector<double> weight(problem.moving[i].size(), 1.0);
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (size_t j = 0; j < problem.moving[i].size(); ++j) {
      const int k = problem.moving[i][j];
      const double d = input.string.bead_distances_m[o.beads[k]] / distance_unit;
      const Eigen::Vector3d m = to_frame * o.uv[k].homogeneous();
      const double u = m.x() / m.z(), v = m.y() / m.z();
      const Eigen::Vector3d r1(d, 0.0, -d * u), r2(0.0, d, -d * v);
      const double w = weight[j];
      ata += w * (r1 * r1.transpose() + r2 * r2.transpose());
      atb += w * (r1 * (u - a_frame.x()) + r2 * (v - a_frame.y()));
    }
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
    if (ldlt.info() != Eigen::Success) return false;
    *h = ldlt.solve(atb);
    if (!h->allFinite()) return false;
    // The algebraic equations are the reprojection errors times (1 + d h_3) =
    // z_k / z_A: reweight once so that every bead counts as its pixel error.
    bool all_in_front = true;
    for (size_t j = 0; j < problem.moving[i].size(); ++j) {
      const int k = problem.moving[i][j];
      const double d = input.string.bead_distances_m[o.beads[k]] / distance_unit;
      const double depth = 1.0 + d * (*h)[2];
      all_in_front &= depth > 0.0;
      weight[j] = depth > 0.0 ? 1.0 / (depth * depth) : 1.0;
    }
    if (!all_in_front) break;
  }
  return true;
}

StatusOr<ClosedFormResult> SolveClosedForm(const Zhang1dInput& input, const Zhang1dProblem& problem,
                                           const std::vector<Eigen::Vector2d>& fixed_point_images,
                                           const std::vector<bool>& use,
                                           const ClosedFormOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  if (fixed_point_images.size() != problem.hangings.size()) {
    return InvalidArgument("one fixed-point image per hanging of the observations is needed");
  }
  if (!use.empty() && use.size() != input.observations.size()) {
    return InvalidArgument("`use` must have one entry per observation");
  }
  PLUMB_ASSIGN_OR_RETURN(const ConicSystem sys,
                         BuildConicSystem(input, problem, fixed_point_images, use, options));
  ClosedFormResult result;
  result.v_singular_values = RelativeSingularValues(sys.v_only);
  result.num_instants = sys.num_rows;
  const Eigen::VectorXd y = sys.m.colPivHouseholderQr().solve(sys.rhs);
  const Eigen::Matrix<double, 6, 1> x = y.head<6>();
  double z0 = 0.0;
  PLUMB_ASSIGN_OR_RETURN(CameraIntrinsics kn, IntrinsicsFromConicVector(x, &z0));
  // K = T^-1 K_n: the normalized camera back in pixels.
  const Eigen::Matrix3d k = sys.to_frame.inverse() * kn.K();
  CameraIntrinsics camera = CameraIntrinsics::FromK(k / k(2, 2));
  if (!camera.AllFinite() || !(camera.fx > 0.0) || !(camera.fy > 0.0)) {
    return FailedPrecondition("the closed form gave a camera with non-positive focal lengths");
  }
  const size_t num_h = problem.hangings.size();
  std::vector<double> z(num_h, z0 * sys.distance_unit);
  for (size_t h = 1; h < num_h; ++h) {
    const double th = y[6 + h - 1];
    if (!(th > 0.0)) {
      return FailedPrecondition("the closed form is not real: the depth ratio of hanging " +
                                std::to_string(problem.hangings[h].value()) + " came out <= 0");
    }
    z[h] = z0 * sys.distance_unit / std::sqrt(th);
  }
  result.state.intrinsics = camera;
  const Eigen::Matrix3d k_inv = camera.K().inverse();
  for (size_t h = 0; h < num_h; ++h) {
    result.state.fixed_points_in_cam.push_back(z[h] *
                                               (k_inv * fixed_point_images[h].homogeneous()));
  }
  const Eigen::Matrix3d kn_inv = kn.K().inverse();
  result.state.directions_in_cam.assign(input.observations.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (sys.have_h[i]) result.state.directions_in_cam[i] = (kn_inv * sys.h[i]).normalized();
  }
  result.message = "closed form from " + std::to_string(sys.num_rows) +
                   " instants: " + DescribeIntrinsics(camera);
  return result;
}

}  // namespace plumb
