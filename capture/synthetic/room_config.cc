// SPDX-License-Identifier: Apache-2.0
// The synthetic room YAML, read through the tables of solver/io/yaml_options.h: one table per
// section, the rules across keys (a hanging's motion and its keys, the string of the hangings,
// the free-running phase) as the tables' checks, then the options' own Check().
#include "capture/synthetic/room_config.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <utility>
#include <vector>

#include "solver/io/text_file.h"
#include "solver/io/yaml_options.h"
#include "solver/math/constants.h"
#include "solver/simulation/random.h"

namespace plumb::synthetic {
namespace {

using io::IntRange;
using io::ListSize;
using io::OptionTable;
using io::Range;
using io::TextLength;
using io::YamlNode;
using io::YamlValue;

constexpr double kNsPerMs = 1e6;
constexpr double kNsPerUs = 1e3;

// Fields of the cameras (sim::RoomOptions) and their clocks, for the tables on SyntheticRoom.
template <typename M>
auto InRoom(M sim::RoomOptions::*member) {
  return [member](auto* room) { return &(room->scene.room.*member); };
}
template <typename M>
auto InClocks(M CameraClockOptions::*member) {
  return [member](auto* room) { return &(room->clocks.*member); };
}

// The entry `key` of a mapping when it is given (neither absent nor null), else nullptr.
const YamlNode* Given(const YamlValue& map, const char* key) {
  const YamlNode* node = map.node().Find(key);
  return node != nullptr && !node->IsNull() ? node : nullptr;
}

std::vector<std::pair<std::string, StringMotion>> MotionNames() {
  return {{"fixed_point", StringMotion::kFixedPoint}, {"free", StringMotion::kFree}};
}

// ---- cameras

// [width, height]: integers in 2..65536, at most sim::kMaxImagePixels.
StatusOr<std::pair<int, int>> ReadImageSize(const YamlValue& v) {
  return v.ImageSize(IntRange::Closed(2, 65536), sim::kMaxImagePixels);
}

std::string FormatImageSize(int width, int height) {
  return "[" + std::to_string(width) + ", " + std::to_string(height) + "]";
}

Status ReadRoomImageSize(const YamlValue& v, SyntheticRoom* room) {
  PLUMB_ASSIGN_OR_RETURN(const auto size, ReadImageSize(v));
  room->scene.room.image_width = size.first;
  room->scene.room.image_height = size.second;
  return Status::Ok();
}

// cameras.timing: the clocks of every camera, for the synchronizer.
const OptionTable<SyntheticRoom>& TimingTable() {
  using R = sim::RoomOptions;
  using C = CameraClockOptions;
  static const auto* table =
      &(*new OptionTable<SyntheticRoom>())
           .Scaled("offset_ms", InRoom(&R::time_offset_ns), kNsPerMs, Range{},
                   "exposure offset of every camera from the trigger, ms")
           .Scaled("offset_spread_ms", InRoom(&R::time_offset_spread_ns), kNsPerMs,
                   Range::AtLeast(0.0), "plus a per-camera offset drawn in [-spread, +spread], ms")
           .Scaled("capture_jitter_ms", InRoom(&R::capture_jitter_ns), kNsPerMs,
                   Range::AtLeast(0.0), "standard deviation of the exposure time, ms")
           .Scaled("timestamp_bias_ms", InRoom(&R::timestamp_bias_ns), kNsPerMs, Range{},
                   "error of the reported timestamps, ms")
           .Scaled("timestamp_jitter_ms", InRoom(&R::timestamp_jitter_ns), kNsPerMs,
                   Range::AtLeast(0.0), "standard deviation of the reported timestamps, ms")
           .Number("drop_probability", InRoom(&R::drop_probability), Range::Closed(0.0, 0.99),
                   "probability that a frame is lost")
           .Enum("phase", InClocks(&C::random_phase),
                 std::vector<std::pair<std::string, bool>>{{"fixed", false}, {"random", true}},
                 "fixed: the offsets above; random: free-running cameras, each exposing at its "
                 "own phase over a whole instant period")
           .Scaled("latency_spread_ms", InClocks(&C::latency_spread_ns), kNsPerMs,
                   Range::AtLeast(0.0),
                   "per-camera timestamp latency drawn in [-spread, +spread] (plus the bias), ms")
           .Bool("own_counters", InClocks(&C::own_counters),
                 "each camera counts its frames from its own random start")
           .Check([](const YamlValue& map, SyntheticRoom* room) -> Status {
             const YamlNode* spread = Given(map, "offset_spread_ms");
             if (!room->clocks.random_phase || spread == nullptr) return Status::Ok();
             return map.Entry(*spread).Context(InvalidArgument(
                 "phase: random draws the offsets over a whole period; give one of the two"));
           });
  return *table;
}

// One entry of cameras.overrides: the camera's replacements and its clock.
struct OverrideSpec {
  sim::CameraOverride camera;
  std::optional<int64_t> latency_ns;  // CameraClockOptions::latency_ns of the camera.
  std::optional<uint64_t> counter_start;
  int num_cameras = 1;  // cameras.count: the valid indices are 0..num_cameras-1.
};

template <typename M>
auto InOverride(M sim::CameraOverride::*member) {
  return [member](auto* spec) { return &(spec->camera.*member); };
}

Status ReadOverrideIndex(const YamlValue& v, OverrideSpec* spec) {
  PLUMB_ASSIGN_OR_RETURN(const int64_t index,
                         v.Integer(IntRange::Closed(0, spec->num_cameras - 1)));
  spec->camera.index = static_cast<int>(index);
  return Status::Ok();
}

Status ReadOverrideImageSize(const YamlValue& v, OverrideSpec* spec) {
  PLUMB_ASSIGN_OR_RETURN(const auto size, ReadImageSize(v));
  spec->camera.width = size.first;
  spec->camera.height = size.second;
  return Status::Ok();
}

const OptionTable<OverrideSpec>& OverrideTable() {
  using C = sim::CameraOverride;
  static const auto* table =
      &(*new OptionTable<OverrideSpec>())
           .Custom(
               "index", &ReadOverrideIndex,
               [](const OverrideSpec& s) { return std::to_string(s.camera.index); },
               "the camera, 0..count-1")
           .Required()
           .Text("id", InOverride(&C::id), TextLength{1}, "its id")
           .Custom(
               "image_size", &ReadOverrideImageSize,
               [](const OverrideSpec& s) {
                 return s.camera.width ? FormatImageSize(*s.camera.width, *s.camera.height) : "";
               },
               "[width, height], pixels")
           .Number("fx", InOverride(&C::fx), Range::Above(0.0), "focal length, pixels")
           .Number("fy", InOverride(&C::fy), Range::Above(0.0), "focal length, pixels")
           .Number("cx", InOverride(&C::cx), Range{}, "principal point, pixels")
           .Number("cy", InOverride(&C::cy), Range{}, "principal point, pixels")
           .Number("skew", InOverride(&C::skew), Range{}, "skew, pixels")
           .Vector("distortion", InOverride(&C::dist), Range{}, "k1 k2 p1 p2 k3")
           .Vector("position_m", InOverride(&C::position_in_room), Range{},
                   "camera centre, room frame, metres")
           .Vector("look_at_m", InOverride(&C::look_at_in_room), Range{},
                   "a point on the optical axis, room frame, metres")
           .Number("roll_deg", InOverride(&C::roll_deg), Range{}, "about the optical axis")
           .Number("frame_rate_hz", InOverride(&C::frame_rate_hz), Range::Above(0.0), "Hz")
           .Number("exposure_us", InOverride(&C::exposure_us), Range::Above(0.0), "us")
           .Scaled("offset_ms", InOverride(&C::time_offset_ns), kNsPerMs, Range{},
                   "exposure offset from the trigger, ms")
           .Number("drop_probability", InOverride(&C::drop_probability),
                   Range{0.0, 1.0, /*lo_open=*/false, /*hi_open=*/true},
                   "probability that a frame is lost")
           .Scaled("latency_ms", &OverrideSpec::latency_ns, kNsPerMs, Range{},
                   "timestamp latency (replaces the one drawn), ms")
           .Int("counter_start", &OverrideSpec::counter_start,
                IntRange::Closed(0, static_cast<int64_t>(kMaxCounterStart) - 1),
                "the frame counter at instant 0")
           .Scaled("line_delay_us", InOverride(&C::line_delay_ns), kNsPerUs, Range::AtLeast(0.0),
                   "rolling-shutter row delay, us");
  return *table;
}

// cameras.overrides: a list of per-camera replacements, each camera at most once.
Status ReadOverrides(const YamlValue& v, SyntheticRoom* room) {
  PLUMB_RETURN_IF_ERROR(v.ExpectList(ListSize{}, "camera overrides"));
  sim::RoomOptions& r = room->scene.room;
  r.overrides.clear();
  for (const YamlValue& item : v.Items()) {
    OverrideSpec spec;
    spec.num_cameras = r.num_cameras;
    PLUMB_RETURN_IF_ERROR(OverrideTable().Read(item, &spec));
    const int index = spec.camera.index;
    for (const sim::CameraOverride& other : r.overrides) {
      if (other.index == index) {
        return item.Entry(*Given(item, "index"))
            .Error("names camera " + std::to_string(index) + ", which is overridden twice");
      }
    }
    if (spec.latency_ns) room->clocks.latency_ns[index] = *spec.latency_ns;
    if (spec.counter_start) room->clocks.counter_start[index] = *spec.counter_start;
    r.overrides.push_back(spec.camera);
  }
  return Status::Ok();
}

const OptionTable<SyntheticRoom>& CamerasTable() {
  using R = sim::RoomOptions;
  static const auto* table =
      &(*new OptionTable<SyntheticRoom>())
           .Int("count", InRoom(&R::num_cameras), IntRange::Closed(1, 256),
                "cameras on a ring around the swing")
           .Required()
           .Custom(
               "image_size", &ReadRoomImageSize,
               [](const SyntheticRoom& r) {
                 return FormatImageSize(r.scene.room.image_width, r.scene.room.image_height);
               },
               "[width, height], pixels")
           .Required()
           .Number("focal_length_px", InRoom(&R::focal_length_px), Range::Above(0.0),
                   "nominal fx; fy = fx * (1 + aspect variation)")
           .Required()
           .Number("ring_radius_m", InRoom(&R::ring_radius_m), Range::Above(0.0),
                   "horizontal distance of the cameras from the ring axis, m")
           .Number("ring_height_m", InRoom(&R::ring_height_m), Range{},
                   "height of the camera centres, m")
           .Vector("ring_center_m", InRoom(&R::ring_center_in_room), Range{},
                   "horizontal position of the ring axis, m")
           .Number("start_azimuth_deg", InRoom(&R::start_azimuth_deg), Range{},
                   "azimuth of camera 0 around the ring, degrees from +X towards +Y")
           .Vector("look_at_m", InRoom(&R::look_at_in_room), Range{},
                   "aim point of every camera (default: the swing volume's centre), m")
           .Number("focal_variation", InRoom(&R::focal_variation), Range::Closed(0.0, 0.49),
                   "per-camera variation of fx (relative), drawn in [-v, +v]")
           .Number("aspect_variation", InRoom(&R::aspect_variation), Range::Closed(0.0, 0.49),
                   "per-camera variation of fy / fx - 1")
           .Number("principal_point_variation_px", InRoom(&R::principal_point_variation_px),
                   Range::AtLeast(0.0), "per-camera variation of the principal point, pixels")
           .Vector("distortion", InRoom(&R::distortion), Range{}, "k1 k2 p1 p2 k3 (OpenCV order)")
           .Vector("distortion_variation", InRoom(&R::distortion_variation), Range::AtLeast(0.0),
                   "per-camera variation of each distortion coefficient")
           .Number("azimuth_jitter_deg", InRoom(&R::azimuth_jitter_deg), Range::AtLeast(0.0),
                   "placement variation along the ring, degrees")
           .Number("position_jitter_m", InRoom(&R::position_jitter_m), Range::AtLeast(0.0),
                   "placement variation of the centre, m")
           .Number("look_at_jitter_m", InRoom(&R::look_at_jitter_m), Range::AtLeast(0.0),
                   "variation of the aim point, m")
           .Number("roll_jitter_deg", InRoom(&R::roll_jitter_deg), Range::AtLeast(0.0),
                   "variation about the optical axis, degrees")
           .Number("frame_rate_hz", InRoom(&R::frame_rate_hz), Range::AboveUpTo(0.0, 10000.0),
                   "free-running rate of the synthetic backend, Hz")
           .Number("exposure_us", InRoom(&R::exposure_us), Range::Above(0.0),
                   "exposure (motion blur), at most one frame period, us")
           .Text("id_prefix", InRoom(&R::id_prefix), TextLength{1},
                 "camera ids: <id_prefix><index>")
           .Section(
               "timing", [](auto* r) { return r; }, TimingTable(), "clocks, for the synchronizer")
           .Scaled("line_delay_us", InRoom(&R::line_delay_ns), kNsPerUs, Range::AtLeast(0.0),
                   "rolling shutter: row r is exposed r x line delay after row 0, us")
           .Custom("overrides", &ReadOverrides, nullptr,
                   "per-camera replacements: [{index: 3, id: side, fx: 700, ...}]");
  return *table;
}

// ---- the string and its hangings

const OptionTable<sim::SceneOptions>& StringTable() {
  static const auto* table =
      &(*new OptionTable<sim::SceneOptions>())
           .Numbers(
               "bead_distances_m", [](auto* s) { return &s->string.bead_distances_m; }, ListSize{},
               Range{},
               "metres from the fixed point (0 = a visible bead at it); of a wand: from bead 0")
           .Required()
           .Number("bead_radius_m", &sim::SceneOptions::bead_radius_m, Range::Closed(0.0, 1.0),
                   "radius of every bead, m")
           .Enum(
               "motion", [](auto* s) { return &s->string.motion; }, MotionNames(),
               "fixed_point (swings from a fixed point) or free (a hand-held wand)");
  return *table;
}

// One entry of hangings: it swings from its fixed point or (motion: free) is a wand waved by
// hand through a volume.
struct HangingSpec {
  sim::HangingOptions hanging;
  std::optional<StringMotion> motion;                      // Its own motion: key.
  StringMotion string_motion = StringMotion::kFixedPoint;  // string.motion: the default.

  StringMotion Motion() const { return motion.value_or(string_motion); }
};

// A hanging's keys for its motion: a fixed point, or a wand's volume and period.
Status CheckHanging(const YamlValue& map, HangingSpec* spec) {
  if (spec->Motion() == StringMotion::kFree) {
    if (const YamlNode* fixed_point = Given(map, "fixed_point_m")) {
      return map.Entry(*fixed_point)
          .Context(
              InvalidArgument("a free hanging (a wand) has no fixed point; give volume_center_m"));
    }
    spec->hanging.fixed_point_in_room = spec->hanging.wand.volume_center_in_room;
    return Status::Ok();
  }
  for (const char* key : {"volume_center_m", "volume_half_size_m", "wave_period_s"}) {
    if (const YamlNode* wand = Given(map, key)) {
      return map.Entry(*wand).Error("is only for a free hanging (motion: free)");
    }
  }
  if (Given(map, "fixed_point_m") == nullptr) {
    return InvalidArgument(map.Where() + ": missing required key '" + map.PathOf("fixed_point_m") +
                           "' (a hanging swinging from a fixed point; motion: free for a wand)");
  }
  return Status::Ok();
}

const OptionTable<HangingSpec>& HangingTable() {
  static const auto* table =
      &(*new OptionTable<HangingSpec>())
           .Enum("motion", &HangingSpec::motion, MotionNames(),
                 "fixed_point or free (default: string.motion)")
           .Vector(
               "fixed_point_m", [](auto* h) { return &h->hanging.fixed_point_in_room; }, Range{},
               "the fixed point, room frame, m (required for a fixed hanging)")
           .Number(
               "duration_s", [](auto* h) { return &h->hanging.duration_s; }, Range::Above(0.0),
               "how long the string swings (the wand is waved), s")
           .Vector(
               "volume_center_m", [](auto* h) { return &h->hanging.wand.volume_center_in_room; },
               Range{}, "a wand: centre of the box its centre sweeps, room frame, m")
           .Vector(
               "volume_half_size_m", [](auto* h) { return &h->hanging.wand.volume_half_size_m; },
               Range::AtLeast(0.0), "a wand: half the box's size along x, y, z, m")
           .Number(
               "wave_period_s", [](auto* h) { return &h->hanging.wand.wave_period_s; },
               Range::Above(0.0), "a wand: typical period of a sweep, s")
           .Check(&CheckHanging);
  return *table;
}

// hangings: one after another; string.hanging_motions when any gives its own motion.
Status ReadHangings(const YamlValue& v, SyntheticRoom* room) {
  sim::SceneOptions& s = room->scene;
  PLUMB_RETURN_IF_ERROR(v.ExpectList(ListSize::AtLeast(1), "hangings"));
  std::vector<sim::HangingOptions> hangings;
  std::vector<StringMotion> motions;
  bool per_hanging = false;
  for (const YamlValue& item : v.Items()) {
    HangingSpec spec;
    spec.string_motion = s.string.motion;
    PLUMB_RETURN_IF_ERROR(HangingTable().Read(item, &spec));
    per_hanging |= spec.motion.has_value();
    motions.push_back(spec.Motion());
    hangings.push_back(spec.hanging);
  }
  s.hangings = std::move(hangings);
  if (per_hanging) s.string.hanging_motions = std::move(motions);
  return Status::Ok();
}

// ---- motion, sampling, observations, render

// [min, max] in degrees into radians, as x * kPi / 180 (the rounding the motion has always had).
Status ReadDegrees(const YamlValue& v, Range range, double* min_rad, double* max_rad) {
  PLUMB_ASSIGN_OR_RETURN(const auto degrees, v.Interval(range));
  *min_rad = degrees.first * kPi / 180.0;
  *max_rad = degrees.second * kPi / 180.0;
  return Status::Ok();
}

std::string FormatDegrees(double min_rad, double max_rad) {
  return "[" + io::FormatDouble(min_rad * 180.0 / kPi) + ", " +
         io::FormatDouble(max_rad * 180.0 / kPi) + "]";
}

Status CheckSwing(const YamlValue& map, sim::MotionOptions* m) {
  if (m->initial_swing_angle_deg <= m->max_swing_angle_deg) return Status::Ok();
  const YamlNode* initial = Given(map, "initial_swing_angle_deg");
  const YamlValue at = initial != nullptr ? map.Entry(*initial)
                                          : YamlValue(map.node(), map.source(),
                                                      map.PathOf("initial_swing_angle_deg"));
  return at.Error("(" + io::FormatDouble(m->initial_swing_angle_deg) + ") must not exceed " +
                  map.PathOf("max_swing_angle_deg") + " (" +
                  io::FormatDouble(m->max_swing_angle_deg) + ")");
}

const OptionTable<sim::MotionOptions>& MotionTable() {
  using M = sim::MotionOptions;
  static const auto* table =
      &(*new OptionTable<M>())
           .Parsed("mode", &M::mode, &sim::ParseMotionMode, &sim::MotionModeName,
                   "spherical | planar (degenerate) | random_directions")
           .Number("gravity_mps2", &M::gravity_mps2, Range::Above(0.0), "m/s^2")
           .Number("equivalent_length_m", &M::equivalent_length_m, Range::AtLeast(0.0),
                   "pendulum length, m (0: from the beads, a rigid rod of equal bead masses)")
           .Number("damping_per_s", &M::damping_per_s, Range::AtLeast(0.0), "1/s")
           .Number("push_rate_hz", &M::push_rate_hz, Range::AtLeast(0.0),
                   "mean rate of the random pushes that change the swing, Hz")
           .Number("push_strength_rad_s", &M::push_strength_rad_s, Range::AtLeast(0.0),
                   "typical angular-velocity change of a push, rad/s")
           .Number("max_swing_angle_deg", &M::max_swing_angle_deg, Range::AboveUpTo(0.0, 90.0),
                   "degrees from the vertical")
           .Number("initial_swing_angle_deg", &M::initial_swing_angle_deg, Range::Closed(0.0, 90.0),
                   "release angle from the vertical, degrees")
           .Number("initial_ellipticity", &M::initial_ellipticity, Range::Closed(-1.0, 1.0),
                   "0: released at rest (planar until pushed), 1: circular")
           .Custom(
               "plane_azimuth_deg",
               [](const YamlValue& v, M* m) -> Status {
                 PLUMB_ASSIGN_OR_RETURN(m->plane_azimuth_deg, v.Number());
                 return Status::Ok();
               },
               [](const M& m) {
                 return std::isnan(m.plane_azimuth_deg) ? std::string()
                                                        : io::FormatDouble(m.plane_azimuth_deg);
               },
               "planar: the swing plane's azimuth, world frame, degrees (default: random)")
           .Number("step_s", &M::step_s, Range::AboveUpTo(0.0, 0.1), "integrator step (RK4), s")
           .Custom(
               "theta_range_deg",
               [](const YamlValue& v, M* m) {
                 return ReadDegrees(v, Range::AtLeast(0.0), &m->theta_min_rad, &m->theta_max_rad);
               },
               [](const M& m) { return FormatDegrees(m.theta_min_rad, m.theta_max_rad); },
               "random_directions: [min, max] of theta, degrees")
           .Custom(
               "phi_range_deg",
               [](const YamlValue& v, M* m) {
                 return ReadDegrees(v, Range::AtLeast(-360.0), &m->phi_min_rad, &m->phi_max_rad);
               },
               [](const M& m) { return FormatDegrees(m.phi_min_rad, m.phi_max_rad); },
               "random_directions: [min, max] of phi, degrees")
           .Parsed("direction_frame", &M::direction_frame, &sim::ParseDirectionFrame,
                   &sim::DirectionFrameName, "the frame of theta and phi: first_camera | world")
           .Check(&CheckSwing);
  return *table;
}

const OptionTable<sim::SceneOptions>& SamplingTable() {
  using S = sim::SceneOptions;
  static const auto* table =
      &(*new OptionTable<S>())
           .Number("instant_rate_hz", &S::instant_rate_hz, Range::AboveUpTo(0.0, 10000.0),
                   "instants of plumb simulate (a synchronized trigger), Hz")
           .Int("start_time_ns", &S::start_time_ns, IntRange::AtLeast(0),
                "CLOCK_REALTIME of the start, ns");
  return *table;
}

const OptionTable<sim::ObservationOptions>& ObservationsTable() {
  using O = sim::ObservationOptions;
  static const auto* table =
      &(*new OptionTable<O>())
           .Number("noise_sigma_px", &O::noise_sigma_px, Range::AtLeast(0.0),
                   "standard deviation of the noise of each coordinate, pixels")
           .Number("outlier_fraction", &O::outlier_fraction, Range::Closed(0.0, 0.99),
                   "fraction of the points replaced by a gross error")
           .Interval("outlier_range_px", &O::outlier_min_px, &O::outlier_max_px,
                     Range::AtLeast(0.0), "[min, max] displacement of an outlier, pixels")
           .Number("missing_probability", &O::missing_probability, Range::Closed(0.0, 0.99),
                   "probability that a visible bead is not reported")
           .Number("border_margin_px", &O::border_margin_px, Range::AtLeast(0.0),
                   "beads nearer to the border are not reported, pixels")
           .Bool("include_invisible", &O::include_invisible,
                 "also report beads outside the image or hidden by other beads");
  return *table;
}

// render.distractors and render.occluders.
const OptionTable<RenderOptions>& DistractorTable() {
  using R = RenderOptions;
  static const auto* table =
      &(*new OptionTable<R>())
           .Int("count", &R::distractor_count, IntRange::Closed(0, 1000), "blobs per camera")
           .Interval("radius_px", &R::distractor_min_radius_px, &R::distractor_max_radius_px,
                     Range::AtLeast(1e-3), "[min, max] radius, pixels")
           .Number("level", &R::distractor_level, Range::Closed(0.0, 255.0), "DN");
  return *table;
}

const OptionTable<RenderOptions>& OccluderTable() {
  using R = RenderOptions;
  static const auto* table =
      &(*new OptionTable<R>())
           .Int("count", &R::occluder_count, IntRange::Closed(0, 100), "bars per camera")
           .Interval("width_px", &R::occluder_min_width_px, &R::occluder_max_width_px,
                     Range::AtLeast(1e-3), "[min, max] width, pixels")
           .Number("level", &R::occluder_level, Range::Closed(0.0, 255.0), "DN");
  return *table;
}

const OptionTable<RenderOptions>& RenderTable() {
  using R = RenderOptions;
  static const auto* table =
      &(*new OptionTable<R>())
           .Parsed("pixel_format", &R::pixel_format, &ParsePixelFormat, &PixelFormatName,
                   "MONO8 MONO16 RGB8 BGR8 BAYER_RGGB8 YUYV")
           .Number("background_level", &R::background_level, Range::Closed(0.0, 255.0), "DN")
           .Number("texture_amplitude", &R::texture_amplitude, Range::Closed(0.0, 255.0), "DN")
           .Number("texture_scale_px", &R::texture_scale_px, Range::AtLeast(1.0),
                   "feature size of the background texture, pixels")
           .Number("vignetting", &R::vignetting, Range::Closed(0.0, 1.0),
                   "darkening at the image corners")
           .Vector("background_tint", &R::background_tint, Range::Closed(0.0, 1.0),
                   "RGB multipliers (colour formats)")
           .Number("bead_level", &R::bead_level, Range::Closed(0.0, 255.0), "DN at a bead's centre")
           .Number("bead_shading", &R::bead_shading, Range::Closed(0.0, 1.0),
                   "darkening towards the rim")
           .Vector("bead_color", &R::bead_color, Range::Closed(0.0, 1.0), "RGB multipliers")
           .Number("edge_width_px", &R::edge_width_px, Range::AboveUpTo(0.0, 20.0),
                   "anti-aliased edge, pixels")
           .Bool("motion_blur", &R::motion_blur, "average the string over the exposure")
           .Int("blur_samples", &R::blur_samples, IntRange::Closed(1, 64),
                "string positions averaged")
           .Number("read_noise_dn", &R::read_noise_dn, Range::Closed(0.0, 100.0),
                   "sensor noise: sigma^2 = read^2 + shot_gain * level")
           .Number("shot_noise_gain", &R::shot_noise_gain, Range::Closed(0.0, 100.0), "DN")
           .Section(
               "distractors", [](auto* r) { return r; }, DistractorTable(),
               "static bright blobs (lamps, reflective markers)")
           .Section(
               "occluders", [](auto* r) { return r; }, OccluderTable(),
               "vertical bars in front of the scene");
  return *table;
}

// ---- the room

// The rules across sections, once every key is read.
Status FinishRoom(const YamlValue& root, SyntheticRoom* room) {
  sim::SceneOptions& s = room->scene;
  room->observations.seed = s.seed + 1000;
  room->render.seed = s.seed;
  if (Given(root, "hangings") == nullptr && s.string.motion == StringMotion::kFree) {
    // The default hanging, as a wand waved through the default volume.
    sim::HangingOptions& h = s.hangings.front();
    h.fixed_point_in_room = h.wand.volume_center_in_room;
  }
  // The string with the hangings' motions (a wand needs two beads away from bead 0, ...).
  if (const Status valid = s.string.Check(); !valid.ok()) {
    const YamlValue string = root.Entry(*Given(root, "string"));
    return string.Entry(*Given(string, "bead_distances_m")).Context(valid);
  }
  if (room->clocks.random_phase) {
    // Free-running: a phase anywhere in the instant period.
    s.room.time_offset_spread_ns = std::llround(0.5e9 / s.instant_rate_hz);
  }
  return Status::Ok();
}

const OptionTable<SyntheticRoom>& RoomTable() {
  static const auto* table =
      &(*new OptionTable<SyntheticRoom>())
           .Int(
               "seed", [](auto* r) { return &r->scene.seed; }, IntRange::AtLeast(0),
               "everything random (room, motion, timing, noise, rendering) follows it")
           .Section(
               "cameras", [](auto* r) { return r; }, CamerasTable(), "the cameras on a ring")
           .Required()
           .Section(
               "string", [](auto* r) { return &r->scene; }, StringTable(), "the bead string")
           .Required()
           .Custom("hangings", &ReadHangings, nullptr,
                   "one after another; the first fixed point is the world origin")
           .Section(
               "motion", [](auto* r) { return &r->scene.motion; }, MotionTable(),
               "the string's motion")
           .Section(
               "sampling", [](auto* r) { return &r->scene; }, SamplingTable(),
               "the instants of plumb simulate")
           .Section("observations", &SyntheticRoom::observations, ObservationsTable(),
                    "the noisy observations of plumb simulate")
           .Section("render", &SyntheticRoom::render, RenderTable(), "the rendered frames")
           .Check(&FinishRoom);
  return *table;
}

}  // namespace

StatusOr<SyntheticRoom> ParseRoomYaml(const std::string& text, const std::string& source) {
  SyntheticRoom room;
  room.source = source;
  PLUMB_RETURN_IF_ERROR(RoomTable().ReadDocument(text, source, &room));
  // The options' own rules across keys (an exposure longer than a frame, ...).
  Status status = room.scene.Check();
  if (status.ok()) status = room.observations.Check();
  if (status.ok()) status = room.render.Check();
  if (!status.ok()) return status.WithContext(source);
  return room;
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
