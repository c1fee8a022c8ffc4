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
  const Status s = ApplyTrackerYaml(yaml, "RIG.yaml", &o);
  ASSERT_TRUE(s.ok()) << s.ToString();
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

// One policy for every options file (solver/io/yaml_options.h): an unknown key is an error
// naming the file, the line, the key and the nearest valid key.
TEST(TrackerOptionsIoTest, NoSectionChangesNothingAndUnknownKeysAreErrors) {
  TrackerOptions o;
  ASSERT_TRUE(ApplyTrackerYaml("string: {bead_distances_m: [1, 2, 3]}\n", "R", &o).ok());
  ASSERT_TRUE(ApplyTrackerYaml("tracker:\n", "R", &o).ok());
  EXPECT_EQ(o.detector.threshold, TrackerOptions{}.detector.threshold);
  const Status s = ApplyTrackerYaml("tracker:\n  thresold: 3\n", "R.yaml", &o);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(),
            "R.yaml:2: unknown tracker option 'tracker.thresold' (did you mean 'threshold'?)");
  EXPECT_EQ(SetTrackerOption("min_aera_px", "3", &o).message(),
            "unknown tracker option 'tracker.min_aera_px' (did you mean 'min_area_px'?)");
}

TEST(TrackerOptionsIoTest, BadValuesNameFileLineAndKey) {
  TrackerOptions o;
  Status s = ApplyTrackerYaml("tracker:\n  min_area_px: many\n", "RIG.yaml", &o);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("RIG.yaml:2"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("min_area_px"), std::string::npos) << s.message();
  EXPECT_EQ(s.message(), "RIG.yaml:2: tracker.min_area_px must be an integer, got 'many'");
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
  EXPECT_TRUE(ApplyTrackerOptionAssignment("color_rgb=[1, 2, 3]", &o).ok());
  EXPECT_EQ(o.score.color_rgb[2], 3);
  EXPECT_FALSE(ApplyTrackerOptionAssignment("color_rgb=1,2", &o).ok());
  EXPECT_FALSE(ApplyTrackerOptionAssignment("color_rgb=1,2,3,4", &o).ok());
  EXPECT_TRUE(ApplyTrackerOptionAssignment("polarity= dark ", &o).ok());
  EXPECT_EQ(o.score.polarity, Polarity::kDark);
  EXPECT_FALSE(ApplyTrackerOptionAssignment("threshold", &o).ok());
  EXPECT_FALSE(ApplyTrackerOptionAssignment("nonsense=1", &o).ok());
  EXPECT_FALSE(ApplyTrackerOptionAssignment("min_roundness=2", &o).ok());  // Check() fails.
  EXPECT_GT(TrackerOptionKeys().size(), 20u);
}

}  // namespace
}  // namespace plumb::tracker
