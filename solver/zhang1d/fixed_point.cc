// SPDX-License-Identifier: Apache-2.0
// Line fitting with covariance and the weighted, robust estimation of the fixed-point image
// (Zhang (2004), §2.5.6, eqs. (2.47) and (2.48)).
#include "solver/zhang1d/fixed_point.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "solver/math/constants.h"
#include "solver/math/statistics.h"

namespace plumb {
namespace {

// Smallest noise level used as the scale of the robust loss (pixels), so that noiseless data do
// not divide by zero.
constexpr double kMinSigmaPx = 1e-9;

// IRLS weight of a residual `r` for a loss with threshold `k` (both in the same units).
double RobustWeight(FixedPointOptions::Loss loss, double r, double k) {
  const double a = std::abs(r);
  switch (loss) {
    case FixedPointOptions::Loss::kNone:
      return 1.0;
    case FixedPointOptions::Loss::kHuber:
      return a <= k ? 1.0 : k / a;
    case FixedPointOptions::Loss::kCauchy:
      return 1.0 / (1.0 + (a / k) * (a / k));
  }
  return 1.0;
}

// Residual of line i at point a normalized to unit variance (pixels at 1 px noise).
double NormalizedLineResidual(const ImageLine& line, const Eigen::Vector2d& a) {
  const double r = line.l.dot(a.homogeneous());
  return r / std::sqrt(line.Variance(a));
}

// Accumulates the 2x2 normal equations of (2.47)/(2.48) and solves them.
class NormalEquations {
 public:
  void AddLine(const ImageLine& line, double weight) {
    const Eigen::Vector2d n = line.l.head<2>();
    m_ += weight * n * n.transpose();
    b_ -= weight * line.l[2] * n;
  }
  void AddPoint(const Eigen::Vector2d& p, double weight) {
    m_ += weight * Eigen::Matrix2d::Identity();
    b_ += weight * p;
  }
  // False when the system does not determine a point (ratio of eigenvalues below `min_ratio`).
  bool Solve(double min_ratio, Eigen::Vector2d* a, Eigen::Matrix2d* inverse,
             double* conditioning) const {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(m_);
    const Eigen::Vector2d& ev = eig.eigenvalues();
    *conditioning = ev[1] > 0.0 ? ev[0] / ev[1] : 0.0;
    if (!(ev[0] > 0.0) || *conditioning < min_ratio) return false;
    *inverse = eig.eigenvectors() * ev.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
    *a = *inverse * b_;
    return a->allFinite();
  }

 private:
  Eigen::Matrix2d m_ = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b_ = Eigen::Vector2d::Zero();
};

// Least median of squares over pairs of lines: the intersection that the most lines pass near.
bool LeastMedianStart(const std::vector<ImageLine>& lines, const FixedPointOptions& options,
                      Eigen::Vector2d* start) {
  const int n = static_cast<int>(lines.size());
  // The median is judged on at most this many lines, spread over the input.
  constexpr int kMaxJudged = 1000;
  std::vector<int> judged;
  const int stride = std::max(1, n / kMaxJudged);
  for (int i = 0; i < n; i += stride) judged.push_back(i);

  std::vector<std::pair<int, int>> pairs;
  const int64_t all_pairs = static_cast<int64_t>(n) * (n - 1) / 2;
  if (all_pairs <= options.max_start_samples) {
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) pairs.emplace_back(i, j);
    }
  } else {
    std::mt19937_64 rng(options.seed);
    std::uniform_int_distribution<int> pick(0, n - 1);
    while (static_cast<int>(pairs.size()) < options.max_start_samples) {
      const int i = pick(rng);
      const int j = pick(rng);
      if (i != j) pairs.emplace_back(i, j);
    }
  }

  double best = std::numeric_limits<double>::infinity();
  std::vector<double> r2(judged.size());
  for (const auto& [i, j] : pairs) {
    const Eigen::Vector3d x = lines[i].l.cross(lines[j].l);
    // Nearly parallel lines meet far away (or not at all): a poor candidate, skip it.
    if (std::abs(x[2]) < 1e-12 * x.head<2>().norm()) continue;
    const Eigen::Vector2d a = x.head<2>() / x[2];
    if (!a.allFinite()) continue;
    for (size_t k = 0; k < judged.size(); ++k) {
      const double r = NormalizedLineResidual(lines[judged[k]], a);
      r2[k] = r * r;
    }
    const double med = Median(r2);
    if (med < best) {
      best = med;
      *start = a;
    }
  }
  return std::isfinite(best);
}

Status CheckLines(const std::vector<ImageLine>& lines) {
  for (size_t i = 0; i < lines.size(); ++i) {
    if (!lines[i].l.allFinite() || !lines[i].covariance.allFinite() || lines[i].num_points < 2) {
      return InvalidArgument("line " + std::to_string(i) +
                             " is not a fitted line (use FitImageLine)");
    }
  }
  return Status::Ok();
}

Status NotLocated(double conditioning) {
  return FailedPrecondition(
      "the image lines of the string are (nearly) parallel or coincide: they do not locate the "
      "fixed point (eigenvalue ratio " +
      std::to_string(conditioning) + ")");
}

// The lines and the fixed-point observations, valid for the estimation.
Status CheckEstimateInput(const std::vector<ImageLine>& lines,
                          const std::vector<Eigen::Vector2d>& points,
                          const FixedPointOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(CheckLines(lines));
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      return InvalidArgument("fixed-point observation " + std::to_string(i) + " is not finite");
    }
  }
  if (points.empty() && lines.size() < 2) {
    return FailedPrecondition("a hidden fixed point needs at least 2 image lines, got " +
                              std::to_string(lines.size()));
  }
  return Status::Ok();
}

// The start of the reweighting: robust (the median of the observations, or the least median
// of squares over pairs of lines) or, without it or when it fails, Zhang's first iteration
// (2004, §2.5.6): weights 1 / trace(Lambda_i).
StatusOr<Eigen::Vector2d> StartPoint(const std::vector<ImageLine>& lines,
                                     const std::vector<Eigen::Vector2d>& points,
                                     const FixedPointOptions& options) {
  Eigen::Vector2d a = Eigen::Vector2d::Zero();
  if (options.robust_start) {
    if (!points.empty()) {
      std::vector<double> us, vs;
      for (const auto& p : points) {
        us.push_back(p.x());
        vs.push_back(p.y());
      }
      return Eigen::Vector2d(Median(us), Median(vs));
    }
    if (LeastMedianStart(lines, options, &a)) return a;
  }
  NormalEquations eq;
  for (const ImageLine& line : lines) eq.AddLine(line, 1.0 / line.covariance.trace());
  for (const auto& p : points) eq.AddPoint(p, 1.0);
  Eigen::Matrix2d inv;
  double cond = 0.0;
  if (!eq.Solve(options.min_conditioning, &a, &inv, &cond)) return NotLocated(cond);
  return a;
}

// The normalized residuals of the lines and points at a point, and the robust noise they show.
struct Residuals {
  std::vector<double> line;   // Per line.
  std::vector<double> point;  // Per point: |d| / sqrt(2), the variance of one coordinate.
  std::vector<double> abs_values;

  // The residuals at `at`; returns the MAD noise estimate (at least kMinSigmaPx).
  double Update(const std::vector<ImageLine>& lines, const std::vector<Eigen::Vector2d>& points,
                const Eigen::Vector2d& at) {
    line.resize(lines.size());
    point.resize(points.size());
    abs_values.clear();
    for (size_t i = 0; i < lines.size(); ++i) {
      line[i] = NormalizedLineResidual(lines[i], at);
      abs_values.push_back(std::abs(line[i]));
    }
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector2d d = at - points[i];
      point[i] = d.norm() / std::sqrt(2.0);
      abs_values.push_back(std::abs(d.x()));
      abs_values.push_back(std::abs(d.y()));
    }
    return std::max(kMinSigmaPx, kMadToSigma * Median(abs_values));
  }
};

// Where the reweighting ended: the point, the weights of its last iteration, the inverse of its
// normal matrix.
struct Reweighted {
  Eigen::Vector2d a = Eigen::Vector2d::Zero();
  std::vector<double> line_w, point_w;
  Eigen::Matrix2d inverse = Eigen::Matrix2d::Identity();
  Residuals residuals;
  double sigma = 0.0;  // The MAD noise at the point.
  int iterations = 0;
};

// Iteratively reweighted least squares with the robust loss and the outlier cut, from `start`,
// until the point moves less than the tolerance (then one final pass).
StatusOr<Reweighted> Reweight(const std::vector<ImageLine>& lines,
                              const std::vector<Eigen::Vector2d>& points,
                              const FixedPointOptions& options, const Eigen::Vector2d& start) {
  Reweighted out;
  out.a = start;
  out.line_w.assign(lines.size(), 1.0);
  out.point_w.assign(points.size(), 1.0);
  const std::vector<double>& line_r = out.residuals.line;
  const std::vector<double>& point_r = out.residuals.point;
  out.sigma = out.residuals.Update(lines, points, out.a);
  bool final_pass = false;
  while (true) {
    ++out.iterations;
    const double k = options.loss_scale_sigmas * out.sigma;
    const double outlier = options.outlier_sigmas * out.sigma;
    NormalEquations eq;
    for (size_t i = 0; i < lines.size(); ++i) {
      double w = RobustWeight(options.loss, line_r[i], k);
      if (std::abs(line_r[i]) > outlier) w = 0.0;
      out.line_w[i] = w;
      if (w > 0.0) eq.AddLine(lines[i], w / lines[i].Variance(out.a));
    }
    for (size_t i = 0; i < points.size(); ++i) {
      double w = RobustWeight(options.loss, point_r[i], k);
      if (point_r[i] > outlier) w = 0.0;
      out.point_w[i] = w;
      if (w > 0.0) eq.AddPoint(points[i], w);
    }
    Eigen::Vector2d next;
    double conditioning = 0.0;
    if (!eq.Solve(options.min_conditioning, &next, &out.inverse, &conditioning)) {
      return NotLocated(conditioning);
    }
    const double step = (next - out.a).norm();
    out.a = next;
    out.sigma = out.residuals.Update(lines, points, out.a);
    if (final_pass) break;
    if (step <= options.tolerance_px || out.iterations >= options.max_iterations) {
      final_pass = true;
    }
  }
  return out;
}

// Outcome, noise level and covariance from the inliers of the last iteration.
FixedPointResult Outcome(const Reweighted& r, bool visible) {
  FixedPointResult result;
  const size_t num_lines = r.line_w.size(), num_points = r.point_w.size();
  double cost = 0.0;
  int inliers = 0;
  int scalar_residuals = 0;
  result.line_inlier.assign(num_lines, true);
  result.point_inlier.assign(num_points, true);
  for (size_t i = 0; i < num_lines; ++i) {
    if (r.line_w[i] == 0.0) {
      result.line_inlier[i] = false;
      ++result.num_outliers;
      continue;
    }
    cost += r.residuals.line[i] * r.residuals.line[i];
    ++inliers;
    scalar_residuals += 1;
  }
  for (size_t i = 0; i < num_points; ++i) {
    if (r.point_w[i] == 0.0) {
      result.point_inlier[i] = false;
      ++result.num_outliers;
      continue;
    }
    cost += 2.0 * r.residuals.point[i] * r.residuals.point[i];
    ++inliers;
    scalar_residuals += 2;
  }
  const int dof = scalar_residuals - 2;
  const double sigma_unbiased = dof > 0 ? std::sqrt(cost / dof) : r.sigma;
  result.image_point = r.a;
  result.sigma_px = std::max(sigma_unbiased, 0.0);
  result.degrees_of_freedom = std::max(dof, 0);
  result.covariance = r.inverse * (result.sigma_px * result.sigma_px);
  result.summary.success = true;
  result.summary.iterations = r.iterations;
  result.summary.final_cost = cost;
  result.summary.message = std::string(visible ? "visible" : "hidden") + " fixed point from " +
                           std::to_string(inliers) + " inlier " +
                           (visible ? "lines and points" : "lines") + ", " +
                           std::to_string(result.num_outliers) + " outliers, sigma " +
                           std::to_string(result.sigma_px) + " px";
  return result;
}

// The shared estimation of (2.47) (no points) and (2.48) (points and lines).
StatusOr<FixedPointResult> Estimate(const std::vector<ImageLine>& lines,
                                    const std::vector<Eigen::Vector2d>& points,
                                    const FixedPointOptions& options) {
  PLUMB_RETURN_IF_ERROR(CheckEstimateInput(lines, points, options));
  PLUMB_ASSIGN_OR_RETURN(const Eigen::Vector2d start, StartPoint(lines, points, options));
  PLUMB_ASSIGN_OR_RETURN(const Reweighted reweighted, Reweight(lines, points, options, start));
  return Outcome(reweighted, !points.empty());
}

}  // namespace

double ImageLine::Distance(const Eigen::Vector2d& m) const { return l.dot(m.homogeneous()); }

double ImageLine::Variance(const Eigen::Vector2d& m) const {
  const Eigen::Vector3d mh = m.homogeneous();
  return std::max(mh.dot(covariance * mh), std::numeric_limits<double>::min());
}

bool FitImageLine(const std::vector<Eigen::Vector2d>& points, ImageLine* line) {
  const int n = static_cast<int>(points.size());
  if (n < 2) return false;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const auto& p : points) c += p;
  c /= n;
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const auto& p : points) scatter += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
  const double spread = eig.eigenvalues()[1];
  if (!(spread > 0.0) || !c.allFinite()) return false;
  const Eigen::Vector2d normal = eig.eigenvectors().col(0);
  const Eigen::Vector2d along = eig.eigenvectors().col(1);

  // l = (n, -n.c) with |n| = 1. To first order the fit has two independent errors: the angle
  // psi (variance 1/spread), turning the line about the centroid, and the offset of the
  // centroid across the line (variance 1/n).
  const Eigen::Vector3d l(normal.x(), normal.y(), -normal.dot(c));
  const Eigen::Vector3d d_psi(along.x(), along.y(), -along.dot(c));
  const Eigen::Vector3d d_offset(0.0, 0.0, -1.0);

  line->l = l;
  line->covariance = d_psi * d_psi.transpose() / spread + d_offset * d_offset.transpose() / n;
  line->centroid = c;
  line->direction = along;
  line->spread_px2 = spread;
  line->residual_px2 = std::max(0.0, eig.eigenvalues()[0]);
  line->num_points = n;
  return true;
}

Status FixedPointOptions::Check() const {
  if (!(loss_scale_sigmas > 0.0)) return InvalidArgument("loss_scale_sigmas must be > 0");
  if (!(outlier_sigmas > 0.0)) return InvalidArgument("outlier_sigmas must be > 0");
  if (max_start_samples < 1) return InvalidArgument("max_start_samples must be >= 1");
  if (max_iterations < 1) return InvalidArgument("max_iterations must be >= 1");
  if (!(tolerance_px >= 0.0)) return InvalidArgument("tolerance_px must be >= 0");
  if (!(min_conditioning >= 0.0 && min_conditioning < 1.0)) {
    return InvalidArgument("min_conditioning must be in [0, 1)");
  }
  return Status::Ok();
}

StatusOr<FixedPointResult> EstimateHiddenFixedPoint(const std::vector<ImageLine>& lines,
                                                    const FixedPointOptions& options) {
  return Estimate(lines, {}, options);
}

StatusOr<FixedPointResult> EstimateVisibleFixedPoint(const std::vector<ImageLine>& lines,
                                                     const std::vector<Eigen::Vector2d>& points,
                                                     const FixedPointOptions& options) {
  if (points.empty() && lines.empty()) {
    return FailedPrecondition("a visible fixed point needs observations or lines, got none");
  }
  if (points.empty()) return Estimate(lines, {}, options);
  return Estimate(lines, points, options);
}

}  // namespace plumb
