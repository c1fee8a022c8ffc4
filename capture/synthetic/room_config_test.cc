// SPDX-License-Identifier: Apache-2.0
// Tests of the room YAML: the embedded default, a full custom room, and every kind of bad input
// refused with the file, the line, the key path and the problem.
#include "capture/synthetic/room_config.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "solver/math/constants.h"

namespace plumb::synthetic {
namespace {

std::string SourceDir() {
  const char* dir = std::getenv("PLUMB_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

constexpr const char* kMinimal = R"(
cameras:
  count: 2
  image_size: [640, 480]
  focal_length_px: 600
string:
  bead_distances_m: [0.3, 0.6]
)";

TEST(RoomConfigTest, DefaultRoomIsTheShippedFile) {
  const std::string file = ReadFile(SourceDir() + "/capture/synthetic/rooms/default.yaml");
  ASSERT_FALSE(file.empty()) << "PLUMB_SOURCE_DIR=" << SourceDir();
  EXPECT_EQ(file, std::string(kDefaultRoomYaml));
  StatusOr<SyntheticRoom> room = LoadRoom("default");
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  EXPECT_EQ(room->source, kDefaultRoomSource);
  EXPECT_EQ(room->scene.room.num_cameras, 8);
  EXPECT_EQ(room->scene.room.image_width, 1280);
  EXPECT_EQ(room->scene.room.image_height, 1024);
  EXPECT_EQ(room->scene.string.bead_distances_m, (std::vector<double>{0.25, 0.5, 0.75, 1.0}));
  EXPECT_EQ(room->render.pixel_format, PixelFormat::kMono8);
  EXPECT_EQ(room->render.distractor_count, 1);
  EXPECT_DOUBLE_EQ(room->observations.noise_sigma_px, 0.3);
  // The theta/phi ranges in degrees are those of Zhang (2004), §2.5.7, in radians.
  EXPECT_NEAR(room->scene.motion.theta_min_rad, kPi / 6, 1e-12);
  EXPECT_NEAR(room->scene.motion.phi_max_rad, 2 * kPi, 1e-12);
  EXPECT_TRUE(LoadRoom("").ok());
}

TEST(RoomConfigTest, ExampleRoomsLoad) {
  for (const char* name :
       {"default", "planar", "two_hangings", "zhang2004_experiment", "lab_rgb", "wand"}) {
    const std::string path = SourceDir() + "/capture/synthetic/rooms/" + name + ".yaml";
    StatusOr<SyntheticRoom> room = LoadRoom(path);
    EXPECT_TRUE(room.ok()) << path << ": " << room.status().ToString();
    if (room.ok()) {
      EXPECT_TRUE(sim::BuildScene(room->scene).ok()) << path;
    }
  }
}

TEST(RoomConfigTest, MinimalRoomKeepsTheDefaults) {
  StatusOr<SyntheticRoom> room = ParseRoomYaml(kMinimal, "min.yaml");
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  EXPECT_EQ(room->scene.room.num_cameras, 2);
  EXPECT_EQ(room->scene.room.image_width, 640);
  EXPECT_EQ(room->scene.room.focal_length_px, 600);
  EXPECT_EQ(room->scene.hangings.size(), 1u);
  EXPECT_EQ(room->scene.motion.mode, sim::MotionMode::kSpherical);
  EXPECT_EQ(room->scene.seed, 1u);
}

TEST(RoomConfigTest, FullRoomIsRead) {
  const std::string text = R"(
seed: 42
cameras:
  count: 3
  image_size: [800, 600]
  focal_length_px: 700
  ring_radius_m: 3
  look_at_m: [0, 0, 1.8]
  distortion: [-0.1, 0.01, 0, 0, 0]
  timing: {offset_ms: 1.5, offset_spread_ms: 2, capture_jitter_ms: 0.1, timestamp_bias_ms: -3,
           timestamp_jitter_ms: 0.05, drop_probability: 0.02}
  overrides:
    - {index: 1, id: side, image_size: [640, 480], fx: 650, cx: 300, distortion: [0, 0, 0, 0, 0],
       position_m: [0, 3, 2], look_at_m: [0, 0, 2], offset_ms: -1, drop_probability: 0.5}
string: {bead_distances_m: [0, 0.35, 0.7], bead_radius_m: 0.01}
hangings:
  - {fixed_point_m: [0, 0, 2.4], duration_s: 10}
  - {fixed_point_m: [0.5, 0, 2.4]}
motion: {mode: planar, plane_azimuth_deg: 45, damping_per_s: 0, push_rate_hz: 0.5}
sampling: {instant_rate_hz: 25, start_time_ns: 1000}
observations: {noise_sigma_px: 1.5, outlier_fraction: 0.1, outlier_range_px: [5, 50],
               include_invisible: true}
render: {pixel_format: BAYER_RGGB8, bead_color: [1, 0.8, 0.2], motion_blur: false,
         distractors: {count: 4, radius_px: [2, 5], level: 250}, occluders: {count: 2}}
)";
  StatusOr<SyntheticRoom> room = ParseRoomYaml(text, "full.yaml");
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  const sim::SceneOptions& s = room->scene;
  EXPECT_EQ(s.seed, 42u);
  EXPECT_EQ(s.room.num_cameras, 3);
  EXPECT_EQ(s.room.ring_radius_m, 3.0);
  ASSERT_TRUE(s.room.look_at_in_room.has_value());
  EXPECT_EQ(s.room.look_at_in_room->z(), 1.8);
  EXPECT_EQ(s.room.time_offset_ns, 1500000);
  EXPECT_EQ(s.room.time_offset_spread_ns, 2000000);
  EXPECT_EQ(s.room.timestamp_bias_ns, -3000000);
  EXPECT_DOUBLE_EQ(s.room.capture_jitter_ns, 100000.0);
  ASSERT_EQ(s.room.overrides.size(), 1u);
  const sim::CameraOverride& o = s.room.overrides[0];
  EXPECT_EQ(o.index, 1);
  EXPECT_EQ(*o.id, "side");
  EXPECT_EQ(*o.width, 640);
  EXPECT_EQ(*o.fx, 650.0);
  EXPECT_FALSE(o.fy.has_value());
  EXPECT_EQ(*o.time_offset_ns, -1000000);
  EXPECT_EQ(s.string.bead_distances_m.front(), 0.0);
  EXPECT_EQ(s.bead_radius_m, 0.01);
  ASSERT_EQ(s.hangings.size(), 2u);
  EXPECT_EQ(s.hangings[1].duration_s, 30.0);
  EXPECT_EQ(s.motion.mode, sim::MotionMode::kPlanar);
  EXPECT_EQ(s.motion.plane_azimuth_deg, 45.0);
  EXPECT_EQ(s.instant_rate_hz, 25.0);
  EXPECT_EQ(s.start_time_ns, 1000);
  EXPECT_EQ(room->observations.outlier_max_px, 50.0);
  EXPECT_TRUE(room->observations.include_invisible);
  EXPECT_EQ(room->render.pixel_format, PixelFormat::kBayerRggb8);
  EXPECT_FALSE(room->render.motion_blur);
  EXPECT_EQ(room->render.distractor_count, 4);
  EXPECT_EQ(room->render.occluder_count, 2);
  StatusOr<sim::SimulatedScene> scene = sim::BuildScene(s);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  EXPECT_EQ(scene->cameras[1].info.id, "side");
  EXPECT_EQ(scene->cameras[1].intrinsics.cx, 300.0);
}

// Replaces the first occurrence of `from` in the minimal room.
std::string Edit(const std::string& from, const std::string& to) {
  std::string text = kMinimal;
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

struct BadCase {
  const char* name;
  std::string text;
  std::vector<std::string> expected;  // Substrings of the message.
};

TEST(RoomConfigTest, BadInputIsRefusedWithFileKeyAndProblem) {
  const std::vector<BadCase> cases = {
      {"missing top-level section",
       "cameras: {count: 1, image_size: [4, 4], focal_length_px: 1}\n",
       {"room.yaml", "string", "missing required key"}},
      {"missing camera field",
       Edit("  focal_length_px: 600\n", ""),
       {"room.yaml:3", "cameras.focal_length_px", "missing required key"}},
      {"missing bead distances",
       Edit("  bead_distances_m: [0.3, 0.6]", "  bead_radius_m: 0.01"),
       {"string.bead_distances_m", "missing required key"}},
      {"wrong type (text for a number)",
       Edit("count: 2", "count: two"),
       {"room.yaml:3", "cameras.count", "must be an integer in 1..256", "'two'"}},
      {"wrong type (float for an integer)",
       Edit("count: 2", "count: 2.5"),
       {"cameras.count", "must be an integer"}},
      {"wrong keys (a size is [width, height] or {width, height})",
       Edit("[640, 480]", "{w: 640, h: 480}"),
       {"room.yaml:4", "unknown key 'cameras.image_size.w'", "width, height"}},
      {"wrong type (scalar for a size)",
       Edit("[640, 480]", "640"),
       {"room.yaml:4", "cameras.image_size", "must be [width, height]"}},
      {"wrong type (scalar for a section)",
       Edit("string:\n  bead_distances_m: [0.3, 0.6]", "string: 3"),
       {"string", "must be a mapping"}},
      {"negative size",
       Edit("[640, 480]", "[640, -480]"),
       {"room.yaml:4", "cameras.image_size", "2..65536", "-480"}},
      {"huge image",
       Edit("[640, 480]", "[65536, 65536]"),
       {"cameras.image_size", "100 megapixels", "65536"}},
      {"zero camera count", Edit("count: 2", "count: 0"), {"cameras.count", "1..256", "0"}},
      {"negative focal length",
       Edit("focal_length_px: 600", "focal_length_px: -600"),
       {"room.yaml:5", "cameras.focal_length_px", "must be > 0", "-600"}},
      {"unknown top-level key",
       std::string(kMinimal) + "lights: 3\n",
       {"room.yaml:8", "lights", "unknown key", "expected one of"}},
      {"unknown nested key",
       Edit("  focal_length_px: 600", "  focal_length_px: 600\n  zoom: 2"),
       {"room.yaml:6", "cameras.zoom", "unknown key"}},
      {"misspelt render key",
       std::string(kMinimal) + "render: {bead_lvl: 200}\n",
       {"render.bead_lvl", "unknown key", "did you mean 'bead_level'?"}},
      {"misspelt string key",
       Edit("  bead_distances_m: [0.3, 0.6]", "  bead_distances_m: [0.3, 0.6]\n  motoin: free"),
       {"room.yaml:8", "string.motoin", "did you mean 'motion'?"}},
      {"duplicate key", Edit("  count: 2", "  count: 2\n  count: 3"), {"cameras.count", "twice"}},
      {"bead distances not increasing",
       Edit("[0.3, 0.6]", "[0.6, 0.3]"),
       {"string.bead_distances_m", "strictly increasing"}},
      {"non-numeric list entry",
       Edit("[0.3, 0.6]", "[0.3, x]"),
       {"string.bead_distances_m[1]", "must be a number", "'x'"}},
      {"vector of the wrong length",
       std::string(kMinimal) + "hangings: [{fixed_point_m: [0, 0]}]\n",
       {"hangings[0].fixed_point_m", "a list of 3 numbers", "a list of 2"}},
      {"hanging without fixed point",
       std::string(kMinimal) + "hangings: [{duration_s: 3}]\n",
       {"hangings[0].fixed_point_m", "missing required key"}},
      {"empty hangings", std::string(kMinimal) + "hangings: []\n", {"hangings", "non-empty list"}},
      {"negative duration",
       std::string(kMinimal) + "hangings: [{fixed_point_m: [0,0,2], duration_s: -1}]\n",
       {"hangings[0].duration_s", "must be > 0"}},
      {"unknown motion mode",
       std::string(kMinimal) + "motion: {mode: wobbly}\n",
       {"room.yaml:8", "motion.mode", "wobbly", "spherical"}},
      {"probability out of range",
       std::string(kMinimal) + "observations: {outlier_fraction: 2}\n",
       {"observations.outlier_fraction", "must be in [0, 0.99]"}},
      {"bad pixel format",
       std::string(kMinimal) + "render: {pixel_format: JPEG}\n",
       {"render.pixel_format", "JPEG"}},
      {"bad boolean",
       std::string(kMinimal) + "render: {motion_blur: maybe}\n",
       {"render.motion_blur", "must be true or false"}},
      {"override of a missing camera",
       Edit("  focal_length_px: 600", "  focal_length_px: 600\n  overrides: [{index: 5}]"),
       {"cameras.overrides[0].index", "0..1", "5"}},
      {"override without index",
       Edit("  focal_length_px: 600", "  focal_length_px: 600\n  overrides: [{fx: 5}]"),
       {"cameras.overrides[0].index", "missing required key"}},
      {"override twice",
       Edit("  focal_length_px: 600",
            "  focal_length_px: 600\n  overrides: [{index: 1}, {index: 1}]"),
       {"cameras.overrides[1].index", "overridden twice"}},
      {"exposure longer than a frame",
       Edit("  focal_length_px: 600", "  focal_length_px: 600\n  exposure_us: 50000"),
       {"room.yaml", "exposure_us", "frame period"}},
      {"initial swing above the maximum",
       std::string(kMinimal) + "motion: {max_swing_angle_deg: 20, initial_swing_angle_deg: 30}\n",
       {"motion.initial_swing_angle_deg", "max_swing_angle_deg"}},
      {"range min > max",
       std::string(kMinimal) + "observations: {outlier_range_px: [50, 5]}\n",
       {"observations.outlier_range_px", "min <= max"}},
      {"YAML syntax error", "cameras: [count: 2\nstring: {\n", {"room.yaml:", "not valid YAML"}},
      {"not a mapping", "- 1\n- 2\n", {"room.yaml", "expected a mapping at the top"}},
      {"empty file", "", {"room.yaml", "expected a mapping"}},
  };
  for (const BadCase& c : cases) {
    StatusOr<SyntheticRoom> room = ParseRoomYaml(c.text, "room.yaml");
    ASSERT_FALSE(room.ok()) << c.name << ": accepted\n" << c.text;
    EXPECT_EQ(room.status().code(), StatusCode::kInvalidArgument) << c.name;
    for (const std::string& e : c.expected) {
      EXPECT_NE(room.status().message().find(e), std::string::npos)
          << c.name << ": '" << e << "' not in: " << room.status().message();
    }
  }
}

// The whole message of the tables' policy: file, line, key path, the problem and what was given.
TEST(RoomConfigTest, MessagesNameTheFileLineAndKeyPath) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      // Unknown keys: the nearest valid key, or the valid keys of that level.
      {std::string(kMinimal) + "render: {blur_sample: 4}\n",
       "room.yaml:8: unknown key 'render.blur_sample' (did you mean 'blur_samples'?)"},
      // A key at the wrong level: RIG.yaml's string.hangings, the cameras' timing at the top.
      {Edit("  bead_distances_m: [0.3, 0.6]",
            "  bead_distances_m: [0.3, 0.6]\n  hangings: [{motion: free}]"),
       "room.yaml:8: unknown key 'string.hangings' (expected one of: bead_distances_m, "
       "bead_radius_m, motion)"},
      {std::string(kMinimal) + "timing: {phase: random}\n",
       "room.yaml:8: unknown key 'timing' (expected one of: seed, cameras, string, hangings, "
       "motion, sampling, observations, render)"},
      {std::string(kMinimal) + "hangings: [{fixed_point_m: [0, 0, 2], wand: {}}]\n",
       "room.yaml:8: unknown key 'hangings[0].wand' (expected one of: motion, fixed_point_m, "
       "duration_s, volume_center_m, volume_half_size_m, wave_period_s)"},
      // Keys given twice: a section, a key of a list's entry.
      {std::string(kMinimal) + "string: {bead_distances_m: [0.5, 1]}\n",
       "room.yaml:8: key 'string' appears twice"},
      {std::string(kMinimal) + "hangings: [{fixed_point_m: [0, 0, 2], duration_s: 5, "
                               "duration_s: 6}]\n",
       "room.yaml:8: key 'hangings[0].duration_s' appears twice"},
      // Values: the entry of a list, a unit the field cannot hold, the rules across keys.
      {std::string(kMinimal) + "render: {bead_color: [1, 2, 1]}\n",
       "room.yaml:8: render.bead_color[1] must be in [0, 1], got 2"},
      {Edit("  focal_length_px: 600",
            "  focal_length_px: 600\n  distortion_variation: [0, -1, 0, 0, 0]"),
       "room.yaml:6: cameras.distortion_variation[1] must be >= 0, got -1"},
      {Edit("  focal_length_px: 600", "  focal_length_px: 600\n  timing: {offset_ms: 1e300}"),
       "room.yaml:6: cameras.timing.offset_ms is out of range, got 1e300"},
      {Edit("  focal_length_px: 600",
            "  focal_length_px: 600\n  overrides: [{index: 1}, {index: 1, fx: 500}]"),
       "room.yaml:6: cameras.overrides[1].index names camera 1, which is overridden twice"},
      {std::string(kMinimal) + "hangings:\n  - duration_s: 3\n",
       "room.yaml:9: missing required key 'hangings[0].fixed_point_m' (a hanging swinging from a "
       "fixed point; motion: free for a wand)"},
      {std::string(kMinimal) + "motion: {theta_range_deg: [90, 30]}\n",
       "room.yaml:8: motion.theta_range_deg must be [min, max] with min <= max, got [90, 30]"},
      {std::string(kMinimal) + "motion: {max_swing_angle_deg: 20}\n",
       "room.yaml:8: motion.initial_swing_angle_deg (25) must not exceed "
       "motion.max_swing_angle_deg (20)"},
      {std::string(kMinimal) + "seed: -1\n",
       "room.yaml:8: seed must be a non-negative integer, got -1"},
  };
  for (const auto& [text, message] : cases) {
    StatusOr<SyntheticRoom> room = ParseRoomYaml(text, "room.yaml");
    ASSERT_FALSE(room.ok()) << "accepted:\n" << text;
    EXPECT_EQ(room.status().code(), StatusCode::kInvalidArgument) << text;
    EXPECT_EQ(room.status().message(), message) << text;
  }
}

// An absent or null key (`key:`, `~`), a null section, keep the defaults.
TEST(RoomConfigTest, NullKeysKeepTheDefaults) {
  const std::string text = std::string(kMinimal) +
                           "seed: ~\nmotion:\nsampling: {instant_rate_hz: ~}\n"
                           "render:\n  bead_level: ~\n  motion_blur:\n  distractors:\n";
  StatusOr<SyntheticRoom> room = ParseRoomYaml(text, "null.yaml");
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  const SyntheticRoom defaults = *ParseRoomYaml(kMinimal, "min.yaml");
  EXPECT_EQ(room->scene.seed, 1u);
  EXPECT_EQ(room->scene.instant_rate_hz, defaults.scene.instant_rate_hz);
  EXPECT_EQ(room->scene.motion.max_swing_angle_deg, defaults.scene.motion.max_swing_angle_deg);
  EXPECT_EQ(room->render.bead_level, RenderOptions{}.bead_level);
  EXPECT_TRUE(room->render.motion_blur);
  EXPECT_EQ(room->render.distractor_count, RenderOptions{}.distractor_count);
  // A required key given as null is missing.
  StatusOr<SyntheticRoom> missing = ParseRoomYaml(Edit("count: 2", "count:"), "room.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().message(), "room.yaml:3: missing required key 'cameras.count'");
}

// Units: milliseconds and microseconds of the file are the nanoseconds of the options, degrees
// their radians.
TEST(RoomConfigTest, UnitsAreConverted) {
  const std::string text = Edit("  focal_length_px: 600",
                                "  focal_length_px: 600\n  line_delay_us: 12.5\n"
                                "  timing: {offset_ms: -0.25, capture_jitter_ms: 0.002}\n"
                                "  overrides: [{index: 0, offset_ms: 3, line_delay_us: 7}]") +
                           "motion: {theta_range_deg: [45, 90], phi_range_deg: [-90, 0]}\n";
  StatusOr<SyntheticRoom> room = ParseRoomYaml(text, "units.yaml");
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  const sim::RoomOptions& r = room->scene.room;
  EXPECT_DOUBLE_EQ(r.line_delay_ns, 12500.0);
  EXPECT_EQ(r.time_offset_ns, -250000);
  EXPECT_DOUBLE_EQ(r.capture_jitter_ns, 2000.0);
  ASSERT_EQ(r.overrides.size(), 1u);
  EXPECT_EQ(r.overrides[0].time_offset_ns, 3000000);
  EXPECT_EQ(r.overrides[0].line_delay_ns, 7000.0);
  EXPECT_DOUBLE_EQ(room->scene.motion.theta_min_rad, kPi / 4);
  EXPECT_DOUBLE_EQ(room->scene.motion.theta_max_rad, kPi / 2);
  EXPECT_DOUBLE_EQ(room->scene.motion.phi_min_rad, -kPi / 2);
  EXPECT_EQ(room->scene.motion.phi_max_rad, 0.0);
}

constexpr const char* kWandRoom = R"(
cameras: {count: 4, image_size: [640, 480], focal_length_px: 500}
string: {bead_distances_m: [0, 0.2, 0.5], motion: free}
hangings:
  - {duration_s: 20, volume_center_m: [0.1, 0, 1.3], volume_half_size_m: [0.5, 0.4, 0.3]}
)";

// A wand room: every instant's beads keep the wand's distances along a line, the wand's centre
// stays in its box (world origin at the box centre), and it moves smoothly (a hand, not a
// teleport) while turning through many directions.
TEST(RoomConfigTest, WandRoomWavesAWandThroughItsVolume) {
  StatusOr<SyntheticRoom> room = ParseRoomYaml(kWandRoom, "wand.yaml");
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  EXPECT_EQ(room->scene.string.motion, StringMotion::kFree);
  EXPECT_TRUE(room->scene.string.hanging_motions.empty());
  room->scene.SetNumInstantsPerHanging(400);
  StatusOr<sim::SimulatedScene> scene = sim::SimulateScene(room->scene);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  EXPECT_EQ(scene->MakeRig().string.motion, StringMotion::kFree);
  const Eigen::Vector3d half(0.5, 0.4, 0.3);
  double max_step_m = 0, min_z = 1, max_z = -1, min_x = 1, max_x = -1;
  for (size_t i = 0; i < scene->instants.size(); ++i) {
    const sim::SimInstant& at = scene->instants[i];
    ASSERT_EQ(at.beads_in_world.size(), 3u);
    EXPECT_NEAR((at.beads_in_world[1] - at.beads_in_world[0]).norm(), 0.2, 1e-12);
    EXPECT_NEAR((at.beads_in_world[2] - at.beads_in_world[0]).norm(), 0.5, 1e-12);
    // The centre in the room frame: within the box around [0.1, 0, 1.3].
    const Eigen::Vector3d centre =
        scene->world_from_room.Inverse() * (0.5 * (at.beads_in_world[0] + at.beads_in_world[2]));
    const Eigen::Vector3d offset = centre - Eigen::Vector3d(0.1, 0, 1.3);
    for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(offset[k]), half[k] + 1e-9) << i;
    const Eigen::Vector3d d = at.pose.direction_world;
    min_z = std::min(min_z, d.z());
    max_z = std::max(max_z, d.z());
    min_x = std::min(min_x, d.x());
    max_x = std::max(max_x, d.x());
    if (i > 0) {
      max_step_m = std::max(
          max_step_m, (at.beads_in_world[2] - scene->instants[i - 1].beads_in_world[2]).norm());
    }
  }
  // At 10 Hz a 4 s sweep moves the far bead by some centimetres, never by the whole volume.
  EXPECT_LT(max_step_m, 0.35);
  EXPECT_GT(max_step_m, 0.01);
  EXPECT_LT(min_z, -0.5);
  EXPECT_GT(max_z, 0.5);
  EXPECT_LT(min_x, -0.7);
  EXPECT_GT(max_x, 0.7);
  // The world origin is the volume's centre: the room frame's [0.1, 0, 1.3].
  EXPECT_NEAR((scene->world_from_room * Eigen::Vector3d(0.1, 0, 1.3)).norm(), 0.0, 1e-9);
}

// One fixed hanging then a wand: RIG.yaml gets each hanging's motion.
TEST(RoomConfigTest, MixedHangingsListTheirMotions) {
  const std::string text = std::string(kMinimal) + R"(hangings:
  - {fixed_point_m: [0, 0, 2.5], duration_s: 5}
  - {motion: free, duration_s: 5, wave_period_s: 3}
)";
  StatusOr<SyntheticRoom> room = ParseRoomYaml(text, "mixed.yaml");
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  const std::vector<StringMotion> expected = {StringMotion::kFixedPoint, StringMotion::kFree};
  EXPECT_EQ(room->scene.string.hanging_motions, expected);
  EXPECT_EQ(room->scene.hangings[1].wand.wave_period_s, 3.0);
  StatusOr<sim::SimulatedScene> scene = sim::SimulateScene(room->scene);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  EXPECT_EQ(scene->MakeRig().string.hanging_motions, expected);
  // The fixed hanging's string hangs from the origin; the wand moves.
  EXPECT_LT(scene->instants.front().pose.fixed_point_world.norm(), 1e-12);
  const size_t last = scene->instants.size() - 1;
  EXPECT_EQ(scene->instants[last].hanging, HangingId(1));
  EXPECT_GT((scene->instants[last].pose.fixed_point_world -
             scene->instants[last - 1].pose.fixed_point_world)
                .norm(),
            1e-4);
}

TEST(RoomConfigTest, BadWandKeysAreRefused) {
  // The string section comes first: the lines count from it.
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"string: {bead_distances_m: [0, 0.5], motion: wobbly}",
       {"room.yaml:1", "string.motion", "one of fixed_point, free", "wobbly"}},
      {"string: {bead_distances_m: [0, 0.5], motion: free}\n"
       "hangings: [{fixed_point_m: [0, 0, 2]}]",
       {"room.yaml:2", "hangings[0].fixed_point_m", "no fixed point", "volume_center_m"}},
      {"string: {bead_distances_m: [0.2, 0.5]}\n"
       "hangings: [{fixed_point_m: [0, 0, 2], wave_period_s: 2}]",
       {"room.yaml:2", "hangings[0].wave_period_s", "only for a free hanging"}},
      {"string: {bead_distances_m: [0, 0.5]}\nhangings: [{motion: free, wave_period_s: 0}]",
       {"room.yaml:2", "hangings[0].wave_period_s", "must be > 0"}},
      {"string: {bead_distances_m: [0, 0.5]}\n"
       "hangings: [{motion: free, volume_half_size_m: [1, -1, 1]}]",
       {"room.yaml:2", "hangings[0].volume_half_size_m", ">= 0"}},
      {"string: {bead_distances_m: [0, 0.5]}\n"
       "hangings: [{motion: free}, {fixed_point_m: [0, 0, 2]}]",
       {"room.yaml:1", "string.bead_distances_m", "two beads away from the fixed point"}},
      {"string: {bead_distances_m: [0.5], motion: free}",
       {"room.yaml:1", "string.bead_distances_m", "two beads"}},
  };
  for (const auto& [text, expected] : cases) {
    const std::string room_text =
        text + "\ncameras: {count: 2, image_size: [640, 480], focal_length_px: 600}\n";
    StatusOr<SyntheticRoom> room = ParseRoomYaml(room_text, "room.yaml");
    ASSERT_FALSE(room.ok()) << room_text;
    EXPECT_EQ(room.status().code(), StatusCode::kInvalidArgument) << text;
    for (const std::string& e : expected) {
      EXPECT_NE(room.status().message().find(e), std::string::npos)
          << "'" << e << "' not in: " << room.status().message();
    }
  }
  // A 2-bead wand alone is fine (bead 0 at the end).
  EXPECT_TRUE(ParseRoomYaml("string: {bead_distances_m: [0, 0.5]}\n"
                            "hangings: [{motion: free}]\n"
                            "cameras: {count: 2, image_size: [640, 480], focal_length_px: 600}\n",
                            "room.yaml")
                  .ok());
}

// Free-running clocks: a random phase over the instant period, per-camera latency and counter
// start (drawn from the seed, replaced by overrides), a rolling shutter's line delay.
TEST(RoomConfigTest, FreeRunningClocksAndRollingShutter) {
  const std::string text = std::string(kMinimal) + R"(sampling: {instant_rate_hz: 20}
)";
  std::string free = text;
  free.replace(free.find("  focal_length_px: 600\n"), 22,
               "  focal_length_px: 600\n  line_delay_us: 30\n"
               "  timing: {phase: random, latency_spread_ms: 8, own_counters: true}\n"
               "  overrides: [{index: 1, latency_ms: -3, counter_start: 42, line_delay_us: 0}]\n");
  StatusOr<SyntheticRoom> room = ParseRoomYaml(free, "free.yaml");
  ASSERT_TRUE(room.ok()) << room.status().ToString();
  EXPECT_EQ(room->scene.room.time_offset_spread_ns, 25'000'000);  // Half of the 50 ms period.
  EXPECT_DOUBLE_EQ(room->scene.room.line_delay_ns, 30000.0);
  const std::vector<CameraClock> clocks = DrawCameraClocks(*room);
  ASSERT_EQ(clocks.size(), 2u);
  EXPECT_LE(std::abs(clocks[0].latency_ns), 8'000'000);
  EXPECT_LT(clocks[0].counter_start, kMaxCounterStart);
  EXPECT_EQ(clocks[1].latency_ns, -3'000'000);
  EXPECT_EQ(clocks[1].counter_start, 42u);
  StatusOr<sim::SimulatedScene> scene = sim::BuildScene(room->scene);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  EXPECT_DOUBLE_EQ(scene->cameras[0].line_delay_ns, 30000.0);
  EXPECT_DOUBLE_EQ(scene->cameras[1].line_delay_ns, 0.0);
  // The default room stays synchronized: no latency, shared counters.
  StatusOr<SyntheticRoom> plain = ParseRoomYaml(text, "plain.yaml");
  ASSERT_TRUE(plain.ok());
  for (const CameraClock& c : DrawCameraClocks(*plain)) {
    EXPECT_EQ(c.latency_ns, 0);
    EXPECT_EQ(c.counter_start, 0u);
  }
  for (const auto& [snippet, message] : std::vector<std::pair<std::string, std::string>>{
           {"  timing: {phase: sometimes}\n", "cameras.timing.phase must be one of fixed, random"},
           {"  timing: {phase: random, offset_spread_ms: 2}\n", "give one of the two"},
           {"  overrides: [{index: 0, counter_start: -1}]\n", "counter_start must be in 0..999999"},
           {"  line_delay_us: -1\n", "line_delay_us"}}) {
    std::string bad = text;
    bad.insert(bad.find("string:"), snippet);
    StatusOr<SyntheticRoom> r = ParseRoomYaml(bad, "bad.yaml");
    ASSERT_FALSE(r.ok()) << snippet;
    EXPECT_NE(r.status().message().find(message), std::string::npos) << r.status().message();
  }
}

TEST(RoomConfigTest, MissingOrUnreadableFile) {
  StatusOr<SyntheticRoom> room = LoadRoom("/nonexistent/room.yaml");
  ASSERT_FALSE(room.ok());
  EXPECT_EQ(room.status().code(), StatusCode::kNotFound);
  EXPECT_NE(room.status().message().find("/nonexistent/room.yaml"), std::string::npos);
  room = LoadRoom("/tmp");
  ASSERT_FALSE(room.ok());
  EXPECT_NE(room.status().message().find("directory"), std::string::npos);
}

}  // namespace
}  // namespace plumb::synthetic
