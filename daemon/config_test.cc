// SPDX-License-Identifier: Apache-2.0
// Tests of plumbd.yaml parsing: the embedded default, overrides, and every kind of bad input
// refused with the file and the key in the message.
#include "daemon/config.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <iterator>

namespace plumb::plumbd {
namespace {

const char kSolverConfig[] = R"(
role: solver
name: solver-a
string: {bead_distances_m: [0.2, 0.4, 0.6]}
cameras:
  - {id: left, image_size: [1280, 1024]}
  - {id: right, image_size: [640, 480]}
)";

void ExpectError(const std::string& yaml, const std::string& key, const std::string& problem) {
  const StatusOr<DaemonConfig> c = ParseConfig(yaml, "test.yaml");
  ASSERT_FALSE(c.ok()) << "accepted:\n" << yaml;
  EXPECT_EQ(c.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(c.status().message().find("test.yaml"), std::string::npos) << c.status().message();
  EXPECT_NE(c.status().message().find(key), std::string::npos) << c.status().message();
  EXPECT_NE(c.status().message().find(problem), std::string::npos) << c.status().message();
}

// Found by the plumbd_config fuzz target (a heap-use-after-free, seen under ASan: the sanitizer
// pass of tools/test.sh runs this test): looking up a key that a map did not hold inserted it
// into the map being iterated. The input is the fuzzer's, kept as a seed of the corpus.
TEST(ConfigTest, LookupsDoNotModifyTheDocumentWhileIteratingIt) {
  const char* root = std::getenv("PLUMB_SOURCE_DIR");
  ASSERT_NE(root, nullptr);
  std::ifstream in(
      std::string(root) + "/tests/fuzz/corpus/plumbd_config/regression_lookup_inserts.yaml",
      std::ios::binary);
  ASSERT_TRUE(in) << "regression input missing";
  const std::string yaml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const StatusOr<DaemonConfig> c = ParseConfig(yaml, "test.yaml");
  EXPECT_FALSE(c.ok());  // Mangled keys; what matters is that parsing it is safe.
}

TEST(ConfigTest, EmbeddedDefaultIsASyntheticRoomInRoleAll) {
  const StatusOr<DaemonConfig> c = LoadConfig("default");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->role, Role::kAll);
  EXPECT_EQ(c->name, "plumbd");
  ASSERT_EQ(c->cameras.size(), 1u);
  EXPECT_EQ(c->cameras[0].backend, "synthetic");
  EXPECT_EQ(c->cameras[0].device, "*");
  EXPECT_EQ(c->string.NumBeads(), 4);
  EXPECT_EQ(c->lcm.observations_channel, "PLUMB_OBSERVATIONS");
  EXPECT_NE(c->lcm.url.find("recv_buf_size"), std::string::npos);
  EXPECT_EQ(c->backend_options.at("synthetic").at("room"), "default");
  EXPECT_TRUE(c->collection.auto_solve);
}

TEST(ConfigTest, TheDefaultObeysNoUnsignedLcmCommandAndListensOnTheRuntimeDirectory) {
  const StatusOr<DaemonConfig> c = LoadConfig("default");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_FALSE(c->security.allow_unsigned_commands);
  EXPECT_FALSE(c->security.allow_unsigned_observations);
  EXPECT_EQ(c->security.key_file, "");
  EXPECT_EQ(c->security.replay_window_s, 30.0);
  EXPECT_EQ(SignedChannel(c->lcm.command_channel), "PLUMB_COMMAND_SIGNED");
  ::unsetenv("RUNTIME_DIRECTORY");
  EXPECT_EQ(ControlSocketPath(c->security), "/run/plumb/plumbd.sock");
  ::setenv("RUNTIME_DIRECTORY", "/run/plumb-a:/run/plumb-b", 1);
  EXPECT_EQ(ControlSocketPath(c->security), "/run/plumb-a/plumbd.sock");
  ::unsetenv("RUNTIME_DIRECTORY");
  SecurityConfig s;
  s.control_socket = "none";
  EXPECT_EQ(ControlSocketPath(s), "");
  s.control_socket = "/tmp/x.sock";
  EXPECT_EQ(ControlSocketPath(s), "/tmp/x.sock");
  ExpectError("security: {replay_window_s: 0}\n", "security.replay_window_s", "");
  ExpectError("security: {allow_unsigned_command: true}\n", "allow_unsigned_commands", "");
}

TEST(ConfigTest, LivePageReportAndWatchSections) {
  const StatusOr<DaemonConfig> d = LoadConfig("default");
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_TRUE(d->http.enabled);
  EXPECT_EQ(d->http.address, "127.0.0.1");
  EXPECT_EQ(d->http.port, 8470);
  EXPECT_TRUE(d->report.enabled);
  EXPECT_TRUE(d->watch.enabled);
  const StatusOr<DaemonConfig> c =
      ParseConfig(std::string(kSolverConfig) +
                      "http: {enabled: false, address: 0.0.0.0, port: 0, max_request_bytes: 4096}\n"
                      "report: {enabled: false, python: /usr/bin/python3, timeout_s: 30}\n"
                      "watch: {repair: false, window_instants: 40, confirm_instants: 3}\n",
                  "test.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_FALSE(c->http.enabled);
  EXPECT_EQ(c->http.address, "0.0.0.0");
  EXPECT_EQ(c->http.port, 0);
  EXPECT_EQ(c->http.max_request_bytes, 4096);
  EXPECT_FALSE(c->report.enabled);
  EXPECT_EQ(c->report.python, "/usr/bin/python3");
  EXPECT_EQ(c->report.timeout_s, 30.0);
  EXPECT_FALSE(c->watch.repair);
  EXPECT_EQ(c->watch.window_instants, 40);
  EXPECT_EQ(c->watch.confirm_instants, 3);
  ExpectError("http: {port: 70000}\n", "http.port", "");
  ExpectError("http: {prot: 80}\n", "port", "");
  ExpectError("http: {enabled: maybe}\n", "http.enabled", "");
  ExpectError("report: {timeout_s: 0}\n", "report.timeout_s", "");
  ExpectError("watch: {false_alarm_probability: 0}\n", "watch.false_alarm_probability", "");
}

TEST(ConfigTest, InstalledFileEqualsTheEmbeddedDefault) {
  const char* src = std::getenv("PLUMB_SOURCE_DIR");
  if (src == nullptr) GTEST_SKIP() << "PLUMB_SOURCE_DIR not set (run through ctest)";
  std::ifstream in(std::string(src) + "/daemon/plumbd.yaml", std::ios::binary);
  ASSERT_TRUE(in);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, EmbeddedDefaultConfigText());
}

TEST(ConfigTest, SolverRoleNeedsTheRigButNoBackend) {
  const StatusOr<DaemonConfig> c = ParseConfig(kSolverConfig, "test.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->role, Role::kSolver);
  EXPECT_FALSE(c->RunsCapture());
  EXPECT_TRUE(c->RunsSolver());
  ASSERT_EQ(c->cameras.size(), 2u);
  EXPECT_EQ(c->cameras[1].id, "right");
  EXPECT_EQ(c->cameras[1].width, 640);
  EXPECT_EQ(c->cameras[1].height, 480);
}

// A room calibrated with a hand-held wand (or mixed hangings): the string keys of RIG.yaml.
TEST(ConfigTest, StringMotionAsInRigYaml) {
  std::string wand = kSolverConfig;
  wand.replace(wand.find("[0.2, 0.4, 0.6]}"), 16, "[0, 0.25, 0.5], motion: free}");
  const StatusOr<DaemonConfig> c = ParseConfig(wand, "test.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->string.motion, StringMotion::kFree);
  std::string mixed = kSolverConfig;
  mixed.replace(mixed.find("]}"), 2, "], hangings: [{motion: fixed_point}, {motion: free}]}");
  const StatusOr<DaemonConfig> m = ParseConfig(mixed, "test.yaml");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->string.MotionOf(0), StringMotion::kFixedPoint);
  EXPECT_EQ(m->string.MotionOf(1), StringMotion::kFree);
  ExpectError("string: {bead_distances_m: [0.2, 0.4], motion: wobbly}\n", "string.motion",
              "fixed_point");
}

TEST(ConfigTest, CameraStreamFields) {
  const StatusOr<DaemonConfig> c = ParseConfig(R"(
string: {bead_distances_m: [0, 0.5, 1.0]}
cameras:
  - id: top
    backend: aravis
    device: 127.0.0.2
    pixel_format: MONO8
    roi: [8, 16, 640, 480]
    frame_rate_hz: 60
    exposure_us: 2000
    gain_db: 3
    trigger: hardware
    trigger_source: Line2
    buffer_count: 16
    options: {packet_size: 1500}
)",
                                               "test.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  const CameraConfig& cam = c->cameras[0];
  EXPECT_EQ(cam.id, "top");
  EXPECT_EQ(cam.stream.offset_x, 8);
  EXPECT_EQ(cam.stream.height, 480);
  EXPECT_DOUBLE_EQ(cam.stream.frame_rate_hz, 60);
  EXPECT_EQ(cam.stream.trigger, TriggerMode::kHardware);
  EXPECT_EQ(cam.stream.trigger_source, "Line2");
  EXPECT_EQ(cam.stream.buffer_count, 16);
  EXPECT_EQ(cam.stream.options.at("packet_size"), "1500");
}

TEST(ConfigTest, SolverTimingAutoFollowsTheCamerasTrigger) {
  const std::string rig = "string: {bead_distances_m: [0, 0.5, 1.0]}\n";
  const std::string two_triggered =
      "cameras:\n  - {id: a, backend: aravis, device: 127.0.0.2, trigger: hardware}\n"
      "  - {id: b, backend: aravis, device: 127.0.0.3, trigger: software}\n";
  auto timing = [&](const std::string& yaml, std::string* why) {
    const StatusOr<DaemonConfig> c = ParseConfig(rig + yaml, "test.yaml");
    EXPECT_TRUE(c.ok()) << c.status().ToString();
    return c.ok() ? ResolveSolverTiming(*c, why) : std::string();
  };
  std::string why;
  EXPECT_EQ(timing(two_triggered, &why), "synchronized");
  EXPECT_NE(why.find("every camera is triggered"), std::string::npos) << why;
  // One free-running camera (the default trigger) makes the room free-running, named.
  EXPECT_EQ(timing(two_triggered + "  - {id: c, backend: aravis, device: 127.0.0.4}\n", &why),
            "continuous");
  EXPECT_NE(why.find("camera c runs free"), std::string::npos) << why;
  // Grouping by the nearest frame is for free-running cameras.
  EXPECT_EQ(timing(two_triggered + "collection: {grouping: nearest}\n", &why), "continuous");
  // An explicit choice wins over the rule.
  EXPECT_EQ(timing(two_triggered + "solver: {timing: continuous}\n", &why), "continuous");
  // A free wand follows the cameras' rule: free-running cameras solve it continuous.
  const StatusOr<DaemonConfig> wand = ParseConfig(
      "string: {bead_distances_m: [0, 0.25, 0.5], motion: free}\n"
      "cameras:\n  - {backend: synthetic, device: \"*\"}\n",
      "test.yaml");
  ASSERT_TRUE(wand.ok()) << wand.status().ToString();
  EXPECT_EQ(ResolveSolverTiming(*wand, &why), "continuous");
  EXPECT_EQ(timing("cameras:\n  - {backend: synthetic, device: \"*\"}\n"
                   "solver: {timing: synchronized}\n",
                   &why),
            "synchronized");
  // The embedded default (free-running synthetic cameras) solves with the continuous model.
  const StatusOr<DaemonConfig> d = LoadConfig("");
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->solver.timing, "auto");
  EXPECT_EQ(ResolveSolverTiming(*d), "continuous");
  ExpectError(rig + "solver: {timing: triggered}\n", "solver.timing", "synchronized");
}

TEST(ConfigTest, OverridesApplyBeforeValidation) {
  std::vector<ConfigOverride> o;
  for (const char* s : {"collection.instants_per_camera=42", "role=solver", "name=x",
                        "cameras=[{id: a, image_size: [10, 20]}]", "lcm.channels.status=S2"}) {
    const auto parsed = ParseConfigOverride(s);
    ASSERT_TRUE(parsed.ok());
    o.push_back(*parsed);
  }
  const StatusOr<DaemonConfig> c = LoadConfig("default", o);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->collection.instants_per_camera, 42);
  EXPECT_EQ(c->role, Role::kSolver);
  EXPECT_EQ(c->lcm.status_channel, "S2");
  EXPECT_EQ(c->cameras.at(0).id, "a");

  EXPECT_FALSE(ParseConfigOverride("no_equals_sign").ok());
  const auto bad = LoadConfig("default", {{"collection.instants_per_camera", "lots"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("collection.instants_per_camera"), std::string::npos);
}

TEST(ConfigTest, MalformedInputNamesTheKey) {
  ExpectError("role: [all", "test.yaml:1:", "not valid YAML");
  ExpectError("- just\n- a list\n", "top level", "mapping");
  ExpectError(std::string(kSolverConfig) + "colection: {}\n", "colection", "unknown key");
  ExpectError(std::string(kSolverConfig) + "collection: {instants_per_camera: many}\n",
              "collection.instants_per_camera", "must be an integer");
  ExpectError(std::string(kSolverConfig) + "collection: {instants_per_camera: -5}\n",
              "collection.instants_per_camera", "must be in");
  ExpectError(std::string(kSolverConfig) + "collection: {min_coverage: 1.5}\n",
              "collection.min_coverage", "must be in");
  ExpectError(std::string(kSolverConfig) + "collection: {auto_solve: perhaps}\n",
              "collection.auto_solve", "true or false");
  ExpectError(std::string(kSolverConfig) + "lcm: {channels: {status: [a]}}\n",
              "lcm.channels.status", "must be a string");
  ExpectError(std::string(kSolverConfig) + "publish: {exports: [opencv, pdf]}\n",
              "publish.exports[1]", "must be one of");
  ExpectError(std::string(kSolverConfig) + "solver: {distortion: fisheye}\n", "solver.distortion",
              "'fisheye' is not auto, auto:MODEL or a MODEL (none, k1, k1k2");
  ExpectError("role: master\n", "role", "must be one of all, capture, solver");
  ExpectError("role: solver\nstring: {bead_distances_m: [0.5, 0.25, 1]}\ncameras: []\n",
              "string.bead_distances_m", "increasing");
  ExpectError("role: solver\nstring: {bead_distances_m: [0.25, x]}\n", "string.bead_distances_m[1]",
              "must be a number");
  ExpectError("role: solver\nstring: {bead_distances_m: [0.25, 0.5]}\ncameras: {a: 1}\n", "cameras",
              "must be a list");
  ExpectError("role: solver\nstring: {bead_distances_m: [0.25, 0.5, 1]}\n", "cameras",
              "list the cameras");
  ExpectError("role: solver\nstring: {bead_distances_m: [0.25, 0.5, 1]}\ncameras: [{id: a}]\n",
              "cameras[0].image_size", "required for role solver");
  ExpectError(
      "role: solver\nstring: {bead_distances_m: [0.25, 0.5, 1]}\n"
      "cameras: [{id: a, image_size: [640]}]\n",
      "cameras[0].image_size", "[width, height]");
  ExpectError(
      "role: solver\nstring: {bead_distances_m: [0.25, 0.5, 1]}\n"
      "cameras: [{id: a, image_size: [640, 480]}, {id: a, image_size: [640, 480]}]\n",
      "cameras[1].id", "listed twice");
  ExpectError("role: capture\ncameras: [{device: '0'}]\n", "cameras[0].backend", "required");
  ExpectError("role: capture\ncameras: [{backend: v4l2, device: '0', trigger: sometimes}]\n",
              "cameras[0].trigger", "free_run");
  ExpectError("role: capture\ncameras: [{backend: v4l2, device: '0', pixel_format: XYZ9}]\n",
              "cameras[0].pixel_format", "");
  ExpectError("role: capture\ncameras: [{backend: v4l2, device: '0', colour: red}]\n",
              "cameras[0].colour", "unknown key");
  ExpectError("role: capture\ncameras: [{backend: v4l2, device: '*', id: x}]\n", "cameras[0].id",
              "every device");
  ExpectError(
      "role: capture\ncameras: [{backend: v4l2, device: '0'}]\n"
      "backends: {v4l2: {nested: {a: 1}}}\n",
      "backends.v4l2.nested", "single value");
  ExpectError("role: capture\ncameras: [{backend: v4l2, device: '0'}]\nstatus_period_s: 0\n",
              "status_period_s", "must be in");
  ExpectError(
      std::string(kSolverConfig) + "collection: {instants_per_camera: 500, max_instants: 100}\n",
      "collection.max_instants", "below");
}

// One policy for every options file (solver/io/yaml_options.h): the file, the line, the key path,
// and for an unknown key the nearest valid one; a value given by --set has no line in the file.
TEST(ConfigTest, MessagesNameTheLineAndTheNearestKey) {
  auto message = [](const std::string& yaml, const std::vector<ConfigOverride>& o = {}) {
    const StatusOr<DaemonConfig> c = ParseConfig(yaml, "test.yaml", o);
    return c.ok() ? std::string("accepted") : c.status().message();
  };
  EXPECT_EQ(message("rol: all\n"), "test.yaml:1: unknown key 'rol' (did you mean 'role'?)");
  EXPECT_EQ(message(std::string(kSolverConfig) + "collection:\n  min_beads: 0\n"),
            "test.yaml:9: collection.min_beads must be in 1..1000, got 0");
  EXPECT_EQ(message(std::string(kSolverConfig) + "collection: {instants_per_camera: 500, "
                                                 "max_instants: 100}\n"),
            "test.yaml:8: collection.max_instants (100) is below "
            "collection.instants_per_camera (500)");
  EXPECT_EQ(message(kSolverConfig, {{"solver.num_threads", "0"}}),
            "test.yaml: solver.num_threads must be in 1..256, got 0");
  EXPECT_EQ(message(kSolverConfig, {{"cameras.5.id", "x"}}),
            "--set cameras.5.id: '5' is not an index of the list");
  EXPECT_EQ(message(std::string(kSolverConfig) + "tracker:\n  min_area: 3\n"),
            "test.yaml:9: unknown tracker option 'tracker.min_area' (did you mean 'min_area_px'?)");
  EXPECT_EQ(message("role: capture\ncameras:\n  - {backend: v4l2}\n"),
            "test.yaml:3: cameras[0].device is required for role capture/all");
}

TEST(ConfigTest, TrackerOptionsAreValidatedByTheTracker) {
  const auto ok = ParseConfig(std::string(kSolverConfig) +
                                  "tracker: {polarity: dark, color_mode: rgb, "
                                  "color_rgb: [255, 40, 40], min_area_px: 4}\n",
                              "test.yaml");
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->tracker.at("color_rgb"), "255,40,40");
  tracker::TrackerOptions options;
  EXPECT_TRUE(ApplyTrackerOptions(ok->tracker, &options).ok());
  ExpectError(std::string(kSolverConfig) + "tracker: {polarity: sideways}\n", "tracker",
              "sideways");
  ExpectError(std::string(kSolverConfig) + "tracker: {no_such_option: 1}\n", "tracker",
              "no_such_option");
}

TEST(ConfigTest, MissingFileIsNotFound) {
  const auto c = LoadConfig("/nonexistent/plumbd.yaml");
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kNotFound);
  EXPECT_NE(c.status().message().find("/nonexistent/plumbd.yaml"), std::string::npos);
}

}  // namespace
}  // namespace plumb::plumbd
