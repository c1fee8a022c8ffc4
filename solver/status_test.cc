// SPDX-License-Identifier: Apache-2.0
// Tests of Status/StatusOr and the status macros: errors propagate with their code and message,
// values arrive moved, and reading the value of an error stops the program with the message.
#include "solver/status.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

namespace plumb {
namespace {

StatusOr<int> Half(int x) {
  if (x % 2 != 0) return InvalidArgument(std::to_string(x) + " is odd");
  return x / 2;
}

// Each PLUMB_ASSIGN_OR_RETURN declares its own hidden temporary: several in one scope.
StatusOr<int> Quarter(int x) {
  PLUMB_ASSIGN_OR_RETURN(const int half, Half(x));
  PLUMB_ASSIGN_OR_RETURN(int quarter, Half(half));
  return quarter;
}

Status QuarterInto(int x, int* out) {
  PLUMB_ASSIGN_OR_RETURN(*out, Quarter(x));
  return Status::Ok();
}

Status HalfWithContext(int x, int* out) {
  PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(*out, Half(x), "row " + std::to_string(x));
  return Status::Ok();
}

TEST(StatusMacros, AssignOrReturnGivesTheValueOrTheError) {
  EXPECT_EQ(*Quarter(12), 3);
  const StatusOr<int> odd = Quarter(6);  // 6 -> 3 -> odd.
  ASSERT_FALSE(odd.ok());
  EXPECT_EQ(odd.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(odd.status().message(), "3 is odd");
  int out = -1;
  EXPECT_TRUE(QuarterInto(8, &out).ok());
  EXPECT_EQ(out, 2);
  const Status bad = QuarterInto(5, &out);
  EXPECT_EQ(bad.message(), "5 is odd");
  EXPECT_EQ(out, 2);  // Untouched on error.
}

TEST(StatusMacros, ContextIsAddedOnlyToErrors) {
  int out = 0;
  EXPECT_TRUE(HalfWithContext(4, &out).ok());
  EXPECT_EQ(out, 2);
  const Status s = HalfWithContext(7, &out);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "row 7: 7 is odd");
}

TEST(StatusMacros, ContextIsNotEvaluatedOnSuccess) {
  int evaluations = 0;
  auto context = [&]() {
    ++evaluations;
    return std::string("context");
  };
  auto f = [&](int x) -> Status {
    int out = 0;
    PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(out, Half(x), context());
    return out == x / 2 ? Status::Ok() : Internal("wrong value");
  };
  EXPECT_TRUE(f(2).ok());
  EXPECT_EQ(evaluations, 0);
  EXPECT_FALSE(f(3).ok());
  EXPECT_EQ(evaluations, 1);
}

StatusOr<std::unique_ptr<std::string>> MakeText(bool ok) {
  if (!ok) return NotFound("no text");
  return std::make_unique<std::string>("text");
}

TEST(StatusMacros, MoveOnlyValuesAndReferencesWork) {
  auto f = [](bool ok) -> StatusOr<size_t> {
    PLUMB_ASSIGN_OR_RETURN(std::unique_ptr<std::string> text, MakeText(ok));
    PLUMB_ASSIGN_OR_RETURN(const std::unique_ptr<std::string>& again, MakeText(ok));
    return text->size() + again->size();
  };
  EXPECT_EQ(*f(true), 8u);
  EXPECT_EQ(f(false).status().code(), StatusCode::kNotFound);
}

TEST(StatusMacros, ReturnIfErrorPassesErrorsThrough) {
  auto f = [](int x) -> StatusOr<std::vector<int>> {
    PLUMB_RETURN_IF_ERROR(Half(x).status());
    return std::vector<int>{x};
  };
  EXPECT_TRUE(f(2).ok());
  EXPECT_EQ(f(3).status().message(), "3 is odd");
}

TEST(StatusOrDeathTest, ValueOfAnErrorAbortsWithTheMessage) {
  const StatusOr<int> error = NotFound("calibration.json: no such file");
  EXPECT_DEATH((void)error.value(),
               "StatusOr::value\\(\\) on an error: not found: "
               "calibration.json: no such file");
  EXPECT_DEATH((void)*error, "not found: calibration.json");
  StatusOr<std::string> text = IoError("disk on fire");
  EXPECT_DEATH((void)text->size(), "i/o error: disk on fire");
  EXPECT_DEATH((void)std::move(text).value(), "i/o error: disk on fire");
}

TEST(StatusOr, HoldsAValueOrAnError) {
  StatusOr<std::string> v = std::string("abc");
  ASSERT_TRUE(v.ok());
  EXPECT_TRUE(v.status().ok());
  EXPECT_EQ(v->size(), 3u);
  EXPECT_EQ(std::move(v).value(), "abc");
  const StatusOr<int> e = OutOfRange("index 9");
  EXPECT_FALSE(e.ok());
  EXPECT_EQ(e.status().ToString(), "out of range: index 9");
  EXPECT_EQ(e.status().WithContext("bead").message(), "bead: index 9");
}

}  // namespace
}  // namespace plumb
