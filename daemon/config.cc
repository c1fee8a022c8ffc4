// SPDX-License-Identifier: Apache-2.0
// Parsing and validation of plumbd.yaml: strict (unknown keys are errors), every message names
// the file and the key path.
#include "daemon/config.h"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "solver/camera_model.h"
#include "solver/io/text_file.h"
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
  static const std::string text(kEmbeddedDefaultConfig);
  return text;
}

Status ApplyTrackerOptions(const std::map<std::string, std::string>& values,
                           tracker::TrackerOptions* options) {
  for (const auto& [key, value] : values) {
    PLUMB_RETURN_IF_ERROR(tracker::SetTrackerOption(key, value, options));
  }
  return options->Check();
}

StatusOr<ConfigOverride> ParseConfigOverride(const std::string& text) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    return InvalidArgument("override '" + text + "' is not of the form key.path=value");
  }
  return ConfigOverride{text.substr(0, eq), text.substr(eq + 1)};
}

namespace {

// Walks one mapping node, remembering which keys were read so that the rest can be reported as
// unknown. Every error is "<source>: <path>: <problem>".
class Section {
 public:
  Section(const YAML::Node& node, std::string source, std::string path, Status* error)
      : node_(node), source_(std::move(source)), path_(std::move(path)), error_(error) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) {
      Fail(path_.empty() ? "<top level>" : path_, "must be a mapping of keys to values");
    }
  }

  bool ok() const { return error_->ok(); }
  bool Has(const std::string& key) const { return IsMap() && node_[key] && !node_[key].IsNull(); }
  YAML::Node Raw(const std::string& key) {
    seen_.insert(key);
    // The const operator[]: on a mutable node yaml-cpp inserts a missing key into the map, which
    // invalidates the iterators of a loop over that map (a use-after-free found by fuzzing).
    const YAML::Node& node = node_;
    return IsMap() ? node[key] : YAML::Node();
  }
  std::string Path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  Section Sub(const std::string& key) { return Section(Raw(key), source_, Path(key), error_); }

  void Fail(const std::string& key_path, const std::string& problem) {
    if (error_->ok()) *error_ = InvalidArgument(source_ + ": " + key_path + ": " + problem);
  }
  void FailKey(const std::string& key, const std::string& problem) { Fail(Path(key), problem); }

  void String(const std::string& key, std::string* out, bool required = false) {
    const YAML::Node n = Raw(key);
    if (!n || n.IsNull()) {
      if (required) FailKey(key, "is required");
      return;
    }
    if (!n.IsScalar()) return FailKey(key, "must be a string");
    *out = n.Scalar();
  }

  void Bool(const std::string& key, bool* out) {
    const YAML::Node n = Raw(key);
    if (!n || n.IsNull()) return;
    bool v;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) {
      return FailKey(key, "must be true or false, not '" + Text(n) + "'");
    }
    *out = v;
  }

  void Int(const std::string& key, int* out, long lo, long hi) {
    const YAML::Node n = Raw(key);
    if (!n || n.IsNull()) return;
    int64_t v = 0;
    if (!n.IsScalar() || !io::ParseInt64(n.Scalar(), &v)) {
      return FailKey(key, "must be an integer, not '" + Text(n) + "'");
    }
    if (v < lo || v > hi) {
      return FailKey(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                              "], not " + std::to_string(v));
    }
    *out = static_cast<int>(v);
  }

  void Double(const std::string& key, double* out, double lo, double hi) {
    const YAML::Node n = Raw(key);
    if (!n || n.IsNull()) return;
    double v = 0;
    if (!n.IsScalar() || !ParseFiniteDouble(n.Scalar(), &v)) {
      return FailKey(key, "must be a number, not '" + Text(n) + "'");
    }
    if (!(v >= lo && v <= hi)) {
      std::ostringstream os;
      os << "must be in [" << lo << ", " << hi << "], not " << n.Scalar();
      return FailKey(key, os.str());
    }
    *out = v;
  }

  void OneOf(const std::string& key, std::string* out, const std::vector<std::string>& allowed) {
    std::string v = *out;
    String(key, &v);
    if (!ok()) return;
    for (const auto& a : allowed) {
      if (v == a) {
        *out = v;
        return;
      }
    }
    FailKey(key, "must be one of " + io::Join(allowed, ", ") + ", not '" + v + "'");
  }

  // Reports the first key of the mapping that was never read.
  void RejectUnknown() {
    if (!ok() || !IsMap()) return;
    for (const auto& kv : node_) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : "<non-scalar key>";
      if (!seen_.count(key)) return FailKey(key, "unknown key");
    }
  }

  static std::string Text(const YAML::Node& n) {
    if (n.IsScalar()) return n.Scalar();
    if (n.IsSequence()) return "<list>";
    if (n.IsMap()) return "<mapping>";
    return "<null>";
  }
  static bool ParseFiniteDouble(const std::string& s, double* v) {
    return io::ParseDouble(s, v) && std::isfinite(*v);
  }

 private:
  bool IsMap() const { return node_ && node_.IsMap(); }

  YAML::Node node_;
  std::string source_;
  std::string path_;
  Status* error_;
  std::set<std::string> seen_;
};

// A map of scalar values as text (backend options, tracker options). With `allow_lists`, a
// list of scalars becomes "a,b,c" (tracker colours).
void StringMap(Section& parent, const std::string& key, std::map<std::string, std::string>* out,
               bool allow_lists = false) {
  const YAML::Node n = parent.Raw(key);
  if (!n || n.IsNull()) return;
  if (!n.IsMap()) return parent.FailKey(key, "must be a mapping of keys to values");
  for (const auto& kv : n) {
    const std::string k = kv.first.Scalar();
    if (allow_lists && kv.second.IsSequence()) {
      std::string joined;
      for (const auto& item : kv.second) {
        if (!item.IsScalar()) {
          return parent.Fail(parent.Path(key) + "." + k, "must be a list of single values");
        }
        joined += (joined.empty() ? "" : ",") + item.Scalar();
      }
      (*out)[k] = joined;
      continue;
    }
    if (!kv.second.IsScalar()) {
      return parent.Fail(parent.Path(key) + "." + k, "must be a single value (string or number)");
    }
    (*out)[k] = kv.second.Scalar();
  }
}

void ParseCamera(Section& c, const std::string& path, CameraConfig* cam) {
  c.String("id", &cam->id);
  c.String("backend", &cam->backend);
  c.String("device", &cam->device);
  const YAML::Node size = c.Raw("image_size");
  if (size && !size.IsNull()) {
    int64_t w = 0, h = 0;
    if (!size.IsSequence() || size.size() != 2 || !size[0].IsScalar() || !size[1].IsScalar() ||
        !io::ParseInt64(size[0].Scalar(), &w) || !io::ParseInt64(size[1].Scalar(), &h)) {
      return c.FailKey("image_size", "must be a list [width, height] of two integers");
    }
    if (w <= 0 || h <= 0 || w > 65535 || h > 65535) {
      return c.FailKey("image_size", "width and height must be in [1, 65535]");
    }
    cam->width = static_cast<int>(w);
    cam->height = static_cast<int>(h);
  }
  StreamConfig& s = cam->stream;
  c.String("pixel_format", &s.pixel_format);
  if (c.ok() && !s.pixel_format.empty()) {
    const auto pf = ParsePixelFormat(s.pixel_format);
    if (!pf.ok()) c.FailKey("pixel_format", pf.status().message());
  }
  const YAML::Node roi = c.Raw("roi");
  if (roi && !roi.IsNull()) {
    int64_t v[4];
    bool good = roi.IsSequence() && roi.size() == 4;
    for (int i = 0; good && i < 4; ++i) {
      good =
          roi[i].IsScalar() && io::ParseInt64(roi[i].Scalar(), &v[i]) && v[i] >= 0 && v[i] <= 65535;
    }
    if (!good)
      return c.FailKey("roi", "must be [offset_x, offset_y, width, height], integers >= 0");
    s.offset_x = static_cast<int>(v[0]);
    s.offset_y = static_cast<int>(v[1]);
    s.width = static_cast<int>(v[2]);
    s.height = static_cast<int>(v[3]);
  }
  c.Double("frame_rate_hz", &s.frame_rate_hz, 0.0, 10000.0);
  c.Double("exposure_us", &s.exposure_us, 0.0, 1e8);
  c.Double("gain_db", &s.gain_db, -1.0, 100.0);
  std::string trigger = TriggerModeName(s.trigger);
  c.String("trigger", &trigger);
  if (c.ok()) {
    const auto mode = ParseTriggerMode(trigger);
    if (!mode.ok()) {
      c.FailKey("trigger", "must be free_run, software or hardware, not '" + trigger + "'");
    } else {
      s.trigger = *mode;
    }
  }
  c.String("trigger_source", &s.trigger_source);
  c.Int("buffer_count", &s.buffer_count, 1, 1024);
  StringMap(c, "options", &s.options);
  c.RejectUnknown();
  (void)path;
}

Status ApplyOverride(YAML::Node root, const ConfigOverride& o, const std::string& source) {
  std::vector<std::string> parts;
  std::stringstream ss(o.key);
  for (std::string p; std::getline(ss, p, '.');) {
    if (p.empty()) return InvalidArgument("--set " + o.key + ": empty key segment");
    parts.push_back(p);
  }
  YAML::Node value;
  try {
    value = YAML::Load(o.value);
  } catch (const YAML::Exception& e) {
    return InvalidArgument("--set " + o.key + ": value '" + o.value + "' is not YAML: " + e.msg);
  }
  // yaml-cpp nodes are handles: walking by assignment would rebind, so recurse instead.
  std::function<Status(YAML::Node, size_t)> set = [&](YAML::Node node, size_t i) -> Status {
    const std::string& p = parts[i];
    const bool last = i + 1 == parts.size();
    if (node.IsSequence()) {
      int64_t index = -1;
      if (!io::ParseInt64(p, &index) || index < 0 || index >= static_cast<int64_t>(node.size())) {
        return InvalidArgument("--set " + o.key + ": '" + p + "' is not an index of the list");
      }
      if (last) {
        node[static_cast<size_t>(index)] = value;
        return Status::Ok();
      }
      return set(node[static_cast<size_t>(index)], i + 1);
    }
    if (!node.IsMap() && !node.IsNull()) {
      return InvalidArgument("--set " + o.key + ": '" + p + "' is below a single value");
    }
    if (last) {
      node[p] = value;
      return Status::Ok();
    }
    YAML::Node child = node[p];
    if (!child || child.IsNull()) {
      node[p] = YAML::Node(YAML::NodeType::Map);
      child = node[p];
    }
    return set(child, i + 1);
  };
  (void)source;
  return set(root, 0);
}

}  // namespace

StatusOr<DaemonConfig> ParseConfig(const std::string& yaml_text, const std::string& source,
                                   const std::vector<ConfigOverride>& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    return InvalidArgument(source + ": line " + std::to_string(e.mark.line + 1) +
                           ": not valid YAML: " + e.msg);
  }
  if (!root || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) return InvalidArgument(source + ": the top level must be a mapping of keys");
  for (const auto& o : overrides) PLUMB_RETURN_IF_ERROR(ApplyOverride(root, o, source));

  DaemonConfig config;
  config.source = source;
  Status error;
  try {
    Section top(root, source, "", &error);
    top.String("name", &config.name);
    if (top.ok() && (config.name.empty() || config.name.size() > 64)) {
      top.FailKey("name", "must be 1 to 64 characters");
    }
    std::string role = RoleName(config.role);
    top.OneOf("role", &role, {"all", "capture", "solver"});
    config.role = role == "capture"  ? Role::kCapture
                  : role == "solver" ? Role::kSolver
                                     : Role::kAll;
    top.String("state_directory", &config.state_directory);
    if (top.ok() && config.state_directory.empty()) top.FailKey("state_directory", "is empty");
    top.OneOf("log_level", &config.log_level, {"debug", "info", "warning", "error"});
    top.Double("status_period_s", &config.status_period_s, 0.05, 60.0);

    {
      Section lcm = top.Sub("lcm");
      lcm.String("url", &config.lcm.url);
      Section ch = lcm.Sub("channels");
      ch.String("observations", &config.lcm.observations_channel);
      ch.String("calibration", &config.lcm.calibration_channel);
      ch.String("status", &config.lcm.status_channel);
      ch.String("command", &config.lcm.command_channel);
      for (const auto* c : {&config.lcm.observations_channel, &config.lcm.calibration_channel,
                            &config.lcm.status_channel, &config.lcm.command_channel}) {
        if (ch.ok() && (c->empty() || c->size() > 63)) {
          ch.Fail(ch.Path("*"), "channel names must be 1 to 63 characters");
        }
      }
      ch.RejectUnknown();
      if (lcm.ok() && config.lcm.url.empty()) lcm.FailKey("url", "is empty");
      lcm.RejectUnknown();
    }

    {
      Section str = top.Sub("string");
      const YAML::Node d = str.Raw("bead_distances_m");
      if (d && !d.IsNull()) {
        if (!d.IsSequence()) {
          str.FailKey("bead_distances_m", "must be a list of distances in metres");
        } else {
          for (size_t i = 0; i < d.size() && str.ok(); ++i) {
            double v = 0;
            if (!d[i].IsScalar() || !Section::ParseFiniteDouble(d[i].Scalar(), &v)) {
              str.Fail(str.Path("bead_distances_m") + "[" + std::to_string(i) + "]",
                       "must be a number");
            }
            config.string.bead_distances_m.push_back(v);
          }
          if (str.ok()) {
            const Status s = config.string.Check();
            if (!s.ok()) str.FailKey("bead_distances_m", s.message());
          }
        }
      }
      str.RejectUnknown();
    }

    {
      const YAML::Node cams = top.Raw("cameras");
      if (cams && !cams.IsNull()) {
        if (!cams.IsSequence()) {
          top.FailKey("cameras", "must be a list of cameras");
        } else {
          for (size_t i = 0; i < cams.size() && top.ok(); ++i) {
            const std::string path = "cameras[" + std::to_string(i) + "]";
            Section c(cams[i], source, path, &error);
            CameraConfig cam;
            ParseCamera(c, path, &cam);
            config.cameras.push_back(cam);
          }
        }
      }
    }

    {
      Section backends = top.Sub("backends");
      const YAML::Node b = top.Raw("backends");
      if (b && b.IsMap()) {
        for (const auto& kv : b) {
          const std::string name = kv.first.Scalar();
          StringMap(backends, name, &config.backend_options[name]);
        }
      }
    }
    StringMap(top, "tracker", &config.tracker, /*allow_lists=*/true);
    if (top.ok()) {
      tracker::TrackerOptions options;
      const Status t = ApplyTrackerOptions(config.tracker, &options);
      if (!t.ok()) top.Fail("tracker", t.message());
    }

    {
      Section c = top.Sub("collection");
      CollectionConfig& cc = config.collection;
      c.Int("instants_per_camera", &cc.instants_per_camera, 1, 10000000);
      c.Double("min_coverage", &cc.min_coverage, 0.0, 1.0);
      c.Int("coverage_grid", &cc.coverage_grid, 1, 64);
      c.Int("max_instants", &cc.max_instants, 1, 10000000);
      c.Int("min_beads", &cc.min_beads, 1, 1000);
      c.Double("min_instant_interval_s", &cc.min_instant_interval_s, 0.0, 3600.0);
      c.Double("sync_tolerance_s", &cc.sync_tolerance_s, 1e-6, 1.0);
      c.Bool("auto_solve", &cc.auto_solve);
      c.Bool("start_on_boot", &cc.start_on_boot);
      c.RejectUnknown();
    }

    {
      Section p = top.Sub("publish");
      p.Double("republish_period_s", &config.publish.republish_period_s, 0.0, 86400.0);
      p.Int("history", &config.publish.history, 0, 100000);
      const YAML::Node e = p.Raw("exports");
      if (e && !e.IsNull()) {
        config.publish.exports.clear();
        if (!e.IsSequence()) {
          p.FailKey("exports", "must be a list (any of opencv, ros, kalibr, colmap)");
        } else {
          for (size_t i = 0; i < e.size() && p.ok(); ++i) {
            const std::string v = e[i].IsScalar() ? e[i].Scalar() : "";
            if (v != "opencv" && v != "ros" && v != "kalibr" && v != "colmap") {
              p.Fail(
                  p.Path("exports") + "[" + std::to_string(i) + "]",
                  "must be one of opencv, ros, kalibr, colmap, not '" + Section::Text(e[i]) + "'");
            }
            config.publish.exports.push_back(v);
          }
        }
      }
      p.RejectUnknown();
    }

    {
      Section p = top.Sub("persistence");
      p.Int("fsync_every", &config.persistence.fsync_every, 1, 1000000);
      p.Double("fsync_interval_s", &config.persistence.fsync_interval_s, 0.0, 3600.0);
      p.RejectUnknown();
    }

    {
      Section s = top.Sub("solver");
      SolverConfig& sc = config.solver;
      s.OneOf("distortion", &sc.distortion, DistortionPresetNames());
      s.Bool("fix_skew", &sc.fix_skew);
      s.OneOf("robust_loss", &sc.robust_loss, RobustLossNames());
      s.Double("robust_loss_scale_px", &sc.robust_loss_scale_px, 1e-3, 1e3);
      s.Int("max_iterations", &sc.max_iterations, 1, 100000);
      s.Int("num_threads", &sc.num_threads, 1, 256);
      s.RejectUnknown();
    }
    top.RejectUnknown();
  } catch (const YAML::Exception& e) {
    return InvalidArgument(source + ": " + e.msg);
  }
  if (!error.ok()) return error;

  // Cross-field rules.
  auto fail = [&](const std::string& key, const std::string& problem) {
    return InvalidArgument(source + ": " + key + ": " + problem);
  };
  if (config.RunsSolver() && config.string.bead_distances_m.empty()) {
    return fail("string.bead_distances_m",
                "is required for role " + std::string(RoleName(config.role)));
  }
  if (config.cameras.empty()) {
    return fail("cameras", config.RunsCapture() ? "no camera to open: list at least one"
                                                : "list the cameras of the rig (id, image_size)");
  }
  std::set<std::string> ids;
  for (size_t i = 0; i < config.cameras.size(); ++i) {
    CameraConfig& cam = config.cameras[i];
    const std::string path = "cameras[" + std::to_string(i) + "]";
    if (config.RunsCapture()) {
      if (cam.backend.empty()) return fail(path + ".backend", "is required for role capture/all");
      if (cam.device.empty()) return fail(path + ".device", "is required for role capture/all");
      if (cam.device == "*" && !cam.id.empty()) {
        return fail(path + ".id", "cannot name every device of device: \"*\"");
      }
      if (cam.id.empty() && cam.device != "*") cam.id = cam.device;
    } else {
      if (cam.id.empty()) return fail(path + ".id", "is required for role solver");
      if (cam.width == 0) {
        return fail(path + ".image_size", "is required for role solver (the rig's image size)");
      }
    }
    if (!cam.id.empty() && !ids.insert(cam.id).second) {
      return fail(path + ".id", "camera '" + cam.id + "' is listed twice");
    }
  }
  if (config.collection.max_instants < config.collection.instants_per_camera) {
    return fail("collection.max_instants", "is below collection.instants_per_camera");
  }
  return config;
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
