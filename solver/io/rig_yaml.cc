// SPDX-License-Identifier: Apache-2.0
// Reader and writer of RIG.yaml (bead string + cameras).
#include "solver/io/rig_yaml.h"

#include <cstdint>
#include <limits>
#include <sstream>

#include "solver/io/text_file.h"
#include "solver/io/yaml_options.h"

namespace plumb {
namespace {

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

// [width, height] (or {width: w, height: h}), positive integers.
Status ReadImageSize(const io::YamlValue& v, CameraInfo* c) {
  PLUMB_ASSIGN_OR_RETURN(const auto size, v.ImageSize(io::IntRange::AtLeast(1)));
  c->width = size.first;
  c->height = size.second;
  return Status::Ok();
}

Status ReadCameraId(const io::YamlValue& v, CameraInfo* c) {
  if (!v.node().IsScalar() || v.node().text.empty()) {
    return v.Error("must be a name or a number, got " + v.node().Describe());
  }
  if (!IsUtf8(v.node().text)) return v.Error("is not valid UTF-8 text");
  c->id = v.node().text;
  return Status::Ok();
}

// string.motion (and string.hangings[].motion): fixed_point or free.
StatusOr<StringMotion> ReadMotion(const io::YamlValue& v) {
  PLUMB_ASSIGN_OR_RETURN(const std::string text, v.Text());
  if (text == "fixed_point") return StringMotion::kFixedPoint;
  if (text == "free") return StringMotion::kFree;
  return v.Error(
      "must be fixed_point (a string swinging from a fixed point) or free (a hand-held "
      "wand), got " +
      v.node().Describe());
}

// One entry of string.hangings.
struct HangingSpec {
  StringMotion motion = StringMotion::kFixedPoint;
};

const io::OptionTable<HangingSpec>& HangingTable() {
  static const auto* table =
      &(*new io::OptionTable<HangingSpec>())
           .Custom(
               "motion",
               [](const io::YamlValue& v, HangingSpec* h) -> Status {
                 PLUMB_ASSIGN_OR_RETURN(h->motion, ReadMotion(v));
                 return Status::Ok();
               },
               [](const HangingSpec& h) { return std::string(StringMotionName(h.motion)); },
               "fixed_point or free")
           .Required();
  return *table;
}

// string.hangings: [{motion: free}, {motion: fixed_point}, ...], entry h for OBS.csv hanging h.
Status ReadHangings(const io::YamlValue& v, BeadString* s) {
  PLUMB_RETURN_IF_ERROR(v.ExpectList(io::ListSize::AtLeast(1), "hangings"));
  s->hanging_motions.clear();
  for (const io::YamlValue& item : v.Items()) {
    HangingSpec spec;
    PLUMB_RETURN_IF_ERROR(HangingTable().Read(item, &spec));
    s->hanging_motions.push_back(spec.motion);
  }
  return Status::Ok();
}

// The shutter keys of DESIGN.md (cameras[].shutter, cameras[].line_delay_ns). A rolling camera
// with a line delay has it held fixed by the network bundle, without one it is estimated; a
// global shutter with a positive delay is refused by Rig::Check().
Status ReadShutter(const io::YamlValue& v, CameraInfo* c) {
  PLUMB_ASSIGN_OR_RETURN(const std::string text, v.Text());
  if (text == "global" || text == "rolling") {
    c->shutter = text == "rolling" ? Shutter::kRolling : Shutter::kGlobal;
    return Status::Ok();
  }
  return v.Error("must be global or rolling, got " + v.node().Describe());
}

Status ReadLineDelay(const io::YamlValue& v, CameraInfo* c) {
  PLUMB_ASSIGN_OR_RETURN(c->line_delay_ns, v.Number(io::Range::AtLeast(0.0)));
  return Status::Ok();
}

const io::OptionTable<CameraInfo>& CameraTable() {
  static const auto* table =
      &(*new io::OptionTable<CameraInfo>())
           .Custom(
               "id", &ReadCameraId, [](const CameraInfo& c) { return io::YamlDoubleQuoted(c.id); },
               "the camera's name, as in OBS.csv (a number is taken as its text)")
           .Required()
           .Custom(
               "image_size", &ReadImageSize,
               [](const CameraInfo& c) {
                 return "[" + std::to_string(c.width) + ", " + std::to_string(c.height) + "]";
               },
               "[width, height], pixels")
           .Required()
           .Custom(
               "shutter", &ReadShutter,
               [](const CameraInfo& c) {
                 return c.shutter == Shutter::kRolling ? std::string("rolling") : std::string();
               },
               "global (default) or rolling (row r exposed r x line_delay_ns after row 0)")
           .Custom(
               "line_delay_ns", &ReadLineDelay,
               [](const CameraInfo& c) {
                 return c.LineDelayGiven() ? io::FormatDouble(c.line_delay_ns) : std::string();
               },
               "row delay of a rolling shutter, ns: held fixed when given, else estimated");
  return *table;
}

const io::OptionTable<BeadString>& StringTable() {
  static const auto* table = [] {
    auto* t = &(*new io::OptionTable<BeadString>())
                   .Numbers("bead_distances_m", &BeadString::bead_distances_m, io::ListSize{},
                            io::Range{}, "metres from the fixed point, strictly increasing")
                   .Required();
    AddStringMotionKeys(t);
    return t;
  }();
  return *table;
}

// The rig; `string` required or not (the target-based calibrations need only the cameras).
const io::OptionTable<Rig>& RigTable(bool require_string) {
  auto make = [](bool required) {
    auto* table = new io::OptionTable<Rig>();
    table->Section("string", &Rig::string, StringTable(), "the bead string");
    if (required) table->Required();
    table->List("cameras", &Rig::cameras, CameraTable(), io::ListSize{}, "the cameras of the rig")
        .Required()
        .Ignored("tracker", "the bead tracker's options (plumb track)");
    return table;
  };
  static const auto* with_string = make(true);
  static const auto* cameras_only = make(false);
  return require_string ? *with_string : *cameras_only;
}

StatusOr<Rig> ParseRig(const std::string& text, const std::string& source, bool require_string) {
  Rig rig;
  PLUMB_RETURN_IF_ERROR(RigTable(require_string).ReadDocument(text, source, &rig));
  // Without a string section (allowed for the target-based commands) only the cameras are
  // checked: Rig::Check on a copy with a valid placeholder string.
  Rig check = rig;
  if (!require_string && check.string.bead_distances_m.empty()) {
    check.string.bead_distances_m = {1.0, 2.0};
  }
  Status valid = check.Check();
  if (!valid.ok()) return valid.WithContext(source);
  return rig;
}

}  // namespace

void AddStringMotionKeys(io::OptionTable<BeadString>* table) {
  table
      ->Custom(
          "motion",
          [](const io::YamlValue& v, BeadString* s) -> Status {
            PLUMB_ASSIGN_OR_RETURN(s->motion, ReadMotion(v));
            return Status::Ok();
          },
          [](const BeadString& s) {
            return s.motion == StringMotion::kFree ? std::string("free") : std::string();
          },
          "fixed_point (default: a string swinging from a fixed point) or free (a hand-held "
          "wand: distances from bead 0)")
      .Custom(
          "hangings", &ReadHangings, [](const BeadString&) { return std::string(); },
          "per hanging (OBS.csv hanging h = entry h): [{motion: free}, {motion: fixed_point}, "
          "...]; overrides motion");
}

StatusOr<Rig> ParseRigYaml(const std::string& text, const std::string& source) {
  return ParseRig(text, source, /*require_string=*/true);
}

StatusOr<Rig> ReadRigYaml(const std::string& path) {
  PLUMB_ASSIGN_OR_RETURN(std::string text, io::ReadTextFile(path));
  return ParseRigYaml(text, path);
}

StatusOr<std::vector<CameraInfo>> ReadRigCamerasYaml(const std::string& path) {
  PLUMB_ASSIGN_OR_RETURN(std::string text, io::ReadTextFile(path));
  PLUMB_ASSIGN_OR_RETURN(Rig rig, ParseRig(text, path, /*require_string=*/false));
  return rig.cameras;
}

std::string RigToYaml(const Rig& rig) {
  std::ostringstream out;
  out << "string:\n  bead_distances_m: [";
  for (size_t k = 0; k < rig.string.bead_distances_m.size(); ++k) {
    out << (k ? ", " : "") << io::FormatDouble(rig.string.bead_distances_m[k]);
  }
  out << "]\n";
  if (rig.string.motion == StringMotion::kFree) out << "  motion: free\n";
  if (!rig.string.hanging_motions.empty()) {
    out << "  hangings:\n";
    for (StringMotion m : rig.string.hanging_motions) {
      out << "    - motion: " << StringMotionName(m) << "\n";
    }
  }
  out << "cameras:\n";
  for (const CameraInfo& c : rig.cameras) {
    out << "  - id: " << io::YamlDoubleQuoted(c.id) << "\n    image_size: [" << c.width << ", "
        << c.height << "]\n";
    if (c.shutter == Shutter::kRolling) out << "    shutter: rolling\n";
    if (c.LineDelayGiven()) {
      out << "    line_delay_ns: " << io::FormatDouble(c.line_delay_ns) << "\n";
    }
  }
  return out.str();
}

Status WriteRigYaml(const std::string& path, const Rig& rig) {
  return io::WriteTextFile(path, RigToYaml(rig));
}

}  // namespace plumb
