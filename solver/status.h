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

namespace internal {
// Prints "StatusOr::value() on an error: <status>" to stderr and aborts. Reading the value of an
// error is a programmer bug (check ok() first, or use PLUMB_ASSIGN_OR_RETURN), so it stops the
// program loudly in every build type instead of reading an empty optional.
[[noreturn]] void DieOfStatusOrValueOnError(const Status& status);
}  // namespace internal

// A value or the Status that explains why there is none. value(), * and -> on an error abort
// with the status message (see internal::DieOfStatusOrValueOnError).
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
    CheckHasValue();
    return *value_;
  }
  const T& value() const& {
    CheckHasValue();
    return *value_;
  }
  T&& value() && {
    CheckHasValue();
    return std::move(*value_);
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  void CheckHasValue() const {
    if (!value_.has_value()) internal::DieOfStatusOrValueOnError(status_);
  }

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

// PLUMB_ASSIGN_OR_RETURN(lhs, expr): evaluates `expr` (a StatusOr<T>) once; when it holds an
// error, returns that Status from the enclosing function (which returns Status or any
// StatusOr<U>); else moves the value into `lhs`, which is a new variable (`auto x`, `Foo x`,
// `const Foo& x`: a reference binds to the value kept alive in a hidden temporary until the end
// of the scope) or an existing one (`x`, `member_`, `*out`).
//   PLUMB_ASSIGN_OR_RETURN(std::string text, io::ReadTextFile(path));
// PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(lhs, expr, context) returns status.WithContext(context)
// instead; `context` (a std::string) is evaluated only on the error path.
// Both expand to several statements: use them as statements of a block, not as the body of an
// unbraced if/for. `lhs` must not contain an unparenthesized comma (name a type alias instead).
#define PLUMB_ASSIGN_OR_RETURN(lhs, expr) \
  PLUMB_ASSIGN_OR_RETURN_IMPL_(PLUMB_STATUS_CONCAT_(plumb_statusor_, __LINE__), lhs, expr)
#define PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(lhs, expr, context)                                   \
  PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT_IMPL_(PLUMB_STATUS_CONCAT_(plumb_statusor_, __LINE__), lhs, \
                                            expr, context)

// Implementation details of the macros above. `statusor` names a variable and `lhs` is a
// declaration: neither can be parenthesized.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define PLUMB_STATUS_CONCAT_INNER_(a, b) a##b
#define PLUMB_STATUS_CONCAT_(a, b) PLUMB_STATUS_CONCAT_INNER_(a, b)
#define PLUMB_ASSIGN_OR_RETURN_IMPL_(statusor, lhs, expr) \
  auto statusor = (expr);                                 \
  if (!statusor.ok()) return statusor.status();           \
  lhs = std::move(statusor).value()
#define PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT_IMPL_(statusor, lhs, expr, context) \
  auto statusor = (expr);                                                       \
  if (!statusor.ok()) return statusor.status().WithContext(context);            \
  lhs = std::move(statusor).value()
// NOLINTEND(bugprone-macro-parentheses)
