// SPDX-License-Identifier: Apache-2.0
// The nested-model likelihood-ratio choice of the distortion model (see distortion_selection.h).
#include "solver/distortion_selection.h"

#include <fmt/format.h>

#include <cmath>
#include <sstream>

#include "solver/math/statistics.h"

namespace plumb {
namespace {

int CountTrue(const DistortionSet& set) {
  int n = 0;
  for (bool b : set) n += b ? 1 : 0;
  return n;
}

// The verdict of a selection whose reference and choice are known.
std::string Verdict(const DistortionSelection& sel, double test_level) {
  std::ostringstream why;
  for (size_t j = 0; j < sel.candidates.size(); ++j) {
    const DistortionCandidate& c = sel.candidates[j];
    if (j > 0) why << "; ";
    why << c.name << ": ";
    if (!c.success) {
      why << "not calibrated (" << c.message << ")";
    } else if (static_cast<int>(j) == sel.reference) {
      why << "sigma " << fmt::format("{:.3g}", c.sigma_px) << " px (reference)";
    } else {
      why << "sigma " << fmt::format("{:.3g}", c.sigma_px) << " px, chi2 "
          << fmt::format("{:.4g}", c.chi2) << " on " << c.dof << " dof (threshold "
          << fmt::format("{:.3g}", c.threshold) << ")";
    }
  }
  return "selected " + sel.candidates[sel.chosen].name +
         " as the smallest model that no larger one beats at level " +
         fmt::format("{:.2g}", test_level) + " [" + why.str() + "]";
}

}  // namespace

Status DistortionSelectionOptions::Check() const {
  if (!(test_level > 0.0 && test_level < 1.0)) {
    return InvalidArgument("distortion_test_level must be in (0, 1)");
  }
  return Status::Ok();
}

std::vector<DistortionSet> DistortionLadder(const DistortionSet& largest) {
  std::vector<DistortionSet> ladder;
  for (const char* name : {"none", "k1", "k1k2", "k1k2p1p2", "full"}) {
    DistortionSet s{};
    ParseDistortionModel(name, &s);
    bool within = true;
    for (int d = 0; d < kNumDistortionParams; ++d) within &= !s[d] || largest[d];
    if (within && s != largest) ladder.push_back(s);
  }
  ladder.push_back(largest);
  return ladder;
}

DistortionSelection SelectDistortion(
    const DistortionSet& largest, const DistortionSelectionOptions& options,
    const std::function<DistortionFit(const DistortionSet&)>& fit,
    const std::function<double(int, int)>& sum_squared_on_reference) {
  DistortionSelection sel;
  const std::vector<DistortionSet> ladder = DistortionLadder(largest);
  for (size_t j = 0; j < ladder.size(); ++j) {
    const DistortionFit f = fit(ladder[j]);
    DistortionCandidate c;
    c.set = ladder[j];
    c.name = DistortionModelName(ladder[j]);
    c.success = f.success;
    c.sigma_px = f.sigma_px;
    c.sum_squared = f.sum_squared;
    c.message = f.message;
    sel.candidates.push_back(c);
    if (c.success && std::isfinite(c.sigma_px)) sel.reference = static_cast<int>(j);
  }
  if (sel.reference < 0) {
    sel.verdict = "no distortion model could be calibrated";
    return sel;
  }
  const auto sum_squared = [&](int j) {
    return sum_squared_on_reference ? sum_squared_on_reference(j, sel.reference)
                                    : sel.candidates[j].sum_squared;
  };
  const DistortionCandidate& ref = sel.candidates[sel.reference];
  const double ref_sum_squared = sum_squared(sel.reference);
  const double variance = ref.sigma_px * ref.sigma_px;
  sel.chosen = sel.reference;
  for (int j = 0; j < sel.reference; ++j) {
    DistortionCandidate& c = sel.candidates[j];
    if (!c.success) continue;
    c.dof = CountTrue(ladder[sel.reference]) - CountTrue(ladder[j]);
    c.threshold = ChiSquareQuantile(c.dof, 1.0 - options.test_level);
    c.chi2 = variance > 0.0 ? (sum_squared(j) - ref_sum_squared) / variance : 0.0;
    if (c.chi2 <= c.threshold && sel.chosen == sel.reference) sel.chosen = j;
  }
  sel.verdict = Verdict(sel, options.test_level);
  return sel;
}

}  // namespace plumb
