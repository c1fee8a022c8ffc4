// SPDX-License-Identifier: Apache-2.0
// OBS.csv of the offline contract: one row per detected bead, read into and written from the
// BeadPoints of a Dataset.
//
// Format (DESIGN.md): a header naming the columns `camera,instant,bead,u,v` and optionally
// `time_ns` and `hanging`, in any order; one row per bead. `camera` is the text of a RIG.yaml
// camera id, `instant` any integer, `bead` the 0-based index into `string.bead_distances_m`,
// `u,v` pixels in the OpenCV convention (centre of the top-left pixel = 0,0), `time_ns` the frame
// time (empty or absent = unknown), `hanging` the placement of the fixed point (empty or absent
// = 0). The reader tolerates a UTF-8 byte-order mark, CRLF line ends, spaces around fields,
// blank lines, lines starting with '#', RFC 4180 double-quoted fields and unknown extra columns
// (a warning). Every error names the file and the line.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "solver/dataset.h"
#include "solver/status.h"

namespace plumb {

struct ObservationsCsvReadResult {
  std::vector<BeadPoint> points;      // In file order, validated against the rig.
  std::vector<std::string> warnings;  // Ignored columns and the like (also logged, "io").
};

// Parses OBS.csv text. `source` names the input in messages (a file name). The rig supplies the
// camera ids (matched by their exact text) and the number of beads. Rejects: a missing or
// duplicated column, a row with the wrong number of fields, a non-numeric or non-finite field,
// an unknown camera, a bead index out of range, a duplicate (camera, instant, bead), an instant
// with two hangings. An input without rows is valid (the solver says what is missing).
StatusOr<ObservationsCsvReadResult> ParseObservationsCsv(const std::string& text, const Rig& rig,
                                                         const std::string& source = "OBS.csv");

// Reads the file at `path` (NotFound / IoError when it cannot be read) and parses it.
StatusOr<ObservationsCsvReadResult> ReadObservationsCsv(const std::string& path, const Rig& rig);

// Reads OBS.csv into a Dataset that carries `rig`.
StatusOr<Dataset> ReadDataset(const std::string& observations_path, const Rig& rig);

struct ObservationsCsvWriteOptions {
  // Write the `time_ns` column: kAuto when any point has time_ns >= 0.
  enum class Column { kAuto, kAlways, kNever };
  Column time_ns = Column::kAuto;
  // Write the `hanging` column: kAuto when any point has a hanging other than 0.
  Column hanging = Column::kAuto;
};

// Writes OBS.csv for `dataset.points` (camera ids from `dataset.rig`), in the order of the
// points, coordinates in the shortest text that reads back to the same double. Fails on a
// camera index outside the rig.
Status WriteObservationsCsv(std::ostream& out, const Dataset& dataset,
                            const ObservationsCsvWriteOptions& options = {});
Status WriteObservationsCsv(const std::string& path, const Dataset& dataset,
                            const ObservationsCsvWriteOptions& options = {});

}  // namespace plumb
