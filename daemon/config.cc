// SPDX-License-Identifier: Apache-2.0
// Parsing and validation of plumbd.yaml through the tables of solver/io/yaml_options.h: strict
// (an unknown key is an error naming the nearest valid one), every message names the file, the
// line and the key path. ParseConfig is three stages: the document (with the --set overrides),
// the tables, and the rules across keys that depend on the role.
#include "daemon/config.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "solver/calibrate.h"
#include "solver/camera_model.h"
#include "solver/io/rig_yaml.h"
#include "solver/io/text_file.h"
#include "solver/io/yaml_options.h"
#include "solver/math/robust_loss.h"
#include "solver/tracker/tracker_options_io.h"

namespace plumb::plumbd {

extern const char kEmbeddedDefaultConfig[];  // Generated from daemon/plumbd.yaml by CMake.

const char* RoleName(Role role) {
  switch (role) {
    case Role::kAll:
      return "all";
    case Role::kCapture:
      return "capture";
    case Role::kSolver:
      return "solver";
  }
  return "?";
}

const std::string& EmbeddedDefaultConfigText() {
  static const std::string kText(kEmbeddedDefaultConfig);
  return kText;
}

Status ApplyTrackerOptions(const std::map<std::string, std::string>& values,
                           tracker::TrackerOptions* options) {
  const io::YamlNode map = io::YamlMapOf(values);
  return tracker::ReadTrackerSection(io::YamlValue(map, "", "tracker"), options);
}

std::string ControlSocketPath(const SecurityConfig& security) {
  if (security.control_socket == "none") return "";
  if (!security.control_socket.empty()) return security.control_socket;
  // systemd's RuntimeDirectory= (a colon-separated list when there are several: the first).
  const char* runtime = std::getenv("RUNTIME_DIRECTORY");
  if (runtime != nullptr && *runtime != '\0') {
    const std::string dir(runtime);
    return dir.substr(0, dir.find(':')) + "/plumbd.sock";
  }
  return "/run/plumb/plumbd.sock";
}

std::string SignedChannel(const std::string& channel) { return channel + "_SIGNED"; }

StatusOr<ConfigOverride> ParseConfigOverride(const std::string& text) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    return InvalidArgument("override '" + text + "' is not of the form key.path=value");
  }
  return ConfigOverride{text.substr(0, eq), text.substr(eq + 1)};
}

namespace {

using io::IntRange;
using io::OptionTable;
using io::Range;
using io::TextLength;
using io::YamlNode;
using io::YamlValue;

constexpr int kMaxInstants = 10000000;

// ---- Stage 1: the document, with the overrides applied.

// A value of an override has no line in the file: its messages name the file and the key.
void ClearLines(YamlNode* node) {
  node->line = 0;
  node->key_line = 0;
  for (YamlNode& child : node->children) ClearLines(&child);
}

// Sets `value` at parts[i..] below `node` (map keys, or indices of lists), making the missing
// mappings on the way.
Status SetAt(YamlNode* node, const std::vector<std::string>& parts, size_t i, YamlNode value,
             const std::string& key) {
  const std::string& p = parts[i];
  const bool last = i + 1 == parts.size();
  YamlNode* child = nullptr;
  if (node->IsList()) {
    int64_t index = -1;
    if (!io::ParseInt64(p, &index) || index < 0 ||
        index >= static_cast<int64_t>(node->children.size())) {
      return InvalidArgument("--set " + key + ": '" + p + "' is not an index of the list");
    }
    child = &node->children[static_cast<size_t>(index)];
  } else {
    if (!node->IsMap() && !node->IsNull()) {
      return InvalidArgument("--set " + key + ": '" + p + "' is below a single value");
    }
    node->kind = YamlNode::Kind::kMap;
    for (YamlNode& c : node->children) {
      if (c.key == p) child = &c;
    }
    if (child == nullptr) {
      node->children.emplace_back();
      child = &node->children.back();
      child->key = p;
    }
  }
  if (!last) return SetAt(child, parts, i + 1, std::move(value), key);
  value.key = child->key;
  *child = std::move(value);
  return Status::Ok();
}

Status ApplyOverride(const ConfigOverride& o, YamlNode* root) {
  std::vector<std::string> parts;
  std::stringstream ss(o.key);
  for (std::string p; std::getline(ss, p, '.');) {
    if (p.empty()) return InvalidArgument("--set " + o.key + ": empty key segment");
    parts.push_back(p);
  }
  if (parts.empty()) return InvalidArgument("--set " + o.key + ": empty key");
  StatusOr<YamlNode> value = io::ParseYaml(o.value, "--set " + o.key);
  if (!value.ok()) {
    return InvalidArgument("--set " + o.key + ": value '" + o.value +
                           "' is not YAML: " + value.status().message());
  }
  ClearLines(&*value);
  return SetAt(root, parts, 0, std::move(*value), o.key);
}

StatusOr<YamlNode> ReadDocument(const std::string& yaml_text, const std::string& source,
                                const std::vector<ConfigOverride>& overrides) {
  PLUMB_ASSIGN_OR_RETURN(YamlNode root, io::ParseYaml(yaml_text, source));
  if (root.IsNull()) root.kind = YamlNode::Kind::kMap;  // An empty file: every default.
  if (!root.IsMap()) {
    return InvalidArgument(source + ": the top level must be a mapping of keys, got " +
                           root.Describe());
  }
  for (const ConfigOverride& o : overrides) PLUMB_RETURN_IF_ERROR(ApplyOverride(o, &root));
  return root;
}

// ---- Stage 2: the tables.

// Integers [a, b, ...] of the list `v`, `n` of them, each in `range`; else `problem`.
Status ReadIntegers(const YamlValue& v, size_t n, IntRange range, const std::string& problem,
                    std::vector<int>* out) {
  bool good = v.node().IsList() && v.node().children.size() == n;
  for (size_t i = 0; good && i < n; ++i) {
    const StatusOr<int64_t> x = v.Item(i).Integer(range);
    good = x.ok();
    if (good) out->push_back(static_cast<int>(*x));
  }
  if (!good) return v.Error(problem + ", got " + v.node().Describe());
  return Status::Ok();
}

Status ReadImageSize(const YamlValue& v, CameraConfig* cam) {
  PLUMB_ASSIGN_OR_RETURN(const auto size, v.ImageSize(IntRange::Closed(1, 65535)));
  cam->width = size.first;
  cam->height = size.second;
  return Status::Ok();
}

std::string FormatImageSize(const CameraConfig& cam) {
  if (cam.width == 0) return "";
  return "[" + std::to_string(cam.width) + ", " + std::to_string(cam.height) + "]";
}

Status ReadRoi(const YamlValue& v, CameraConfig* cam) {
  std::vector<int> roi;
  PLUMB_RETURN_IF_ERROR(ReadIntegers(v, 4, IntRange::Closed(0, 65535),
                                     "must be [offset_x, offset_y, width, height], integers in "
                                     "0..65535",
                                     &roi));
  StreamConfig& s = cam->stream;
  s.offset_x = roi[0];
  s.offset_y = roi[1];
  s.width = roi[2];
  s.height = roi[3];
  return Status::Ok();
}

std::string FormatRoi(const CameraConfig& cam) {
  const StreamConfig& s = cam.stream;
  if (s.width == 0 && s.height == 0 && s.offset_x == 0 && s.offset_y == 0) return "";
  return "[" + std::to_string(s.offset_x) + ", " + std::to_string(s.offset_y) + ", " +
         std::to_string(s.width) + ", " + std::to_string(s.height) + "]";
}

Status ReadPixelFormat(const YamlValue& v, CameraConfig* cam) {
  PLUMB_ASSIGN_OR_RETURN(std::string name, v.Text());
  if (!name.empty()) {
    const StatusOr<PixelFormat> format = ParsePixelFormat(name);
    if (!format.ok()) return v.Context(format.status());
  }
  cam->stream.pixel_format = std::move(name);
  return Status::Ok();
}

const OptionTable<CameraConfig>& CameraTable() {
  static const auto* table =
      &(*new OptionTable<CameraConfig>())
           .Text("id", &CameraConfig::id,
                 "name in observations, status and calibrations (default: the device id)")
           .Text("backend", &CameraConfig::backend,
                 "synthetic | aravis | v4l2 | libcamera | file (role all/capture)")
           .Text("device", &CameraConfig::device,
                 "the backend's device id; \"*\" opens every device it finds")
           .Custom("image_size", &ReadImageSize, &FormatImageSize,
                   "[width, height], pixels (role solver: required; else from the device)")
           .Custom(
               "pixel_format", &ReadPixelFormat,
               [](const CameraConfig& c) { return io::YamlQuote(c.stream.pixel_format); },
               "requested pixel format (\"\" = the device's default)")
           .Custom("roi", &ReadRoi, &FormatRoi, "[offset_x, offset_y, width, height], pixels")
           .Number(
               "frame_rate_hz", [](auto* c) { return &c->stream.frame_rate_hz; },
               Range::Closed(0.0, 10000.0), "requested frame rate, Hz (0 = the device's)")
           .Number(
               "exposure_us", [](auto* c) { return &c->stream.exposure_us; },
               Range::Closed(0.0, 1e8), "exposure time, microseconds (0 = auto/default)")
           .Number(
               "gain_db", [](auto* c) { return &c->stream.gain_db; }, Range::Closed(-1.0, 100.0),
               "analogue gain, dB (< 0 = default)")
           .Enum(
               "trigger", [](auto* c) { return &c->stream.trigger; },
               std::vector<std::pair<std::string, TriggerMode>>{
                   {"free_run", TriggerMode::kFreeRun},
                   {"software", TriggerMode::kSoftware},
                   {"hardware", TriggerMode::kHardware}},
               "free_run | software | hardware")
           .Text(
               "trigger_source", [](auto* c) { return &c->stream.trigger_source; },
               "the trigger line of trigger: hardware")
           .Int(
               "buffer_count", [](auto* c) { return &c->stream.buffer_count; },
               IntRange::Closed(1, 1024), "driver buffers in the pool")
           .Strings(
               "options", [](auto* c) { return &c->stream.options; }, /*allow_lists=*/false,
               "backend-specific keys (documented by each backend)");
  return *table;
}

// lcm.channels: fields of LcmConfig too.
const OptionTable<LcmConfig>& ChannelTable() {
  static const TextLength kChannel{1, 63};
  static const auto* table =
      &(*new OptionTable<LcmConfig>())
           .Text("observations", &LcmConfig::observations_channel, kChannel,
                 "bead_observation_t, capture -> solver")
           .Text("calibration", &LcmConfig::calibration_channel, kChannel, "calibration_t")
           .Text("status", &LcmConfig::status_channel, kChannel, "status_t")
           .Text("command", &LcmConfig::command_channel, kChannel, "command_t");
  return *table;
}

const OptionTable<LcmConfig>& LcmTable() {
  static const auto* table =
      &(*new OptionTable<LcmConfig>())
           .Text("url", &LcmConfig::url, TextLength{1}, "LCM provider URL")
           .Section(
               "channels", [](auto* l) { return l; }, ChannelTable(), "the LCM channels");
  return *table;
}

const OptionTable<BeadString>& StringTable() {
  static const auto* table = [] {
    auto* t =
        &(*new OptionTable<BeadString>())
             .Numbers("bead_distances_m", &BeadString::bead_distances_m, io::ListSize{}, Range{},
                      "metres from the fixed point (of a wand: from bead 0), strictly "
                      "increasing (role all/solver)");
    AddStringMotionKeys(t);  // motion: fixed_point | free, hangings: [...], as in RIG.yaml.
    t->Check([](const YamlValue& map, BeadString* s) -> Status {
      const YamlNode* d = map.node().Find("bead_distances_m");
      if (d == nullptr || d->IsNull()) return Status::Ok();
      const Status valid = s->Check();
      return valid.ok() ? valid : map.Entry(*d).Context(valid);
    });
    return t;
  }();
  return *table;
}

const OptionTable<CollectionConfig>& CollectionTable() {
  using C = CollectionConfig;
  static const auto* table =
      &(*new OptionTable<C>())
           .Int("instants_per_camera", &C::instants_per_camera, IntRange::Closed(1, kMaxInstants),
                "instants in which each camera must see the string")
           .Number("min_coverage", &C::min_coverage, Range::Closed(0.0, 1.0),
                   "fraction of each camera's image grid hit by beads")
           .Int("coverage_grid", &C::coverage_grid, IntRange::Closed(1, 64),
                "the coverage grid is coverage_grid x coverage_grid cells")
           .Int("max_instants", &C::max_instants, IntRange::Closed(1, kMaxInstants),
                "hard stop (memory and solve time)")
           .Int("min_beads", &C::min_beads, IntRange::Closed(1, 1000),
                "an observation with fewer identified beads is not kept")
           .Number("min_instant_interval_s", &C::min_instant_interval_s, Range::Closed(0.0, 3600.0),
                   "keep at most one instant per interval, seconds (0 = every frame)")
           .Number("sync_tolerance_s", &C::sync_tolerance_s, Range::Closed(1e-6, 1.0),
                   "observations of different cameras within this time are one instant, s")
           .Choice("grouping", &C::grouping, {"timestamp", "nearest"},
                   "timestamp (synchronized cameras) or nearest (free-running cameras)")
           .Number("frame_period_s", &C::frame_period_s, Range::Closed(0.0, 10.0),
                   "nearest grouping: the cameras' frame period, s (0 = measured)")
           .Bool("auto_solve", &C::auto_solve, "solve as soon as the targets are reached")
           .Bool("start_on_boot", &C::start_on_boot,
                 "start collecting at start when no collection is to be resumed")
           .Check([](const YamlValue& map, C* c) -> Status {
             if (c->max_instants >= c->instants_per_camera) return Status::Ok();
             const YamlNode* at = map.node().Find("max_instants");
             const YamlValue v = at != nullptr ? map.Entry(*at) : map;
             return v.Error("(" + std::to_string(c->max_instants) + ") is below " +
                            map.PathOf("instants_per_camera") + " (" +
                            std::to_string(c->instants_per_camera) + ")");
           });
  return *table;
}

const std::vector<std::string>& ExportNames() {
  static const std::vector<std::string> kNames = {"opencv", "ros", "kalibr", "colmap"};
  return kNames;
}

Status ReadExports(const YamlValue& v, PublishConfig* p) {
  PLUMB_RETURN_IF_ERROR(v.ExpectList(io::ListSize{}, "export names"));
  std::vector<std::string> exports;
  for (const YamlValue& item : v.Items()) {
    const std::string name = item.node().IsScalar() ? item.node().text : "";
    if (std::find(ExportNames().begin(), ExportNames().end(), name) == ExportNames().end()) {
      return item.Error("must be one of " + io::Join(ExportNames(), ", ") + ", got " +
                        item.node().Describe());
    }
    exports.push_back(name);
  }
  p->exports = std::move(exports);
  return Status::Ok();
}

std::string FormatExports(const PublishConfig& p) {
  std::string text;
  for (const std::string& e : p.exports) text += (text.empty() ? "" : ", ") + e;
  return "[" + text + "]";
}

const OptionTable<PublishConfig>& PublishTable() {
  static const auto* table =
      &(*new OptionTable<PublishConfig>())
           .Number("republish_period_s", &PublishConfig::republish_period_s,
                   Range::Closed(0.0, 86400.0),
                   "the last calibration_t again, for late subscribers, s (0 = never)")
           .Int("history", &PublishConfig::history, IntRange::Closed(0, 100000),
                "previous calibrations kept in <state>/history")
           .Custom("exports", &ReadExports, &FormatExports,
                   "files written beside calibration.json: any of opencv, ros, kalibr, colmap");
  return *table;
}

const OptionTable<PersistenceConfig>& PersistenceTable() {
  static const auto* table =
      &(*new OptionTable<PersistenceConfig>())
           .Int("fsync_every", &PersistenceConfig::fsync_every, IntRange::Closed(1, 1000000),
                "fsync the observation log after this many events...")
           .Number("fsync_interval_s", &PersistenceConfig::fsync_interval_s,
                   Range::Closed(0.0, 3600.0), "...or this long after the first unsynced one, s");
  return *table;
}

const OptionTable<SolverConfig>& SolverTable() {
  static const auto* table =
      &(*new OptionTable<SolverConfig>())
           .Custom(
               "distortion",
               [](const YamlValue& v, SolverConfig* c) -> Status {
                 PLUMB_ASSIGN_OR_RETURN(std::string choice, v.Text());
                 CalibrateOptions check;
                 if (Status s = SetDistortionChoice(choice, &check); !s.ok()) return v.Context(s);
                 c->distortion = std::move(choice);
                 return Status::Ok();
               },
               [](const SolverConfig& c) { return io::YamlQuote(c.distortion); },
               "the distortion coefficients: auto (one camera: the smallest of none < k1 < "
               "k1k2 < k1k2p1p2 that no larger one beats; several: k1 k2 p1 p2), auto:MODEL, or "
               "a MODEL: none | k1 | k1k2 | k1k2k3 | k1k2p1p2 | full | a list such as k1,p1,p2")
           .Bool("fix_skew", &SolverConfig::fix_skew, "skew held at 0 (rectangular pixels)")
           .Choice("robust_loss", &SolverConfig::robust_loss, RobustLossNames(),
                   "the robust loss of the reprojection errors")
           .Number("robust_loss_scale_px", &SolverConfig::robust_loss_scale_px,
                   Range::Closed(1e-3, 1e3), "the robust loss's scale, pixels")
           .Int("max_iterations", &SolverConfig::max_iterations, IntRange::Closed(1, 100000),
                "iterations of each optimisation")
           .Int("num_threads", &SolverConfig::num_threads, IntRange::Closed(1, 256),
                "solver threads")
           .Choice("timing", &SolverConfig::timing, {"auto", "synchronized", "continuous"},
                   "the bundle's time model: synchronized (triggered cameras), continuous "
                   "(free-running: clock offsets and line delays estimated), auto (synchronized "
                   "when every camera is triggered)");
  return *table;
}

const OptionTable<SecurityConfig>& SecurityTable() {
  using S = SecurityConfig;
  static const auto* table =
      &(*new OptionTable<S>())
           .Text("control_socket", &S::control_socket,
                 "the Unix socket of plumb ctl (\"\" = $RUNTIME_DIRECTORY/plumbd.sock or "
                 "/run/plumb/plumbd.sock, none = no socket)")
           .Text("key_file", &S::key_file,
                 "HMAC-SHA256 key of signed LCM commands and observations (mode 0600)")
           .Bool("allow_unsigned_commands", &S::allow_unsigned_commands,
                 "obey unsigned command_t over LCM (closed networks only)")
           .Bool("allow_unsigned_observations", &S::allow_unsigned_observations,
                 "accept unsigned bead_observation_t over LCM (closed networks only)")
           .Number("replay_window_s", &S::replay_window_s, Range::Closed(0.1, 3600.0),
                   "signed messages older or newer than this are refused, s")
           .Int("nonce_cache_size", &S::nonce_cache_size, IntRange::Closed(16, 10000000),
                "nonces remembered against replay");
  return *table;
}

const OptionTable<HttpConfig>& HttpTable() {
  using H = HttpConfig;
  static const auto* table =
      &(*new OptionTable<H>())
           .Bool("enabled", &H::enabled, "serve the live page and /api/status")
           .Text("address", &H::address, TextLength{1, 255},
                 "listen address (127.0.0.1 = this host only)")
           .Int("port", &H::port, IntRange::Closed(0, 65535), "TCP port (0 = ephemeral)")
           .Int("threads", &H::threads, IntRange::Closed(1, 64), "request threads")
           .Int("max_request_bytes", &H::max_request_bytes, IntRange::Closed(1024, 1 << 20),
                "request line + headers + body, bytes (larger is refused)")
           .Number("timeout_s", &H::timeout_s, Range::Closed(0.1, 600.0),
                   "read/write timeout of a connection, s");
  return *table;
}

const OptionTable<ReportConfig>& ReportTable() {
  using R = ReportConfig;
  static const auto* table =
      &(*new OptionTable<R>())
           .Bool("enabled", &R::enabled, "write report.html after every solve")
           .Text("python", &R::python, "the Python of the generator (\"\" = found)")
           .Text("package_dir", &R::package_dir,
                 "the folder of the plumb_report package (\"\" = found)")
           .Number("timeout_s", &R::timeout_s, Range::Closed(1.0, 3600.0),
                   "the generator is stopped after this long, s");
  return *table;
}

const OptionTable<WatchConfig>& WatchTable() {
  using W = WatchConfig;
  static const auto* table =
      &(*new OptionTable<W>())
           .Bool("enabled", &W::enabled, "watch the published calibration for bumped cameras")
           .Bool("repair", &W::repair, "re-solve and publish a flagged camera's pose")
           .Int("window_instants", &W::window_instants, IntRange::Closed(5, 100000),
                "instants of a camera's test")
           .Int("confirm_instants", &W::confirm_instants, IntRange::Closed(1, 100000),
                "failed tests in a row that flag a camera")
           .Number("false_alarm_probability", &W::false_alarm_probability,
                   Range::AboveUpTo(0.0, 0.5), "probability of one test failing by chance")
           .Number("systematic_px", &W::systematic_px, Range::Closed(0.0, 100.0),
                   "median residual a correct calibration still shows, pixels")
           .Int("repair_instants", &W::repair_instants, IntRange::Closed(5, 100000),
                "instants the repaired pose is fitted to")
           .Number("track_interval_s", &W::track_interval_s, Range::Closed(0.0, 60.0),
                   "role all, not collecting: one frame per camera tracked per interval for "
                   "the watch, s (0 = none)");
  return *table;
}

// backends: {<name>: {key: value}}: each backend's options, read by the backend.
Status ReadBackends(const YamlValue& v, DaemonConfig* config) {
  PLUMB_RETURN_IF_ERROR(v.ExpectMap());
  std::map<std::string, std::map<std::string, std::string>> backends;
  for (const YamlNode& child : v.node().children) {
    const YamlValue entry = v.Entry(child);
    if (backends.count(child.key) != 0) return entry.Error("appears twice");
    if (child.IsNull()) continue;
    PLUMB_RETURN_IF_ERROR(io::ReadStrings(entry, /*allow_lists=*/false, &backends[child.key]));
  }
  config->backend_options = std::move(backends);
  return Status::Ok();
}

// tracker: stored as text for the trackers of the capture hosts, checked here by the tracker's
// own table (its keys and ranges).
Status ReadTracker(const YamlValue& v, DaemonConfig* config) {
  PLUMB_RETURN_IF_ERROR(io::ReadStrings(v, /*allow_lists=*/true, &config->tracker));
  tracker::TrackerOptions options;
  return tracker::ReadTrackerSection(v, &options);
}

const OptionTable<DaemonConfig>& ConfigTable() {
  using D = DaemonConfig;
  static const auto* table =
      &(*new OptionTable<D>())
           .Text("name", &D::name, TextLength{1, 64},
                 "instance name: status_t.source, command_t.target")
           .Enum("role", &D::role,
                 std::vector<std::pair<std::string, Role>>{
                     {"all", Role::kAll}, {"capture", Role::kCapture}, {"solver", Role::kSolver}},
                 "all | capture | solver")
           .Section("lcm", &D::lcm, LcmTable(), "LCM URL and channels")
           .Text("state_directory", &D::state_directory, TextLength{1},
                 "observation log, calibrations, history")
           .Choice("log_level", &D::log_level, {"debug", "info", "warning", "error"},
                   "debug | info | warning | error")
           .Number("status_period_s", &D::status_period_s, Range::Closed(0.05, 60.0),
                   "status_t period, seconds")
           .Section("string", &D::string, StringTable(), "the bead string")
           .List("cameras", &D::cameras, CameraTable(), io::ListSize{}, "the cameras")
           .Custom(
               "backends", &ReadBackends, [](const D&) { return std::string(); },
               "backend-wide options, by backend name")
           .Custom(
               "tracker", &ReadTracker, [](const D&) { return std::string(); },
               "the bead tracker's options (solver/tracker/tracker_options_io.h)")
           .Section("collection", &D::collection, CollectionTable(), "when collection stops")
           .Section("publish", &D::publish, PublishTable(), "what is published and kept")
           .Section("persistence", &D::persistence, PersistenceTable(),
                    "durability of the observation log")
           .Section("solver", &D::solver, SolverTable(), "solver options")
           .Section("security", &D::security, SecurityTable(),
                    "the control socket, signed LCM messages")
           .Section("http", &D::http, HttpTable(),
                    "the live page (buttons only with security.key_file)")
           .Section("report", &D::report, ReportTable(), "the HTML report of every solve")
           .Section("watch", &D::watch, WatchTable(), "bumped-camera detection and repair");
  return *table;
}

// ---- Stage 3: the rules across keys that depend on the role.

// Each camera's id, backend and device for the role; camera ids unique.
Status CheckCameras(const YamlValue& root, DaemonConfig* config) {
  const YamlNode* list = root.node().Find("cameras");
  const YamlValue cameras = list != nullptr ? root.Entry(*list) : root;
  if (config->cameras.empty()) {
    const std::string problem = config->RunsCapture()
                                    ? "no camera to open: list at least one"
                                    : "list the cameras of the rig (id, image_size)";
    return list != nullptr ? cameras.Error(problem)
                           : InvalidArgument(root.source() + ": cameras: " + problem);
  }
  std::set<std::string> ids;
  for (size_t i = 0; i < config->cameras.size(); ++i) {
    CameraConfig& cam = config->cameras[i];
    const YamlValue item = cameras.Item(i);
    auto error = [&](const std::string& key, const std::string& problem) {
      const YamlValue at(item.node(), item.source(), item.PathOf(key));
      return at.Error(problem);
    };
    if (config->RunsCapture()) {
      if (cam.backend.empty()) return error("backend", "is required for role capture/all");
      if (cam.device.empty()) return error("device", "is required for role capture/all");
      if (cam.device == "*" && !cam.id.empty()) {
        return error("id", "cannot name every device of device: \"*\"");
      }
      if (cam.id.empty() && cam.device != "*") cam.id = cam.device;
    } else {
      if (cam.id.empty()) return error("id", "is required for role solver");
      if (cam.width == 0) {
        return error("image_size", "is required for role solver (the rig's image size)");
      }
    }
    if (!cam.id.empty() && !ids.insert(cam.id).second) {
      return error("id", "names camera '" + cam.id + "', which is listed twice");
    }
  }
  return Status::Ok();
}

Status CheckRole(const YamlValue& root, DaemonConfig* config) {
  if (config->RunsSolver() && config->string.bead_distances_m.empty()) {
    const YamlNode* s = root.node().Find("string");
    const std::string problem = "is required for role " + std::string(RoleName(config->role));
    if (s == nullptr) {
      return InvalidArgument(root.source() + ": string.bead_distances_m " + problem);
    }
    const YamlValue at(*s, root.source(), "string.bead_distances_m");
    return at.Error(problem);
  }
  return CheckCameras(root, config);
}

}  // namespace

StatusOr<DaemonConfig> ParseConfig(const std::string& yaml_text, const std::string& source,
                                   const std::vector<ConfigOverride>& overrides) {
  PLUMB_ASSIGN_OR_RETURN(const YamlNode root, ReadDocument(yaml_text, source, overrides));
  DaemonConfig config;
  config.source = source;
  const YamlValue top(root, source);
  PLUMB_RETURN_IF_ERROR(ConfigTable().Read(top, &config));
  PLUMB_RETURN_IF_ERROR(CheckRole(top, &config));
  return config;
}

std::string ResolveSolverTiming(const DaemonConfig& config, std::string* why) {
  auto answer = [why](const char* timing, std::string reason) {
    if (why != nullptr) *why = std::move(reason);
    return std::string(timing);
  };
  const std::string& timing = config.solver.timing;
  if (timing != "auto") return answer(timing.c_str(), "solver.timing: " + timing);
  if (config.collection.grouping == "nearest") {
    return answer("continuous", "auto: collection.grouping is nearest (free-running cameras)");
  }
  for (const CameraConfig& camera : config.cameras) {
    if (camera.stream.trigger == TriggerMode::kFreeRun) {
      const std::string name = camera.id.empty() ? camera.backend + ":" + camera.device : camera.id;
      return answer("continuous", "auto: camera " + name + " runs free");
    }
  }
  if (config.cameras.empty()) return answer("continuous", "auto: no camera configured");
  return answer("synchronized", "auto: every camera is triggered");
}

StatusOr<DaemonConfig> LoadConfig(const std::string& path,
                                  const std::vector<ConfigOverride>& overrides) {
  if (path.empty() || path == "default") {
    return ParseConfig(EmbeddedDefaultConfigText(), "<embedded default config>", overrides);
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path + ": cannot open the configuration file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return IoError(path + ": read failed");
  return ParseConfig(text.str(), path, overrides);
}

}  // namespace plumb::plumbd
