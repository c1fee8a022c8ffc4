// SPDX-License-Identifier: Apache-2.0
// Tests of the RIG.yaml reader and writer: accepted variations, each error, round trip.
#include "solver/io/rig_yaml.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include "solver/io/text_file.h"
#include "solver/logging.h"

namespace plumb {
namespace {

void ExpectError(const std::string& text, const std::string& fragment) {
  auto r = ParseRigYaml(text, "rig.yaml");
  ASSERT_FALSE(r.ok()) << "accepted:\n" << text;
  EXPECT_NE(r.status().message().find(fragment), std::string::npos)
      << "message '" << r.status().message() << "' lacks '" << fragment << "'";
}

TEST(RigYaml, ReadsContractExample) {
  auto r = ParseRigYaml(
      "string:\n  bead_distances_m: [0.0, 0.35, 0.7]\ncameras:\n"
      "  - id: cam0\n    image_size: [640, 480]\n"
      "  - {id: 3, image_size: [1280, 1024]}\n",
      "rig.yaml");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->cameras.size(), 2u);
  EXPECT_EQ(r->cameras[0].id, "cam0");
  EXPECT_EQ(r->cameras[0].width, 640);
  EXPECT_EQ(r->cameras[0].height, 480);
  EXPECT_EQ(r->cameras[1].id, "3");  // A numeric id is its text.
  EXPECT_EQ(r->cameras[1].width, 1280);
  ASSERT_EQ(r->string.bead_distances_m.size(), 3u);
  EXPECT_DOUBLE_EQ(r->string.bead_distances_m[1], 0.35);
  EXPECT_TRUE(r->string.FixedPointVisible());
}

// One policy for every options file (solver/io/yaml_options.h): a key RIG.yaml does not have is
// an error naming the nearest valid key; `tracker` (plumb track's options) is valid.
TEST(RigYaml, UnknownKeysAreErrorsNamingTheNearestValidKey) {
  const std::string rig =
      "string:\n  bead_distances_m: [0.2, 0.4]\ntracker:\n  polarity: bright\n"
      "cameras:\n  - id: a\n    image_size: {width: 64, height: 48}\n";
  auto r = ParseRigYaml(rig, "rig.yaml");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->cameras[0].height, 48);
  ExpectError("version: 2\n" + rig,
              "rig.yaml:1: unknown key 'version' (expected one of: string, cameras, tracker)");
  ExpectError(
      "string:\n  bead_distance_m: [0.2, 0.4]\ncameras: []\n",
      "rig.yaml:2: unknown key 'string.bead_distance_m' (did you mean 'bead_distances_m'?)");
  ExpectError(rig + "    serial: X1\n", "rig.yaml:8: unknown key 'cameras[0].serial'");
  ExpectError(rig + "    image_sise: [1, 2]\n",
              "unknown key 'cameras[0].image_sise' (did you mean 'image_size'?)");
  ExpectError(rig + "  - {id: b, image_size: {w: 1, h: 2}}\n",
              "unknown key 'cameras[1].image_size.w' (expected one of: width, height)");
  ExpectError(rig + "cameras: []\n", "rig.yaml:8: key 'cameras' appears twice");
}

TEST(RigYaml, RejectsMissingAndMistypedKeys) {
  const std::string cams = "cameras:\n  - id: c\n    image_size: [640, 480]\n";
  const std::string str = "string:\n  bead_distances_m: [0.1, 0.2, 0.3]\n";
  ExpectError("", "expected a mapping");
  ExpectError("string: [\n", "not valid YAML");
  ExpectError(cams, "missing required key 'string'");
  ExpectError("string: 3\n" + cams, "rig.yaml:1: string must be a mapping, got '3'");
  ExpectError("string:\n  beads: [1]\n" + cams, "rig.yaml:2: unknown key 'string.beads'");
  ExpectError("string:\n  bead_distances_m: ~\n" + cams,
              "missing required key 'string.bead_distances_m'");
  ExpectError("string:\n  bead_distances_m: 0.5\n" + cams, "must be a list of numbers");
  ExpectError("string:\n  bead_distances_m: [0.1, abc]\n" + cams,
              "rig.yaml:2: string.bead_distances_m[1] must be a number, got 'abc'");
  ExpectError("string:\n  bead_distances_m: [0.1, .nan]\n" + cams, "must be");
  ExpectError("string:\n  bead_distances_m: [0.1, 0.3, 0.2]\n" + cams, "strictly increasing");
  ExpectError("string:\n  bead_distances_m: [0.1, 0.1, 0.2]\n" + cams, "strictly increasing");
  ExpectError("string:\n  bead_distances_m: [-0.1, 0.1, 0.2]\n" + cams, "negative");
  ExpectError("string:\n  bead_distances_m: [0.0, 0.1]\n" + cams, "at least two beads");
  ExpectError("string:\n  bead_distances_m: []\n" + cams, "empty");
  ExpectError(str, "missing required key 'cameras'");
  ExpectError(str + "cameras: {id: c}\n", "cameras must be a list, got a mapping");
  ExpectError(str + "cameras: []\n", "no camera");
  ExpectError(str + "cameras:\n  - image_size: [1, 1]\n", "missing required key 'cameras[0].id'");
  ExpectError(str + "cameras:\n  - id: [1]\n    image_size: [1, 1]\n",
              "cameras[0].id must be a name or a number, got a list");
  ExpectError(str + "cameras:\n  - id: c\n", "missing required key 'cameras[0].image_size'");
  ExpectError(str + "cameras:\n  - id: c\n    image_size: 640\n",
              "cameras[0].image_size must be [width, height]");
  ExpectError(str + "cameras:\n  - id: c\n    image_size: [640, 480, 3]\n", "[width, height]");
  ExpectError(str + "cameras:\n  - id: c\n    image_size: [640.5, 480]\n",
              "image_size[0] (width) must be a positive integer");
  ExpectError(str + "cameras:\n  - id: c\n    image_size: [640, -480]\n", "image_size[1] (height)");
  ExpectError(str +
                  "cameras:\n  - id: c\n    image_size: [1, 1]\n  - id: c\n    image_size: [1, "
                  "1]\n",
              "'c' appears twice");
}

// string.motion and string.hangings (a hand-held wand, issue 12): fixed_point by default, free
// for every hanging or per hanging; a wrong motion, a wrong entry, a wand of one bead are refused
// naming the key; the rig reads back from its YAML.
TEST(RigYaml, StringMotionKeys) {
  auto rig = [](const std::string& distances, const std::string& string_extra) {
    return "string:\n  bead_distances_m: " + distances + "\n" + string_extra +
           "cameras:\n  - id: a\n    image_size: [64, 48]\n";
  };
  auto parse = [&](const std::string& text) {
    auto r = ParseRigYaml(text, "rig.yaml");
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return r.ok() ? r->string : BeadString{};
  };
  const BeadString plain = parse(rig("[0.2, 0.4]", ""));
  EXPECT_EQ(plain.motion, StringMotion::kFixedPoint);
  EXPECT_FALSE(plain.AnyFree());
  EXPECT_EQ(parse(rig("[0.2, 0.4]", "  motion: fixed_point\n")).motion, StringMotion::kFixedPoint);
  const BeadString wand = parse(rig("[0, 0.5]", "  motion: free\n"));
  EXPECT_EQ(wand.motion, StringMotion::kFree);
  EXPECT_TRUE(wand.AnyFree());
  EXPECT_FALSE(wand.AnyFixed());
  const BeadString mixed =
      parse(rig("[0, 0.2, 0.5]", "  hangings:\n    - motion: free\n    - {motion: fixed_point}\n"));
  ASSERT_EQ(mixed.hanging_motions.size(), 2u);
  EXPECT_EQ(mixed.MotionOf(0), StringMotion::kFree);
  EXPECT_EQ(mixed.MotionOf(1), StringMotion::kFixedPoint);
  EXPECT_TRUE(mixed.AnyFree() && mixed.AnyFixed());
  // Round trip.
  Rig back_rig;
  back_rig.string = mixed;
  CameraInfo camera;
  camera.id = "a";
  camera.width = 64;
  camera.height = 48;
  back_rig.cameras = {camera};
  auto back = ParseRigYaml(RigToYaml(back_rig), "back.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->string.hanging_motions, mixed.hanging_motions);
  back_rig.string = wand;
  back = ParseRigYaml(RigToYaml(back_rig), "back.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->string.motion, StringMotion::kFree);

  ExpectError(rig("[0.2, 0.4]", "  motion: swinging\n"),
              "rig.yaml:3: string.motion must be fixed_point (a string swinging from a fixed "
              "point) or free (a hand-held wand), got 'swinging'");
  ExpectError(rig("[0.2, 0.4]", "  hangings:\n    - motion: flying\n"),
              "string.hangings[0].motion must be fixed_point");
  ExpectError(rig("[0.2, 0.4]", "  hangings:\n    - speed: 1\n"), "string.hangings[0]");
  ExpectError(rig("[0.2, 0.4]", "  hangings: []\n"), "string.hangings");
  // One bead: no scale for a wand.
  ExpectError(rig("[0.0]", "  motion: free\n"), "a free wand needs at least two beads (has 1)");
  // Two beads are enough for a wand (its bead 0 is no fixed point), not for a fixed point.
  EXPECT_EQ(parse(rig("[0, 0.5]", "  motion: free\n")).NumBeads(), 2);
  ExpectError(rig("[0, 0.5]", ""), "at least two beads away from the fixed point");
}

// The camera keys of the open issues: a wrong shutter or a negative delay is refused naming it.
TEST(RigYaml, ShutterKeysAreChecked) {
  auto rig = [](const std::string& camera_extra) {
    return "string:\n  bead_distances_m: [0.2, 0.4]\n"
           "cameras:\n  - id: a\n    image_size: [64, 48]\n" +
           camera_extra;
  };
  auto r = ParseRigYaml(rig("    shutter: global\n    line_delay_ns: 0\n"), "rig.yaml");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectError(rig("    shutter: fast\n"),
              "rig.yaml:6: cameras[0].shutter must be global or rolling, got 'fast'");
  ExpectError(rig("    line_delay_ns: -1\n"), "cameras[0].line_delay_ns must be >= 0, got -1");
}

// The shutter keys are read for real: global by default with no delay, rolling with a given
// delay (held fixed by the bundle) or without one (estimated); a delay on a global shutter, a
// negative or non-finite one, is refused naming the camera.
TEST(RigYaml, ShutterKeys) {
  auto rig = [](const std::string& camera_extra) {
    return "string:\n  bead_distances_m: [0.2, 0.4]\ncameras:\n  - id: a\n    image_size: [64, "
           "48]\n" +
           camera_extra;
  };
  auto parse = [&](const std::string& extra) {
    auto r = ParseRigYaml(rig(extra), "rig.yaml");
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return r.ok() ? r->cameras.at(0) : CameraInfo{};
  };
  const CameraInfo plain = parse("");
  EXPECT_EQ(plain.shutter, Shutter::kGlobal);
  EXPECT_FALSE(plain.LineDelayGiven());
  const CameraInfo given = parse("    shutter: rolling\n    line_delay_ns: 29.6\n");
  EXPECT_EQ(given.shutter, Shutter::kRolling);
  EXPECT_DOUBLE_EQ(given.line_delay_ns, 29.6);
  const CameraInfo estimated = parse("    shutter: rolling\n");
  EXPECT_EQ(estimated.shutter, Shutter::kRolling);
  EXPECT_FALSE(estimated.LineDelayGiven());
  const CameraInfo zero = parse("    shutter: global\n    line_delay_ns: 0\n");
  EXPECT_EQ(zero.shutter, Shutter::kGlobal);
  EXPECT_EQ(zero.line_delay_ns, 0.0);
  // Written back and read again: the same keys.
  Rig written;
  written.string.bead_distances_m = {0.2, 0.4};
  written.cameras = {given, estimated, plain};
  written.cameras[1].id = "b";
  written.cameras[2].id = "c";
  auto back = ParseRigYaml(RigToYaml(written), "back.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->cameras[0].shutter, Shutter::kRolling);
  EXPECT_DOUBLE_EQ(back->cameras[0].line_delay_ns, 29.6);
  EXPECT_EQ(back->cameras[1].shutter, Shutter::kRolling);
  EXPECT_FALSE(back->cameras[1].LineDelayGiven());
  EXPECT_EQ(back->cameras[2].shutter, Shutter::kGlobal);
  ExpectError(rig("    line_delay_ns: 29.6\n"),
              "rig.yaml: cameras[0].line_delay_ns (camera 'a') is 29.6");
  ExpectError(rig("    shutter: rolling\n    line_delay_ns: .nan\n"), "line_delay_ns");
}

TEST(RigYaml, CamerasOnlyRigHasAnOptionalString) {
  const std::string path =
      ::testing::TempDir() + "/plumb_cameras_only_rig_" + std::to_string(::getpid()) + ".yaml";
  auto write = [&](const std::string& text) { ASSERT_TRUE(io::WriteTextFile(path, text).ok()); };
  write("cameras:\n  - id: cam0\n    image_size: [640, 480]\n");
  auto cams = ReadRigCamerasYaml(path);
  ASSERT_TRUE(cams.ok()) << cams.status().ToString();
  ASSERT_EQ(cams->size(), 1u);
  EXPECT_EQ((*cams)[0].width, 640);
  EXPECT_FALSE(ReadRigYaml(path).ok());  // `plumb solve` still needs the string.
  write("string:\n  bead_distances_m: [0.5, 0.2]\ncameras:\n  - id: a\n    image_size: [6, 4]\n");
  EXPECT_FALSE(ReadRigCamerasYaml(path).ok());  // A present string is still checked.
  write("cameras:\n  - id: a\n    image_size: [6, 4]\n  - id: a\n    image_size: [6, 4]\n");
  auto dup = ReadRigCamerasYaml(path);
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.status().message().find("appears twice"), std::string::npos);
}

// Found by the rig_yaml fuzz target: an id with bytes that are not UTF-8 was accepted, and
// RigToYaml wrote it back as another id.
TEST(RigYaml, CameraIdsMustBeUtf8) {
  const std::string head = "string:\n  bead_distances_m: [0.0, 0.35, 0.70]\ncameras:\n  - id: ";
  const std::string tail = "\n    image_size: [640, 480]\n";
  // \x31 is '1' (a 1 right after \xbc would extend that escape).
  for (const std::string bad :
       {"cam0\xbc\xbc\x31", "\xc0\xafx", "a\xed\xa0\x80", "z\xe2\x82", "\xf4\x90\x80\x80"}) {
    ExpectError(head + bad + tail, "cameras[0].id is not valid UTF-8 text");
  }
  for (const std::string good : {"cam0", "kam\xc3\xa9ra", "\xe2\x82\xac", "\xf0\x9f\x93\xb7"}) {
    auto rig = ParseRigYaml(head + good + tail, "rig.yaml");
    ASSERT_TRUE(rig.ok()) << rig.status().message();
    auto again = ParseRigYaml(RigToYaml(*rig), "written.yaml");
    ASSERT_TRUE(again.ok()) << again.status().message();
    EXPECT_EQ(again->cameras[0].id, good);
  }
}

TEST(RigYaml, MissingFileIsNotFound) {
  auto r = ReadRigYaml("/nonexistent/rig.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
}

TEST(RigYaml, RoundTrip) {
  Rig rig;
  rig.string.bead_distances_m = {0.0, 0.1 + 0.2, 1.0 / 3.0};
  rig.cameras = {{"0", 640, 480}, {"cam: \"x\"", 1, 2}, {"yes", 3, 4}};
  const std::string path =
      ::testing::TempDir() + "/rig_yaml_roundtrip_" + std::to_string(::getpid()) + ".yaml";
  ASSERT_TRUE(WriteRigYaml(path, rig).ok());
  auto back = ReadRigYaml(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString() << "\n" << RigToYaml(rig);
  ASSERT_EQ(back->cameras.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back->cameras[i].id, rig.cameras[i].id);
    EXPECT_EQ(back->cameras[i].width, rig.cameras[i].width);
    EXPECT_EQ(back->cameras[i].height, rig.cameras[i].height);
  }
  EXPECT_EQ(back->string.bead_distances_m, rig.string.bead_distances_m);
}

}  // namespace
}  // namespace plumb
