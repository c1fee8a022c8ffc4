// SPDX-License-Identifier: Apache-2.0
// Distinct id types, so that a camera index can never be passed where an instant id is expected.
#pragma once

#include <cstdint>
#include <functional>
#include <ostream>

namespace plumb {

template <typename Tag, typename Rep>
class StrongId {
 public:
  using ValueType = Rep;
  constexpr StrongId() = default;
  constexpr explicit StrongId(Rep value) : value_(value) {}
  constexpr Rep value() const { return value_; }

  friend constexpr bool operator==(StrongId a, StrongId b) { return a.value_ == b.value_; }
  friend constexpr bool operator!=(StrongId a, StrongId b) { return a.value_ != b.value_; }
  friend constexpr bool operator<(StrongId a, StrongId b) { return a.value_ < b.value_; }
  friend constexpr bool operator<=(StrongId a, StrongId b) { return a.value_ <= b.value_; }
  friend constexpr bool operator>(StrongId a, StrongId b) { return a.value_ > b.value_; }
  friend constexpr bool operator>=(StrongId a, StrongId b) { return a.value_ >= b.value_; }
  friend std::ostream& operator<<(std::ostream& os, StrongId id) { return os << id.value_; }

 private:
  Rep value_{};
};

// Dense index of a camera in a Rig (0 .. cameras.size()-1). The user-facing camera name is the
// string CameraInfo::id.
using CameraIndex = StrongId<struct CameraIndexTag, int>;
// One moment observed by one or more cameras (a synchronized frame group); any int64 value.
using InstantId = StrongId<struct InstantIdTag, int64_t>;
// One placement of the fixed point of the string.
using HangingId = StrongId<struct HangingIdTag, int>;

}  // namespace plumb

namespace std {
template <typename Tag, typename Rep>
struct hash<plumb::StrongId<Tag, Rep>> {
  size_t operator()(plumb::StrongId<Tag, Rep> id) const noexcept {
    return std::hash<Rep>()(id.value());
  }
};
}  // namespace std
