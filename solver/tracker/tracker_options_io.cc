// SPDX-License-Identifier: Apache-2.0
// The table of tracker option keys (solver/io/yaml_options.h), and the `tracker:` section of
// RIG.yaml.
#include "solver/tracker/tracker_options_io.h"

#include <array>
#include <sstream>

#include "solver/io/text_file.h"

namespace plumb::tracker {
namespace {

using Table = io::OptionTable<TrackerOptions>;

// [r, g, b] from YAML (a list) or from a flag ("r,g,b" or "[r, g, b]").
Status ReadRgb(const io::YamlValue& v, TrackerOptions* o) {
  std::array<double, 3> rgb{};
  if (v.node().IsList()) {
    PLUMB_ASSIGN_OR_RETURN(const std::vector<double> values, v.Numbers(io::ListSize::Exactly(3)));
    for (size_t i = 0; i < 3; ++i) rgb[i] = values[i];
  } else {
    PLUMB_ASSIGN_OR_RETURN(std::string text, v.Text());
    text = std::string(io::Trim(text));
    if (!text.empty() && text.front() == '[') text.erase(0, 1);
    if (!text.empty() && text.back() == ']') text.pop_back();
    std::stringstream ss(text);
    size_t n = 0;
    bool good = true;
    for (std::string part; good && std::getline(ss, part, ',');) {
      good = n < 3 && io::ParseDouble(io::Trim(part), &rgb[n++]);
    }
    good = good && n == 3;
    if (!good) return v.Error("must be three numbers [r, g, b], got " + v.node().Describe());
  }
  o->score.color_rgb = rgb;
  return Status::Ok();
}

std::string FormatRgb(const TrackerOptions& o) {
  const auto& c = o.score.color_rgb;
  return "[" + io::FormatDouble(c[0]) + ", " + io::FormatDouble(c[1]) + ", " +
         io::FormatDouble(c[2]) + "]";
}

// The score image: polarity, colour and Bayer handling (solver/tracker/score_image.h).
void AddScoreKeys(Table* t) {
  t->Parsed(
       "polarity", [](auto* o) { return &o->score.polarity; }, &ParsePolarity, &PolarityName,
       "bright | dark: beads brighter or darker than the background")
      .Parsed(
          "color_mode", [](auto* o) { return &o->score.color_mode; }, &ParseColorMode,
          &ColorModeName, "luminance | rgb | hsv: how colour frames become a score")
      .Custom("color_rgb", &ReadRgb, &FormatRgb,
              "[r, g, b]: the bead colour of the rgb mode (0..255)")
      .Number(
          "color_sigma", [](auto* o) { return &o->score.color_sigma; }, io::Range{},
          "spread of the rgb mode's Gaussian colour model (RGB units)")
      .Number(
          "hue_deg", [](auto* o) { return &o->score.hue_deg; }, io::Range{},
          "hsv mode: the bead hue, degrees")
      .Number(
          "hue_tolerance_deg", [](auto* o) { return &o->score.hue_tolerance_deg; }, io::Range{},
          "hsv mode: accepted hue distance, degrees")
      .Number(
          "min_saturation", [](auto* o) { return &o->score.min_saturation; }, io::Range{},
          "hsv mode: minimum saturation (0..1)")
      .Number(
          "min_value", [](auto* o) { return &o->score.min_value; }, io::Range{},
          "hsv mode: minimum value (0..255)")
      .Parsed(
          "bayer_mode", [](auto* o) { return &o->score.bayer_mode; }, &ParseBayerMode,
          &BayerModeName, "filter | raw: Bayer luminance by the 3x3 filter or the raw mosaic");
}

// Blob detection and subpixel localisation (blob_detector.h, subpixel.h).
void AddDetectorKeys(Table* t) {
  t->Int(
       "threshold", [](auto* o) { return &o->detector.threshold; }, io::IntRange{},
       "detection threshold, 8-bit grey level; 0 = automatic")
      .Number(
          "threshold_sigmas", [](auto* o) { return &o->detector.threshold_sigmas; }, io::Range{},
          "automatic threshold: noise multiples above the background")
      .Number(
          "min_contrast", [](auto* o) { return &o->detector.min_contrast; }, io::Range{},
          "automatic threshold: least contrast above the background (8-bit)")
      .Int(
          "min_area_px", [](auto* o) { return &o->detector.min_area_px; }, io::IntRange{},
          "smallest bead blob, pixels")
      .Int(
          "max_area_px", [](auto* o) { return &o->detector.max_area_px; }, io::IntRange{},
          "largest bead blob, pixels")
      .Number(
          "min_roundness", [](auto* o) { return &o->detector.min_roundness; }, io::Range{},
          "least roundness (minor/major axis) of a bead blob, 0..1")
      .Bool(
          "reject_border_blobs", [](auto* o) { return &o->detector.reject_border_blobs; },
          "drop blobs touching the image border (true/false)")
      .Parsed(
          "localization", [](auto* o) { return &o->localizer.method; }, &ParseLocalizationMethod,
          &LocalizationMethodName, "gaussian | centroid: the subpixel method")
      .Number(
          "window_margin_px", [](auto* o) { return &o->localizer.window_margin_px; }, io::Range{},
          "localisation window beyond the blob radius, pixels")
      .Number(
          "ring_width_px", [](auto* o) { return &o->localizer.ring_width_px; }, io::Range{},
          "width of the background ring around the window, pixels");
}

// Identification of the string among the blobs (string_identifier.h).
void AddIdentifierKeys(Table* t) {
  t->Int(
       "min_beads", [](auto* o) { return &o->identifier.min_beads; }, io::IntRange{},
       "fewest identified beads for a frame to count")
      .Number(
          "collinearity_px", [](auto* o) { return &o->identifier.collinearity_px; }, io::Range{},
          "largest distance of a bead from the string's line, pixels")
      .Number(
          "collinearity_rel", [](auto* o) { return &o->identifier.collinearity_rel; }, io::Range{},
          "plus this fraction of the string's image length (lens distortion)")
      .Number(
          "spacing_tolerance", [](auto* o) { return &o->identifier.spacing_tolerance; },
          io::Range{}, "largest spacing residual, fraction of the bead gap")
      .Number(
          "min_gap_px", [](auto* o) { return &o->identifier.min_gap_px; }, io::Range{},
          "beads closer than this in the image are not identified")
      .Int(
          "max_missing_run", [](auto* o) { return &o->identifier.max_missing_run; }, io::IntRange{},
          "longest run of missing beads between two seen ones")
      .Number(
          "max_foreshortening", [](auto* o) { return &o->identifier.max_foreshortening; },
          io::Range{}, "largest ratio of the bead gaps at the two ends of the string")
      .Number(
          "fixed_point_px", [](auto* o) { return &o->identifier.fixed_point_px; }, io::Range{},
          "tolerance of the predicted fixed point image, pixels")
      .Number(
          "fixed_point_rel", [](auto* o) { return &o->identifier.fixed_point_rel; }, io::Range{},
          "plus this fraction of the string's image length")
      .Int(
          "max_candidates", [](auto* o) { return &o->identifier.max_candidates; }, io::IntRange{},
          "blobs kept per frame for identification (3..64)")
      .Number(
          "max_area_ratio", [](auto* o) { return &o->identifier.max_area_ratio; }, io::Range{},
          "largest ratio of a bead's depth-normalised blob area to the string's median (0 = "
          "off)");
}

// Tracking between frames and learning the fixed point (tracker.h).
void AddTrackingKeys(Table* t) {
  t->Bool("tracking", &TrackerOptions::enable_tracking,
          "search predicted regions before the whole frame (true/false)")
      .Number("roi_min_half_px", &TrackerOptions::roi_min_half_px, io::Range{},
              "smallest half size of a bead's search square, pixels")
      .Number("roi_max_half_px", &TrackerOptions::roi_max_half_px, io::Range{},
              "largest half size of a bead's search square, pixels")
      .Int("bootstrap_min_frames", &TrackerOptions::bootstrap_min_frames, io::IntRange{},
           "frames with a usable string needed to learn the fixed point")
      .Int("bootstrap_max_frames", &TrackerOptions::bootstrap_max_frames, io::IntRange{},
           "frames buffered before the fallback direction is used")
      .Parsed("fallback_direction", &TrackerOptions::fallback_direction, &ParseFallbackDirection,
              &FallbackDirectionName,
              "up | down | none: where bead 0 is when the fixed point is unknown")
      .Int("relearn_after_frames", &TrackerOptions::relearn_after_frames, io::IntRange{},
           "frames missing the fixed point before it is learned again");
}

// Every key; the values' ranges are TrackerOptions::Check()'s.
const Table& TrackerTable() {
  static const Table* table = [] {
    auto* t = new Table("tracker option");
    AddScoreKeys(t);
    AddDetectorKeys(t);
    AddIdentifierKeys(t);
    AddTrackingKeys(t);
    return t;
  }();
  return *table;
}

}  // namespace

std::vector<std::string> TrackerOptionKeys() {
  std::vector<std::string> keys;
  for (const io::OptionHelp& h : TrackerTable().Help()) {
    keys.push_back(h.key + ": " + h.help +
                   (h.default_value.empty() ? "" : " [default: " + h.default_value + "]"));
  }
  return keys;
}

Status SetTrackerOption(const std::string& key, const std::string& value, TrackerOptions* options) {
  const io::YamlNode map = io::YamlMapOf({{key, value}});
  return TrackerTable().Read(io::YamlValue(map, "", "tracker"), options);
}

Status ReadTrackerSection(const io::YamlValue& section, TrackerOptions* options) {
  TrackerOptions updated = *options;
  PLUMB_RETURN_IF_ERROR(TrackerTable().Read(section, &updated));
  const Status valid = updated.Check();
  if (!valid.ok()) return section.Context(valid);
  *options = updated;
  return Status::Ok();
}

Status ApplyTrackerOptionAssignment(const std::string& assignment, TrackerOptions* options) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    return InvalidArgument("tracker option '" + assignment + "' is not of the form key=value");
  }
  PLUMB_RETURN_IF_ERROR(SetTrackerOption(std::string(io::Trim(assignment.substr(0, eq))),
                                         assignment.substr(eq + 1), options));
  return options->Check();
}

Status ApplyTrackerYaml(const std::string& yaml_text, const std::string& source,
                        TrackerOptions* options) {
  PLUMB_ASSIGN_OR_RETURN(const io::YamlNode root, io::ParseYaml(yaml_text, source));
  const io::YamlNode* section = root.Find("tracker");
  if (section == nullptr || section->IsNull()) return Status::Ok();
  return ReadTrackerSection(io::YamlValue(root, source).Entry(*section), options);
}

Status ApplyTrackerYamlFile(const std::string& path, TrackerOptions* options) {
  PLUMB_ASSIGN_OR_RETURN(std::string text, io::ReadTextFile(path));
  return ApplyTrackerYaml(text, path, options);
}

}  // namespace plumb::tracker
