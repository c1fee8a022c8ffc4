// SPDX-License-Identifier: Apache-2.0
// Tracker options from text: the optional `tracker:` section of RIG.yaml and `key=value` pairs
// (command-line flags), through one table of keys.
//
//   tracker:
//     polarity: bright            # bright | dark
//     color_mode: luminance       # luminance | rgb | hsv
//     color_rgb: [255, 40, 40]    # rgb mode: the bead's colour, and color_sigma its spread
//     hue_deg: 0                  # hsv mode: hue, hue_tolerance_deg, min_saturation, min_value
//     bayer_mode: filter          # filter | raw
//     threshold: 0                # 0 = automatic (background + max(threshold_sigmas * noise,
//                                 #     min_contrast)), else 8-bit grey level
//     min_area_px: 3
//     max_area_px: 20000
//     min_roundness: 0.35
//     localization: gaussian      # gaussian | centroid
//     collinearity_px: 1.5
//     spacing_tolerance: 0.2
//     tracking: true
//     fallback_direction: up      # up | down | none
//
// Read through one table of keys (solver/io/yaml_options.h): an unknown key is an error naming
// the nearest valid key, a malformed value an error naming the source, the line, the key and the
// value ("RIG.yaml:9: tracker.min_area_px must be an integer, got 'many'").
#pragma once

#include <string>
#include <vector>

#include "solver/io/yaml_options.h"
#include "solver/status.h"
#include "solver/tracker/tracker.h"

namespace plumb::tracker {

// The keys SetTrackerOption() accepts, with a one-line description and the default each
// ("key: description [default: value]").
std::vector<std::string> TrackerOptionKeys();

// Sets one option from its text value ("true"/"false" for switches, "[r, g, b]" or "r,g,b" for
// color_rgb). InvalidArgument for an unknown key or a malformed value. Does not call Check().
Status SetTrackerOption(const std::string& key, const std::string& value, TrackerOptions* options);

// Reads a mapping of tracker options (the `tracker:` section of RIG.yaml or plumbd.yaml) into
// `options`, then Check(); on an error `options` is unchanged.
Status ReadTrackerSection(const io::YamlValue& section, TrackerOptions* options);

// Applies "key=value" to `options` (then Check()).
Status ApplyTrackerOptionAssignment(const std::string& assignment, TrackerOptions* options);

// Applies the `tracker:` section of the YAML text (absent or null = no change) to `options`, then
// Check(); on an error `options` is unchanged. `source` names the text in messages.
Status ApplyTrackerYaml(const std::string& yaml_text, const std::string& source,
                        TrackerOptions* options);
// The same from a file (NotFound / IoError when it cannot be read).
Status ApplyTrackerYamlFile(const std::string& path, TrackerOptions* options);

}  // namespace plumb::tracker
