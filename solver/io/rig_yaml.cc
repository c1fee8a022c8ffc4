// SPDX-License-Identifier: Apache-2.0
// Reader and writer of RIG.yaml (bead string + cameras).
#include "solver/io/rig_yaml.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <sstream>

#include "solver/io/text_file.h"
#include "solver/logging.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "solver.io";

// Well-formed UTF-8 (no overlong forms, surrogates or code points above U+10FFFF): YAML is
// Unicode text, and an id that is not would be written back (RigToYaml, CALIB.json) as another
// name or not at all.
bool IsUtf8(const std::string& s) {
  size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    int n = 0;
    uint32_t cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      n = 1;
      cp = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
      n = 2;
      cp = c & 0x0F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      n = 3;
      cp = c & 0x07;
    } else {
      return false;
    }
    if (i + static_cast<size_t>(n) >= s.size()) return false;  // Cut short.
    for (int k = 1; k <= n; ++k) {
      const auto t = static_cast<unsigned char>(s[i + static_cast<size_t>(k)]);
      if ((t & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (t & 0x3F);
    }
    if ((n == 2 && (cp < 0x800 || (cp >= 0xD800 && cp <= 0xDFFF))) ||
        (n == 3 && (cp < 0x10000 || cp > 0x10FFFF))) {
      return false;
    }
    i += static_cast<size_t>(n) + 1;
  }
  return true;
}

class RigParser {
 public:
  RigParser(std::string source, std::vector<std::string>* warnings, bool require_string = true)
      : source_(std::move(source)), warnings_(warnings), require_string_(require_string) {}

  StatusOr<Rig> Parse(const std::string& text) {
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      return InvalidArgument(Where(e.mark) + ": not valid YAML: " + e.msg);
    }
    if (!root.IsMap()) {
      return InvalidArgument(
          source_ + ": expected a mapping with the keys 'string' and 'cameras' at the top");
    }
    Rig rig;
    try {
      PLUMB_RETURN_IF_ERROR(ParseRoot(root, &rig));
    } catch (const YAML::Exception& e) {
      return InvalidArgument(Where(e.mark) + ": " + e.msg);
    }
    // Without a string section (allowed for the target-based commands) only the cameras are
    // checked: Rig::Check on a copy with a valid placeholder string.
    Rig check = rig;
    if (!require_string_ && check.string.bead_distances_m.empty()) {
      check.string.bead_distances_m = {1.0, 2.0};
    }
    Status valid = check.Check();
    if (!valid.ok()) return valid.WithContext(source_);
    return rig;
  }

 private:
  std::string Where(const YAML::Mark& mark) const {
    if (mark.is_null()) return source_;
    return source_ + ":" + std::to_string(mark.line + 1);
  }
  std::string Where(const YAML::Node& node) const { return Where(node.Mark()); }

  void Warn(const std::string& message) {
    PLUMB_LOG(kWarning, kLogCategory) << message;
    if (warnings_ != nullptr) warnings_->push_back(message);
  }

  void WarnUnknownKeys(const YAML::Node& map, const std::string& prefix,
                       const std::vector<std::string>& known) {
    for (const auto& kv : map) {
      const std::string key = kv.first.Scalar();
      bool is_known = false;
      for (const std::string& k : known) is_known |= key == k;
      if (!is_known) Warn(Where(kv.first) + ": ignoring unknown key '" + prefix + key + "'");
    }
  }

  static std::string Describe(const YAML::Node& node) {
    switch (node.Type()) {
      case YAML::NodeType::Null:
        return "nothing (null)";
      case YAML::NodeType::Scalar:
        return "'" + node.Scalar() + "'";
      case YAML::NodeType::Sequence:
        return "a list";
      case YAML::NodeType::Map:
        return "a mapping";
      default:
        return "an undefined value";
    }
  }

  Status ParseNumber(const YAML::Node& node, const std::string& key, double* value) {
    if (!node.IsScalar() || !io::ParseDouble(node.Scalar(), value)) {
      return InvalidArgument(Where(node) + ": " + key + " must be a number, got " + Describe(node));
    }
    if (!std::isfinite(*value)) {
      return InvalidArgument(Where(node) + ": " + key + " must be finite, got " + Describe(node));
    }
    return Status::Ok();
  }

  Status ParsePositiveInt(const YAML::Node& node, const std::string& key, int* value) {
    if (!node.IsScalar() || !io::ParseInt(node.Scalar(), value) || *value <= 0) {
      return InvalidArgument(Where(node) + ": " + key + " must be a positive integer, got " +
                             Describe(node));
    }
    return Status::Ok();
  }

  Status ParseRoot(const YAML::Node& root, Rig* rig) {
    WarnUnknownKeys(root, "", {"string", "cameras", "tracker"});
    const YAML::Node string = root["string"];
    if (!string && !require_string_) return ParseCameras(root, rig);
    if (!string) return InvalidArgument(source_ + ": missing required key 'string'");
    if (!string.IsMap()) {
      return InvalidArgument(Where(string) +
                             ": 'string' must be a mapping with 'bead_distances_m', got " +
                             Describe(string));
    }
    WarnUnknownKeys(string, "string.", {"bead_distances_m"});
    const YAML::Node distances = string["bead_distances_m"];
    if (!distances) {
      return InvalidArgument(Where(string) + ": missing required key 'string.bead_distances_m'");
    }
    if (!distances.IsSequence()) {
      return InvalidArgument(
          Where(distances) +
          ": 'string.bead_distances_m' must be a list of numbers (metres), got " +
          Describe(distances));
    }
    for (size_t k = 0; k < distances.size(); ++k) {
      double d = 0.0;
      PLUMB_RETURN_IF_ERROR(
          ParseNumber(distances[k], "string.bead_distances_m[" + std::to_string(k) + "]", &d));
      rig->string.bead_distances_m.push_back(d);
    }
    return ParseCameras(root, rig);
  }

  Status ParseCameras(const YAML::Node& root, Rig* rig) {
    const YAML::Node cameras = root["cameras"];
    if (!cameras) return InvalidArgument(source_ + ": missing required key 'cameras'");
    if (!cameras.IsSequence()) {
      return InvalidArgument(Where(cameras) + ": 'cameras' must be a list, got " +
                             Describe(cameras));
    }
    for (size_t i = 0; i < cameras.size(); ++i) {
      const YAML::Node cam = cameras[i];
      const std::string key = "cameras[" + std::to_string(i) + "]";
      if (!cam.IsMap()) {
        return InvalidArgument(Where(cam) + ": '" + key +
                               "' must be a mapping with 'id' and 'image_size', got " +
                               Describe(cam));
      }
      WarnUnknownKeys(cam, key + ".", {"id", "image_size"});
      CameraInfo info;
      const YAML::Node id = cam["id"];
      if (!id) return InvalidArgument(Where(cam) + ": missing required key '" + key + ".id'");
      if (!id.IsScalar() || id.Scalar().empty()) {
        return InvalidArgument(Where(id) + ": '" + key + ".id' must be a name or a number, got " +
                               Describe(id));
      }
      if (!IsUtf8(id.Scalar())) {
        return InvalidArgument(Where(id) + ": '" + key + ".id' is not valid UTF-8 text");
      }
      info.id = id.Scalar();
      const YAML::Node size = cam["image_size"];
      if (!size) {
        return InvalidArgument(Where(cam) + ": missing required key '" + key + ".image_size'");
      }
      if (size.IsSequence() && size.size() == 2) {
        PLUMB_RETURN_IF_ERROR(
            ParsePositiveInt(size[0], key + ".image_size[0] (width)", &info.width));
        PLUMB_RETURN_IF_ERROR(
            ParsePositiveInt(size[1], key + ".image_size[1] (height)", &info.height));
      } else if (size.IsMap() && size["width"] && size["height"]) {
        PLUMB_RETURN_IF_ERROR(
            ParsePositiveInt(size["width"], key + ".image_size.width", &info.width));
        PLUMB_RETURN_IF_ERROR(
            ParsePositiveInt(size["height"], key + ".image_size.height", &info.height));
      } else {
        return InvalidArgument(Where(size) + ": '" + key +
                               ".image_size' must be [width, height] in pixels, got " +
                               Describe(size));
      }
      rig->cameras.push_back(info);
    }
    return Status::Ok();
  }

  std::string source_;
  std::vector<std::string>* warnings_;
  bool require_string_ = true;
};

// A YAML scalar that reads back as the same string (quoted when YAML would retype or mangle it).
std::string YamlString(const std::string& s) {
  YAML::Emitter out;
  out << YAML::DoubleQuoted << s;
  return out.c_str();
}

}  // namespace

StatusOr<Rig> ParseRigYaml(const std::string& text, const std::string& source,
                           std::vector<std::string>* warnings) {
  return RigParser(source, warnings).Parse(text);
}

StatusOr<Rig> ReadRigYaml(const std::string& path, std::vector<std::string>* warnings) {
  PLUMB_ASSIGN_OR_RETURN(std::string text, io::ReadTextFile(path));
  return ParseRigYaml(text, path, warnings);
}

StatusOr<std::vector<CameraInfo>> ReadRigCamerasYaml(const std::string& path,
                                                     std::vector<std::string>* warnings) {
  StatusOr<std::string> text = io::ReadTextFile(path);
  if (!text.ok()) return text.status();
  StatusOr<Rig> rig = RigParser(path, warnings, /*require_string=*/false).Parse(*text);
  if (!rig.ok()) return rig.status();
  return rig->cameras;
}

std::string RigToYaml(const Rig& rig) {
  std::ostringstream out;
  out << "string:\n  bead_distances_m: [";
  for (size_t k = 0; k < rig.string.bead_distances_m.size(); ++k) {
    out << (k ? ", " : "") << io::FormatDouble(rig.string.bead_distances_m[k]);
  }
  out << "]\ncameras:\n";
  for (const CameraInfo& c : rig.cameras) {
    out << "  - id: " << YamlString(c.id) << "\n    image_size: [" << c.width << ", " << c.height
        << "]\n";
  }
  return out.str();
}

Status WriteRigYaml(const std::string& path, const Rig& rig) {
  return io::WriteTextFile(path, RigToYaml(rig));
}

}  // namespace plumb
