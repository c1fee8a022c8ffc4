// SPDX-License-Identifier: Apache-2.0
// RIG.yaml of the offline contract: the bead string and the cameras of a rig.
//
//   string:
//     bead_distances_m: [0.0, 0.35, 0.70]   # metres from the fixed point, strictly increasing
//   cameras:
//     - id: cam0                            # text; a number (id: 0) is taken as its text "0"
//       image_size: [640, 480]              # [width, height] pixels
//
// Read with solver/io/yaml_options.h: an unknown key is an error naming the nearest valid key
// (`tracker:` is known: plumb track's options, read by solver/tracker/tracker_options_io.h); a
// missing or mistyped key is an error naming the file, the line and the key. Per camera
// `shutter: global | rolling` (default global) and `line_delay_ns` (a rolling shutter's row
// delay: held fixed when given, estimated by the network bundle when not; a positive delay on a
// global shutter is refused). `string.motion: fixed_point | free` (default fixed_point; free: a
// hand-held wand, distances from bead 0) or per hanging `string.hangings: [{motion: free}, ...]`
// (entry h is OBS.csv's hanging h; a dataset using a hanging the list lacks is refused).
#pragma once

#include <string>
#include <vector>

#include "solver/dataset.h"
#include "solver/io/yaml_options.h"
#include "solver/status.h"

namespace plumb {

// Parses RIG.yaml text; `source` names it in messages. The returned rig passes Rig::Check().
StatusOr<Rig> ParseRigYaml(const std::string& text, const std::string& source = "RIG.yaml");
StatusOr<Rig> ReadRigYaml(const std::string& path);

// The cameras of a RIG.yaml whose `string` section is optional (the target-based calibrations,
// `plumb calibrate-3d`); a present `string` is still checked.
StatusOr<std::vector<CameraInfo>> ReadRigCamerasYaml(const std::string& path);

// The RIG.yaml text of `rig` (reads back to the same rig, distances bit-exact).
std::string RigToYaml(const Rig& rig);

// Adds RIG.yaml's `string.motion` and `string.hangings` keys to a table of the string (plumbd's
// config reads its `string` section with the same keys and rules).
void AddStringMotionKeys(io::OptionTable<BeadString>* table);
Status WriteRigYaml(const std::string& path, const Rig& rig);

}  // namespace plumb
