// SPDX-License-Identifier: Apache-2.0
// Tests of the distortion-model selection on fits whose costs are set by the test: the
// likelihood-ratio rule, the reference's data, failures.
#include "solver/distortion_selection.h"

#include <gtest/gtest.h>

#include <map>

#include "solver/math/statistics.h"

namespace plumb {
namespace {

DistortionSet Model(const std::string& name) {
  DistortionSet s{};
  EXPECT_TRUE(ParseDistortionModel(name, &s)) << name;
  return s;
}

// Fits whose sum of squares is given per model, noise sigma 0.5 px for every model.
std::function<DistortionFit(const DistortionSet&)> FakeFits(
    const std::map<std::string, double>& sum_squared, std::vector<std::string>* order) {
  return [sum_squared, order](const DistortionSet& set) {
    const std::string name = DistortionModelName(set);
    order->push_back(name);
    DistortionFit f;
    const auto it = sum_squared.find(name);
    f.success = it != sum_squared.end();
    f.sum_squared = f.success ? it->second : 0.0;
    f.sigma_px = 0.5;
    f.message = f.success ? "ok" : "did not converge";
    return f;
  };
}

TEST(DistortionSelection, TheLadderIsTheNestedPresetsWithinTheLargest) {
  const std::vector<DistortionSet> ladder = DistortionLadder(Model("k1k2p1p2"));
  ASSERT_EQ(ladder.size(), 4u);
  EXPECT_EQ(ladder[0], Model("none"));
  EXPECT_EQ(ladder[1], Model("k1"));
  EXPECT_EQ(ladder[2], Model("k1k2"));
  EXPECT_EQ(ladder[3], Model("k1k2p1p2"));
  // A largest model outside the presets ends the ladder after the presets within it.
  const std::vector<DistortionSet> odd = DistortionLadder(Model("k1,p1"));
  ASSERT_EQ(odd.size(), 3u);
  EXPECT_EQ(odd[1], Model("k1"));
  EXPECT_EQ(odd[2], Model("k1,p1"));
}

TEST(DistortionSelection, ChoosesTheSmallestModelNoLargerOneBeats) {
  // Variance 0.25 px^2: the cost difference in units of it is 4 x the difference of sums.
  const double level = 1e-3;
  const double q3 = ChiSquareQuantile(3.0, 1.0 - level);  // k1 against k1k2p1p2: 3 dof.
  std::vector<std::string> order;
  // none is beaten by far; k1 is within the 3-dof threshold of the reference; k1k2 too.
  const double ref = 100.0;
  const std::map<std::string, double> sums = {{"none", ref + 1000.0},
                                              {"k1", ref + 0.25 * 0.9 * q3},
                                              {"k1k2", ref + 0.1},
                                              {"k1k2p1p2", ref}};
  const DistortionSelection sel = SelectDistortion(
      Model("k1k2p1p2"), DistortionSelectionOptions{level}, FakeFits(sums, &order));
  EXPECT_EQ(order, (std::vector<std::string>{"none", "k1", "k1k2", "k1k2p1p2"}));
  EXPECT_EQ(sel.reference, 3);
  ASSERT_EQ(sel.chosen, 1) << sel.verdict;
  EXPECT_EQ(sel.candidates[1].dof, 3);
  EXPECT_NEAR(sel.candidates[1].threshold, q3, 1e-12);
  EXPECT_NEAR(sel.candidates[1].chi2, 0.9 * q3, 1e-9);
  EXPECT_GT(sel.candidates[0].chi2, sel.candidates[0].threshold);
  EXPECT_NE(sel.verdict.find("selected k1 "), std::string::npos) << sel.verdict;
}

TEST(DistortionSelection, SmallerModelsAreMeasuredOnTheReferencesData) {
  std::vector<std::string> order;
  const std::map<std::string, double> own = {{"none", 10.0}, {"k1", 10.0}};
  // On the beads the reference kept, "none" is far worse than its own fit says.
  const auto on_reference = [](int j, int reference) {
    EXPECT_EQ(reference, 1);
    return j == 0 ? 500.0 : 10.0;
  };
  const DistortionSelection sel = SelectDistortion(Model("k1"), DistortionSelectionOptions{},
                                                   FakeFits(own, &order), on_reference);
  EXPECT_EQ(sel.chosen, 1);
  EXPECT_NEAR(sel.candidates[0].chi2, (500.0 - 10.0) / 0.25, 1e-9);
  // Without the callback each candidate's own sum counts: no difference, the smallest wins.
  EXPECT_EQ(
      SelectDistortion(Model("k1"), DistortionSelectionOptions{}, FakeFits(own, &order)).chosen, 0);
}

TEST(DistortionSelection, FailedModelsAreNamedAndTheLargestCalibratedIsTheReference) {
  std::vector<std::string> order;
  const std::map<std::string, double> sums = {{"none", 50.0}, {"k1", 49.0}};  // k1k2 fails.
  const DistortionSelection sel =
      SelectDistortion(Model("k1k2"), DistortionSelectionOptions{}, FakeFits(sums, &order));
  EXPECT_EQ(sel.reference, 1);
  EXPECT_EQ(sel.chosen, 0);
  EXPECT_FALSE(sel.candidates[2].success);
  EXPECT_NE(sel.verdict.find("k1k2: not calibrated (did not converge)"), std::string::npos)
      << sel.verdict;
  const DistortionSelection none =
      SelectDistortion(Model("k1"), DistortionSelectionOptions{}, FakeFits({}, &order));
  EXPECT_EQ(none.chosen, -1);
  EXPECT_EQ(none.verdict, "no distortion model could be calibrated");
  EXPECT_FALSE(DistortionSelectionOptions{0.0}.Check().ok());
  EXPECT_FALSE(DistortionSelectionOptions{1.0}.Check().ok());
}

}  // namespace
}  // namespace plumb
