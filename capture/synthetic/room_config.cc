// SPDX-License-Identifier: Apache-2.0
// Strict reader of the synthetic room YAML.
#include "capture/synthetic/room_config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include "solver/io/text_file.h"
#include "solver/io/yaml_options.h"
#include "solver/math/constants.h"
#include "solver/simulation/random.h"

namespace plumb::synthetic {
namespace {

// Throws nothing: every problem becomes a Status naming the file, the line and the key path.
class RoomParser {
 public:
  explicit RoomParser(std::string source) : source_(std::move(source)) {}

  StatusOr<SyntheticRoom> Parse(const std::string& text) {
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      return InvalidArgument(Where(e.mark) + ": not valid YAML: " + e.msg);
    }
    if (!root.IsMap()) {
      return InvalidArgument(source_ +
                             ": expected a mapping at the top (keys cameras, string, ...)");
    }
    SyntheticRoom room;
    room.source = source_;
    try {
      PLUMB_RETURN_IF_ERROR(ParseRoot(root, &room));
    } catch (const YAML::Exception& e) {
      return InvalidArgument(Where(e.mark) + ": " + e.msg);
    }
    Status status = room.scene.Check();
    if (status.ok()) status = room.observations.Check();
    if (status.ok()) status = room.render.Check();
    if (!status.ok()) return status.WithContext(source_);
    return room;
  }

 private:
  std::string Where(const YAML::Mark& mark) const {
    if (mark.is_null()) return source_;
    return source_ + ":" + std::to_string(mark.line + 1);
  }
  std::string Where(const YAML::Node& node) const { return Where(node.Mark()); }

  Status Error(const YAML::Node& node, const std::string& path, const std::string& problem) const {
    return InvalidArgument(Where(node) + ": " + path + ": " + problem);
  }

  static std::string Describe(const YAML::Node& node) {
    switch (node.Type()) {
      case YAML::NodeType::Null:
        return "nothing";
      case YAML::NodeType::Scalar:
        return "'" + node.Scalar() + "'";
      case YAML::NodeType::Sequence:
        return "a list";
      case YAML::NodeType::Map:
        return "a mapping";
      default:
        return "an undefined value";
    }
  }

  // Refuses keys that are not in `known`, and a node that is not a mapping.
  Status CheckMap(const YAML::Node& map, const std::string& path,
                  const std::vector<std::string>& known) const {
    if (!map.IsMap()) {
      return Error(map, path.empty() ? "(top)" : path, "expected a mapping, got " + Describe(map));
    }
    std::set<std::string> seen;
    for (const auto& kv : map) {
      const std::string key = kv.first.Scalar();
      bool is_known = false;
      for (const std::string& k : known) is_known |= key == k;
      if (!is_known) {
        const std::string nearest = io::NearestKey(key, known);
        return Error(kv.first, Join(path, key),
                     nearest.empty()
                         ? "unknown key (expected one of: " + io::Join(known, ", ") + ")"
                         : "unknown key (did you mean '" + nearest + "'?)");
      }
      if (!seen.insert(key).second) return Error(kv.first, Join(path, key), "appears twice");
    }
    return Status::Ok();
  }

  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  Status Require(const YAML::Node& map, const std::string& path, const std::string& key) const {
    if (!map[key]) return Error(map, Join(path, key), "missing required key");
    return Status::Ok();
  }

  // Scalars. Each returns ok without touching *out when the key is absent.
  Status Double(const YAML::Node& map, const std::string& path, const std::string& key,
                double* out) const {
    const YAML::Node n = map[key];
    if (!n) return Status::Ok();
    double v = 0.0;
    if (!n.IsScalar() || !io::ParseDouble(n.Scalar(), &v) || !std::isfinite(v)) {
      return Error(n, Join(path, key), "expected a finite number, got " + Describe(n));
    }
    *out = v;
    return Status::Ok();
  }
  // A number with lower bound `lo` (inclusive unless `strict`).
  Status Bounded(const YAML::Node& map, const std::string& path, const std::string& key,
                 double* out, double lo, bool strict, double hi = INFINITY) const {
    double v = *out;
    PLUMB_RETURN_IF_ERROR(Double(map, path, key, &v));
    if (map[key]) {
      if ((strict && !(v > lo)) || (!strict && !(v >= lo)) || v > hi) {
        std::ostringstream range;
        if (std::isinf(hi)) {
          range << "must be " << (strict ? "> " : ">= ") << lo;
        } else {
          range << "must be in " << (strict ? "(" : "[") << lo << ", " << hi << "]";
        }
        return Error(map[key], Join(path, key), range.str() + ", got " + map[key].Scalar());
      }
    }
    *out = v;
    return Status::Ok();
  }
  Status Int64(const YAML::Node& map, const std::string& path, const std::string& key,
               int64_t* out) const {
    const YAML::Node n = map[key];
    if (!n) return Status::Ok();
    int64_t v = 0;
    if (!n.IsScalar() || !io::ParseInt64(n.Scalar(), &v)) {
      return Error(n, Join(path, key), "expected an integer, got " + Describe(n));
    }
    *out = v;
    return Status::Ok();
  }
  Status Int(const YAML::Node& map, const std::string& path, const std::string& key, int* out,
             int lo, int hi) const {
    const YAML::Node n = map[key];
    if (!n) return Status::Ok();
    int64_t v = 0;
    PLUMB_RETURN_IF_ERROR(Int64(map, path, key, &v));
    if (v < lo || v > hi) {
      return Error(
          n, Join(path, key),
          "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + n.Scalar());
    }
    *out = static_cast<int>(v);
    return Status::Ok();
  }
  Status Bool(const YAML::Node& map, const std::string& path, const std::string& key,
              bool* out) const {
    const YAML::Node n = map[key];
    if (!n) return Status::Ok();
    bool v = false;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) {
      return Error(n, Join(path, key), "expected true or false, got " + Describe(n));
    }
    *out = v;
    return Status::Ok();
  }
  Status String(const YAML::Node& map, const std::string& path, const std::string& key,
                std::string* out) const {
    const YAML::Node n = map[key];
    if (!n) return Status::Ok();
    if (!n.IsScalar() || n.Scalar().empty()) {
      return Error(n, Join(path, key), "expected a non-empty text, got " + Describe(n));
    }
    *out = n.Scalar();
    return Status::Ok();
  }
  // A list of exactly `size` finite numbers (any size when size < 0).
  Status Numbers(const YAML::Node& map, const std::string& path, const std::string& key, int size,
                 std::vector<double>* out) const {
    const YAML::Node n = map[key];
    if (!n) return Status::Ok();
    const std::string what =
        size >= 0 ? "a list of " + std::to_string(size) + " numbers" : "a list of numbers";
    if (!n.IsSequence() || (size >= 0 && static_cast<int>(n.size()) != size)) {
      return Error(n, Join(path, key),
                   "expected " + what + ", got " +
                       (n.IsSequence() ? "a list of " + std::to_string(n.size()) : Describe(n)));
    }
    std::vector<double> values;
    for (size_t i = 0; i < n.size(); ++i) {
      double v = 0.0;
      if (!n[i].IsScalar() || !io::ParseDouble(n[i].Scalar(), &v) || !std::isfinite(v)) {
        return Error(n[i], Join(path, key) + "[" + std::to_string(i) + "]",
                     "expected a finite number, got " + Describe(n[i]));
      }
      values.push_back(v);
    }
    *out = values;
    return Status::Ok();
  }
  Status Vector3(const YAML::Node& map, const std::string& path, const std::string& key,
                 Eigen::Vector3d* out) const {
    std::vector<double> v;
    PLUMB_RETURN_IF_ERROR(Numbers(map, path, key, 3, &v));
    if (!v.empty()) *out = Eigen::Vector3d(v[0], v[1], v[2]);
    return Status::Ok();
  }
  Status Color(const YAML::Node& map, const std::string& path, const std::string& key,
               std::array<double, 3>* out) const {
    std::vector<double> v;
    PLUMB_RETURN_IF_ERROR(Numbers(map, path, key, 3, &v));
    if (v.empty()) return Status::Ok();
    for (int c = 0; c < 3; ++c) {
      if (v[c] < 0.0 || v[c] > 1.0) {
        return Error(map[key], Join(path, key), "entries must be in [0, 1]");
      }
      (*out)[c] = v[c];
    }
    return Status::Ok();
  }
  // [min, max] with lo <= min <= max.
  Status Range(const YAML::Node& map, const std::string& path, const std::string& key, double lo,
               double* min, double* max) const {
    std::vector<double> v;
    PLUMB_RETURN_IF_ERROR(Numbers(map, path, key, 2, &v));
    if (v.empty()) return Status::Ok();
    if (v[0] < lo || v[1] < v[0]) {
      std::ostringstream m;
      m << "must be [min, max] with " << lo << " <= min <= max";
      return Error(map[key], Join(path, key), m.str());
    }
    *min = v[0];
    *max = v[1];
    return Status::Ok();
  }
  Status ImageSize(const YAML::Node& map, const std::string& path, int* width, int* height) const {
    const YAML::Node n = map["image_size"];
    if (!n) return Status::Ok();
    const std::string key = Join(path, "image_size");
    if (!n.IsSequence() || n.size() != 2) {
      return Error(n, key, "expected [width, height], got " + Describe(n));
    }
    int64_t v[2];
    for (int i = 0; i < 2; ++i) {
      long long x = 0;
      if (!n[i].IsScalar() || !YAML::convert<long long>::decode(n[i], x)) {
        return Error(n[i], key, "expected two integers, got " + Describe(n[i]));
      }
      v[i] = x;
    }
    if (v[0] < 2 || v[1] < 2 || v[0] > 65536 || v[1] > 65536 ||
        v[0] * v[1] > sim::kMaxImagePixels) {
      return Error(n, key,
                   "width and height must be in 2..65536 pixels and at most 100 megapixels, "
                   "got [" +
                       n[0].Scalar() + ", " + n[1].Scalar() + "]");
    }
    *width = static_cast<int>(v[0]);
    *height = static_cast<int>(v[1]);
    return Status::Ok();
  }
  Status Milliseconds(const YAML::Node& map, const std::string& path, const std::string& key,
                      bool allow_negative, double* ns) const {
    double ms = *ns * 1e-6;
    PLUMB_RETURN_IF_ERROR(allow_negative ? Double(map, path, key, &ms)
                                         : Bounded(map, path, key, &ms, 0.0, false));
    *ns = ms * 1e6;
    return Status::Ok();
  }

  Status ParseRoot(const YAML::Node& root, SyntheticRoom* room) {
    PLUMB_RETURN_IF_ERROR(CheckMap(
        root, "",
        {"seed", "cameras", "string", "hangings", "motion", "sampling", "observations", "render"}));
    PLUMB_RETURN_IF_ERROR(Require(root, "", "cameras"));
    PLUMB_RETURN_IF_ERROR(Require(root, "", "string"));
    int64_t seed = 1;
    PLUMB_RETURN_IF_ERROR(Int64(root, "", "seed", &seed));
    if (seed < 0) return Error(root["seed"], "seed", "must be >= 0");
    room->scene.seed = static_cast<uint64_t>(seed);
    room->observations.seed = static_cast<uint64_t>(seed) + 1000;
    room->render.seed = static_cast<uint64_t>(seed);
    PLUMB_RETURN_IF_ERROR(ParseCameras(root["cameras"], room));
    PLUMB_RETURN_IF_ERROR(ParseString(root["string"], &room->scene));
    if (root["hangings"]) {
      PLUMB_RETURN_IF_ERROR(ParseHangings(root["hangings"], &room->scene));
    } else if (room->scene.string.motion == StringMotion::kFree) {
      // The default hanging, as a wand waved through the default volume.
      sim::HangingOptions& h = room->scene.hangings.front();
      h.fixed_point_in_room = h.wand.volume_center_in_room;
    }
    const YAML::Node string = root["string"];
    if (Status valid = room->scene.string.Check(); !valid.ok()) {
      return Error(string["bead_distances_m"], "string.bead_distances_m", valid.message());
    }
    if (root["motion"]) PLUMB_RETURN_IF_ERROR(ParseMotion(root["motion"], &room->scene.motion));
    if (root["sampling"]) PLUMB_RETURN_IF_ERROR(ParseSampling(root["sampling"], &room->scene));
    if (root["observations"]) {
      PLUMB_RETURN_IF_ERROR(ParseObservations(root["observations"], &room->observations));
    }
    if (root["render"]) PLUMB_RETURN_IF_ERROR(ParseRender(root["render"], &room->render));
    if (room->clocks.random_phase) {
      // Free-running: a phase anywhere in the instant period.
      room->scene.room.time_offset_spread_ns = std::llround(0.5e9 / room->scene.instant_rate_hz);
    }
    return Status::Ok();
  }

  Status ParseCameras(const YAML::Node& n, SyntheticRoom* room) {
    sim::RoomOptions* r = &room->scene.room;
    const std::string p = "cameras";
    PLUMB_RETURN_IF_ERROR(CheckMap(n, p,
                                   {"count",
                                    "image_size",
                                    "focal_length_px",
                                    "ring_radius_m",
                                    "ring_height_m",
                                    "ring_center_m",
                                    "start_azimuth_deg",
                                    "look_at_m",
                                    "focal_variation",
                                    "aspect_variation",
                                    "principal_point_variation_px",
                                    "distortion",
                                    "distortion_variation",
                                    "azimuth_jitter_deg",
                                    "position_jitter_m",
                                    "look_at_jitter_m",
                                    "roll_jitter_deg",
                                    "frame_rate_hz",
                                    "exposure_us",
                                    "id_prefix",
                                    "timing",
                                    "line_delay_us",
                                    "overrides"}));
    for (const char* key : {"count", "image_size", "focal_length_px"}) {
      PLUMB_RETURN_IF_ERROR(Require(n, p, key));
    }
    PLUMB_RETURN_IF_ERROR(Int(n, p, "count", &r->num_cameras, 1, 256));
    PLUMB_RETURN_IF_ERROR(ImageSize(n, p, &r->image_width, &r->image_height));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "focal_length_px", &r->focal_length_px, 0.0, true));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "ring_radius_m", &r->ring_radius_m, 0.0, true));
    PLUMB_RETURN_IF_ERROR(Double(n, p, "ring_height_m", &r->ring_height_m));
    std::vector<double> v;
    PLUMB_RETURN_IF_ERROR(Numbers(n, p, "ring_center_m", 2, &v));
    if (!v.empty()) r->ring_center_in_room = Eigen::Vector2d(v[0], v[1]);
    PLUMB_RETURN_IF_ERROR(Double(n, p, "start_azimuth_deg", &r->start_azimuth_deg));
    if (n["look_at_m"]) {
      Eigen::Vector3d look_at;
      PLUMB_RETURN_IF_ERROR(Vector3(n, p, "look_at_m", &look_at));
      r->look_at_in_room = look_at;
    }
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "focal_variation", &r->focal_variation, 0.0, false, 0.49));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "aspect_variation", &r->aspect_variation, 0.0, false, 0.49));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "principal_point_variation_px",
                                  &r->principal_point_variation_px, 0.0, false));
    v.clear();
    PLUMB_RETURN_IF_ERROR(Numbers(n, p, "distortion", kNumDistortionParams, &v));
    for (size_t i = 0; i < v.size(); ++i) r->distortion[i] = v[i];
    v.clear();
    PLUMB_RETURN_IF_ERROR(Numbers(n, p, "distortion_variation", kNumDistortionParams, &v));
    for (size_t i = 0; i < v.size(); ++i) {
      if (v[i] < 0.0) {
        return Error(n["distortion_variation"], p + ".distortion_variation",
                     "entries must be >= 0");
      }
      r->distortion_variation[i] = v[i];
    }
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "azimuth_jitter_deg", &r->azimuth_jitter_deg, 0.0, false));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "position_jitter_m", &r->position_jitter_m, 0.0, false));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "look_at_jitter_m", &r->look_at_jitter_m, 0.0, false));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "roll_jitter_deg", &r->roll_jitter_deg, 0.0, false));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "frame_rate_hz", &r->frame_rate_hz, 0.0, true, 10000.0));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "exposure_us", &r->exposure_us, 0.0, true));
    PLUMB_RETURN_IF_ERROR(String(n, p, "id_prefix", &r->id_prefix));
    double line_delay_us = r->line_delay_ns * 1e-3;
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "line_delay_us", &line_delay_us, 0.0, false));
    r->line_delay_ns = line_delay_us * 1e3;
    if (n["timing"]) PLUMB_RETURN_IF_ERROR(ParseTiming(n["timing"], p + ".timing", room));
    if (n["overrides"]) {
      PLUMB_RETURN_IF_ERROR(ParseOverrides(n["overrides"], p + ".overrides", room));
    }
    return Status::Ok();
  }

  Status ParseTiming(const YAML::Node& n, const std::string& p, SyntheticRoom* room) {
    sim::RoomOptions* r = &room->scene.room;
    PLUMB_RETURN_IF_ERROR(CheckMap(
        n, p,
        {"offset_ms", "offset_spread_ms", "capture_jitter_ms", "timestamp_bias_ms",
         "timestamp_jitter_ms", "drop_probability", "phase", "latency_spread_ms", "own_counters"}));
    std::string phase = "fixed";
    PLUMB_RETURN_IF_ERROR(String(n, p, "phase", &phase));
    if (phase != "fixed" && phase != "random") {
      return Error(n["phase"], p + ".phase", "must be fixed or random, got '" + phase + "'");
    }
    if (phase == "random" && n["offset_spread_ms"]) {
      return Error(n["offset_spread_ms"], p + ".offset_spread_ms",
                   "phase: random draws the offsets over a whole period; give one of the two");
    }
    room->clocks.random_phase = phase == "random";
    double latency_spread = 0.0;
    PLUMB_RETURN_IF_ERROR(Milliseconds(n, p, "latency_spread_ms", false, &latency_spread));
    room->clocks.latency_spread_ns = std::llround(latency_spread);
    PLUMB_RETURN_IF_ERROR(Bool(n, p, "own_counters", &room->clocks.own_counters));
    double offset = static_cast<double>(r->time_offset_ns);
    double spread = static_cast<double>(r->time_offset_spread_ns);
    double bias = static_cast<double>(r->timestamp_bias_ns);
    PLUMB_RETURN_IF_ERROR(Milliseconds(n, p, "offset_ms", true, &offset));
    PLUMB_RETURN_IF_ERROR(Milliseconds(n, p, "offset_spread_ms", false, &spread));
    PLUMB_RETURN_IF_ERROR(Milliseconds(n, p, "capture_jitter_ms", false, &r->capture_jitter_ns));
    PLUMB_RETURN_IF_ERROR(Milliseconds(n, p, "timestamp_bias_ms", true, &bias));
    PLUMB_RETURN_IF_ERROR(
        Milliseconds(n, p, "timestamp_jitter_ms", false, &r->timestamp_jitter_ns));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "drop_probability", &r->drop_probability, 0.0, false, 0.99));
    r->time_offset_ns = std::llround(offset);
    r->time_offset_spread_ns = std::llround(spread);
    r->timestamp_bias_ns = std::llround(bias);
    return Status::Ok();
  }

  Status ParseOverrides(const YAML::Node& n, const std::string& p, SyntheticRoom* room) {
    sim::RoomOptions* r = &room->scene.room;
    if (!n.IsSequence()) return Error(n, p, "expected a list, got " + Describe(n));
    for (size_t i = 0; i < n.size(); ++i) {
      const YAML::Node o = n[i];
      const std::string q = p + "[" + std::to_string(i) + "]";
      PLUMB_RETURN_IF_ERROR(CheckMap(
          o, q,
          {"index", "id", "image_size", "fx", "fy", "cx", "cy", "skew", "distortion", "position_m",
           "look_at_m", "roll_deg", "frame_rate_hz", "exposure_us", "offset_ms", "drop_probability",
           "latency_ms", "counter_start", "line_delay_us"}));
      PLUMB_RETURN_IF_ERROR(Require(o, q, "index"));
      sim::CameraOverride c;
      PLUMB_RETURN_IF_ERROR(Int(o, q, "index", &c.index, 0, r->num_cameras - 1));
      std::string id;
      PLUMB_RETURN_IF_ERROR(String(o, q, "id", &id));
      if (o["id"]) c.id = id;
      int w = 0, h = 0;
      PLUMB_RETURN_IF_ERROR(ImageSize(o, q, &w, &h));
      if (o["image_size"]) {
        c.width = w;
        c.height = h;
      }
      auto optional = [&](const char* key, std::optional<double>* out, double lo, bool strict,
                          bool bounded) -> Status {
        if (!o[key]) return Status::Ok();
        double v = 0.0;
        PLUMB_RETURN_IF_ERROR(bounded ? Bounded(o, q, key, &v, lo, strict) : Double(o, q, key, &v));
        *out = v;
        return Status::Ok();
      };
      PLUMB_RETURN_IF_ERROR(optional("fx", &c.fx, 0.0, true, true));
      PLUMB_RETURN_IF_ERROR(optional("fy", &c.fy, 0.0, true, true));
      PLUMB_RETURN_IF_ERROR(optional("cx", &c.cx, 0.0, false, false));
      PLUMB_RETURN_IF_ERROR(optional("cy", &c.cy, 0.0, false, false));
      PLUMB_RETURN_IF_ERROR(optional("skew", &c.skew, 0.0, false, false));
      PLUMB_RETURN_IF_ERROR(optional("roll_deg", &c.roll_deg, 0.0, false, false));
      PLUMB_RETURN_IF_ERROR(optional("frame_rate_hz", &c.frame_rate_hz, 0.0, true, true));
      PLUMB_RETURN_IF_ERROR(optional("exposure_us", &c.exposure_us, 0.0, true, true));
      PLUMB_RETURN_IF_ERROR(optional("drop_probability", &c.drop_probability, 0.0, false, true));
      if (c.drop_probability && *c.drop_probability >= 1.0) {
        return Error(o["drop_probability"], q + ".drop_probability", "must be below 1");
      }
      std::optional<double> offset_ms;
      PLUMB_RETURN_IF_ERROR(optional("offset_ms", &offset_ms, 0.0, false, false));
      if (offset_ms) c.time_offset_ns = std::llround(*offset_ms * 1e6);
      std::optional<double> latency_ms, line_delay_us;
      PLUMB_RETURN_IF_ERROR(optional("latency_ms", &latency_ms, 0.0, false, false));
      if (latency_ms) room->clocks.latency_ns[c.index] = std::llround(*latency_ms * 1e6);
      PLUMB_RETURN_IF_ERROR(optional("line_delay_us", &line_delay_us, 0.0, false, true));
      if (line_delay_us) c.line_delay_ns = *line_delay_us * 1e3;
      if (o["counter_start"]) {
        int64_t start = 0;
        PLUMB_RETURN_IF_ERROR(Int64(o, q, "counter_start", &start));
        if (start < 0 || static_cast<uint64_t>(start) >= kMaxCounterStart) {
          return Error(o["counter_start"], q + ".counter_start",
                       "must be in [0, " + std::to_string(kMaxCounterStart) + ")");
        }
        room->clocks.counter_start[c.index] = static_cast<uint64_t>(start);
      }
      std::vector<double> d;
      PLUMB_RETURN_IF_ERROR(Numbers(o, q, "distortion", kNumDistortionParams, &d));
      if (!d.empty()) {
        std::array<double, kNumDistortionParams> dist{};
        for (int j = 0; j < kNumDistortionParams; ++j) dist[j] = d[j];
        c.dist = dist;
      }
      if (o["position_m"]) {
        Eigen::Vector3d x;
        PLUMB_RETURN_IF_ERROR(Vector3(o, q, "position_m", &x));
        c.position_in_room = x;
      }
      if (o["look_at_m"]) {
        Eigen::Vector3d x;
        PLUMB_RETURN_IF_ERROR(Vector3(o, q, "look_at_m", &x));
        c.look_at_in_room = x;
      }
      for (const sim::CameraOverride& other : r->overrides) {
        if (other.index == c.index) {
          return Error(o["index"], q + ".index",
                       "camera " + std::to_string(c.index) + " is overridden twice");
        }
      }
      r->overrides.push_back(c);
    }
    return Status::Ok();
  }

  Status ParseString(const YAML::Node& n, sim::SceneOptions* s) {
    const std::string p = "string";
    PLUMB_RETURN_IF_ERROR(CheckMap(n, p, {"bead_distances_m", "bead_radius_m", "motion"}));
    PLUMB_RETURN_IF_ERROR(Require(n, p, "bead_distances_m"));
    std::vector<double> d;
    PLUMB_RETURN_IF_ERROR(Numbers(n, p, "bead_distances_m", -1, &d));
    BeadString string;
    string.bead_distances_m = d;
    PLUMB_RETURN_IF_ERROR(Motion(n, p, &string.motion));
    s->string = string;  // Checked once the hangings' motions are known (CheckString).
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "bead_radius_m", &s->bead_radius_m, 0.0, false, 1.0));
    return Status::Ok();
  }

  // string.motion or hangings[i].motion: fixed_point | free.
  Status Motion(const YAML::Node& map, const std::string& path, StringMotion* out) const {
    if (!map["motion"]) return Status::Ok();
    std::string text;
    PLUMB_RETURN_IF_ERROR(String(map, path, "motion", &text));
    if (text != "fixed_point" && text != "free") {
      return Error(map["motion"], Join(path, "motion"),
                   "must be fixed_point or free, got '" + text + "'");
    }
    *out = text == "free" ? StringMotion::kFree : StringMotion::kFixedPoint;
    return Status::Ok();
  }

  // A free hanging's wand: the volume it is waved through and its sweep period.
  Status Wand(const YAML::Node& n, const std::string& q, sim::WandMotionOptions* w) const {
    PLUMB_RETURN_IF_ERROR(Vector3(n, q, "volume_center_m", &w->volume_center_in_room));
    PLUMB_RETURN_IF_ERROR(Vector3(n, q, "volume_half_size_m", &w->volume_half_size_m));
    if (n["volume_half_size_m"] && !(w->volume_half_size_m.minCoeff() >= 0.0)) {
      return Error(n["volume_half_size_m"], q + ".volume_half_size_m", "entries must be >= 0");
    }
    return Bounded(n, q, "wave_period_s", &w->wave_period_s, 0.0, true);
  }

  // Each hanging swings from its fixed point, or (motion: free) is a wand waved by hand.
  Status ParseHangings(const YAML::Node& n, sim::SceneOptions* s) {
    const std::string p = "hangings";
    if (!n.IsSequence() || n.size() == 0) {
      return Error(n, p, "expected a non-empty list of hangings, got " + Describe(n));
    }
    s->hangings.clear();
    std::vector<StringMotion> motions;
    bool per_hanging = false;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string q = p + "[" + std::to_string(i) + "]";
      PLUMB_RETURN_IF_ERROR(CheckMap(n[i], q,
                                     {"motion", "fixed_point_m", "duration_s", "volume_center_m",
                                      "volume_half_size_m", "wave_period_s"}));
      StringMotion motion = s->string.motion;
      PLUMB_RETURN_IF_ERROR(Motion(n[i], q, &motion));
      per_hanging |= static_cast<bool>(n[i]["motion"]);
      motions.push_back(motion);
      sim::HangingOptions h;
      if (motion == StringMotion::kFree) {
        if (n[i]["fixed_point_m"]) {
          return Error(n[i]["fixed_point_m"], q + ".fixed_point_m",
                       "a free hanging (a wand) has no fixed point; give volume_center_m");
        }
        PLUMB_RETURN_IF_ERROR(Wand(n[i], q, &h.wand));
        h.fixed_point_in_room = h.wand.volume_center_in_room;
      } else {
        for (const char* key : {"volume_center_m", "volume_half_size_m", "wave_period_s"}) {
          if (n[i][key]) {
            return Error(n[i][key], q + "." + key, "only for a free hanging (motion: free)");
          }
        }
        PLUMB_RETURN_IF_ERROR(Require(n[i], q, "fixed_point_m"));
        PLUMB_RETURN_IF_ERROR(Vector3(n[i], q, "fixed_point_m", &h.fixed_point_in_room));
      }
      PLUMB_RETURN_IF_ERROR(Bounded(n[i], q, "duration_s", &h.duration_s, 0.0, true));
      s->hangings.push_back(h);
    }
    if (per_hanging) s->string.hanging_motions = motions;
    return Status::Ok();
  }

  Status ParseMotion(const YAML::Node& n, sim::MotionOptions* m) {
    const std::string p = "motion";
    PLUMB_RETURN_IF_ERROR(
        CheckMap(n, p,
                 {"mode", "gravity_mps2", "equivalent_length_m", "damping_per_s", "push_rate_hz",
                  "push_strength_rad_s", "max_swing_angle_deg", "initial_swing_angle_deg",
                  "initial_ellipticity", "plane_azimuth_deg", "step_s", "theta_range_deg",
                  "phi_range_deg", "direction_frame"}));
    if (n["mode"]) {
      std::string mode;
      PLUMB_RETURN_IF_ERROR(String(n, p, "mode", &mode));
      StatusOr<sim::MotionMode> parsed = sim::ParseMotionMode(mode);
      if (!parsed.ok()) return Error(n["mode"], p + ".mode", parsed.status().message());
      m->mode = *parsed;
    }
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "gravity_mps2", &m->gravity_mps2, 0.0, true));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "equivalent_length_m", &m->equivalent_length_m, 0.0, false));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "damping_per_s", &m->damping_per_s, 0.0, false));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "push_rate_hz", &m->push_rate_hz, 0.0, false));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "push_strength_rad_s", &m->push_strength_rad_s, 0.0, false));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "max_swing_angle_deg", &m->max_swing_angle_deg, 0.0, true, 90.0));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "initial_swing_angle_deg", &m->initial_swing_angle_deg, 0.0, false, 90.0));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "initial_ellipticity", &m->initial_ellipticity, -1.0, false, 1.0));
    PLUMB_RETURN_IF_ERROR(Double(n, p, "plane_azimuth_deg", &m->plane_azimuth_deg));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "step_s", &m->step_s, 0.0, true, 0.1));
    double lo = m->theta_min_rad * 180.0 / kPi, hi = m->theta_max_rad * 180.0 / kPi;
    PLUMB_RETURN_IF_ERROR(Range(n, p, "theta_range_deg", 0.0, &lo, &hi));
    m->theta_min_rad = lo * kPi / 180.0;
    m->theta_max_rad = hi * kPi / 180.0;
    lo = m->phi_min_rad * 180.0 / kPi;
    hi = m->phi_max_rad * 180.0 / kPi;
    PLUMB_RETURN_IF_ERROR(Range(n, p, "phi_range_deg", -360.0, &lo, &hi));
    m->phi_min_rad = lo * kPi / 180.0;
    m->phi_max_rad = hi * kPi / 180.0;
    if (n["direction_frame"]) {
      std::string frame;
      PLUMB_RETURN_IF_ERROR(String(n, p, "direction_frame", &frame));
      StatusOr<sim::DirectionFrame> parsed = sim::ParseDirectionFrame(frame);
      if (!parsed.ok()) {
        return Error(n["direction_frame"], p + ".direction_frame", parsed.status().message());
      }
      m->direction_frame = *parsed;
    }
    if (m->initial_swing_angle_deg > m->max_swing_angle_deg) {
      return Error(n, p + ".initial_swing_angle_deg", "must not exceed max_swing_angle_deg");
    }
    return Status::Ok();
  }

  Status ParseSampling(const YAML::Node& n, sim::SceneOptions* s) {
    const std::string p = "sampling";
    PLUMB_RETURN_IF_ERROR(CheckMap(n, p, {"instant_rate_hz", "start_time_ns"}));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "instant_rate_hz", &s->instant_rate_hz, 0.0, true, 10000.0));
    PLUMB_RETURN_IF_ERROR(Int64(n, p, "start_time_ns", &s->start_time_ns));
    if (s->start_time_ns < 0)
      return Error(n["start_time_ns"], p + ".start_time_ns", "must be >= 0");
    return Status::Ok();
  }

  Status ParseObservations(const YAML::Node& n, sim::ObservationOptions* o) {
    const std::string p = "observations";
    PLUMB_RETURN_IF_ERROR(
        CheckMap(n, p,
                 {"noise_sigma_px", "outlier_fraction", "outlier_range_px", "missing_probability",
                  "border_margin_px", "include_invisible"}));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "noise_sigma_px", &o->noise_sigma_px, 0.0, false));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "outlier_fraction", &o->outlier_fraction, 0.0, false, 0.99));
    PLUMB_RETURN_IF_ERROR(
        Range(n, p, "outlier_range_px", 0.0, &o->outlier_min_px, &o->outlier_max_px));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "missing_probability", &o->missing_probability, 0.0, false, 0.99));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "border_margin_px", &o->border_margin_px, 0.0, false));
    PLUMB_RETURN_IF_ERROR(Bool(n, p, "include_invisible", &o->include_invisible));
    return Status::Ok();
  }

  Status ParseRender(const YAML::Node& n, RenderOptions* r) {
    const std::string p = "render";
    PLUMB_RETURN_IF_ERROR(
        CheckMap(n, p,
                 {"pixel_format", "background_level", "texture_amplitude", "texture_scale_px",
                  "vignetting", "background_tint", "bead_level", "bead_shading", "bead_color",
                  "edge_width_px", "motion_blur", "blur_samples", "read_noise_dn",
                  "shot_noise_gain", "distractors", "occluders"}));
    if (n["pixel_format"]) {
      std::string name;
      PLUMB_RETURN_IF_ERROR(String(n, p, "pixel_format", &name));
      StatusOr<PixelFormat> format = ParsePixelFormat(name);
      if (!format.ok())
        return Error(n["pixel_format"], p + ".pixel_format", format.status().message());
      r->pixel_format = *format;
    }
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "background_level", &r->background_level, 0.0, false, 255.0));
    PLUMB_RETURN_IF_ERROR(
        Bounded(n, p, "texture_amplitude", &r->texture_amplitude, 0.0, false, 255.0));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "texture_scale_px", &r->texture_scale_px, 1.0, false));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "vignetting", &r->vignetting, 0.0, false, 1.0));
    PLUMB_RETURN_IF_ERROR(Color(n, p, "background_tint", &r->background_tint));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "bead_level", &r->bead_level, 0.0, false, 255.0));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "bead_shading", &r->bead_shading, 0.0, false, 1.0));
    PLUMB_RETURN_IF_ERROR(Color(n, p, "bead_color", &r->bead_color));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "edge_width_px", &r->edge_width_px, 0.0, true, 20.0));
    PLUMB_RETURN_IF_ERROR(Bool(n, p, "motion_blur", &r->motion_blur));
    PLUMB_RETURN_IF_ERROR(Int(n, p, "blur_samples", &r->blur_samples, 1, 64));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "read_noise_dn", &r->read_noise_dn, 0.0, false, 100.0));
    PLUMB_RETURN_IF_ERROR(Bounded(n, p, "shot_noise_gain", &r->shot_noise_gain, 0.0, false, 100.0));
    if (n["distractors"]) {
      const YAML::Node d = n["distractors"];
      const std::string q = p + ".distractors";
      PLUMB_RETURN_IF_ERROR(CheckMap(d, q, {"count", "radius_px", "level"}));
      PLUMB_RETURN_IF_ERROR(Int(d, q, "count", &r->distractor_count, 0, 1000));
      PLUMB_RETURN_IF_ERROR(Range(d, q, "radius_px", 1e-3, &r->distractor_min_radius_px,
                                  &r->distractor_max_radius_px));
      PLUMB_RETURN_IF_ERROR(Bounded(d, q, "level", &r->distractor_level, 0.0, false, 255.0));
    }
    if (n["occluders"]) {
      const YAML::Node d = n["occluders"];
      const std::string q = p + ".occluders";
      PLUMB_RETURN_IF_ERROR(CheckMap(d, q, {"count", "width_px", "level"}));
      PLUMB_RETURN_IF_ERROR(Int(d, q, "count", &r->occluder_count, 0, 100));
      PLUMB_RETURN_IF_ERROR(
          Range(d, q, "width_px", 1e-3, &r->occluder_min_width_px, &r->occluder_max_width_px));
      PLUMB_RETURN_IF_ERROR(Bounded(d, q, "level", &r->occluder_level, 0.0, false, 255.0));
    }
    return Status::Ok();
  }

  std::string source_;
};

}  // namespace

StatusOr<SyntheticRoom> ParseRoomYaml(const std::string& text, const std::string& source) {
  return RoomParser(source).Parse(text);
}

StatusOr<SyntheticRoom> LoadRoom(const std::string& path) {
  if (path.empty() || path == "default") return ParseRoomYaml(kDefaultRoomYaml, kDefaultRoomSource);
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    return InvalidArgument(path + ": is a directory, not a room file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path + ": cannot open the room file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return IoError(path + ": cannot read the room file");
  return ParseRoomYaml(text.str(), path);
}

std::vector<CameraClock> DrawCameraClocks(const SyntheticRoom& room) {
  std::vector<CameraClock> clocks(static_cast<size_t>(room.scene.room.num_cameras));
  for (size_t c = 0; c < clocks.size(); ++c) {
    // A stream of its own per camera (index above the scene's timing streams, 0..255).
    std::mt19937_64 rng =
        sim::MakeRng(room.scene.seed, sim::RandomStream::kTiming, (uint64_t{1} << 32) + c);
    const double spread = static_cast<double>(room.clocks.latency_spread_ns);
    const double latency = sim::Uniform(rng, -spread, spread);
    const double start = sim::Uniform(rng, 0.0, static_cast<double>(kMaxCounterStart));
    const int index = static_cast<int>(c);
    const auto latency_override = room.clocks.latency_ns.find(index);
    clocks[c].latency_ns = latency_override != room.clocks.latency_ns.end()
                               ? latency_override->second
                               : std::llround(latency);
    const auto start_override = room.clocks.counter_start.find(index);
    clocks[c].counter_start =
        start_override != room.clocks.counter_start.end() ? start_override->second
        : room.clocks.own_counters ? static_cast<uint64_t>(start) % kMaxCounterStart
                                   : 0;
  }
  return clocks;
}

void ApplyCameraClocks(const std::vector<CameraClock>& clocks, sim::SimulatedScene* scene) {
  for (int c = 0; c < scene->NumCameras() && c < static_cast<int>(clocks.size()); ++c) {
    scene->cameras[c].timestamp_bias_ns += clocks[c].latency_ns;
    for (sim::SimInstant& instant : scene->instants) {
      instant.cameras[c].timestamp_ns += clocks[c].latency_ns;
    }
  }
}

}  // namespace plumb::synthetic
