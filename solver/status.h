// SPDX-License-Identifier: Apache-2.0
// Status and StatusOr: how every recoverable failure (bad input, degenerate data, missing device)
// is returned to the caller with a message a user can act on.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>

namespace plumb {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // Malformed input: a file, a config key, a message field.
  kNotFound,            // A file, camera or device that does not exist.
  kFailedPrecondition,  // Valid input on which the method cannot work (degenerate motion, ...).
  kOutOfRange,          // An index or value outside its allowed range.
  kUnavailable,         // A device or peer that stopped answering or vanished.
  kDeadlineExceeded,    // A timeout expired (e.g. no frame within the wait).
  kUnimplemented,       // An operation the backend or device does not offer.
  kIoError,             // The operating system refused a read or a write.
  kNotConverged,        // An optimizer ended without meeting its convergence criteria.
  kInternal,            // A bug: an invariant did not hold.
};

const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "invalid argument: <message>", or "ok".
  std::string ToString() const;

  // Returns a copy whose message is "<context>: <message>" (for adding a file name, a key, ...).
  Status WithContext(const std::string& context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) {
  return Status(StatusCode::kInvalidArgument, std::move(m));
}
inline Status NotFound(std::string m) { return Status(StatusCode::kNotFound, std::move(m)); }
inline Status FailedPrecondition(std::string m) {
  return Status(StatusCode::kFailedPrecondition, std::move(m));
}
inline Status OutOfRange(std::string m) { return Status(StatusCode::kOutOfRange, std::move(m)); }
inline Status Unavailable(std::string m) { return Status(StatusCode::kUnavailable, std::move(m)); }
inline Status DeadlineExceeded(std::string m) {
  return Status(StatusCode::kDeadlineExceeded, std::move(m));
}
inline Status Unimplemented(std::string m) {
  return Status(StatusCode::kUnimplemented, std::move(m));
}
inline Status IoError(std::string m) { return Status(StatusCode::kIoError, std::move(m)); }
inline Status NotConverged(std::string m) {
  return Status(StatusCode::kNotConverged, std::move(m));
}
inline Status Internal(std::string m) { return Status(StatusCode::kInternal, std::move(m)); }

// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(T value) : value_(std::move(value)) {}         // NOLINT: implicit by design.
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT: implicit by design.
    assert(!status_.ok() && "StatusOr built from an ok Status without a value");
    if (status_.ok()) status_ = Internal("StatusOr built from an ok Status without a value");
  }

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }

  T& value() & {
    assert(ok());
    return *value_;
  }
  const T& value() const& {
    assert(ok());
    return *value_;
  }
  T&& value() && {
    assert(ok());
    return std::move(*value_);
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace plumb

// Returns the status from the enclosing function when it is not ok.
#define PLUMB_RETURN_IF_ERROR(expr)                \
  do {                                             \
    ::plumb::Status plumb_status_ = (expr);        \
    if (!plumb_status_.ok()) return plumb_status_; \
  } while (false)
