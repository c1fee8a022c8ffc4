// SPDX-License-Identifier: Apache-2.0
// The table of tracker option keys, and the `tracker:` section of RIG.yaml.
#include "solver/tracker/tracker_options_io.h"

#include <yaml-cpp/yaml.h>

#include <array>
#include <cctype>
#include <cmath>
#include <functional>
#include <sstream>

#include "solver/io/text_file.h"
#include "solver/logging.h"

namespace plumb::tracker {
namespace {

constexpr char kLogCategory[] = "solver.tracker";

using Setter = std::function<Status(const std::string& value, TrackerOptions* o)>;

struct Entry {
  const char* key;
  const char* help;
  Setter set;
};

Status Bad(const std::string& key, const std::string& value, const std::string& expected) {
  return InvalidArgument("tracker option '" + key + "': '" + value + "' is not " + expected);
}

Setter DoubleField(std::function<double*(TrackerOptions*)> field, const char* key) {
  return [field, key](const std::string& v, TrackerOptions* o) {
    double d;
    if (!io::ParseDouble(io::Trim(v), &d) || !std::isfinite(d)) return Bad(key, v, "a number");
    *field(o) = d;
    return Status::Ok();
  };
}

Setter IntField(std::function<int*(TrackerOptions*)> field, const char* key) {
  return [field, key](const std::string& v, TrackerOptions* o) {
    int i;
    if (!io::ParseInt(io::Trim(v), &i)) return Bad(key, v, "an integer");
    *field(o) = i;
    return Status::Ok();
  };
}

Setter BoolField(std::function<bool*(TrackerOptions*)> field, const char* key) {
  return [field, key](const std::string& v, TrackerOptions* o) {
    const std::string n = io::AsciiLower(io::Trim(v));
    if (n == "true" || n == "yes" || n == "on" || n == "1") {
      *field(o) = true;
    } else if (n == "false" || n == "no" || n == "off" || n == "0") {
      *field(o) = false;
    } else {
      return Bad(key, v, "true or false");
    }
    return Status::Ok();
  };
}

template <typename E>
Setter EnumField(std::function<E*(TrackerOptions*)> field,
                 StatusOr<E> (*parse)(const std::string&)) {
  return [field, parse](const std::string& v, TrackerOptions* o) {
    PLUMB_ASSIGN_OR_RETURN(*field(o), parse(std::string(io::Trim(v))));
    return Status::Ok();
  };
}

Status SetRgb(const std::string& v, TrackerOptions* o) {
  std::string text(io::Trim(v));
  if (!text.empty() && text.front() == '[') text.erase(0, 1);
  if (!text.empty() && text.back() == ']') text.pop_back();
  std::stringstream ss(text);
  std::string part;
  std::array<double, 3> rgb{};
  int n = 0;
  while (std::getline(ss, part, ',')) {
    if (n >= 3 || !io::ParseDouble(io::Trim(part), &rgb[n])) {
      return Bad("color_rgb", v, "three numbers [r, g, b]");
    }
    ++n;
  }
  if (n != 3) return Bad("color_rgb", v, "three numbers [r, g, b]");
  o->score.color_rgb = rgb;
  return Status::Ok();
}

const std::vector<Entry>& Table() {
  static const std::vector<Entry> table = {
      {"polarity", "bright | dark: beads brighter or darker than the background",
       EnumField<Polarity>([](TrackerOptions* o) { return &o->score.polarity; }, &ParsePolarity)},
      {"color_mode", "luminance | rgb | hsv: how colour frames become a score",
       EnumField<ColorMode>([](TrackerOptions* o) { return &o->score.color_mode; },
                            &ParseColorMode)},
      {"color_rgb", "[r, g, b]: the bead colour of the rgb mode (0..255)", &SetRgb},
      {"color_sigma", "spread of the rgb mode's Gaussian colour model (RGB units)",
       DoubleField([](TrackerOptions* o) { return &o->score.color_sigma; }, "color_sigma")},
      {"hue_deg", "hsv mode: the bead hue, degrees",
       DoubleField([](TrackerOptions* o) { return &o->score.hue_deg; }, "hue_deg")},
      {"hue_tolerance_deg", "hsv mode: accepted hue distance, degrees",
       DoubleField([](TrackerOptions* o) { return &o->score.hue_tolerance_deg; },
                   "hue_tolerance_deg")},
      {"min_saturation", "hsv mode: minimum saturation (0..1)",
       DoubleField([](TrackerOptions* o) { return &o->score.min_saturation; }, "min_saturation")},
      {"min_value", "hsv mode: minimum value (0..255)",
       DoubleField([](TrackerOptions* o) { return &o->score.min_value; }, "min_value")},
      {"bayer_mode", "filter | raw: Bayer luminance by the 3x3 filter or the raw mosaic",
       EnumField<BayerMode>([](TrackerOptions* o) { return &o->score.bayer_mode; },
                            &ParseBayerMode)},
      {"threshold", "detection threshold, 8-bit grey level; 0 = automatic",
       IntField([](TrackerOptions* o) { return &o->detector.threshold; }, "threshold")},
      {"threshold_sigmas", "automatic threshold: noise multiples above the background",
       DoubleField([](TrackerOptions* o) { return &o->detector.threshold_sigmas; },
                   "threshold_sigmas")},
      {"min_contrast", "automatic threshold: least contrast above the background (8-bit)",
       DoubleField([](TrackerOptions* o) { return &o->detector.min_contrast; }, "min_contrast")},
      {"min_area_px", "smallest bead blob, pixels",
       IntField([](TrackerOptions* o) { return &o->detector.min_area_px; }, "min_area_px")},
      {"max_area_px", "largest bead blob, pixels",
       IntField([](TrackerOptions* o) { return &o->detector.max_area_px; }, "max_area_px")},
      {"min_roundness", "least roundness (minor/major axis) of a bead blob, 0..1",
       DoubleField([](TrackerOptions* o) { return &o->detector.min_roundness; }, "min_roundness")},
      {"reject_border_blobs", "drop blobs touching the image border (true/false)",
       BoolField([](TrackerOptions* o) { return &o->detector.reject_border_blobs; },
                 "reject_border_blobs")},
      {"localization", "gaussian | centroid: the subpixel method",
       EnumField<LocalizationMethod>([](TrackerOptions* o) { return &o->localizer.method; },
                                     &ParseLocalizationMethod)},
      {"window_margin_px", "localisation window beyond the blob radius, pixels",
       DoubleField([](TrackerOptions* o) { return &o->localizer.window_margin_px; },
                   "window_margin_px")},
      {"ring_width_px", "width of the background ring around the window, pixels",
       DoubleField([](TrackerOptions* o) { return &o->localizer.ring_width_px; }, "ring_width_px")},
      {"min_beads", "fewest identified beads for a frame to count",
       IntField([](TrackerOptions* o) { return &o->identifier.min_beads; }, "min_beads")},
      {"collinearity_px", "largest distance of a bead from the string's line, pixels",
       DoubleField([](TrackerOptions* o) { return &o->identifier.collinearity_px; },
                   "collinearity_px")},
      {"collinearity_rel", "plus this fraction of the string's image length (lens distortion)",
       DoubleField([](TrackerOptions* o) { return &o->identifier.collinearity_rel; },
                   "collinearity_rel")},
      {"spacing_tolerance", "largest spacing residual, fraction of the bead gap",
       DoubleField([](TrackerOptions* o) { return &o->identifier.spacing_tolerance; },
                   "spacing_tolerance")},
      {"min_gap_px", "beads closer than this in the image are not identified",
       DoubleField([](TrackerOptions* o) { return &o->identifier.min_gap_px; }, "min_gap_px")},
      {"max_missing_run", "longest run of missing beads between two seen ones",
       IntField([](TrackerOptions* o) { return &o->identifier.max_missing_run; },
                "max_missing_run")},
      {"max_foreshortening", "largest ratio of the bead gaps at the two ends of the string",
       DoubleField([](TrackerOptions* o) { return &o->identifier.max_foreshortening; },
                   "max_foreshortening")},
      {"fixed_point_px", "tolerance of the predicted fixed point image, pixels",
       DoubleField([](TrackerOptions* o) { return &o->identifier.fixed_point_px; },
                   "fixed_point_px")},
      {"fixed_point_rel", "plus this fraction of the string's image length",
       DoubleField([](TrackerOptions* o) { return &o->identifier.fixed_point_rel; },
                   "fixed_point_rel")},
      {"max_candidates", "blobs kept per frame for identification (3..64)",
       IntField([](TrackerOptions* o) { return &o->identifier.max_candidates; }, "max_candidates")},
      {"max_area_ratio",
       "largest ratio of a bead's depth-normalised blob area to the string's "
       "median (0 = off)",
       DoubleField([](TrackerOptions* o) { return &o->identifier.max_area_ratio; },
                   "max_area_ratio")},
      {"tracking", "search predicted regions before the whole frame (true/false)",
       BoolField([](TrackerOptions* o) { return &o->enable_tracking; }, "tracking")},
      {"roi_min_half_px", "smallest half size of a bead's search square, pixels",
       DoubleField([](TrackerOptions* o) { return &o->roi_min_half_px; }, "roi_min_half_px")},
      {"roi_max_half_px", "largest half size of a bead's search square, pixels",
       DoubleField([](TrackerOptions* o) { return &o->roi_max_half_px; }, "roi_max_half_px")},
      {"bootstrap_min_frames", "frames with a usable string needed to learn the fixed point",
       IntField([](TrackerOptions* o) { return &o->bootstrap_min_frames; },
                "bootstrap_min_frames")},
      {"bootstrap_max_frames", "frames buffered before the fallback direction is used",
       IntField([](TrackerOptions* o) { return &o->bootstrap_max_frames; },
                "bootstrap_max_frames")},
      {"fallback_direction", "up | down | none: where bead 0 is when the fixed point is unknown",
       EnumField<FallbackDirection>([](TrackerOptions* o) { return &o->fallback_direction; },
                                    &ParseFallbackDirection)},
      {"relearn_after_frames", "frames missing the fixed point before it is learned again",
       IntField([](TrackerOptions* o) { return &o->relearn_after_frames; },
                "relearn_after_frames")},
  };
  return table;
}

}  // namespace

std::vector<std::string> TrackerOptionKeys() {
  std::vector<std::string> keys;
  for (const Entry& e : Table()) keys.push_back(std::string(e.key) + ": " + e.help);
  return keys;
}

Status SetTrackerOption(const std::string& key, const std::string& value, TrackerOptions* options) {
  for (const Entry& e : Table()) {
    if (key == e.key) {
      Status s = e.set(value, options);
      if (!s.ok() && s.message().find("tracker option") == std::string::npos) {
        return InvalidArgument("tracker option '" + key + "': " + s.message());
      }
      return s;
    }
  }
  return InvalidArgument("unknown tracker option '" + key + "'");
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
                        TrackerOptions* options, std::vector<std::string>* warnings) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    return InvalidArgument(source + ":" + std::to_string(e.mark.line + 1) +
                           ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap() || !root["tracker"]) return Status::Ok();
  const YAML::Node section = root["tracker"];
  const std::string where = source + ":" + std::to_string(section.Mark().line + 1);
  if (section.IsNull()) return Status::Ok();
  if (!section.IsMap()) return InvalidArgument(where + ": 'tracker' must be a mapping of options");
  TrackerOptions updated = *options;
  for (const auto& kv : section) {
    const std::string key = kv.first.Scalar();
    const std::string line = source + ":" + std::to_string(kv.first.Mark().line + 1);
    std::string value;
    if (kv.second.IsScalar()) {
      value = kv.second.Scalar();
    } else if (kv.second.IsSequence()) {
      for (size_t i = 0; i < kv.second.size(); ++i) {
        if (!kv.second[i].IsScalar()) {
          return InvalidArgument(line + ": tracker." + key + " must hold numbers");
        }
        value += (i ? "," : "") + kv.second[i].Scalar();
      }
    } else {
      return InvalidArgument(line + ": tracker." + key + " must be a value, not a mapping");
    }
    bool known = false;
    for (const Entry& e : Table()) known |= key == e.key;
    if (!known) {
      const std::string message = line + ": ignoring unknown key 'tracker." + key + "'";
      PLUMB_LOG(kWarning, kLogCategory) << message;
      if (warnings) warnings->push_back(message);
      continue;
    }
    Status s = SetTrackerOption(key, value, &updated);
    if (!s.ok()) return s.WithContext(line);
  }
  Status valid = updated.Check();
  if (!valid.ok()) return valid.WithContext(where);
  *options = updated;
  return Status::Ok();
}

Status ApplyTrackerYamlFile(const std::string& path, TrackerOptions* options,
                            std::vector<std::string>* warnings) {
  PLUMB_ASSIGN_OR_RETURN(std::string text, io::ReadTextFile(path));
  return ApplyTrackerYaml(text, path, options, warnings);
}

}  // namespace plumb::tracker
