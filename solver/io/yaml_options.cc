// SPDX-License-Identifier: Apache-2.0
// The YAML tree (from yaml-cpp), the typed reads of a value and the key policy of the tables.
#include "solver/io/yaml_options.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>

#include "solver/io/text_file.h"

namespace plumb::io {
namespace {

int LineOf(const YAML::Mark& mark) { return mark.is_null() ? 0 : mark.line + 1; }

std::string Located(const std::string& source, int line) {
  if (line <= 0) return source;
  return source + ":" + std::to_string(line);
}

// yaml-cpp nodes into YamlNodes, counting nodes (aliases expand) and depth.
class Converter {
 public:
  explicit Converter(const std::string& source) : source_(source) {}

  Status Convert(const YAML::Node& in, int depth, YamlNode* out) {
    out->line = LineOf(in.Mark());
    if (++count_ > kMaxYamlNodes) {
      return InvalidArgument(Located(source_, out->line) + ": not valid YAML: more than " +
                             std::to_string(kMaxYamlNodes) + " nodes (after expanding aliases)");
    }
    if (depth > kMaxYamlDepth) {
      return InvalidArgument(Located(source_, out->line) + ": not valid YAML: nested deeper than " +
                             std::to_string(kMaxYamlDepth) + " levels");
    }
    switch (in.Type()) {
      case YAML::NodeType::Scalar:
        out->kind = YamlNode::Kind::kScalar;
        out->text = in.Scalar();
        return Status::Ok();
      case YAML::NodeType::Sequence:
        out->kind = YamlNode::Kind::kList;
        for (const YAML::Node& item : in) {
          out->children.emplace_back();
          PLUMB_RETURN_IF_ERROR(Convert(item, depth + 1, &out->children.back()));
          if (out->children.back().line == 0) out->children.back().line = out->line;
        }
        return Status::Ok();
      case YAML::NodeType::Map:
        out->kind = YamlNode::Kind::kMap;
        for (const auto& kv : in) {
          YamlNode child;
          PLUMB_RETURN_IF_ERROR(Convert(kv.second, depth + 1, &child));
          child.key_line = LineOf(kv.first.Mark());
          if (child.line == 0) child.line = child.key_line;
          if (kv.first.IsScalar()) {
            child.key = kv.first.Scalar();
          } else {
            YamlNode key;
            key.kind = kv.first.IsSequence() ? YamlNode::Kind::kList
                       : kv.first.IsMap()    ? YamlNode::Kind::kMap
                                             : YamlNode::Kind::kNull;
            child.key = "(" + key.Describe() + " as a key)";
          }
          out->children.push_back(std::move(child));
        }
        return Status::Ok();
      default:
        out->kind = YamlNode::Kind::kNull;
        return Status::Ok();
    }
  }

 private:
  const std::string& source_;
  int count_ = 0;
};

bool IsPlainSafe(const std::string& text) {
  if (text.empty()) return false;
  for (char c : text) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '.' || c == '/' || c == '-' || c == '+';
    if (!ok) return false;
  }
  double number = 0.0;
  const char first = text.front();
  if ((first == '-' || first == '+') && !ParseDouble(text, &number)) return false;
  static const std::set<std::string> kRetyped = {"true", "false", "yes", "no",  "on",
                                                 "off",  "y",     "n",   "null"};
  return kRetyped.count(AsciiLower(text)) == 0;
}

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

// "<source>:<line>: " of a key, "" for a key=value map without a source.
std::string KeyWhere(const YamlValue& map, const YamlNode& child) {
  const std::string where = Located(map.source(), child.key_line > 0 ? child.key_line : child.line);
  return where.empty() ? where : where + ": ";
}

}  // namespace

const YamlNode* YamlNode::Find(const std::string& name) const {
  if (!IsMap()) return nullptr;
  for (const YamlNode& child : children) {
    if (child.key == name) return &child;
  }
  return nullptr;
}

std::string YamlNode::Describe() const {
  switch (kind) {
    case Kind::kScalar:
      return "'" + text + "'";
    case Kind::kList:
      return "a list";
    case Kind::kMap:
      return "a mapping";
    case Kind::kNull:
      break;
  }
  return "nothing";
}

StatusOr<YamlNode> ParseYaml(const std::string& text, const std::string& source) {
  YamlNode root;
  try {
    const YAML::Node doc = YAML::Load(text);
    PLUMB_RETURN_IF_ERROR(Converter(source).Convert(doc, 0, &root));
  } catch (const YAML::Exception& e) {
    return InvalidArgument(Located(source, LineOf(e.mark)) + ": not valid YAML: " + e.msg);
  }
  return root;
}

YamlNode YamlMapOf(const std::map<std::string, std::string>& values) {
  YamlNode map;
  map.kind = YamlNode::Kind::kMap;
  for (const auto& [key, value] : values) {
    YamlNode child;
    child.kind = YamlNode::Kind::kScalar;
    child.key = key;
    child.text = value;
    map.children.push_back(std::move(child));
  }
  return map;
}

std::string YamlQuote(const std::string& text) {
  return IsPlainSafe(text) ? text : YamlDoubleQuoted(text);
}

std::string YamlDoubleQuoted(const std::string& text) {
  YAML::Emitter out;
  out << YAML::DoubleQuoted << text;
  return out.c_str();
}

std::string NearestKey(const std::string& key, const std::vector<std::string>& keys) {
  const std::string lower = AsciiLower(key);
  const size_t limit = 1 + key.size() / 4;
  std::string best;
  size_t best_distance = limit + 1;
  for (const std::string& k : keys) {
    const size_t d = EditDistance(lower, AsciiLower(k));
    if (d < best_distance) {
      best_distance = d;
      best = k;
    }
  }
  return best;
}

std::string IntRange::Expected() const {
  // The limits of the field's type (IntRange of an int field is clipped to int) are no bound to
  // name: "an integer", not "an integer in -2147483648..2147483647".
  const bool no_lo =
      lo == std::numeric_limits<int64_t>::min() || lo == std::numeric_limits<int32_t>::min();
  const bool no_hi = hi == std::numeric_limits<int64_t>::max() ||
                     hi == std::numeric_limits<int32_t>::max() ||
                     hi == std::numeric_limits<uint32_t>::max();
  if (no_lo && no_hi) return "an integer";
  if (no_hi) {
    if (lo == 1) return "a positive integer";
    if (lo == 0) return "a non-negative integer";
    return "an integer >= " + std::to_string(lo);
  }
  if (no_lo) return "an integer <= " + std::to_string(hi);
  return "an integer in " + std::to_string(lo) + ".." + std::to_string(hi);
}

bool Range::Contains(double v) const {
  const bool above = lo_open ? v > lo : v >= lo;
  const bool below = hi_open ? v < hi : v <= hi;
  return above && below;
}

std::string Range::Describe() const {
  const bool has_lo = std::isfinite(lo);
  const bool has_hi = std::isfinite(hi);
  if (has_lo && has_hi) {
    return std::string("in ") + (lo_open ? "(" : "[") + FormatDouble(lo) + ", " + FormatDouble(hi) +
           (hi_open ? ")" : "]");
  }
  if (has_lo) return (lo_open ? "> " : ">= ") + FormatDouble(lo);
  if (has_hi) return (hi_open ? "< " : "<= ") + FormatDouble(hi);
  return "";
}

std::string ListSize::Describe(const std::string& items) const {
  const std::string of = items.empty() ? "" : " of " + items;
  if (min == max) {
    return "a list of " + std::to_string(min) + (items.empty() ? " items" : " " + items);
  }
  if (min == 1) return "a non-empty list" + of;
  if (min > 1) {
    return "a list of at least " + std::to_string(min) + (items.empty() ? " items" : " " + items);
  }
  return "a list" + of;
}

YamlValue::YamlValue(const YamlNode& node, std::string source, std::string path)
    : node_(&node), source_(std::move(source)), path_(std::move(path)) {}

std::string YamlValue::Where() const {
  return Located(source_, node_->line > 0 ? node_->line : node_->key_line);
}

YamlValue YamlValue::Entry(const YamlNode& child) const {
  return YamlValue(child, source_, PathOf(child.key));
}

YamlValue YamlValue::Item(size_t index) const {
  return YamlValue(node_->children[index], source_, path_ + "[" + std::to_string(index) + "]");
}

std::vector<YamlValue> YamlValue::Items() const {
  std::vector<YamlValue> items;
  for (size_t i = 0; i < node_->children.size(); ++i) items.push_back(Item(i));
  return items;
}

std::string YamlValue::PathOf(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

Status YamlValue::Error(const std::string& problem) const {
  const std::string where = Where();
  const std::string body = path_.empty() ? problem : path_ + " " + problem;
  return InvalidArgument(where.empty() ? body : where + ": " + body);
}

Status YamlValue::Context(const Status& status) const {
  const std::string where = Where();
  const std::string body = path_.empty() ? status.message() : path_ + ": " + status.message();
  return Status(status.code(), where.empty() ? body : where + ": " + body);
}

StatusOr<std::string> YamlValue::Text(TextLength length) const {
  if (!node_->IsScalar()) return Error("must be a string, got " + node_->Describe());
  const size_t n = node_->text.size();
  if (n < length.min || n > length.max) {
    if (length.max == std::numeric_limits<size_t>::max()) {
      return Error(length.min == 1 ? std::string("must not be empty")
                                   : "must be at least " + std::to_string(length.min) +
                                         " characters, got " + node_->Describe());
    }
    return Error("must be " + std::to_string(length.min) + " to " + std::to_string(length.max) +
                 " characters, got " + node_->Describe());
  }
  return node_->text;
}

StatusOr<bool> YamlValue::Bool() const {
  if (node_->IsScalar()) {
    const std::string word = AsciiLower(Trim(node_->text));
    if (word == "true" || word == "yes" || word == "on" || word == "y" || word == "1") return true;
    if (word == "false" || word == "no" || word == "off" || word == "n" || word == "0") {
      return false;
    }
  }
  return Error("must be true or false, got " + node_->Describe());
}

StatusOr<int64_t> YamlValue::Integer(IntRange range) const {
  int64_t v = 0;
  if (!node_->IsScalar() || !ParseInt64(Trim(node_->text), &v)) {
    return Error("must be " + range.Expected() + ", got " + node_->Describe());
  }
  if (v < range.lo || v > range.hi) {
    const bool both = range.lo != std::numeric_limits<int64_t>::min() &&
                      range.hi != std::numeric_limits<int64_t>::max();
    const std::string expected =
        both ? "in " + std::to_string(range.lo) + ".." + std::to_string(range.hi)
             : range.Expected();
    return Error("must be " + expected + ", got " + std::string(Trim(node_->text)));
  }
  return v;
}

StatusOr<double> YamlValue::Number(Range range) const {
  double v = 0.0;
  if (!node_->IsScalar() || !ParseDouble(Trim(node_->text), &v)) {
    return Error("must be a number, got " + node_->Describe());
  }
  if (!std::isfinite(v)) return Error("must be finite, got " + node_->Describe());
  if (!range.Contains(v)) {
    return Error("must be " + range.Describe() + ", got " + std::string(Trim(node_->text)));
  }
  return v;
}

StatusOr<std::vector<double>> YamlValue::Numbers(ListSize size, Range range) const {
  PLUMB_RETURN_IF_ERROR(ExpectList(size, "numbers"));
  std::vector<double> values;
  for (const YamlValue& item : Items()) {
    PLUMB_ASSIGN_OR_RETURN(const double v, item.Number(range));
    values.push_back(v);
  }
  return values;
}

StatusOr<std::pair<double, double>> YamlValue::Interval(Range range) const {
  PLUMB_ASSIGN_OR_RETURN(const std::vector<double> x, Numbers(ListSize::Exactly(2), range));
  if (x[1] < x[0]) {
    return Error("must be [min, max] with min <= max, got " + internal::FormatNumbers(x));
  }
  return std::make_pair(x[0], x[1]);
}

StatusOr<std::pair<int, int>> YamlValue::ImageSize(IntRange side, int64_t max_pixels) const {
  side.lo = std::max<int64_t>(side.lo, std::numeric_limits<int>::min());
  side.hi = std::min<int64_t>(side.hi, std::numeric_limits<int>::max());
  const char* names[2] = {"width", "height"};
  const YamlNode* nodes[2] = {nullptr, nullptr};
  std::string paths[2];
  if (node_->IsList() && node_->children.size() == 2) {
    for (int i = 0; i < 2; ++i) {
      nodes[i] = &node_->children[static_cast<size_t>(i)];
      paths[i] = path_ + "[" + std::to_string(i) + "] (" + names[i] + ")";
    }
  } else if (node_->IsMap()) {
    // A mapping follows the tables' rules: an unknown key is named with the nearest valid one.
    PLUMB_RETURN_IF_ERROR(internal::CheckKeys(*this, {"width", "height"}, "key"));
    for (int i = 0; i < 2; ++i) {
      nodes[i] = node_->Find(names[i]);
      if (nodes[i] == nullptr) return internal::MissingKey(*this, names[i], "key");
      paths[i] = PathOf(names[i]);
    }
  } else {
    const std::string got =
        node_->IsList() ? "a list of " + std::to_string(node_->children.size()) : node_->Describe();
    return Error("must be [width, height] in pixels (or {width: W, height: H}), got " + got);
  }
  int64_t size[2] = {0, 0};
  for (int i = 0; i < 2; ++i) {
    PLUMB_ASSIGN_OR_RETURN(size[i], YamlValue(*nodes[i], source_, paths[i]).Integer(side));
  }
  if (max_pixels > 0 && size[0] * size[1] > max_pixels) {
    return Error("must be at most " + FormatDouble(static_cast<double>(max_pixels) / 1e6) +
                 " megapixels, got [" + std::to_string(size[0]) + ", " + std::to_string(size[1]) +
                 "]");
  }
  return std::make_pair(static_cast<int>(size[0]), static_cast<int>(size[1]));
}

Status YamlValue::ExpectMap() const {
  if (node_->IsMap()) return Status::Ok();
  return Error("must be a mapping, got " + node_->Describe());
}

Status YamlValue::ExpectList(ListSize size, const std::string& items) const {
  if (node_->IsList() && size.Contains(node_->children.size())) return Status::Ok();
  const std::string got =
      node_->IsList() ? "a list of " + std::to_string(node_->children.size()) : node_->Describe();
  return Error("must be " + size.Describe(items) + ", got " + got);
}

Status ReadStrings(const YamlValue& map, bool allow_lists,
                   std::map<std::string, std::string>* out) {
  PLUMB_RETURN_IF_ERROR(map.ExpectMap());
  std::map<std::string, std::string> values;
  for (const YamlNode& child : map.node().children) {
    const YamlValue value = map.Entry(child);
    std::string text;
    if (child.IsScalar()) {
      text = child.text;
    } else if (allow_lists && child.IsList()) {
      for (const YamlValue& item : value.Items()) {
        if (!item.node().IsScalar()) {
          return item.Error("must be a single value, got " + item.node().Describe());
        }
        text += (text.empty() ? "" : ",") + item.node().text;
      }
    } else {
      return value.Error("must be a single value (string or number), got " + child.Describe());
    }
    if (!values.emplace(child.key, text).second) {
      return InvalidArgument(KeyWhere(map, child) + "key '" + value.path() + "' appears twice");
    }
  }
  *out = std::move(values);
  return Status::Ok();
}

void RenderStrings(const std::map<std::string, std::string>& values, int indent, std::string* out) {
  if (values.empty()) {
    *out += " {}\n";
    return;
  }
  *out += "\n";
  for (const auto& [key, value] : values) {
    *out += internal::Indent(indent) + YamlQuote(key) + ": " + YamlQuote(value) + "\n";
  }
}

namespace internal {

Status CheckKeys(const YamlValue& map, const std::vector<std::string>& known,
                 const std::string& noun) {
  std::set<std::string> seen;
  for (const YamlNode& child : map.node().children) {
    const std::string path = map.PathOf(child.key);
    if (std::find(known.begin(), known.end(), child.key) == known.end()) {
      const std::string nearest = NearestKey(child.key, known);
      std::string hint;
      if (!nearest.empty()) {
        hint = " (did you mean '" + nearest + "'?)";
      } else if (known.empty()) {
        hint = " (there are none)";
      } else {
        hint = " (expected one of: " + Join(known, ", ") + ")";
      }
      return InvalidArgument(KeyWhere(map, child) + "unknown " + noun + " '" + path + "'" + hint);
    }
    if (!seen.insert(child.key).second) {
      return InvalidArgument(KeyWhere(map, child) + noun + " '" + path + "' appears twice");
    }
  }
  return Status::Ok();
}

Status MissingKey(const YamlValue& map, const std::string& key, const std::string& noun) {
  const std::string where = map.Where();
  const std::string body = "missing required " + noun + " '" + map.PathOf(key) + "'";
  return InvalidArgument(where.empty() ? body : where + ": " + body);
}

void RenderComment(const std::string& help, const std::string& default_value, int indent,
                   std::string* out) {
  constexpr size_t kWidth = 100;
  std::string text = help;
  if (!default_value.empty()) text += " [default: " + default_value + "]";
  const std::string lead = Indent(indent) + "# ";
  std::string line = lead;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find(' ', start);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(start, end - start);
    if (line.size() > lead.size() && line.size() + 1 + word.size() > kWidth) {
      *out += line + "\n";
      line = lead;
    }
    line += (line.size() > lead.size() ? " " : "") + word;
    start = end + 1;
  }
  if (line.size() > lead.size()) *out += line + "\n";
}

std::string Indent(int n) { return std::string(static_cast<size_t>(std::max(n, 0)), ' '); }

std::string FormatScalar(const std::string& v) { return YamlQuote(v); }
std::string FormatScalar(double v) { return FormatDouble(v); }
std::string FormatScalar(bool v) { return v ? "true" : "false"; }

std::string FormatNumbers(const std::vector<double>& v) {
  if (v.empty()) return "";
  std::string text = "[";
  for (size_t i = 0; i < v.size(); ++i) text += (i ? ", " : "") + FormatDouble(v[i]);
  return text + "]";
}

}  // namespace internal
}  // namespace plumb::io
