// SPDX-License-Identifier: Apache-2.0
// Reader of POINTS.csv (see points_csv.h).
#include "solver/object3d/points_csv.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <sstream>

#include "solver/io/text_file.h"

namespace plumb {
namespace {

constexpr std::array<const char*, 8> kColumns = {"camera", "view", "point", "x",
                                                 "y",      "z",    "u",     "v"};

std::vector<std::string> SplitFields(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::stringstream s(line);
  while (std::getline(s, field, ',')) fields.emplace_back(io::Trim(field));
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

struct RawRow {
  int line = 0;
  std::string camera, point;
  int64_t view = 0;
  Eigen::Vector3d xyz;
  Eigen::Vector2d uv;
};

Status ParseRow(const std::vector<std::string>& f, const std::array<int, 8>& col,
                const std::string& where, RawRow* row) {
  row->camera = f[col[0]];
  row->point = f[col[2]];
  if (row->camera.empty()) return InvalidArgument(where + ": empty camera");
  if (row->point.empty()) return InvalidArgument(where + ": empty point");
  if (!io::ParseInt64(f[col[1]], &row->view)) {
    return InvalidArgument(where + ": view '" + f[col[1]] + "' is not an integer");
  }
  double v[5];
  for (int k = 0; k < 5; ++k) {
    const std::string& text = f[col[3 + k]];
    if (!io::ParseDouble(text, &v[k]) || !std::isfinite(v[k])) {
      return InvalidArgument(where + ": " + kColumns[3 + k] + " '" + text +
                             "' is not a finite number");
    }
  }
  row->xyz = Eigen::Vector3d(v[0], v[1], v[2]);
  row->uv = Eigen::Vector2d(v[3], v[4]);
  return Status::Ok();
}

}  // namespace

StatusOr<Object3dInput> ParsePointsCsv(const std::string& text,
                                       const std::vector<CameraInfo>& cameras,
                                       const std::string& source,
                                       std::vector<std::string>* warnings) {
  std::stringstream lines(text);
  std::string line;
  int number = 0;
  std::array<int, 8> col;
  col.fill(-1);
  size_t width = 0;
  bool header = false;
  std::vector<RawRow> rows;
  while (std::getline(lines, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line = line.substr(3);
    const std::string trimmed(io::Trim(line));
    if (trimmed.empty() || trimmed[0] == '#') continue;
    const std::vector<std::string> f = SplitFields(trimmed);
    const std::string where = source + ":" + std::to_string(number);
    if (!header) {
      for (size_t i = 0; i < f.size(); ++i) {
        const auto it = std::find(kColumns.begin(), kColumns.end(), f[i]);
        if (it == kColumns.end()) {
          if (warnings) warnings->push_back(where + ": ignoring unknown column '" + f[i] + "'");
          continue;
        }
        int& c = col[it - kColumns.begin()];
        if (c >= 0) return InvalidArgument(where + ": column '" + f[i] + "' appears twice");
        c = static_cast<int>(i);
      }
      for (size_t k = 0; k < kColumns.size(); ++k) {
        if (col[k] < 0) {
          return InvalidArgument(where + ": missing column '" + kColumns[k] +
                                 "' (header camera,view,point,x,y,z,u,v)");
        }
      }
      width = f.size();
      header = true;
      continue;
    }
    if (f.size() != width) {
      return InvalidArgument(where + ": " + std::to_string(f.size()) + " fields, the header has " +
                             std::to_string(width));
    }
    RawRow row;
    row.line = number;
    PLUMB_RETURN_IF_ERROR(ParseRow(f, col, where, &row));
    rows.push_back(row);
  }
  if (!header) return InvalidArgument(source + ": empty file (no header)");
  if (rows.empty()) return InvalidArgument(source + ": no point rows");

  Object3dInput in;
  in.cameras = cameras;
  std::map<std::string, int> camera_index, point_index;
  for (size_t c = 0; c < cameras.size(); ++c) camera_index[cameras[c].id] = static_cast<int>(c);
  std::map<int64_t, int> view_index;
  for (const RawRow& r : rows) view_index[r.view] = 0;
  for (auto& [id, index] : view_index) {
    index = static_cast<int>(in.views.size());
    in.views.push_back(id);
  }
  std::vector<int> rows_of_camera(cameras.size(), 0);
  for (const RawRow& r : rows) {
    const std::string where = source + ":" + std::to_string(r.line);
    const auto cam = camera_index.find(r.camera);
    if (cam == camera_index.end()) {
      return InvalidArgument(where + ": camera '" + r.camera + "' is not in the rig");
    }
    auto [it, inserted] = point_index.emplace(r.point, static_cast<int>(in.points.size()));
    if (inserted) {
      in.points.push_back(r.xyz);
      in.point_names.push_back(r.point);
    } else if ((in.points[it->second] - r.xyz).norm() > 1e-9) {
      return InvalidArgument(where + ": point '" + r.point +
                             "' has a different position than on an earlier row");
    }
    in.observations.push_back({cam->second, view_index[r.view], it->second, r.uv, r.line});
    ++rows_of_camera[cam->second];
  }
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (rows_of_camera[c] == 0) {
      return InvalidArgument(source + ": camera '" + cameras[c].id + "' of the rig has no row");
    }
  }
  Status valid = in.Check();
  if (!valid.ok()) return valid.WithContext(source);
  return in;
}

StatusOr<Object3dInput> ReadPointsCsv(const std::string& path,
                                      const std::vector<CameraInfo>& cameras,
                                      std::vector<std::string>* warnings) {
  StatusOr<std::string> text = io::ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParsePointsCsv(*text, cameras, path, warnings);
}

}  // namespace plumb
