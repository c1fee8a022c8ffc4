// SPDX-License-Identifier: Apache-2.0
// Writer and reader of CALIB.json (nlohmann_json).
#include "solver/io/calibration_json.h"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "solver/io/text_file.h"

namespace plumb {
namespace {

using json = nlohmann::json;
using ordered_json = nlohmann::ordered_json;

constexpr const char* kFormat = "plumb-calibration";
constexpr int kVersion = 1;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

ordered_json Number(double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); }

template <typename Matrix>
ordered_json MatrixJson(const Matrix& m) {
  ordered_json rows = ordered_json::array();
  for (int r = 0; r < m.rows(); ++r) {
    ordered_json row = ordered_json::array();
    for (int c = 0; c < m.cols(); ++c) row.push_back(Number(m(r, c)));
    rows.push_back(row);
  }
  return rows;
}

ordered_json VectorJson(const Eigen::Vector3d& v) {
  return ordered_json::array({Number(v.x()), Number(v.y()), Number(v.z())});
}

ordered_json SuggestedHangingJson(const SuggestedHanging& s) {
  ordered_json j;
  j["fixed_point_world"] = VectorJson(s.fixed_point_world);
  j["predicted_mean_center_stddev_m"] = Number(s.predicted_mean_center_stddev_m);
  j["predicted_max_center_stddev_m"] = Number(s.predicted_max_center_stddev_m);
  j["current_mean_center_stddev_m"] = Number(s.current_mean_center_stddev_m);
  j["current_max_center_stddev_m"] = Number(s.current_max_center_stddev_m);
  j["cameras_gaining"] = s.cameras_gaining;
  return j;
}

bool IsFlatArray(const ordered_json& j) {
  if (!j.is_array()) return false;
  for (const auto& e : j) {
    if (e.is_structured()) return false;
  }
  return true;
}

// JSON text with objects one key per line and arrays of numbers (matrix rows, vectors) on one
// line, so that K and R read as matrices.
void Pretty(const ordered_json& j, int indent, std::string* out) {
  const std::string pad(indent, ' ');
  const std::string inner(indent + 2, ' ');
  if (j.is_object()) {
    if (j.empty()) {
      *out += "{}";
      return;
    }
    *out += "{\n";
    size_t i = 0;
    for (auto it = j.begin(); it != j.end(); ++it, ++i) {
      *out += inner + ordered_json(it.key()).dump() + ": ";
      Pretty(it.value(), indent + 2, out);
      *out += i + 1 < j.size() ? ",\n" : "\n";
    }
    *out += pad + "}";
  } else if (IsFlatArray(j)) {
    *out += "[";
    for (size_t i = 0; i < j.size(); ++i) *out += (i ? ", " : "") + j[i].dump();
    *out += "]";
  } else if (j.is_array()) {
    *out += "[\n";
    for (size_t i = 0; i < j.size(); ++i) {
      *out += inner;
      Pretty(j[i], indent + 2, out);
      *out += i + 1 < j.size() ? ",\n" : "\n";
    }
    *out += pad + "]";
  } else {
    *out += j.dump();
  }
}

ordered_json CameraJson(const CameraCalibration& c) {
  ordered_json j;
  j["id"] = c.camera.id;
  j["image_size"] = {c.camera.width, c.camera.height};
  j["calibrated"] = c.calibrated;
  j["K"] = MatrixJson(c.intrinsics.K());
  ordered_json dist = ordered_json::array();
  for (double d : c.intrinsics.dist) dist.push_back(Number(d));
  j["dist"] = dist;
  j["R_cam_from_world"] = MatrixJson(c.cam_from_world.RotationMatrix());
  j["t_cam_from_world"] = VectorJson(c.cam_from_world.translation);
  j["rms_px"] = Number(c.rms_px);
  ordered_json ks;
  for (int p = 0; p < kNumIntrinsicParams; ++p) {
    ks[kIntrinsicParamNames[p]] = Number(c.intrinsics_stddev[p]);
  }
  j["K_stddev"] = ks;
  ordered_json ds;
  for (int p = 0; p < kNumDistortionParams; ++p) {
    ds[kDistortionParamNames[p]] = Number(c.distortion_stddev[p]);
  }
  j["dist_stddev"] = ds;
  if (!c.distortion_model.empty()) j["distortion_model"] = c.distortion_model;
  if (!c.distortion_selection.empty()) j["distortion_selection"] = c.distortion_selection;
  j["pose_covariance"] = MatrixJson(c.pose_covariance);
  // Timing (continuous-time network bundle): written when known.
  if (!std::isnan(c.time_offset_ns)) {
    j["time_offset_ns"] = Number(c.time_offset_ns);
    j["time_offset_stddev_ns"] = Number(c.time_offset_stddev_ns);
  }
  if (!std::isnan(c.line_delay_ns)) {
    j["line_delay_ns"] = Number(c.line_delay_ns);
    j["line_delay_stddev_ns"] = Number(c.line_delay_stddev_ns);
  }
  j["num_observations"] = c.num_observations;
  j["num_outliers"] = c.num_outliers;
  j["num_instants"] = c.num_instants;
  j["coverage"] = Number(c.coverage);
  j["warnings"] = c.warnings;
  return j;
}

// Reading: every accessor names the key path in its error.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  Status Error(const std::string& key, const std::string& what) const {
    return InvalidArgument(source_ + ": " + key + ": " + what);
  }

  Status Number(const json& j, const std::string& key, double* v) const {
    if (j.is_null()) {
      *v = kNaN;
      return Status::Ok();
    }
    if (!j.is_number()) return Error(key, "expected a number, got " + j.dump());
    *v = j.get<double>();
    return Status::Ok();
  }

  Status Integer(const json& j, const std::string& key, int64_t* v) const {
    if (!j.is_number_integer()) return Error(key, "expected an integer, got " + j.dump());
    *v = j.get<int64_t>();
    return Status::Ok();
  }

  template <typename Matrix>
  Status MatrixOf(const json& j, const std::string& key, Matrix* m) const {
    const std::string shape = std::to_string(m->rows()) + "x" + std::to_string(m->cols());
    if (!j.is_array() || static_cast<int>(j.size()) != m->rows()) {
      return Error(key, "expected a " + shape + " array of numbers");
    }
    for (int r = 0; r < m->rows(); ++r) {
      if (!j[r].is_array() || static_cast<int>(j[r].size()) != m->cols()) {
        return Error(key, "expected a " + shape + " array of numbers");
      }
      for (int c = 0; c < m->cols(); ++c) {
        double v = 0.0;
        PLUMB_RETURN_IF_ERROR(
            Number(j[r][c], key + "[" + std::to_string(r) + "][" + std::to_string(c) + "]", &v));
        (*m)(r, c) = v;
      }
    }
    return Status::Ok();
  }

  Status VectorOf(const json& j, const std::string& key, int n, std::vector<double>* v) const {
    if (!j.is_array() || static_cast<int>(j.size()) != n) {
      return Error(key, "expected an array of " + std::to_string(n) + " numbers");
    }
    v->resize(n);
    for (int i = 0; i < n; ++i) {
      PLUMB_RETURN_IF_ERROR(Number(j[i], key + "[" + std::to_string(i) + "]", &(*v)[i]));
    }
    return Status::Ok();
  }

  Status Strings(const json& j, const std::string& key, std::vector<std::string>* out) const {
    if (!j.is_array()) return Error(key, "expected an array of strings");
    for (size_t i = 0; i < j.size(); ++i) {
      if (!j[i].is_string()) return Error(key + "[" + std::to_string(i) + "]", "expected a string");
      out->push_back(j[i].get<std::string>());
    }
    return Status::Ok();
  }

  Status Camera(const json& j, const std::string& key, CameraCalibration* c) const {
    if (!j.is_object()) return Error(key, "expected an object");
    PLUMB_RETURN_IF_ERROR(CameraModel(j, key, c));
    return CameraFigures(j, key, c);
  }

  // The required keys: id, image size, K, dist and the pose.
  Status CameraModel(const json& j, const std::string& key, CameraCalibration* c) const {
    auto need = [&](const char* name) -> StatusOr<const json*> {
      if (!j.contains(name)) return Error(key, "missing required key '" + std::string(name) + "'");
      return &j.at(name);
    };
    PLUMB_ASSIGN_OR_RETURN(const json* id, need("id"));
    if (id->is_string()) {
      c->camera.id = id->get<std::string>();
    } else if (id->is_number()) {
      c->camera.id = id->dump();
    } else {
      return Error(key + ".id", "expected a string");
    }
    if (c->camera.id.empty()) return Error(key + ".id", "is empty");

    PLUMB_ASSIGN_OR_RETURN(const json* size, need("image_size"));
    if (!size->is_array() || size->size() != 2 || !(*size)[0].is_number_integer() ||
        !(*size)[1].is_number_integer() || (*size)[0].get<int64_t>() <= 0 ||
        (*size)[1].get<int64_t>() <= 0) {
      return Error(key + ".image_size", "expected [width, height], two positive integers");
    }
    c->camera.width = (*size)[0].get<int>();
    c->camera.height = (*size)[1].get<int>();

    PLUMB_ASSIGN_OR_RETURN(const json* k, need("K"));
    Eigen::Matrix3d km;
    PLUMB_RETURN_IF_ERROR(MatrixOf(*k, key + ".K", &km));
    if (!km.allFinite() || km(1, 0) != 0.0 || km(2, 0) != 0.0 || km(2, 1) != 0.0 ||
        km(2, 2) != 1.0 || !(km(0, 0) > 0.0) || !(km(1, 1) > 0.0)) {
      return Error(key + ".K", "expected [[fx, skew, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0");
    }
    std::vector<double> dist;
    PLUMB_ASSIGN_OR_RETURN(const json* d, need("dist"));
    PLUMB_RETURN_IF_ERROR(VectorOf(*d, key + ".dist", kNumDistortionParams, &dist));
    std::array<double, kNumDistortionParams> da{};
    for (int i = 0; i < kNumDistortionParams; ++i) {
      if (!std::isfinite(dist[i])) return Error(key + ".dist", "coefficients must be finite");
      da[i] = dist[i];
    }
    c->intrinsics = CameraIntrinsics::FromK(km, da);

    PLUMB_ASSIGN_OR_RETURN(const json* rj, need("R_cam_from_world"));
    Eigen::Matrix3d r;
    PLUMB_RETURN_IF_ERROR(MatrixOf(*rj, key + ".R_cam_from_world", &r));
    if (!r.allFinite() || (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
        r.determinant() < 0.0) {
      return Error(key + ".R_cam_from_world", "is not a rotation matrix");
    }
    PLUMB_ASSIGN_OR_RETURN(const json* tj, need("t_cam_from_world"));
    std::vector<double> t;
    PLUMB_RETURN_IF_ERROR(VectorOf(*tj, key + ".t_cam_from_world", 3, &t));
    if (!std::isfinite(t[0] + t[1] + t[2])) {
      return Error(key + ".t_cam_from_world", "must be finite");
    }
    c->cam_from_world =
        Rigid3d(Eigen::Quaterniond(r).normalized(), Eigen::Vector3d(t[0], t[1], t[2]));
    return Status::Ok();
  }

  // The optional keys: verdict, uncertainties, quality figures, clock, warnings.
  Status CameraFigures(const json& j, const std::string& key, CameraCalibration* c) const {
    if (j.contains("calibrated")) {
      if (!j["calibrated"].is_boolean()) return Error(key + ".calibrated", "expected true/false");
      c->calibrated = j["calibrated"].get<bool>();
    } else {
      c->calibrated = true;
    }
    if (j.contains("rms_px")) {
      PLUMB_RETURN_IF_ERROR(Number(j["rms_px"], key + ".rms_px", &c->rms_px));
    }
    if (j.contains("K_stddev")) {
      const json& s = j["K_stddev"];
      if (!s.is_object()) return Error(key + ".K_stddev", "expected an object");
      for (int p = 0; p < kNumIntrinsicParams; ++p) {
        c->intrinsics_stddev[p] = kNaN;
        if (s.contains(kIntrinsicParamNames[p])) {
          PLUMB_RETURN_IF_ERROR(Number(s[kIntrinsicParamNames[p]],
                                       key + ".K_stddev." + kIntrinsicParamNames[p],
                                       &c->intrinsics_stddev[p]));
        }
      }
    }
    if (j.contains("dist_stddev")) {
      const json& s = j["dist_stddev"];
      if (!s.is_object()) return Error(key + ".dist_stddev", "expected an object");
      for (int p = 0; p < kNumDistortionParams; ++p) {
        c->distortion_stddev[p] = kNaN;
        if (s.contains(kDistortionParamNames[p])) {
          PLUMB_RETURN_IF_ERROR(Number(s[kDistortionParamNames[p]],
                                       key + ".dist_stddev." + kDistortionParamNames[p],
                                       &c->distortion_stddev[p]));
        }
      }
    }
    for (auto [name, out] :
         {std::pair<const char*, std::string*>{"distortion_model", &c->distortion_model},
          {"distortion_selection", &c->distortion_selection}}) {
      if (!j.contains(name)) continue;
      if (!j[name].is_string()) return Error(key + "." + name, "expected a string");
      *out = j[name].get<std::string>();
    }
    if (j.contains("pose_covariance")) {
      PLUMB_RETURN_IF_ERROR(
          MatrixOf(j["pose_covariance"], key + ".pose_covariance", &c->pose_covariance));
    }
    for (auto [name, out] : {std::pair<const char*, double*>{"time_offset_ns", &c->time_offset_ns},
                             {"time_offset_stddev_ns", &c->time_offset_stddev_ns},
                             {"line_delay_ns", &c->line_delay_ns},
                             {"line_delay_stddev_ns", &c->line_delay_stddev_ns}}) {
      if (j.contains(name)) PLUMB_RETURN_IF_ERROR(Number(j[name], key + "." + name, out));
    }
    int64_t v = 0;
    if (j.contains("num_observations")) {
      PLUMB_RETURN_IF_ERROR(Integer(j["num_observations"], key + ".num_observations", &v));
      c->num_observations = static_cast<int>(v);
    }
    if (j.contains("num_outliers")) {
      PLUMB_RETURN_IF_ERROR(Integer(j["num_outliers"], key + ".num_outliers", &v));
      c->num_outliers = static_cast<int>(v);
    }
    if (j.contains("num_instants")) {
      PLUMB_RETURN_IF_ERROR(Integer(j["num_instants"], key + ".num_instants", &v));
      c->num_instants = static_cast<int>(v);
    }
    if (j.contains("coverage")) {
      PLUMB_RETURN_IF_ERROR(Number(j["coverage"], key + ".coverage", &c->coverage));
    }
    if (j.contains("warnings")) {
      PLUMB_RETURN_IF_ERROR(Strings(j["warnings"], key + ".warnings", &c->warnings));
    }
    return Status::Ok();
  }

  StatusOr<Calibration> Parse(const std::string& text) const {
    json root;
    try {
      root = json::parse(text);
    } catch (const json::parse_error& e) {
      return InvalidArgument(source_ + ": not valid JSON: " + e.what());
    }
    if (!root.is_object()) return InvalidArgument(source_ + ": expected a JSON object at the top");
    if (root.contains("format") &&
        (!root["format"].is_string() || root["format"].get<std::string>() != kFormat)) {
      return Error("format", "expected \"" + std::string(kFormat) + "\"");
    }
    if (root.contains("version")) {
      if (!root["version"].is_number_integer()) return Error("version", "expected an integer");
      if (root["version"].get<int>() > kVersion) {
        return Error("version", "version " + root["version"].dump() +
                                    " is newer than this reader (" + std::to_string(kVersion) +
                                    ")");
      }
    }
    Calibration calib;
    if (!root.contains("cameras")) return Error("cameras", "missing required key");
    const json& cams = root["cameras"];
    if (!cams.is_array()) return Error("cameras", "expected an array");
    for (size_t i = 0; i < cams.size(); ++i) {
      CameraCalibration c;
      PLUMB_RETURN_IF_ERROR(Camera(cams[i], "cameras[" + std::to_string(i) + "]", &c));
      if (calib.FindCamera(c.camera.id) >= 0) {
        return Error("cameras[" + std::to_string(i) + "].id",
                     "'" + c.camera.id + "' appears twice");
      }
      calib.cameras.push_back(std::move(c));
    }
    if (root.contains("fixed_points_world")) {
      const json& fps = root["fixed_points_world"];
      if (!fps.is_array()) return Error("fixed_points_world", "expected an array of [x, y, z]");
      for (size_t i = 0; i < fps.size(); ++i) {
        std::vector<double> p;
        PLUMB_RETURN_IF_ERROR(
            VectorOf(fps[i], "fixed_points_world[" + std::to_string(i) + "]", 3, &p));
        calib.fixed_points_world.emplace_back(p[0], p[1], p[2]);
      }
    }
    auto str = [&](const char* name, std::string* out) -> Status {
      if (!root.contains(name)) return Status::Ok();
      if (!root[name].is_string()) return Error(name, "expected a string");
      *out = root[name].get<std::string>();
      return Status::Ok();
    };
    PLUMB_RETURN_IF_ERROR(str("world_frame", &calib.world_frame));
    PLUMB_RETURN_IF_ERROR(str("calibration_id", &calib.calibration_id));
    PLUMB_RETURN_IF_ERROR(str("message", &calib.message));
    int64_t v = 0;
    if (root.contains("created_unix_ns")) {
      PLUMB_RETURN_IF_ERROR(Integer(root["created_unix_ns"], "created_unix_ns", &v));
      calib.created_unix_ns = v;
    }
    if (root.contains("success")) {
      if (!root["success"].is_boolean()) return Error("success", "expected true/false");
      calib.success = root["success"].get<bool>();
    } else {
      calib.success = true;
    }
    if (root.contains("rms_px")) {
      PLUMB_RETURN_IF_ERROR(Number(root["rms_px"], "rms_px", &calib.rms_px));
    }
    calib.bead_spacing_error_pct = kNaN;
    calib.bead_spacing_error_mm = kNaN;
    if (root.contains("bead_spacing_error_pct")) {
      PLUMB_RETURN_IF_ERROR(Number(root["bead_spacing_error_pct"], "bead_spacing_error_pct",
                                   &calib.bead_spacing_error_pct));
    }
    if (root.contains("bead_spacing_error_mm")) {
      PLUMB_RETURN_IF_ERROR(Number(root["bead_spacing_error_mm"], "bead_spacing_error_mm",
                                   &calib.bead_spacing_error_mm));
    }
    for (const char* name : {"num_instants", "num_observations", "num_outliers"}) {
      if (!root.contains(name)) continue;
      PLUMB_RETURN_IF_ERROR(Integer(root[name], name, &v));
      int* target = std::string(name) == "num_instants"       ? &calib.num_instants
                    : std::string(name) == "num_observations" ? &calib.num_observations
                                                              : &calib.num_outliers;
      *target = static_cast<int>(v);
    }
    if (root.contains("warnings")) {
      PLUMB_RETURN_IF_ERROR(Strings(root["warnings"], "warnings", &calib.warnings));
    }
    if (root.contains("suggested_hangings")) {
      PLUMB_RETURN_IF_ERROR(SuggestedHangings(root["suggested_hangings"], &calib));
    }
    return calib;
  }

  Status SuggestedHangings(const json& list, Calibration* calib) const {
    if (!list.is_array()) {
      return Error("suggested_hangings", "expected an array");
    }
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string key = "suggested_hangings[" + std::to_string(i) + "]";
      const json& j = list[i];
      if (!j.is_object()) {
        return Error(key, "expected an object");
      }
      if (!j.contains("fixed_point_world")) {
        return Error(key + ".fixed_point_world", "missing");
      }
      SuggestedHanging s;
      std::vector<double> p;
      PLUMB_RETURN_IF_ERROR(VectorOf(j["fixed_point_world"], key + ".fixed_point_world", 3, &p));
      s.fixed_point_world = Eigen::Vector3d(p[0], p[1], p[2]);
      const std::pair<const char*, double*> numbers[] = {
          {"predicted_mean_center_stddev_m", &s.predicted_mean_center_stddev_m},
          {"predicted_max_center_stddev_m", &s.predicted_max_center_stddev_m},
          {"current_mean_center_stddev_m", &s.current_mean_center_stddev_m},
          {"current_max_center_stddev_m", &s.current_max_center_stddev_m}};
      for (const auto& [name, target] : numbers) {
        if (j.contains(name)) {
          PLUMB_RETURN_IF_ERROR(Number(j[name], key + "." + name, target));
        }
      }
      if (j.contains("cameras_gaining")) {
        PLUMB_RETURN_IF_ERROR(
            Strings(j["cameras_gaining"], key + ".cameras_gaining", &s.cameras_gaining));
      }
      calib->suggested_hangings.push_back(std::move(s));
    }
    return Status::Ok();
  }

 private:
  std::string source_;
};

}  // namespace

std::string CalibrationToJson(const Calibration& c) {
  ordered_json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["calibration_id"] = c.calibration_id;
  j["created_unix_ns"] = c.created_unix_ns;
  j["success"] = c.success;
  j["message"] = c.message;
  j["world_frame"] = c.world_frame;
  ordered_json cams = ordered_json::array();
  for (const CameraCalibration& cam : c.cameras) cams.push_back(CameraJson(cam));
  j["cameras"] = cams;
  ordered_json fps = ordered_json::array();
  for (const Eigen::Vector3d& p : c.fixed_points_world) fps.push_back(VectorJson(p));
  j["fixed_points_world"] = fps;
  j["rms_px"] = Number(c.rms_px);
  j["bead_spacing_error_pct"] = Number(c.bead_spacing_error_pct);
  j["bead_spacing_error_mm"] = Number(c.bead_spacing_error_mm);
  if (!std::isfinite(c.bead_spacing_error_pct) || !std::isfinite(c.bead_spacing_error_mm)) {
    j["bead_spacing_error_note"] =
        c.cameras.size() < 2
            ? "not measurable with a single camera: the bead spacing is checked by triangulating "
              "the beads from two or more cameras"
            : "not computed: too few beads were triangulated";
  }
  j["num_instants"] = c.num_instants;
  j["num_observations"] = c.num_observations;
  j["num_outliers"] = c.num_outliers;
  j["warnings"] = c.warnings;
  ordered_json hangings = ordered_json::array();
  for (const SuggestedHanging& s : c.suggested_hangings) {
    hangings.push_back(SuggestedHangingJson(s));
  }
  j["suggested_hangings"] = hangings;
  std::string text;
  Pretty(j, 0, &text);
  return text + "\n";
}

Status WriteCalibrationJson(const std::string& path, const Calibration& calibration) {
  return io::WriteTextFile(path, CalibrationToJson(calibration));
}

StatusOr<Calibration> ParseCalibrationJson(const std::string& text, const std::string& source) {
  return Reader(source).Parse(text);
}

StatusOr<Calibration> ReadCalibrationJson(const std::string& path) {
  PLUMB_ASSIGN_OR_RETURN(std::string text, io::ReadTextFile(path));
  return ParseCalibrationJson(text, path);
}

}  // namespace plumb
