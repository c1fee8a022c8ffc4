// SPDX-License-Identifier: Apache-2.0
// Tests of the table-driven options reader: the key policy (unknown keys with the nearest valid
// one, duplicates, required keys), typed values and their ranges, nested sections and lists,
// key=value maps, and the rendered YAML reading back to the same values.
#include "solver/io/yaml_options.h"

#include <gtest/gtest.h>

namespace plumb::io {
namespace {

enum class Colour { kRed, kGreen };

struct Point {
  std::string name;
  std::vector<double> xyz;
  Colour colour = Colour::kRed;
};

struct Limits {
  int min_beads = 3;
  double tolerance_s = 0.004;
  std::optional<double> exposure_us;
};

struct Settings {
  std::string title = "plumb";
  bool enabled = true;
  int64_t count = 10;
  uint64_t seed = 0;
  std::string level = "info";
  Limits limits;
  std::vector<Point> points;
  std::map<std::string, std::string> extra;
};

const OptionTable<Point>& PointTable() {
  static const auto* table =
      &(*new OptionTable<Point>())
           .Text("name", &Point::name, TextLength{1, 16}, "the point's name")
           .Required()
           .Numbers("xyz", &Point::xyz, ListSize::Exactly(3), Range{}, "position, metres")
           .Enum("colour", &Point::colour,
                 std::vector<std::pair<std::string, Colour>>{{"red", Colour::kRed},
                                                             {"green", Colour::kGreen}},
                 "red | green");
  return *table;
}

const OptionTable<Limits>& LimitsTable() {
  static const auto* table =
      &(*new OptionTable<Limits>())
           .Int("min_beads", &Limits::min_beads, IntRange::Closed(1, 1000), "fewest beads")
           .Number("tolerance_s", &Limits::tolerance_s, Range::AboveUpTo(0.0, 1.0),
                   "synchronisation tolerance, seconds")
           .Number("exposure_us", &Limits::exposure_us, Range::Above(0.0), "exposure, us");
  return *table;
}

const OptionTable<Settings>& SettingsTable() {
  static const auto* table =
      &(*new OptionTable<Settings>())
           .Text("title", &Settings::title, "a title")
           .Bool("enabled", &Settings::enabled, "on or off")
           .Int("count", &Settings::count, IntRange::AtLeast(1), "how many")
           .Int("seed", &Settings::seed, IntRange{}, "random seed")
           .Choice("level", &Settings::level, {"debug", "info"}, "debug | info")
           .Section("limits", &Settings::limits, LimitsTable(), "the limits")
           .List("points", &Settings::points, PointTable(), ListSize{}, "the points")
           .Strings("extra", &Settings::extra, /*allow_lists=*/true, "anything else")
           .Check([](const YamlValue& map, Settings* s) -> Status {
             if (s->count > 5 && !s->enabled) return map.Error("count > 5 needs enabled");
             return Status::Ok();
           });
  return *table;
}

StatusOr<Settings> Read(const std::string& yaml) {
  Settings s;
  PLUMB_RETURN_IF_ERROR(SettingsTable().ReadDocument(yaml, "s.yaml", &s));
  return s;
}

void ExpectError(const std::string& yaml, const std::string& message) {
  const StatusOr<Settings> s = Read(yaml);
  ASSERT_FALSE(s.ok()) << "accepted:\n" << yaml;
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.status().message(), message);
}

TEST(YamlOptionsTest, ReadsEveryKindOfValue) {
  const StatusOr<Settings> s = Read(R"(
title: "a: b"
enabled: no
count: 4
seed: 12
level: debug
limits: {min_beads: 5, exposure_us: 2000}
points:
  - {name: p, xyz: [1, 2, 3.5]}
  - name: q
    colour: green
extra: {a: 1, colour: [255, 0, 0]}
)");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->title, "a: b");
  EXPECT_FALSE(s->enabled);
  EXPECT_EQ(s->count, 4);
  EXPECT_EQ(s->seed, 12u);
  EXPECT_EQ(s->level, "debug");
  EXPECT_EQ(s->limits.min_beads, 5);
  EXPECT_DOUBLE_EQ(s->limits.tolerance_s, 0.004);  // Absent: the default stays.
  EXPECT_EQ(s->limits.exposure_us, 2000.0);
  ASSERT_EQ(s->points.size(), 2u);
  EXPECT_EQ(s->points[0].xyz, (std::vector<double>{1, 2, 3.5}));
  EXPECT_EQ(s->points[1].colour, Colour::kGreen);
  EXPECT_EQ(s->extra.at("colour"), "255,0,0");
}

TEST(YamlOptionsTest, NullIsAbsent) {
  const StatusOr<Settings> s = Read("title:\ncount: ~\nlimits:\n");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->title, "plumb");
  EXPECT_EQ(s->count, 10);
}

TEST(YamlOptionsTest, UnknownKeyNamesTheNearestValidKey) {
  ExpectError("titel: x\n", "s.yaml:1: unknown key 'titel' (did you mean 'title'?)");
  ExpectError("limits:\n  min_bead: 3\n",
              "s.yaml:2: unknown key 'limits.min_bead' (did you mean 'min_beads'?)");
  ExpectError("points:\n  - name: a\n    XYZ: [1, 2, 3]\n",
              "s.yaml:3: unknown key 'points[0].XYZ' (did you mean 'xyz'?)");
  // Nothing near: the valid keys are listed.
  ExpectError("limits: {zzzzzz: 1}\n",
              "s.yaml:1: unknown key 'limits.zzzzzz' (expected one of: min_beads, tolerance_s, "
              "exposure_us)");
  ExpectError("count: 1\ncount: 2\n", "s.yaml:2: key 'count' appears twice");
}

TEST(YamlOptionsTest, NearestKeyIsAMisspellingOrNothing) {
  const std::vector<std::string> keys = {"bead_distances_m", "motion", "hangings"};
  EXPECT_EQ(NearestKey("bead_distance_m", keys), "bead_distances_m");
  EXPECT_EQ(NearestKey("Bead_Distances_M", keys), "bead_distances_m");
  EXPECT_EQ(NearestKey("motoin", keys), "motion");
  EXPECT_EQ(NearestKey("hanging", keys), "hangings");
  EXPECT_EQ(NearestKey("colour", keys), "");
  EXPECT_EQ(NearestKey("x", keys), "");
}

TEST(YamlOptionsTest, TypeErrorsNameFileLineKeyAndValue) {
  ExpectError("enabled: perhaps\n", "s.yaml:1: enabled must be true or false, got 'perhaps'");
  ExpectError("count: many\n", "s.yaml:1: count must be a positive integer, got 'many'");
  ExpectError("count: 2.5\n", "s.yaml:1: count must be a positive integer, got '2.5'");
  ExpectError("seed: -1\n", "s.yaml:1: seed must be a non-negative integer, got -1");
  ExpectError("title: [a]\n", "s.yaml:1: title must be a string, got a list");
  ExpectError("level: loud\n", "s.yaml:1: level must be one of debug, info, got 'loud'");
  ExpectError("limits: 3\n", "s.yaml:1: limits must be a mapping, got '3'");
  ExpectError("limits:\n  tolerance_s: fast\n",
              "s.yaml:2: limits.tolerance_s must be a number, got 'fast'");
  ExpectError("limits: {tolerance_s: .nan}\n",
              "s.yaml:1: limits.tolerance_s must be a number, got '.nan'");
  ExpectError("limits: {tolerance_s: nan}\n",
              "s.yaml:1: limits.tolerance_s must be finite, got 'nan'");
  ExpectError("points: {a: 1}\n", "s.yaml:1: points must be a list, got a mapping");
  ExpectError("points: [{name: p, xyz: [1, 2]}]\n",
              "s.yaml:1: points[0].xyz must be a list of 3 numbers, got a list of 2");
  ExpectError("points:\n  - name: p\n    xyz: [1, x, 3]\n",
              "s.yaml:3: points[0].xyz[1] must be a number, got 'x'");
  ExpectError("extra: {a: {b: 1}}\n",
              "s.yaml:1: extra.a must be a single value (string or number), got a mapping");
  ExpectError("- 1\n",
              "s.yaml: expected a mapping at the top level (keys: title, enabled, count, "
              "seed, level, limits, points, extra), got a list");
  const StatusOr<Settings> bad = Read("a: [\n");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message().rfind("s.yaml:2: not valid YAML: ", 0), 0u)
      << bad.status().message();
}

TEST(YamlOptionsTest, RangesAndRequiredKeys) {
  ExpectError("count: 0\n", "s.yaml:1: count must be a positive integer, got 0");
  ExpectError("limits: {min_beads: 1001}\n",
              "s.yaml:1: limits.min_beads must be in 1..1000, got 1001");
  ExpectError("limits: {tolerance_s: 0}\n",
              "s.yaml:1: limits.tolerance_s must be in (0, 1], got 0");
  ExpectError("limits: {exposure_us: -5}\n", "s.yaml:1: limits.exposure_us must be > 0, got -5");
  ExpectError("points:\n  - xyz: [1, 2, 3]\n", "s.yaml:2: missing required key 'points[0].name'");
  ExpectError("points: [{name: ''}]\n",
              "s.yaml:1: points[0].name must be 1 to 16 characters, got ''");
  ExpectError("points: [{name: abcdefghijklmnopq}]\n",
              "s.yaml:1: points[0].name must be 1 to 16 characters, got 'abcdefghijklmnopq'");
  ExpectError("enabled: false\ncount: 6\n", "s.yaml:1: count > 5 needs enabled");
}

TEST(YamlOptionsTest, KeyValueMapsUseTheSamePolicy) {
  OptionTable<Limits> table("test option");
  table.Int("min_beads", &Limits::min_beads, IntRange::Closed(1, 1000), "fewest beads")
      .Number("tolerance_s", &Limits::tolerance_s, Range::Above(0), "tolerance");
  Limits l;
  ASSERT_TRUE(
      table.ReadMap({{"min_beads", " 7 "}, {"tolerance_s", "1e-3"}}, "camera 'a'", &l).ok());
  EXPECT_EQ(l.min_beads, 7);
  EXPECT_DOUBLE_EQ(l.tolerance_s, 1e-3);
  Status s = table.ReadMap({{"min_bead", "7"}}, "camera 'a'", &l);
  EXPECT_EQ(s.message(), "camera 'a': unknown test option 'min_bead' (did you mean 'min_beads'?)");
  s = table.ReadMap({{"tolerance_s", "0"}}, "camera 'a'", &l);
  EXPECT_EQ(s.message(), "camera 'a': tolerance_s must be > 0, got 0");
  OptionTable<Limits> empty("synthetic option");
  s = empty.ReadMap({{"wobble", "1"}}, "cam0", &l);
  EXPECT_EQ(s.message(), "cam0: unknown synthetic option 'wobble' (there are none)");
}

TEST(YamlOptionsTest, AliasesCannotExpandWithoutBound) {
  std::string yaml = "a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8]\n";
  for (int i = 1; i < 12; ++i) {
    const std::string prev = "*a" + std::to_string(i - 1);
    yaml += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [" + prev + ", " + prev +
            ", " + prev + ", " + prev + "]\n";
  }
  const StatusOr<YamlNode> root = ParseYaml(yaml, "bomb.yaml");
  ASSERT_FALSE(root.ok());
  EXPECT_NE(root.status().message().find("more than"), std::string::npos);
  std::string deep = "a: ";
  for (int i = 0; i < 100; ++i) deep += "[";
  for (int i = 0; i < 100; ++i) deep += "]";
  EXPECT_FALSE(ParseYaml(deep, "deep.yaml").ok());
}

TEST(YamlOptionsTest, RenderedYamlReadsBackToTheSameValues) {
  Settings s;
  s.title = "yes";  // Would be a boolean to other YAML readers: quoted.
  s.enabled = false;
  s.count = 3;
  s.limits.exposure_us = 1500.25;
  s.points = {{"p", {0.1, 0.2, 1.0 / 3.0}, Colour::kGreen}, {"q", {}, Colour::kRed}};
  s.extra = {{"room", "default"}, {"url", "udpm://239.255.76.67:7667?ttl=0"}};
  const std::string yaml = SettingsTable().Render(s);
  const StatusOr<Settings> back = Read(yaml);
  ASSERT_TRUE(back.ok()) << back.status().ToString() << "\n" << yaml;
  EXPECT_EQ(back->title, "yes");
  EXPECT_FALSE(back->enabled);
  EXPECT_EQ(back->count, 3);
  EXPECT_EQ(back->limits.exposure_us, 1500.25);
  ASSERT_EQ(back->points.size(), 2u);
  EXPECT_EQ(back->points[0].xyz, s.points[0].xyz);  // Shortest round-trip digits.
  EXPECT_EQ(back->points[0].colour, Colour::kGreen);
  EXPECT_TRUE(back->points[1].xyz.empty());
  EXPECT_EQ(back->extra, s.extra);
  // Each key carries its help and default; an unset key is a comment.
  EXPECT_NE(yaml.find("# synchronisation tolerance, seconds [default: 0.004]\n"), std::string::npos)
      << yaml;
  const std::string defaults = SettingsTable().Render(Settings{});
  EXPECT_NE(defaults.find("  # exposure_us:\n"), std::string::npos) << defaults;
  EXPECT_TRUE(Read(defaults).ok()) << defaults;
}

TEST(YamlOptionsTest, HelpListsEveryKeyWithItsDefault) {
  const std::vector<OptionHelp> help = SettingsTable().Help();
  auto find = [&](const std::string& key) -> const OptionHelp* {
    for (const OptionHelp& h : help) {
      if (h.key == key) return &h;
    }
    return nullptr;
  };
  ASSERT_NE(find("limits.tolerance_s"), nullptr);
  EXPECT_EQ(find("limits.tolerance_s")->default_value, "0.004");
  EXPECT_EQ(find("limits.exposure_us")->default_value, "");
  ASSERT_NE(find("points[].colour"), nullptr);
  EXPECT_EQ(find("points[].colour")->default_value, "red");
  EXPECT_EQ(find("count")->help, "how many");
}

}  // namespace
}  // namespace plumb::io
