// SPDX-License-Identifier: Apache-2.0
// Reader and writer of OBS.csv (one row per detected bead).
#include "solver/io/observations_csv.h"

#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <tuple>
#include <unordered_map>

#include "solver/io/text_file.h"
#include "solver/logging.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "solver.io";

// Quotes a field when it would not read back as itself.
std::string QuoteIfNeeded(const std::string& field) {
  const bool needs = field.empty() || field.find_first_of(",\"\r\n#") != std::string::npos ||
                     field.front() == ' ' || field.back() == ' ' || field.front() == '\t' ||
                     field.back() == '\t';
  if (!needs) return field;
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
  return out;
}

std::string KnownCameraList(const Rig& rig) {
  std::string list;
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    if (i > 0) list += ", ";
    list += "'" + rig.cameras[i].id + "'";
  }
  return list.empty() ? "(none)" : list;
}

enum Column { kCamera, kInstant, kBead, kU, kV, kTimeNs, kHanging, kNumColumns };
constexpr const char* kColumnNames[kNumColumns] = {"camera", "instant", "bead",   "u",
                                                   "v",      "time_ns", "hanging"};

// The stages of reading OBS.csv, one object per file: the header (which column holds what), each
// row (a BeadPoint), and the checks across rows (no duplicate bead, one hanging per instant).
class ObservationsCsvParser {
 public:
  explicit ObservationsCsvParser(const Rig& rig, ObservationsCsvReadResult* result)
      : rig_(rig), result_(result) {
    for (size_t i = 0; i < rig.cameras.size(); ++i) {
      camera_index_.emplace(rig.cameras[i].id, static_cast<int>(i));
    }
    for (int& c : column_of_) c = -1;
  }

  bool have_header() const { return have_header_; }

  // The first non-comment line: names (any order, any case) to columns; unknown ones are ignored
  // with a warning, the five required ones must be there.
  Status ReadHeader(const std::vector<std::string>& fields, const std::string& where,
                    std::string_view line) {
    have_header_ = true;
    num_fields_ = fields.size();
    for (size_t f = 0; f < fields.size(); ++f) {
      const std::string name = io::AsciiLower(fields[f]);
      bool known = false;
      for (int c = 0; c < kNumColumns; ++c) {
        if (name != kColumnNames[c]) continue;
        known = true;
        if (column_of_[c] >= 0) {
          return InvalidArgument(where + ": column '" + name + "' appears twice in the header");
        }
        column_of_[c] = static_cast<int>(f);
      }
      if (!known) {
        const std::string w = where + ": ignoring unknown column '" + fields[f] + "'";
        PLUMB_LOG(kWarning, kLogCategory) << w;
        result_->warnings.push_back(w);
      }
    }
    std::string missing;
    for (int c = 0; c <= kV; ++c) {
      if (column_of_[c] < 0) {
        missing += (missing.empty() ? "'" : ", '") + std::string(kColumnNames[c]) + "'";
      }
    }
    if (!missing.empty()) {
      return InvalidArgument(where + ": the header lacks the column(s) " + missing +
                             " (expected camera,instant,bead,u,v[,time_ns,hanging], got '" +
                             std::string(line) + "')");
    }
    return Status::Ok();
  }

  // One data row, checked against the header, the rig and the rows before it.
  Status ReadRow(const std::vector<std::string>& fields, const std::string& where,
                 int line_number) {
    if (fields.size() != num_fields_) {
      return InvalidArgument(where + ": expected " + std::to_string(num_fields_) +
                             " fields as in the header, got " + std::to_string(fields.size()));
    }
    PLUMB_ASSIGN_OR_RETURN(const BeadPoint p, ParsePoint(fields, where));
    PLUMB_RETURN_IF_ERROR(
        CheckAgainstEarlierRows(p, fields[column_of_[kCamera]], where, line_number));
    result_->points.push_back(p);
    return Status::Ok();
  }

 private:
  StatusOr<BeadPoint> ParsePoint(const std::vector<std::string>& fields,
                                 const std::string& where) const {
    auto field = [&](Column c) -> const std::string& { return fields[column_of_[c]]; };
    BeadPoint p;
    const std::string& camera = field(kCamera);
    if (camera.empty()) return InvalidArgument(where + ": the camera field is empty");
    auto cam_it = camera_index_.find(camera);
    if (cam_it == camera_index_.end()) {
      return NotFound(where + ": camera '" + camera +
                      "' is not in the rig (cameras: " + KnownCameraList(rig_) + ")");
    }
    p.camera = CameraIndex(cam_it->second);

    int64_t instant = 0;
    if (!io::ParseInt64(field(kInstant), &instant)) {
      return InvalidArgument(where + ": instant '" + field(kInstant) + "' is not an integer");
    }
    p.instant = InstantId(instant);

    const int num_beads = rig_.string.NumBeads();
    if (!io::ParseInt(field(kBead), &p.bead)) {
      return InvalidArgument(where + ": bead '" + field(kBead) + "' is not an integer");
    }
    if (p.bead < 0 || p.bead >= num_beads) {
      return OutOfRange(where + ": bead index " + std::to_string(p.bead) + " is outside 0.." +
                        std::to_string(num_beads - 1) + " (the beads of string.bead_distances_m)");
    }

    for (Column c : {kU, kV}) {
      double value = 0.0;
      if (!io::ParseDouble(field(c), &value)) {
        return InvalidArgument(where + ": " + kColumnNames[c] + " '" + field(c) +
                               "' is not a number");
      }
      if (!std::isfinite(value)) {
        return InvalidArgument(where + ": " + kColumnNames[c] + " = '" + field(c) +
                               "' is not finite");
      }
      p.uv[c == kU ? 0 : 1] = value;
    }

    if (column_of_[kTimeNs] >= 0 && !field(kTimeNs).empty()) {
      if (!io::ParseInt64(field(kTimeNs), &p.time_ns)) {
        return InvalidArgument(where + ": time_ns '" + field(kTimeNs) + "' is not an integer");
      }
      // Inside plumb a negative time means "no time": a negative stamp would be dropped silently
      // (and written back without it).
      if (p.time_ns < 0) {
        return InvalidArgument(where + ": time_ns '" + field(kTimeNs) +
                               "' is negative (frame times are >= 0 ns; leave it empty when the "
                               "frame has no time)");
      }
    }
    if (column_of_[kHanging] >= 0 && !field(kHanging).empty()) {
      int hanging = 0;
      if (!io::ParseInt(field(kHanging), &hanging) || hanging < 0) {
        return InvalidArgument(where + ": hanging '" + field(kHanging) +
                               "' is not a non-negative integer");
      }
      p.hanging = HangingId(hanging);
    }
    const std::vector<StringMotion>& motions = rig_.string.hanging_motions;
    if (!motions.empty() && p.hanging.value() >= static_cast<int>(motions.size())) {
      return InvalidArgument(where + ": hanging " + std::to_string(p.hanging.value()) +
                             " has no entry in the rig's string.hangings (it lists " +
                             std::to_string(motions.size()) + ")");
    }
    return p;
  }

  // No bead twice per camera and instant; one hanging per instant.
  Status CheckAgainstEarlierRows(const BeadPoint& p, const std::string& camera,
                                 const std::string& where, int line_number) {
    const int64_t instant = p.instant.value();
    auto [seen_it, fresh] =
        seen_.emplace(std::make_tuple(p.camera.value(), instant, p.bead), line_number);
    if (!fresh) {
      return InvalidArgument(where + ": duplicate observation of bead " + std::to_string(p.bead) +
                             " by camera '" + camera + "' at instant " + std::to_string(instant) +
                             " (first at line " + std::to_string(seen_it->second) + ")");
    }
    auto [h_it, h_fresh] =
        hanging_of_instant_.emplace(instant, std::make_pair(p.hanging.value(), line_number));
    if (!h_fresh && h_it->second.first != p.hanging.value()) {
      return InvalidArgument(where + ": instant " + std::to_string(instant) + " has hanging " +
                             std::to_string(p.hanging.value()) + " but hanging " +
                             std::to_string(h_it->second.first) + " at line " +
                             std::to_string(h_it->second.second));
    }
    return Status::Ok();
  }

  const Rig& rig_;
  ObservationsCsvReadResult* result_;
  std::unordered_map<std::string, int> camera_index_;
  int column_of_[kNumColumns];
  size_t num_fields_ = 0;
  bool have_header_ = false;
  // (camera, instant, bead) -> line, and instant -> (hanging, line), for the checks across rows.
  std::map<std::tuple<int, int64_t, int>, int> seen_;
  std::unordered_map<int64_t, std::pair<int, int>> hanging_of_instant_;
};

}  // namespace

StatusOr<ObservationsCsvReadResult> ParseObservationsCsv(const std::string& text, const Rig& rig,
                                                         const std::string& source) {
  ObservationsCsvReadResult result;
  std::string_view rest(text);
  if (rest.size() >= 3 && static_cast<unsigned char>(rest[0]) == 0xEF &&
      static_cast<unsigned char>(rest[1]) == 0xBB && static_cast<unsigned char>(rest[2]) == 0xBF) {
    rest.remove_prefix(3);  // A UTF-8 byte-order mark.
  }
  ObservationsCsvParser parser(rig, &result);
  std::vector<std::string> fields;
  std::string split_error;
  int line_number = 0;
  while (!rest.empty()) {
    const size_t eol = rest.find('\n');
    std::string_view line = rest.substr(0, eol);
    rest = eol == std::string_view::npos ? std::string_view() : rest.substr(eol + 1);
    ++line_number;
    const std::string where = source + ":" + std::to_string(line_number);
    const std::string_view trimmed = io::Trim(line);
    if (trimmed.empty() || trimmed.front() == '#') continue;
    if (!io::SplitCsvLine(trimmed, &fields, &split_error)) {
      return InvalidArgument(where + ": " + split_error);
    }
    if (!parser.have_header()) {
      PLUMB_RETURN_IF_ERROR(parser.ReadHeader(fields, where, trimmed));
    } else {
      PLUMB_RETURN_IF_ERROR(parser.ReadRow(fields, where, line_number));
    }
  }
  if (!parser.have_header()) {
    return InvalidArgument(source + ": empty file (expected the header camera,instant,bead,u,v)");
  }
  return result;
}

StatusOr<ObservationsCsvReadResult> ReadObservationsCsv(const std::string& path, const Rig& rig) {
  PLUMB_ASSIGN_OR_RETURN(std::string text, io::ReadTextFile(path));
  return ParseObservationsCsv(text, rig, path);
}

StatusOr<Dataset> ReadDataset(const std::string& observations_path, const Rig& rig) {
  PLUMB_ASSIGN_OR_RETURN(ObservationsCsvReadResult read,
                         ReadObservationsCsv(observations_path, rig));
  Dataset dataset;
  dataset.rig = rig;
  dataset.points = std::move(read.points);
  return dataset;
}

Status WriteObservationsCsv(std::ostream& out, const Dataset& dataset,
                            const ObservationsCsvWriteOptions& options) {
  using Column = ObservationsCsvWriteOptions::Column;
  bool any_time = false;
  bool any_hanging = false;
  for (const BeadPoint& p : dataset.points) {
    any_time |= p.time_ns >= 0;
    any_hanging |= p.hanging.value() != 0;
  }
  const bool write_time =
      options.time_ns == Column::kAlways || (options.time_ns == Column::kAuto && any_time);
  const bool write_hanging =
      options.hanging == Column::kAlways || (options.hanging == Column::kAuto && any_hanging);

  std::ostringstream text;
  text << "camera,instant,bead,u,v";
  if (write_time) text << ",time_ns";
  if (write_hanging) text << ",hanging";
  text << '\n';
  for (size_t i = 0; i < dataset.points.size(); ++i) {
    const BeadPoint& p = dataset.points[i];
    const int c = p.camera.value();
    if (c < 0 || c >= dataset.rig.NumCameras()) {
      return InvalidArgument("observation " + std::to_string(i) + ": camera index " +
                             std::to_string(c) + " is not in the rig");
    }
    text << QuoteIfNeeded(dataset.rig.cameras[c].id) << ',' << p.instant.value() << ',' << p.bead
         << ',' << io::FormatDouble(p.uv.x()) << ',' << io::FormatDouble(p.uv.y());
    if (write_time) {
      text << ',';
      if (p.time_ns >= 0) text << p.time_ns;
    }
    if (write_hanging) text << ',' << p.hanging.value();
    text << '\n';
  }
  out << text.str();
  if (!out) return IoError("writing OBS.csv failed");
  return Status::Ok();
}

Status WriteObservationsCsv(const std::string& path, const Dataset& dataset,
                            const ObservationsCsvWriteOptions& options) {
  std::ostringstream text;
  PLUMB_RETURN_IF_ERROR(WriteObservationsCsv(text, dataset, options));
  return io::WriteTextFile(path, text.str());
}

}  // namespace plumb
