// SPDX-License-Identifier: Apache-2.0
// Tests of the 1D projective map and of bead identification on exactly known candidate sets.
#include "solver/tracker/string_identifier.h"

#include <gtest/gtest.h>

#include <random>

#include "solver/tracker/tracker_test_util.h"

namespace plumb::tracker {
namespace {

using testing::ImageString;

const std::vector<double> kUniform = {0.25, 0.5, 0.75, 1.0, 1.25, 1.5};
const std::vector<double> kIrregular = {0.2, 0.35, 0.6, 0.7, 0.95, 1.3};

BeadCandidate At(const Eigen::Vector2d& uv) {
  BeadCandidate c;
  c.uv = uv;
  c.sigma_px = 0.05;
  c.amplitude = 150;
  c.quality = 0.9f;
  c.radius_px = 3;
  return c;
}

// Candidates of `string` for `distances`, skipping `missing`, with pixel noise.
std::vector<BeadCandidate> Candidates(const ImageString& string,
                                      const std::vector<double>& distances,
                                      const std::vector<int>& missing = {}, double noise = 0.05,
                                      uint32_t seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise);
  std::vector<BeadCandidate> out;
  for (int k = 0; k < static_cast<int>(distances.size()); ++k) {
    if (std::find(missing.begin(), missing.end(), k) != missing.end()) continue;
    out.push_back(At(string.Bead(distances[k]) + Eigen::Vector2d(n(rng), n(rng))));
  }
  return out;
}

// Bead index of each candidate under `id` (-1 for candidates not assigned).
std::vector<int> BeadOfCandidate(const Identification& id, int num_candidates) {
  std::vector<int> out(num_candidates, -1);
  for (int k = 0; k < static_cast<int>(id.best.candidate_of_bead.size()); ++k) {
    if (id.best.candidate_of_bead[k] >= 0) out[id.best.candidate_of_bead[k]] = k;
  }
  return out;
}

TEST(LineMapTest, ThreePointsAndLeastSquaresRecoverTheMap) {
  const LineMap truth{420.0, 12.0, 0.35};
  const double d[5] = {0.1, 0.4, 0.7, 1.0, 1.3};
  double s[5];
  for (int i = 0; i < 5; ++i) s[i] = truth(d[i]);
  LineMap three;
  ASSERT_TRUE(LineMap::FromThree(d, s, &three));
  LineMap fit;
  ASSERT_TRUE(LineMap::Fit(d, s, nullptr, 5, &fit));
  for (double x : {0.0, 0.5, 2.0}) {
    EXPECT_NEAR(three(x), truth(x), 1e-9);
    EXPECT_NEAR(fit(x), truth(x), 1e-9);
  }
  const double same[3] = {0.5, 0.5, 0.5};
  EXPECT_FALSE(LineMap::FromThree(same, s, &three));
}

TEST(StringIdentifierTest, FullStringWithPerspectiveIsIdentifiedUpToDirection) {
  ImageString string;
  string.angle_rad = 0.3;
  string.perspective = 0.3;
  const auto cands = Candidates(string, kUniform);
  const IdentifierOptions opt;
  // Without the fixed point a uniform string is symmetric: both directions tie.
  const Identification free = IdentifyString(cands, kUniform, opt, std::nullopt);
  EXPECT_FALSE(free.success);
  ASSERT_EQ(free.ties.size(), 2u) << free.message;
  EXPECT_EQ(free.best.num_matched, 6);
  // With it, the direction is decided and index 0 is the bead nearest the fixed point.
  const Identification id = IdentifyString(cands, kUniform, opt, string.fixed_point);
  ASSERT_TRUE(id.success) << id.message;
  EXPECT_EQ(BeadOfCandidate(id, 6), (std::vector<int>{0, 1, 2, 3, 4, 5}));
  EXPECT_LT((id.best.fixed_point_image - string.fixed_point).norm(), 1.0);
}

TEST(StringIdentifierTest, IrregularSpacingFixesTheDirectionWithoutFixedPoint) {
  ImageString string;
  string.angle_rad = -2.0;  // Pointing up-left: index order against the image's v.
  const auto cands = Candidates(string, kIrregular);
  const Identification id = IdentifyString(cands, kIrregular, IdentifierOptions{}, std::nullopt);
  ASSERT_TRUE(id.success) << id.message;
  EXPECT_EQ(BeadOfCandidate(id, 6), (std::vector<int>{0, 1, 2, 3, 4, 5}));
  EXPECT_LT((id.best.fixed_point_image - string.fixed_point).norm(), 1.0);
}

TEST(StringIdentifierTest, OccludedBeadDoesNotShiftTheOthers) {
  ImageString string;
  string.angle_rad = 0.5;
  string.perspective = -0.2;
  for (int missing = 0; missing < 6; ++missing) {
    const auto cands = Candidates(string, kUniform, {missing});
    const Identification id =
        IdentifyString(cands, kUniform, IdentifierOptions{}, string.fixed_point);
    ASSERT_TRUE(id.success) << "missing " << missing << ": " << id.message;
    std::vector<int> expected;
    for (int k = 0; k < 6; ++k) {
      if (k != missing) expected.push_back(k);
    }
    EXPECT_EQ(BeadOfCandidate(id, 5), expected) << "missing " << missing;
    EXPECT_EQ(id.best.candidate_of_bead[missing], -1);
  }
}

TEST(StringIdentifierTest, DistractorsOffAndOnTheLineAreRejected) {
  ImageString string;
  string.angle_rad = -0.4;
  auto cands = Candidates(string, kUniform);
  // A lamp far away, a marker near the string but off its line, and a blob on the line halfway
  // between two beads.
  cands.push_back(At({600, 400}));
  cands.push_back(At(string.Bead(0.6) + Eigen::Vector2d(8, 4)));
  cands.push_back(At(string.Bead(0.625)));
  const Identification id =
      IdentifyString(cands, kUniform, IdentifierOptions{}, string.fixed_point);
  ASSERT_TRUE(id.success) << id.message;
  const auto bead_of = BeadOfCandidate(id, static_cast<int>(cands.size()));
  EXPECT_EQ(bead_of, (std::vector<int>{0, 1, 2, 3, 4, 5, -1, -1, -1}));
}

// A bead hidden behind a lamp-sized blob that lies near its place on the line (within the
// spacing tolerance, as in the benchmark room): the blob is not taken for the bead, because its
// area is far from what the other beads' areas predict at that depth; the others keep theirs.
TEST(StringIdentifierTest, BlobOfTheWrongSizeAtAHiddenBeadIsNotTheBead) {
  ImageString string;
  string.angle_rad = 0.2;
  string.perspective = 0.3;
  auto cands = Candidates(string, kUniform, {2});
  for (int k = 0, i = 0; k < 6; ++k) {
    if (k == 2) continue;
    // Area of a bead of radius 4 px at the depth of bead k: depth ~ 1 + c d.
    const double q = string.perspective * kUniform[k] + 1.0;
    cands[i++].area = static_cast<int>(std::lround(50.0 / (q * q)));
  }
  BeadCandidate lamp = At(string.Bead(kUniform[2]) + 0.1 * (string.Bead(0.5) - string.Bead(0.25)));
  lamp.area = 400;
  cands.push_back(lamp);
  IdentifierOptions opt;
  const Identification id = IdentifyString(cands, kUniform, opt, string.fixed_point);
  ASSERT_TRUE(id.success) << id.message;
  EXPECT_EQ(id.best.candidate_of_bead[2], -1);
  EXPECT_EQ(BeadOfCandidate(id, 6), (std::vector<int>{0, 1, 3, 4, 5, -1}));
  // Without the area test the lamp would be taken for bead 2: the test is what rejects it.
  opt.max_area_ratio = 0;
  const Identification loose = IdentifyString(cands, kUniform, opt, string.fixed_point);
  ASSERT_TRUE(loose.success) << loose.message;
  EXPECT_EQ(loose.best.candidate_of_bead[2], 5);
  // A bead of the right size there is accepted.
  cands.back().area = static_cast<int>(std::lround(50.0 / std::pow(0.3 * 0.75 + 1.0, 2)));
  cands.back().uv = string.Bead(kUniform[2]);
  const Identification right =
      IdentifyString(cands, kUniform, IdentifierOptions{}, string.fixed_point);
  ASSERT_TRUE(right.success) << right.message;
  EXPECT_EQ(right.best.candidate_of_bead[2], 5);
}

TEST(StringIdentifierTest, NearlyVerticalStringOnOneColumn) {
  ImageString string;
  string.fixed_point = {100.3, 20};
  string.angle_rad = 0.002;  // Beads within a fraction of a pixel of one column.
  const auto cands = Candidates(string, kIrregular);
  const Identification id = IdentifyString(cands, kIrregular, IdentifierOptions{}, std::nullopt);
  ASSERT_TRUE(id.success) << id.message;
  EXPECT_EQ(BeadOfCandidate(id, 6), (std::vector<int>{0, 1, 2, 3, 4, 5}));
}

TEST(StringIdentifierTest, StringLeavingTheImageNeedsTheFixedPoint) {
  ImageString string;
  string.angle_rad = 0.2;
  // The last two beads are out of the image: the four left fit every shift of a uniform string.
  const auto cands = Candidates(string, kUniform, {4, 5});
  const Identification free = IdentifyString(cands, kUniform, IdentifierOptions{}, std::nullopt);
  EXPECT_FALSE(free.success);
  EXPECT_GE(free.ties.size(), 3u);
  const Identification id =
      IdentifyString(cands, kUniform, IdentifierOptions{}, string.fixed_point);
  ASSERT_TRUE(id.success) << id.message;
  EXPECT_EQ(BeadOfCandidate(id, 4), (std::vector<int>{0, 1, 2, 3}));
  // The first two out of the image instead.
  const auto tail = Candidates(string, kUniform, {0, 1});
  const Identification id2 =
      IdentifyString(tail, kUniform, IdentifierOptions{}, string.fixed_point);
  ASSERT_TRUE(id2.success) << id2.message;
  EXPECT_EQ(BeadOfCandidate(id2, 4), (std::vector<int>{2, 3, 4, 5}));
}

TEST(StringIdentifierTest, RejectsNonCollinearAndWrongSpacing) {
  ImageString string;
  auto bent = Candidates(string, kUniform);
  bent[3].uv += Eigen::Vector2d(6, 0);  // Far off the line.
  bent[4].uv += Eigen::Vector2d(-7, 0);
  const Identification id = IdentifyString(bent, kUniform, IdentifierOptions{}, string.fixed_point);
  // The four beads still on the line may be identified, but never the displaced ones.
  if (id.success) {
    EXPECT_EQ(id.best.candidate_of_bead[3], -1);
    EXPECT_EQ(id.best.candidate_of_bead[4], -1);
  }
  // Evenly spaced blobs that are not the string's irregular spacing.
  const auto wrong = Candidates(string, kUniform);
  const Identification id2 = IdentifyString(wrong, kIrregular, IdentifierOptions{}, std::nullopt);
  EXPECT_FALSE(id2.success);
  EXPECT_TRUE(id2.ties.empty() || id2.best.num_matched < 6);
}

TEST(StringIdentifierTest, ThreeBeadStringUsesTheFixedPoint) {
  const std::vector<double> three = {0.3, 0.5, 0.8};
  ImageString string;
  string.angle_rad = 1.0;
  const auto cands = Candidates(string, three);
  // Without the fixed point only the spacing ratio (through the foreshortening bound) can
  // decide: it may stay ambiguous, but must never be wrong.
  const Identification free = IdentifyString(cands, three, IdentifierOptions{}, std::nullopt);
  if (free.success) {
    EXPECT_EQ(BeadOfCandidate(free, 3), (std::vector<int>{0, 1, 2}));
  }
  // A symmetric triple cannot be oriented by spacing at all.
  const std::vector<double> symmetric = {0.3, 0.6, 0.9};
  const auto sym = Candidates(string, symmetric);
  EXPECT_FALSE(IdentifyString(sym, symmetric, IdentifierOptions{}, std::nullopt).success);
  ASSERT_TRUE(IdentifyString(sym, symmetric, IdentifierOptions{}, string.fixed_point).success);
  const Identification id = IdentifyString(cands, three, IdentifierOptions{}, string.fixed_point);
  ASSERT_TRUE(id.success) << id.message;
  EXPECT_EQ(BeadOfCandidate(id, 3), (std::vector<int>{0, 1, 2}));
  // A fixed point that is not where the string's spacing puts it is refused.
  const Identification off =
      IdentifyString(cands, three, IdentifierOptions{}, string.fixed_point + string.Dir() * 40.0);
  EXPECT_FALSE(off.success);
}

TEST(StringIdentifierTest, VisibleFixedPointBead) {
  const std::vector<double> with_zero = {0.0, 0.3, 0.6, 0.9, 1.2};
  ImageString string;
  string.angle_rad = -0.7;
  const auto cands = Candidates(string, with_zero);
  const Identification id =
      IdentifyString(cands, with_zero, IdentifierOptions{}, string.fixed_point);
  ASSERT_TRUE(id.success) << id.message;
  EXPECT_EQ(BeadOfCandidate(id, 5), (std::vector<int>{0, 1, 2, 3, 4}));
}

TEST(StringIdentifierTest, VerifyAssignmentChecksSpacingAndFixedPoint) {
  ImageString string;
  string.angle_rad = 0.1;
  const auto cands = Candidates(string, kUniform);
  StringHypothesis h;
  EXPECT_TRUE(VerifyAssignment(cands, {0, 1, 2, 3, 4, 5}, kUniform, IdentifierOptions{},
                               string.fixed_point, &h));
  EXPECT_EQ(h.num_matched, 6);
  // Shifted by one: spacing fits, the fixed point does not.
  EXPECT_FALSE(VerifyAssignment(cands, {-1, 0, 1, 2, 3, 4}, kUniform, IdentifierOptions{},
                                string.fixed_point, &h));
  // Two beads swapped.
  EXPECT_FALSE(VerifyAssignment(cands, {0, 2, 1, 3, 4, 5}, kUniform, IdentifierOptions{},
                                string.fixed_point, &h));
}

TEST(StringIdentifierTest, OptionsCheck) {
  IdentifierOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.min_beads = 2;
  EXPECT_FALSE(o.Check().ok());
  o = IdentifierOptions{};
  o.spacing_tolerance = 0.6;
  EXPECT_FALSE(o.Check().ok());
}

}  // namespace
}  // namespace plumb::tracker
