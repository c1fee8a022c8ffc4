// SPDX-License-Identifier: Apache-2.0
// Tests of the table-driven options reader: the key policy (unknown keys with the nearest valid
// one, duplicates, required keys), typed values and their ranges, nested sections and lists,
// key=value maps, fixed-size vectors, scaled units and intervals, and the rendered YAML reading
// back to the same values.
#include "solver/io/yaml_options.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <array>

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

// Fixed-size vectors, numbers in another unit than the struct's, intervals.
struct Geometry {
  std::array<double, 3> colour{1.0, 1.0, 1.0};
  std::optional<std::array<double, 2>> centre;
  Eigen::Vector3d position{0.0, 0.0, 2.5};
  int64_t offset_ns = 0;
  double jitter_ns = 0.0;
  std::optional<int64_t> latency_ns;
  double window_min_s = 0.0;
  double window_max_s = 1.0;
};

const OptionTable<Geometry>& GeometryTable() {
  using G = Geometry;
  static const auto* table =
      &(*new OptionTable<G>())
           .Vector("colour", &G::colour, Range::Closed(0.0, 1.0), "RGB multipliers")
           .Vector("centre", &G::centre, Range{}, "x, y, metres")
           .Vector("position", &G::position, Range{}, "x, y, z, metres")
           .Scaled("offset_ms", &G::offset_ns, 1e6, Range{}, "offset, ms")
           .Scaled("jitter_ms", &G::jitter_ns, 1e6, Range::AtLeast(0.0), "jitter, ms")
           .Scaled("latency_ms", &G::latency_ns, 1e6, Range{}, "latency, ms")
           .Interval("window_s", &G::window_min_s, &G::window_max_s, Range::AtLeast(0.0),
                     "[min, max], seconds");
  return *table;
}

StatusOr<Geometry> ReadGeometry(const std::string& yaml) {
  Geometry g;
  PLUMB_RETURN_IF_ERROR(GeometryTable().ReadDocument(yaml, "g.yaml", &g));
  return g;
}

TEST(YamlOptionsTest, VectorsScaledNumbersAndIntervals) {
  const StatusOr<Geometry> g = ReadGeometry(
      "colour: [0, 0.5, 1]\ncentre: [2, -3]\nposition: [1, 2, 3]\noffset_ms: 1.5\n"
      "jitter_ms: 0.25\nlatency_ms: -3\nwindow_s: [0.5, 150]\n");
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->colour, (std::array<double, 3>{0.0, 0.5, 1.0}));
  ASSERT_TRUE(g->centre.has_value());
  EXPECT_EQ(*g->centre, (std::array<double, 2>{2.0, -3.0}));
  EXPECT_EQ(g->position, Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_EQ(g->offset_ns, 1500000);
  EXPECT_EQ(g->jitter_ns, 250000.0);
  EXPECT_EQ(g->latency_ns, -3000000);
  EXPECT_EQ(g->window_min_s, 0.5);
  EXPECT_EQ(g->window_max_s, 150.0);
  // Rounded half away from zero into an integer field.
  const StatusOr<Geometry> rounded = ReadGeometry("offset_ms: -0.0000025\n");
  ASSERT_TRUE(rounded.ok()) << rounded.status().ToString();
  EXPECT_EQ(rounded->offset_ns, -3);
  // Absent: the defaults, optional fields unset.
  const StatusOr<Geometry> none = ReadGeometry("centre:\nlatency_ms: ~\n");
  ASSERT_TRUE(none.ok()) << none.status().ToString();
  EXPECT_FALSE(none->centre.has_value());
  EXPECT_FALSE(none->latency_ns.has_value());
  EXPECT_EQ(none->position, Eigen::Vector3d(0.0, 0.0, 2.5));
}

TEST(YamlOptionsTest, VectorScaledAndIntervalErrorsNameTheEntry) {
  auto expect = [](const std::string& yaml, const std::string& message) {
    const StatusOr<Geometry> g = ReadGeometry(yaml);
    ASSERT_FALSE(g.ok()) << "accepted:\n" << yaml;
    EXPECT_EQ(g.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(g.status().message(), message);
  };
  expect("colour: [0, 2, 1]\n", "g.yaml:1: colour[1] must be in [0, 1], got 2");
  expect("colour: [0, 1]\n", "g.yaml:1: colour must be a list of 3 numbers, got a list of 2");
  expect("centre: x\n", "g.yaml:1: centre must be a list of 2 numbers, got 'x'");
  expect("\nposition: [1, 2, inf]\n", "g.yaml:2: position[2] must be finite, got 'inf'");
  expect("jitter_ms: -1\n", "g.yaml:1: jitter_ms must be >= 0, got -1");
  // 1e300 ms is finite, its nanoseconds fit no integer (and the double's would be infinite).
  expect("offset_ms: 1e300\n", "g.yaml:1: offset_ms is out of range, got 1e300");
  expect("jitter_ms: 1e303\n", "g.yaml:1: jitter_ms is out of range, got 1e303");
  expect("window_s: [150, 30]\n",
         "g.yaml:1: window_s must be [min, max] with min <= max, got [150, 30]");
  expect("window_s: [-1, 30]\n", "g.yaml:1: window_s[0] must be >= 0, got -1");
  expect("window_s: 30\n", "g.yaml:1: window_s must be a list of 2 numbers, got '30'");
}

TEST(YamlOptionsTest, VectorsScaledNumbersAndIntervalsRenderBack) {
  Geometry g;
  g.colour = {0.25, 0.5, 1.0};
  g.centre = std::array<double, 2>{-1.5, 2.0};
  g.position = Eigen::Vector3d(0.1, 0.2, 0.3);
  g.offset_ns = -2500000;
  g.jitter_ns = 125000.0;
  g.latency_ns = 3000000;
  g.window_min_s = 0.125;
  g.window_max_s = 1.0 / 3.0;
  const std::string yaml = GeometryTable().Render(g);
  EXPECT_NE(yaml.find("offset_ms: -2.5\n"), std::string::npos) << yaml;
  const StatusOr<Geometry> back = ReadGeometry(yaml);
  ASSERT_TRUE(back.ok()) << back.status().ToString() << "\n" << yaml;
  EXPECT_EQ(back->colour, g.colour);
  EXPECT_EQ(back->centre, g.centre);
  EXPECT_EQ(back->position, g.position);
  EXPECT_EQ(back->offset_ns, g.offset_ns);
  EXPECT_EQ(back->jitter_ns, g.jitter_ns);
  EXPECT_EQ(back->latency_ns, g.latency_ns);
  EXPECT_EQ(back->window_min_s, g.window_min_s);
  EXPECT_EQ(back->window_max_s, g.window_max_s);
  // The defaults: an unset optional is a comment, the others their values.
  const std::string defaults = GeometryTable().Render(Geometry{});
  EXPECT_NE(defaults.find("# centre:\n"), std::string::npos) << defaults;
  EXPECT_NE(defaults.find("position: [0, 0, 2.5]\n"), std::string::npos) << defaults;
  EXPECT_NE(defaults.find("window_s: [0, 1]\n"), std::string::npos) << defaults;
}

// The one image-size reader of RIG.yaml, plumbd.yaml and the synthetic room: [w, h] or
// {width, height}, each side in its range, the product bounded; errors name the side or the key.
TEST(YamlOptionsTest, ImageSizesAsListsOrMappingsWithNamedErrors) {
  const auto size = [](const std::string& value) {
    const StatusOr<YamlNode> root = ParseYaml("image_size: " + value + "\n", "c.yaml");
    EXPECT_TRUE(root.ok()) << root.status().ToString();
    const YamlValue v(root->children[0], "c.yaml", "image_size");
    return v.ImageSize(IntRange::Closed(2, 65536), 100'000'000);
  };
  StatusOr<std::pair<int, int>> s = size("[640, 480]");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(*s, std::make_pair(640, 480));
  s = size("{height: 480, width: 640}");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(*s, std::make_pair(640, 480));
  const std::pair<const char*, std::vector<std::string>> bad[] = {
      {"640", {"c.yaml:1", "image_size must be [width, height]", "got '640'"}},
      {"[640, 480, 3]", {"image_size must be [width, height]", "a list of 3"}},
      {"[640, -480]", {"image_size[1] (height) must be in 2..65536, got -480"}},
      {"[640.5, 480]", {"image_size[0] (width) must be"}},
      {"{width: 640, hieght: 480}", {"unknown key 'image_size.hieght'", "did you mean 'height'"}},
      {"{width: 640}", {"missing required key 'image_size.height'"}},
      {"[65536, 65536]", {"at most 100 megapixels", "[65536, 65536]"}},
  };
  for (const auto& [value, fragments] : bad) {
    s = size(value);
    ASSERT_FALSE(s.ok()) << value;
    for (const std::string& f : fragments) {
      EXPECT_NE(s.status().message().find(f), std::string::npos)
          << value << ": '" << f << "' not in " << s.status().message();
    }
  }
}

}  // namespace
}  // namespace plumb::io
