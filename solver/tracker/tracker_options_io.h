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
// Every key of TrackerOptionKeys() may appear; an unknown key is a warning (logged under
// "tracker" and returned), a malformed value an error naming the source, the key and the value.
#pragma once

#include <string>
#include <vector>

#include "solver/status.h"
#include "solver/tracker/tracker.h"

namespace plumb::tracker {

// The keys SetTrackerOption() accepts, with a one-line description each ("key: description").
std::vector<std::string> TrackerOptionKeys();

// Sets one option from its text value ("true"/"false" for switches, "[r, g, b]" or "r,g,b" for
// color_rgb). InvalidArgument for an unknown key or a malformed value. Does not call Check().
Status SetTrackerOption(const std::string& key, const std::string& value, TrackerOptions* options);

// Applies "key=value" to `options` (then Check()).
Status ApplyTrackerOptionAssignment(const std::string& assignment, TrackerOptions* options);

// Applies the `tracker:` section of the YAML text (absent = no change) to `options`, then
// Check(). `source` names the text in messages; unknown keys go to `warnings` when given.
Status ApplyTrackerYaml(const std::string& yaml_text, const std::string& source,
                        TrackerOptions* options, std::vector<std::string>* warnings = nullptr);
// The same from a file (NotFound / IoError when it cannot be read).
Status ApplyTrackerYamlFile(const std::string& path, TrackerOptions* options,
                            std::vector<std::string>* warnings = nullptr);

}  // namespace plumb::tracker
