// SPDX-License-Identifier: Apache-2.0
// Tests of the tracker option keys and the `tracker:` section of RIG.yaml.
#include "solver/tracker/tracker_options_io.h"

#include <gtest/gtest.h>

namespace plumb::tracker {
namespace {

TEST(TrackerOptionsIoTest, YamlSectionSetsOptions) {
  const std::string yaml = R"(
string:
  bead_distances_m: [0.25, 0.5, 0.75]
cameras:
  - id: cam0
    image_size: [640, 480]
tracker:
  polarity: dark
  color_mode: rgb
  color_rgb: [250, 30, 20]
  threshold: 90
  min_area_px: 6
  localization: centroid
  tracking: false
  spacing_tolerance: 0.15
  fallback_direction: none
)";
  TrackerOptions o;
  std::vector<std::string> warnings;
  ASSERT_TRUE(ApplyTrackerYaml(yaml, "RIG.yaml", &o, &warnings).ok());
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(o.score.polarity, Polarity::kDark);
  EXPECT_EQ(o.score.color_mode, ColorMode::kRgb);
  EXPECT_EQ(o.score.color_rgb[0], 250);
  EXPECT_EQ(o.score.color_rgb[2], 20);
  EXPECT_EQ(o.detector.threshold, 90);
  EXPECT_EQ(o.detector.min_area_px, 6);
  EXPECT_EQ(o.localizer.method, LocalizationMethod::kCentroid);
  EXPECT_FALSE(o.enable_tracking);
  EXPECT_DOUBLE_EQ(o.identifier.spacing_tolerance, 0.15);
  EXPECT_EQ(o.fallback_direction, FallbackDirection::kNone);
}

TEST(TrackerOptionsIoTest, NoSectionChangesNothingAndUnknownKeysWarn) {
  TrackerOptions o;
  ASSERT_TRUE(ApplyTrackerYaml("string: {bead_distances_m: [1, 2, 3]}\n", "R", &o).ok());
  EXPECT_EQ(o.detector.threshold, TrackerOptions{}.detector.threshold);
  std::vector<std::string> warnings;
  ASSERT_TRUE(ApplyTrackerYaml("tracker:\n  thresold: 3\n", "R.yaml", &o, &warnings).ok());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("R.yaml:2"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("tracker.thresold"), std::string::npos) << warnings[0];
}

TEST(TrackerOptionsIoTest, BadValuesNameFileLineAndKey) {
  TrackerOptions o;
  Status s = ApplyTrackerYaml("tracker:\n  min_area_px: many\n", "RIG.yaml", &o);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("RIG.yaml:2"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("min_area_px"), std::string::npos) << s.message();
  s = ApplyTrackerYaml("tracker:\n  polarity: purple\n", "RIG.yaml", &o);
  EXPECT_NE(s.message().find("purple"), std::string::npos) << s.message();
  s = ApplyTrackerYaml("tracker:\n  min_area_px: 50\n  max_area_px: 10\n", "RIG.yaml", &o);
  EXPECT_NE(s.message().find("max_area_px"), std::string::npos) << s.message();
  s = ApplyTrackerYaml("tracker: [1, 2]\n", "RIG.yaml", &o);
  EXPECT_FALSE(s.ok());
  s = ApplyTrackerYaml("tracker: {color_rgb: [1, 2]}\n", "RIG.yaml", &o);
  EXPECT_FALSE(s.ok());
  s = ApplyTrackerYaml("tracker: {a: [\n", "RIG.yaml", &o);
  EXPECT_FALSE(s.ok());
  // A failed section leaves the options untouched.
  EXPECT_EQ(o.detector.min_area_px, TrackerOptions{}.detector.min_area_px);
  EXPECT_EQ(ApplyTrackerYamlFile("/nonexistent/RIG.yaml", &o).code(), StatusCode::kNotFound);
}

TEST(TrackerOptionsIoTest, Assignments) {
  TrackerOptions o;
  EXPECT_TRUE(ApplyTrackerOptionAssignment("threshold=120", &o).ok());
  EXPECT_EQ(o.detector.threshold, 120);
  EXPECT_TRUE(ApplyTrackerOptionAssignment("color_rgb=10,20,30", &o).ok());
  EXPECT_EQ(o.score.color_rgb[1], 20);
  EXPECT_FALSE(ApplyTrackerOptionAssignment("threshold", &o).ok());
  EXPECT_FALSE(ApplyTrackerOptionAssignment("nonsense=1", &o).ok());
  EXPECT_FALSE(ApplyTrackerOptionAssignment("min_roundness=2", &o).ok());  // Check() fails.
  EXPECT_GT(TrackerOptionKeys().size(), 20u);
}

}  // namespace
}  // namespace plumb::tracker
