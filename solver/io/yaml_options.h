// SPDX-License-Identifier: Apache-2.0
// The one reader of options in plumb: YAML files (RIG.yaml, plumbd.yaml, the synthetic room, the
// `tracker:` section) and the key=value maps of the capture backends, each read through a table
// of keys {key, reader, help, default} with one policy:
//
//   - an unknown key is an error naming it and the nearest valid key:
//       rig.yaml:3: unknown key 'string.bead_distance_m' (did you mean 'bead_distances_m'?)
//     (or, when no key is near, the list of the valid ones); a key given twice is an error;
//   - a missing required key: "rig.yaml:5: missing required key 'cameras[0].image_size'";
//   - a value of the wrong type or out of its range names the file, the line and the key path:
//       room.yaml:3: cameras.count must be in 1..256, got 0
//   - an absent or null (`key:`, `~`) optional key keeps the default of the struct.
//
// A table is built once (a function-local static) and read many times:
//
//   const io::OptionTable<Collection>& CollectionTable() {
//     static const auto* table = &(*new io::OptionTable<Collection>())
//         .Int("min_beads", &Collection::min_beads, io::IntRange::Closed(1, 1000),
//              "an observation with fewer identified beads is not kept")
//         .Bool("auto_solve", &Collection::auto_solve, "solve when the targets are reached");
//     return *table;
//   }
//
// A field is a member pointer (&T::x) or a generic lambda returning a pointer to it
// ([](auto* o) { return &o->score.polarity; }, called with T* to write and const T* to render).
// Every table also gives its keys' help and defaults (Help()) and renders values as commented
// YAML (Render()) that reads back to the same values: `plumbd --print-default-config`.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "solver/io/text_file.h"
#include "solver/status.h"

namespace plumb::io {

// A YAML document as a tree of text, what the tables read: scalars keep their text (the readers
// parse numbers strictly, with solver/io/text_file.h) and every node knows its line.
struct YamlNode {
  enum class Kind { kNull, kScalar, kList, kMap };
  Kind kind = Kind::kNull;
  std::string text;                // kScalar: the scalar's text.
  int line = 0;                    // 1-based line of the node; 0 = unknown (a key=value map).
  std::string key;                 // Under a map: the entry's key (text); else "".
  int key_line = 0;                // The line of that key.
  std::vector<YamlNode> children;  // kList: the items; kMap: the entries, in document order.

  bool IsNull() const { return kind == Kind::kNull; }
  bool IsScalar() const { return kind == Kind::kScalar; }
  bool IsList() const { return kind == Kind::kList; }
  bool IsMap() const { return kind == Kind::kMap; }
  // The first entry of a map with this key, or nullptr.
  const YamlNode* Find(const std::string& key) const;
  // What a message says was found: "'text'", "a list", "a mapping", "nothing".
  std::string Describe() const;
};

// Limits of ParseYaml (aliases are expanded: a small file may name a huge tree).
constexpr int kMaxYamlNodes = 100000;
constexpr int kMaxYamlDepth = 64;

// Parses YAML text (the first document) into a tree; "<source>:<line>: not valid YAML: <why>"
// on a syntax error or beyond the limits. An empty document is a null node.
StatusOr<YamlNode> ParseYaml(const std::string& text, const std::string& source);
// The key=value options of a capture backend (StreamConfig::options, Backend::Initialize) as a
// map of scalars without lines.
YamlNode YamlMapOf(const std::map<std::string, std::string>& values);
// `text` as a YAML scalar that reads back as the same string: plain when it is safe
// (PLUMB_STATUS, /var/lib/plumb), else double-quoted with escapes.
std::string YamlQuote(const std::string& text);
// `text` double-quoted with YAML escapes, always (ids that other YAML readers must not retype).
std::string YamlDoubleQuoted(const std::string& text);
// The valid key nearest to `key` by edit distance (case-insensitive) when it is near enough to
// be a misspelling of it (distance <= 1 + length / 4), else "".
std::string NearestKey(const std::string& key, const std::vector<std::string>& keys);

// Ranges of numbers, for the messages "must be in 1..256" and "must be > 0".
struct IntRange {
  int64_t lo = std::numeric_limits<int64_t>::min();
  int64_t hi = std::numeric_limits<int64_t>::max();
  static IntRange AtLeast(int64_t lo) { return {lo, std::numeric_limits<int64_t>::max()}; }
  static IntRange Closed(int64_t lo, int64_t hi) { return {lo, hi}; }
  // "an integer", "a positive integer", "an integer >= 10", "an integer in 1..256".
  std::string Expected() const;
};
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;  // lo itself is outside.
  bool hi_open = false;
  static Range AtLeast(double lo) { return {lo, std::numeric_limits<double>::infinity()}; }
  static Range Above(double lo) {
    return {lo, std::numeric_limits<double>::infinity(), true, false};
  }
  static Range Closed(double lo, double hi) { return {lo, hi}; }
  static Range AboveUpTo(double lo, double hi) { return {lo, hi, true, false}; }
  bool Contains(double v) const;
  // "in [0, 1]", "in (0, 10000]", "> 0", ">= 0", "" (any finite number).
  std::string Describe() const;
};
// How many items a list holds.
struct ListSize {
  size_t min = 0;
  size_t max = std::numeric_limits<size_t>::max();
  static ListSize Exactly(size_t n) { return {n, n}; }
  static ListSize AtLeast(size_t n) { return {n, std::numeric_limits<size_t>::max()}; }
  bool Contains(size_t n) const { return n >= min && n <= max; }
  // "a list of 3 numbers", "a non-empty list of numbers", "a list of numbers".
  std::string Describe(const std::string& items) const;
};
// Bounds of a text's length, in bytes.
struct TextLength {
  size_t min = 0;
  size_t max = std::numeric_limits<size_t>::max();
};

// The names of a 0 | 1 switch (the capture backends' flags), for OptionTable::Enum.
template <typename V>
std::vector<std::pair<std::string, V>> ZeroOne() {
  return {{"0", static_cast<V>(0)}, {"1", static_cast<V>(1)}};
}

// One value of a document with where it is: its source ("rig.yaml", "camera 'cam0'"), its line
// and its key path ("cameras[0].image_size"). Its typed reads fail with the expected form and what
// was found; every message is "<source>:<line>: <path> <problem>".
class YamlValue {
 public:
  YamlValue(const YamlNode& node, std::string source, std::string path = "");

  const YamlNode& node() const { return *node_; }
  const std::string& source() const { return source_; }
  const std::string& path() const { return path_; }
  // "<source>:<line>", or "<source>" when the line is unknown.
  std::string Where() const;
  // The value under `child` (an entry of this map) or item `index` of this list.
  YamlValue Entry(const YamlNode& child) const;
  YamlValue Item(size_t index) const;
  std::vector<YamlValue> Items() const;
  // The path of a key of this map ("cameras[0]" + "id" = "cameras[0].id").
  std::string PathOf(const std::string& key) const;

  // InvalidArgument "<where>: <path> <problem>" ("must be a list, got 'x'").
  Status Error(const std::string& problem) const;
  // A message of another parser (enum names, Check()) about this value: "<where>: <path>: <msg>",
  // its code kept.
  Status Context(const Status& status) const;

  StatusOr<std::string> Text(TextLength length = {}) const;
  StatusOr<bool> Bool() const;  // true/false, yes/no, on/off, y/n, 1/0 (any case).
  StatusOr<int64_t> Integer(IntRange range = {}) const;
  StatusOr<double> Number(Range range = {}) const;  // Finite, in `range`.
  StatusOr<std::vector<double>> Numbers(ListSize size, Range range = {}) const;
  // [min, max]: two numbers in `range` with min <= max.
  StatusOr<std::pair<double, double>> Interval(Range range = {}) const;
  // An image size, [width, height] or {width: W, height: H}: integers in `side` (clipped to
  // int), width x height at most `max_pixels` (0: no limit). Messages name the side
  // ("image_size[1] (height) must be ...").
  StatusOr<std::pair<int, int>> ImageSize(IntRange side, int64_t max_pixels = 0) const;
  Status ExpectMap() const;
  Status ExpectList(ListSize size, const std::string& items = "") const;

 private:
  const YamlNode* node_;
  std::string source_;
  std::string path_;
};

// One key of a table, for help texts and docs.
struct OptionHelp {
  std::string key;            // Dotted path below the table ("channels.status", "cameras[].id").
  std::string default_value;  // YAML text of the default, "" when it has none.
  std::string help;
};

// The reads and renders of OptionTable::Strings().
Status ReadStrings(const YamlValue& map, bool allow_lists, std::map<std::string, std::string>* out);
void RenderStrings(const std::map<std::string, std::string>& values, int indent, std::string* out);

namespace internal {

// The keys of a map that are not in `known`, or given twice: "<where>: unknown <noun> '<path>'
// (did you mean '<nearest>'?)", or "(expected one of: ...)" when none is near.
Status CheckKeys(const YamlValue& map, const std::vector<std::string>& known,
                 const std::string& noun);
Status MissingKey(const YamlValue& map, const std::string& key, const std::string& noun);
// "# <help> [default: <value>]" lines at `indent`, wrapped at 100 columns.
void RenderComment(const std::string& help, const std::string& default_value, int indent,
                   std::string* out);
std::string Indent(int n);

template <typename F>
auto BindField(F field) {
  if constexpr (std::is_member_object_pointer_v<F>) {
    return [field](auto* o) { return &(o->*field); };
  } else {
    return field;
  }
}
template <typename T, typename F>
using FieldType = std::remove_pointer_t<decltype(BindField(std::declval<F>())(std::declval<T*>()))>;

template <typename V>
struct IsOptional : std::false_type {};
template <typename V>
struct IsOptional<std::optional<V>> : std::true_type {};
template <typename V>
struct Unwrap {
  using type = V;
};
template <typename V>
struct Unwrap<std::optional<V>> {
  using type = V;
};

// YAML text of a value ("" = unset: not rendered).
std::string FormatScalar(const std::string& v);
std::string FormatScalar(double v);
std::string FormatScalar(bool v);
template <typename I, typename = std::enable_if_t<std::is_integral_v<I>>>
std::string FormatScalar(I v) {
  return std::to_string(v);
}
template <typename V>
std::string Format(const V& v) {
  return FormatScalar(v);
}
template <typename V>
std::string Format(const std::optional<V>& v) {
  return v ? FormatScalar(*v) : std::string();
}
std::string FormatNumbers(const std::vector<double>& v);
template <typename V>
void FillVector(const std::vector<double>& values, V* out) {
  for (size_t i = 0; i < values.size(); ++i) {
    (*out)[static_cast<decltype(out->size())>(i)] = values[i];
  }
}
template <typename V>
std::string FormatVector(const V& v) {
  std::vector<double> items;
  for (decltype(v.size()) i = 0; i < v.size(); ++i) items.push_back(v[i]);
  return FormatNumbers(items);
}
template <typename V>
std::string FormatVector(const std::optional<V>& v) {
  return v ? FormatVector(*v) : std::string();
}

// `scaled` (the value of `v` times its scale) as a V: rounded for an integer type, refused when
// V cannot hold it.
template <typename V>
StatusOr<V> ScaledTo(const YamlValue& v, double scaled) {
  const std::string got = ", got " + std::string(Trim(v.node().text));
  if constexpr (std::is_integral_v<V>) {
    // V's range as doubles: [min, 2 * (max / 2 + 1)) is exact for every integer type (the
    // division is an integer one on purpose: max / 2 + 1 is a power of two).
    const double lo = static_cast<double>(std::numeric_limits<V>::min());
    const V half_end = std::numeric_limits<V>::max() / 2 + 1;
    const double end = 2.0 * static_cast<double>(half_end);
    const double rounded = std::round(scaled);
    if (!(rounded >= lo && rounded < end)) return v.Error("is out of range" + got);
    return static_cast<V>(rounded);
  } else {
    if (!std::isfinite(scaled)) return v.Error("is out of range" + got);
    return static_cast<V>(scaled);
  }
}

// The range of integer type I, within `range`.
template <typename I>
IntRange Clip(IntRange range) {
  const auto lo = static_cast<int64_t>(std::numeric_limits<I>::min());
  constexpr int64_t kInt64Max = std::numeric_limits<int64_t>::max();
  const int64_t hi =
      static_cast<uint64_t>(std::numeric_limits<I>::max()) > static_cast<uint64_t>(kInt64Max)
          ? kInt64Max
          : static_cast<int64_t>(std::numeric_limits<I>::max());
  return {std::max(range.lo, lo), std::min(range.hi, hi)};
}

}  // namespace internal

// The keys of one mapping, read into a T. See the top of this file.
template <typename T>
class OptionTable {
 public:
  using ReadFn = std::function<Status(const YamlValue& value, T* out)>;
  using FormatFn = std::function<std::string(const T& values)>;  // YAML text; "" = unset.
  using CheckFn = std::function<Status(const YamlValue& map, T* out)>;

  // `noun` names the keys in messages: "unknown <noun> 'x'" ("key", "aravis option").
  explicit OptionTable(std::string noun = "key") : noun_(std::move(noun)) {}

  // An integer field (int, int64_t, uint64_t, or std::optional of one), within `range`.
  template <typename F>
  OptionTable& Int(const char* key, F field, IntRange range, const char* help) {
    auto get = internal::BindField(field);
    using V = typename internal::Unwrap<internal::FieldType<T, F>>::type;
    static_assert(std::is_integral_v<V> && !std::is_same_v<V, bool>, "Int() needs an integer");
    range = internal::Clip<V>(range);
    return Add(
        key, help,
        [get, range](const YamlValue& v, T* o) -> Status {
          PLUMB_ASSIGN_OR_RETURN(const int64_t x, v.Integer(range));
          *get(o) = static_cast<V>(x);
          return Status::Ok();
        },
        [get](const T& o) { return internal::Format(*get(&o)); });
  }
  // A double field (or std::optional<double>): finite, within `range`.
  template <typename F>
  OptionTable& Number(const char* key, F field, Range range, const char* help) {
    auto get = internal::BindField(field);
    return Add(
        key, help,
        [get, range](const YamlValue& v, T* o) -> Status {
          PLUMB_ASSIGN_OR_RETURN(*get(o), v.Number(range));
          return Status::Ok();
        },
        [get](const T& o) { return internal::Format(*get(&o)); });
  }
  template <typename F>
  OptionTable& Bool(const char* key, F field, const char* help) {
    auto get = internal::BindField(field);
    return Add(
        key, help,
        [get](const YamlValue& v, T* o) -> Status {
          PLUMB_ASSIGN_OR_RETURN(*get(o), v.Bool());
          return Status::Ok();
        },
        [get](const T& o) { return internal::Format(*get(&o)); });
  }
  // A std::string (or std::optional<std::string>) field.
  template <typename F>
  OptionTable& Text(const char* key, F field, TextLength length, const char* help) {
    auto get = internal::BindField(field);
    return Add(
        key, help,
        [get, length](const YamlValue& v, T* o) -> Status {
          PLUMB_ASSIGN_OR_RETURN(*get(o), v.Text(length));
          return Status::Ok();
        },
        [get](const T& o) { return internal::Format(*get(&o)); });
  }
  template <typename F>
  OptionTable& Text(const char* key, F field, const char* help) {
    return Text(key, field, TextLength{}, help);
  }
  // A field of type E (an enum, a bool, a string) named by one of `names`.
  template <typename F, typename E>
  OptionTable& Enum(const char* key, F field, std::vector<std::pair<std::string, E>> names,
                    const char* help) {
    auto get = internal::BindField(field);
    std::string list;
    for (const auto& [name, value] : names) list += (list.empty() ? "" : ", ") + name;
    return Add(
        key, help,
        [get, names, list](const YamlValue& v, T* o) -> Status {
          for (const auto& [name, value] : names) {
            if (v.node().IsScalar() && v.node().text == name) {
              *get(o) = value;
              return Status::Ok();
            }
          }
          return v.Error("must be one of " + list + ", got " + v.node().Describe());
        },
        [get, names](const T& o) {
          for (const auto& [name, value] : names) {
            if (*get(&o) == value) return internal::FormatScalar(name);
          }
          return std::string();
        });
  }
  // A std::string field that must be one of `names`.
  template <typename F>
  OptionTable& Choice(const char* key, F field, const std::vector<std::string>& names,
                      const char* help) {
    std::vector<std::pair<std::string, std::string>> pairs;
    pairs.reserve(names.size());
    for (const std::string& n : names) pairs.emplace_back(n, n);
    return Enum(key, field, std::move(pairs), help);
  }
  // A field with a parser of its own: `parse(text)` (trimmed) gives StatusOr<V> (its message is
  // kept), `name(value)` the text back.
  template <typename F, typename P, typename N>
  OptionTable& Parsed(const char* key, F field, P parse, N name, const char* help) {
    auto get = internal::BindField(field);
    return Add(
        key, help,
        [get, parse](const YamlValue& v, T* o) -> Status {
          PLUMB_ASSIGN_OR_RETURN(const std::string text, v.Text());
          auto parsed = parse(std::string(Trim(text)));
          if (!parsed.ok()) return v.Context(parsed.status());
          *get(o) = *parsed;
          return Status::Ok();
        },
        [get, name](const T& o) -> std::string {
          const auto& value = *get(&o);
          if constexpr (internal::IsOptional<std::decay_t<decltype(value)>>::value) {
            return value ? internal::FormatScalar(std::string(name(*value))) : std::string();
          } else {
            return internal::FormatScalar(std::string(name(value)));
          }
        });
  }
  // A std::vector<double> field: a list of finite numbers in `range`.
  template <typename F>
  OptionTable& Numbers(const char* key, F field, ListSize size, Range range, const char* help) {
    auto get = internal::BindField(field);
    return Add(
        key, help,
        [get, size, range](const YamlValue& v, T* o) -> Status {
          PLUMB_ASSIGN_OR_RETURN(*get(o), v.Numbers(size, range));
          return Status::Ok();
        },
        [get](const T& o) { return internal::FormatNumbers(*get(&o)); });
  }
  // A fixed-size vector field (std::array<double, N>, an Eigen fixed-size vector, or a
  // std::optional of one): a list of exactly its size of finite numbers, each in `range`.
  template <typename F>
  OptionTable& Vector(const char* key, F field, Range range, const char* help) {
    auto get = internal::BindField(field);
    using V = typename internal::Unwrap<internal::FieldType<T, F>>::type;
    return Add(
        key, help,
        [get, range](const YamlValue& v, T* o) -> Status {
          const size_t n = static_cast<size_t>(V{}.size());  // The vector's fixed size.
          PLUMB_ASSIGN_OR_RETURN(const std::vector<double> x,
                                 v.Numbers(ListSize::Exactly(n), range));
          auto* out = get(o);  // Filled in place: GCC cannot tell a temporary Eigen vector is set.
          if constexpr (internal::IsOptional<std::remove_pointer_t<decltype(out)>>::value) {
            internal::FillVector(x, &out->emplace());
          } else {
            internal::FillVector(x, out);
          }
          return Status::Ok();
        },
        [get](const T& o) { return internal::FormatVector(*get(&o)); });
  }
  // A number given in one unit and kept in another (milliseconds in the file, nanoseconds in the
  // struct): the value x, in `range` in the file's unit, is stored as x * scale, rounded (half
  // away from zero) for an integer field. The field: a double, an integer, or std::optional of
  // one; a value whose scaled form the field cannot hold is refused.
  template <typename F>
  OptionTable& Scaled(const char* key, F field, double scale, Range range, const char* help) {
    auto get = internal::BindField(field);
    using V = typename internal::Unwrap<internal::FieldType<T, F>>::type;
    static_assert(std::is_arithmetic_v<V> && !std::is_same_v<V, bool>, "Scaled() needs a number");
    return Add(
        key, help,
        [get, scale, range](const YamlValue& v, T* o) -> Status {
          PLUMB_ASSIGN_OR_RETURN(const double x, v.Number(range));
          PLUMB_ASSIGN_OR_RETURN(*get(o), internal::ScaledTo<V>(v, x * scale));
          return Status::Ok();
        },
        [get, scale](const T& o) -> std::string {
          const auto& value = *get(&o);
          if constexpr (internal::IsOptional<std::decay_t<decltype(value)>>::value) {
            return value ? FormatDouble(static_cast<double>(*value) / scale) : std::string();
          } else {
            return FormatDouble(static_cast<double>(value) / scale);
          }
        });
  }
  // An interval [min, max] into two double fields: two finite numbers in `range`, min <= max.
  template <typename F, typename G>
  OptionTable& Interval(const char* key, F min_field, G max_field, Range range, const char* help) {
    auto get_min = internal::BindField(min_field);
    auto get_max = internal::BindField(max_field);
    return Add(
        key, help,
        [get_min, get_max, range](const YamlValue& v, T* o) -> Status {
          PLUMB_ASSIGN_OR_RETURN(const auto interval, v.Interval(range));
          *get_min(o) = interval.first;
          *get_max(o) = interval.second;
          return Status::Ok();
        },
        [get_min, get_max](const T& o) {
          return internal::FormatNumbers({*get_min(&o), *get_max(&o)});
        });
  }
  // A std::map<std::string, std::string> field: a mapping of single values (a list of single
  // values becomes "a,b,c" with `allow_lists`). Its keys belong to someone else (a backend).
  template <typename F>
  OptionTable& Strings(const char* key, F field, bool allow_lists, const char* help) {
    auto get = internal::BindField(field);
    return AddBlock(
        key, help,
        [get, allow_lists](const YamlValue& v, T* o) {
          return ReadStrings(v, allow_lists, get(o));
        },
        [get](const T& o, int indent, std::string* out) { RenderStrings(*get(&o), indent, out); },
        nullptr);
  }
  // A nested mapping read by `table` into the field (a struct S).
  template <typename F, typename S>
  OptionTable& Section(const char* key, F field, const OptionTable<S>& table, const char* help) {
    auto get = internal::BindField(field);
    const OptionTable<S>* sub = &table;
    return AddBlock(
        key, help, [get, sub](const YamlValue& v, T* o) { return sub->Read(v, get(o)); },
        [get, sub](const T& o, int indent, std::string* out) {
          *out += "\n";
          sub->RenderInto(*get(&o), indent, out);
        },
        [sub](const std::string& prefix, std::vector<OptionHelp>* rows) {
          sub->AppendHelp(prefix + ".", rows);
        });
  }
  // A list of mappings, each read by `table` into a new element (a copy of `prototype(*out)` when
  // given, else E{}) of the std::vector<E> field, which the list replaces.
  template <typename F, typename E>
  OptionTable& List(const char* key, F field, const OptionTable<E>& table, ListSize size,
                    const char* help, std::function<E(const T&)> prototype = nullptr) {
    auto get = internal::BindField(field);
    const OptionTable<E>* item_table = &table;
    return AddBlock(
        key, help,
        [get, item_table, size, prototype](const YamlValue& v, T* o) -> Status {
          PLUMB_RETURN_IF_ERROR(v.ExpectList(size));
          std::vector<E> items;
          for (const YamlValue& item : v.Items()) {
            items.push_back(prototype ? prototype(*o) : E{});
            PLUMB_RETURN_IF_ERROR(item_table->Read(item, &items.back()));
          }
          *get(o) = std::move(items);
          return Status::Ok();
        },
        [get, item_table](const T& o, int indent, std::string* out) {
          const std::vector<E>& items = *get(&o);
          if (items.empty()) {
            *out += " []\n";
            return;
          }
          *out += "\n";
          for (size_t i = 0; i < items.size(); ++i) {
            *out += internal::Indent(indent) + "-\n";
            item_table->RenderInto(items[i], indent + 2, out, /*comments=*/i == 0);
          }
        },
        [item_table](const std::string& prefix, std::vector<OptionHelp>* rows) {
          item_table->AppendHelp(prefix + "[].", rows);
        });
  }
  // Anything else: `read` parses the value, `format` gives its YAML text ("" = unset).
  OptionTable& Custom(const char* key, ReadFn read, FormatFn format, const char* help) {
    return Add(key, help, std::move(read), std::move(format));
  }
  // A key that is valid here but read by someone else (RIG.yaml's `tracker:`).
  OptionTable& Ignored(const char* key, const char* help) {
    return Add(key, help, nullptr, nullptr);
  }
  // The key added last must be given.
  OptionTable& Required() {
    entries_.back().required = true;
    return *this;
  }
  // A rule across keys, run after every key was read (with the map, for its messages).
  OptionTable& Check(CheckFn check) {
    checks_.push_back(std::move(check));
    return *this;
  }

  // Reads the mapping `map` into `out`: first the keys (unknown, twice), then each key in table
  // order (a key may depend on one above it), then the checks. On an error `out` may be partly
  // written: read into a copy when that matters.
  Status Read(const YamlValue& map, T* out) const {
    PLUMB_RETURN_IF_ERROR(map.ExpectMap());
    PLUMB_RETURN_IF_ERROR(internal::CheckKeys(map, Keys(), noun_));
    for (const Entry& e : entries_) {
      const YamlNode* child = map.node().Find(e.key);
      if (child == nullptr || child->IsNull()) {
        if (e.required) return internal::MissingKey(map, e.key, noun_);
        continue;
      }
      if (e.read) PLUMB_RETURN_IF_ERROR(e.read(map.Entry(*child), out));
    }
    for (const CheckFn& check : checks_) PLUMB_RETURN_IF_ERROR(check(map, out));
    return Status::Ok();
  }
  // A whole document: its top level must be a mapping.
  Status ReadRoot(const YamlNode& root, const std::string& source, T* out) const {
    if (!root.IsMap()) {
      return InvalidArgument(source + ": expected a mapping at the top level (keys: " + JoinKeys() +
                             "), got " + root.Describe());
    }
    return Read(YamlValue(root, source), out);
  }
  Status ReadDocument(const std::string& text, const std::string& source, T* out) const {
    PLUMB_ASSIGN_OR_RETURN(const YamlNode root, ParseYaml(text, source));
    return ReadRoot(root, source, out);
  }
  // A key=value map (a capture backend's options); `source` names it ("camera 'cam0'").
  Status ReadMap(const std::map<std::string, std::string>& values, const std::string& source,
                 T* out) const {
    return Read(YamlValue(YamlMapOf(values), source), out);
  }

  const std::string& noun() const { return noun_; }
  std::vector<std::string> Keys() const {
    std::vector<std::string> keys;
    for (const Entry& e : entries_) keys.push_back(e.key);
    return keys;
  }
  std::string JoinKeys() const {
    std::string list;
    for (const Entry& e : entries_) list += (list.empty() ? "" : ", ") + e.key;
    return list;
  }
  // Every key (nested ones dotted) with its default (from T{}) and help.
  std::vector<OptionHelp> Help() const {
    std::vector<OptionHelp> rows;
    AppendHelp("", &rows);
    return rows;
  }
  // `values` as YAML that this table reads back to the same values, each key under a comment
  // with its help and default; unset keys appear as comments only.
  std::string Render(const T& values, int indent = 0) const {
    std::string out;
    RenderInto(values, indent, &out);
    return out;
  }

  // For nested tables.
  void AppendHelp(const std::string& prefix, std::vector<OptionHelp>* rows) const {
    const T defaults{};
    for (const Entry& e : entries_) {
      if (e.nested_help) {
        rows->push_back({prefix + e.key, "", e.help});
        e.nested_help(prefix + e.key, rows);
      } else if (e.read) {
        rows->push_back({prefix + e.key, e.format ? e.format(defaults) : "", e.help});
      }
    }
  }
  void RenderInto(const T& values, int indent, std::string* out, bool comments = true) const {
    const T defaults{};
    const std::string pad = internal::Indent(indent);
    for (const Entry& e : entries_) {
      if (!e.read) continue;  // Ignored keys belong to someone else.
      const std::string default_text = e.format ? e.format(defaults) : "";
      if (comments) internal::RenderComment(e.help, default_text, indent, out);
      if (e.block) {
        *out += pad + e.key + ":";
        e.block(values, indent + 2, out);
        continue;
      }
      const std::string text = e.format ? e.format(values) : "";
      *out += (text.empty() ? pad + "# " + e.key + ":" : pad + e.key + ": " + text) + "\n";
    }
  }

 private:
  using BlockFn = std::function<void(const T& values, int indent, std::string* out)>;
  using HelpFn = std::function<void(const std::string& prefix, std::vector<OptionHelp>* rows)>;
  struct Entry {
    std::string key;
    std::string help;
    bool required = false;
    ReadFn read;         // Null for an ignored key.
    FormatFn format;     // Scalars and flow values.
    BlockFn block;       // Sections, lists and maps: what follows "key:".
    HelpFn nested_help;  // Sections and lists: the keys below.
  };

  OptionTable& Add(const char* key, const char* help, ReadFn read, FormatFn format) {
    entries_.push_back(
        Entry{key, help, false, std::move(read), std::move(format), nullptr, nullptr});
    return *this;
  }
  OptionTable& AddBlock(const char* key, const char* help, ReadFn read, BlockFn block,
                        HelpFn nested_help) {
    entries_.push_back(Entry{key, help, false, std::move(read), nullptr, std::move(block),
                             std::move(nested_help)});
    return *this;
  }

  std::string noun_;
  std::vector<Entry> entries_;
  std::vector<CheckFn> checks_;
};

}  // namespace plumb::io
