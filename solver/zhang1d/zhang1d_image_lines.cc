// SPDX-License-Identifier: Apache-2.0
// Image lines, fixed-point images and collinearity noise of the 1D pipeline (see
// zhang1d_image_lines.h).
#include "solver/zhang1d/zhang1d_image_lines.h"

#include <cmath>

#include "solver/logging.h"
#include "solver/math/statistics.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "solver.zhang1d";

// The collinearity residuals so far.
struct Collinearity {
  double rss = 0.0;
  int dof = 0;
};

// One line per usable observation through its moving beads; observations without one are not
// used.
std::vector<ImageLine> FitLines(const Zhang1dInput& input, const Zhang1dProblem& problem,
                                ImageLinesResult* out, Collinearity* collinearity) {
  const size_t n = input.observations.size();
  std::vector<ImageLine> lines(n);
  for (size_t i = 0; i < n; ++i) {
    if (!problem.usable[i]) continue;
    std::vector<Eigen::Vector2d> pts;
    for (int k : problem.moving[i]) pts.push_back(input.observations[i].uv[k]);
    if (!FitImageLine(pts, &lines[i])) {
      out->used[i] = false;
      continue;
    }
    collinearity->rss += lines[i].residual_px2;
    collinearity->dof += lines[i].num_points - 2;
  }
  return lines;
}

// The fixed-point image of hanging h from its lines (and its visible fixed beads). False, with
// the reason in out->summary, when it cannot be located.
bool FitFixedPoint(const Zhang1dInput& input, const Zhang1dProblem& problem,
                   const FixedPointOptions& options, const std::vector<ImageLine>& lines, size_t h,
                   ImageLinesResult* out, Collinearity* collinearity) {
  const bool visible = input.string.FixedPointVisible();
  std::vector<ImageLine> hl;
  std::vector<Eigen::Vector2d> hp;
  std::vector<size_t> line_owner;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!out->used[i] || problem.hanging_index[i] != static_cast<int>(h)) continue;
    hl.push_back(lines[i]);
    line_owner.push_back(i);
    if (visible && problem.fixed_bead[i] >= 0) {
      hp.push_back(input.observations[i].uv[problem.fixed_bead[i]]);
    }
  }
  StatusOr<FixedPointResult> fp = visible && !hp.empty()
                                      ? EstimateVisibleFixedPoint(hl, hp, options)
                                      : EstimateHiddenFixedPoint(hl, options);
  if (!fp.ok()) {
    out->summary.message = "hanging " + std::to_string(problem.hangings[h].value()) +
                           ": fixed-point image: " + fp.status().message();
    return false;
  }
  out->fixed_point_images.push_back(fp->image_point);
  collinearity->rss += fp->sigma_px * fp->sigma_px * fp->degrees_of_freedom;
  collinearity->dof += fp->degrees_of_freedom;
  // Lines that miss the fixed point stay out of the closed form; the refinement judges their
  // beads one by one.
  for (size_t j = 0; j < line_owner.size(); ++j) {
    if (!fp->line_inlier[j]) out->closed_form_use[line_owner[j]] = false;
  }
  if (fp->num_outliers > 0) {
    PLUMB_LOG(kInfo, kLogCategory)
        << "hanging " << problem.hangings[h].value() << ": " << fp->num_outliers
        << " image lines miss the fixed point; they are left out of the closed form";
  }
  return true;
}

// The robust collinearity noise and its plausible low ratio (see ImageLinesResult).
void EstimateRobustCollinearity(const Zhang1dInput& input, ImageLinesResult* out) {
  std::vector<double> variances;
  std::vector<int> dofs;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!out->used[i] || input.observations[i].uv.size() < 3) continue;
    ImageLine all;
    if (!FitImageLine(input.observations[i].uv, &all)) continue;
    const int nu = all.num_points - 2;
    variances.push_back(all.residual_px2 / nu);
    dofs.push_back(nu);
  }
  if (variances.size() < static_cast<size_t>(kZhang1dMinInstants)) {
    out->robust_collinearity_sigma_px = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  const double nu = Median(std::vector<double>(dofs.begin(), dofs.end()));
  const double chi2_median = ChiSquareQuantile(nu, 0.5);
  out->robust_collinearity_sigma_px = std::sqrt(Median(variances) * nu / chi2_median);
  // The sample median of N values sits at a sample quantile with standard error
  // 0.5 / sqrt(N); chi^2_nu is skewed (nu = 1, 2 for 3, 4 beads), so the low side is taken
  // through the quantile function rather than a linearization.
  const double q_low =
      0.5 - kZhang1dMisfitSigmas * 0.5 / std::sqrt(static_cast<double>(variances.size()));
  out->robust_sigma_low_ratio =
      q_low > 0.0 ? std::sqrt(ChiSquareQuantile(nu, q_low) / chi2_median) : 0.0;
}

}  // namespace

ImageLinesResult FitImageLines(const Zhang1dInput& input, const Zhang1dProblem& problem,
                               const FixedPointOptions& options) {
  const size_t n = input.observations.size();
  ImageLinesResult out;
  out.used = problem.usable;
  int usable = 0;
  for (bool b : problem.usable) usable += b ? 1 : 0;
  if (usable < kZhang1dMinInstants) {
    out.summary.message = "too few instants: " + std::to_string(usable) +
                          " show two or more moving beads, at least " +
                          std::to_string(kZhang1dMinInstants) + " are needed (" +
                          std::to_string(n) + " instants in total)";
    return out;
  }
  Collinearity collinearity;
  const std::vector<ImageLine> lines = FitLines(input, problem, &out, &collinearity);
  out.closed_form_use = out.used;
  for (size_t h = 0; h < problem.hangings.size(); ++h) {
    if (!FitFixedPoint(input, problem, options, lines, h, &out, &collinearity)) return out;
  }
  out.collinearity_sigma_px = collinearity.dof > 0 ? std::sqrt(collinearity.rss / collinearity.dof)
                                                   : std::numeric_limits<double>::quiet_NaN();
  EstimateRobustCollinearity(input, &out);
  for (size_t i = 0; i < n; ++i) {
    out.num_used += out.used[i] ? 1 : 0;
    out.num_closed_form += out.closed_form_use[i] ? 1 : 0;
  }
  if (out.num_closed_form < kZhang1dMinInstants) {
    out.summary.message = "too few instants: " + std::to_string(out.num_closed_form) +
                          " consistent with the fixed point, at least " +
                          std::to_string(kZhang1dMinInstants) + " are needed";
    return out;
  }
  out.summary.success = true;
  out.summary.message = "fixed-point images of " + std::to_string(problem.hangings.size()) +
                        " hanging(s) from " + std::to_string(out.num_used) + " instants";
  return out;
}

}  // namespace plumb
