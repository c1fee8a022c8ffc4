// SPDX-License-Identifier: Apache-2.0
// Tests of the shared text helpers: CSV lines, natural file order, strict number parsing.
#include "solver/io/text_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace plumb::io {
namespace {

std::vector<std::string> Split(std::string_view line) {
  std::vector<std::string> fields;
  std::string error;
  EXPECT_TRUE(SplitCsvLine(line, &fields, &error)) << line << ": " << error;
  return fields;
}

TEST(TextFile, CsvFieldsAreTrimmedAndKeepTheirEmptyOnes) {
  using V = std::vector<std::string>;
  EXPECT_EQ(Split("a,b,c"), (V{"a", "b", "c"}));
  EXPECT_EQ(Split(" a , b\t,c "), (V{"a", "b", "c"}));
  EXPECT_EQ(Split("a,,b"), (V{"a", "", "b"}));
  EXPECT_EQ(Split("a,"), (V{"a", ""}));
  EXPECT_EQ(Split(""), (V{""}));
}

TEST(TextFile, CsvQuotesFollowRfc4180WithinALine) {
  using V = std::vector<std::string>;
  EXPECT_EQ(Split("\"a,b\",c"), (V{"a,b", "c"}));
  EXPECT_EQ(Split("\"say \"\"hi\"\"\" , x"), (V{"say \"hi\"", "x"}));
  EXPECT_EQ(Split(" \" padded \" ,y"), (V{" padded ", "y"}));
  std::vector<std::string> fields;
  std::string error;
  EXPECT_FALSE(SplitCsvLine("\"open,b", &fields, &error));
  EXPECT_EQ(error, "unterminated quoted field");
  EXPECT_FALSE(SplitCsvLine("\"a\"b,c", &fields, &error));
  EXPECT_EQ(error, "unexpected text after a quoted field");
}

TEST(TextFile, NaturalOrderComparesNumbersAsNumbers) {
  EXPECT_TRUE(NaturalLess("frame2.png", "frame10.png"));
  EXPECT_FALSE(NaturalLess("frame10.png", "frame2.png"));
  EXPECT_TRUE(NaturalLess("a.png", "b.png"));
  EXPECT_TRUE(NaturalLess("cam1_0009", "cam1_0010"));
  EXPECT_TRUE(NaturalLess("x01", "x1"));
  EXPECT_FALSE(NaturalLess("x1", "x01"));
  EXPECT_FALSE(NaturalLess("same", "same"));
}

TEST(TextFile, LowerCaseAndJoin) {
  EXPECT_EQ(AsciiLower("Time_NS.PNG"), "time_ns.png");
  EXPECT_EQ(AsciiLower("\xC3\x89t\xC3\xA9"), "\xC3\x89t\xC3\xA9");  // Non-ASCII bytes unchanged.
  EXPECT_EQ(Join({"none", "huber", "cauchy"}, ", "), "none, huber, cauchy");
  EXPECT_EQ(Join({"one"}, ", "), "one");
  EXPECT_EQ(Join({}, ", "), "");
}

TEST(TextFile, IntegersAreStrictAndExact) {
  int64_t v = 0;
  ASSERT_TRUE(ParseInt64("1700000000123456789", &v));
  EXPECT_EQ(v, 1700000000123456789);  // Beyond double precision: parsed as an integer.
  ASSERT_TRUE(ParseInt64("-42", &v));
  EXPECT_EQ(v, -42);
  ASSERT_TRUE(ParseInt64("+7", &v));
  EXPECT_EQ(v, 7);
  ASSERT_TRUE(ParseInt64("1e3", &v));  // An integral floating-point spelling.
  EXPECT_EQ(v, 1000);
  for (const char* bad : {"", "+", "1.5", "12x", " 5", "5 ", "0x10", "nan", "1e30"}) {
    EXPECT_FALSE(ParseInt64(bad, &v)) << "'" << bad << "'";
  }
  int i = 0;
  EXPECT_FALSE(ParseInt("3000000000", &i));
  ASSERT_TRUE(ParseInt("-2147483648", &i));
  EXPECT_EQ(i, std::numeric_limits<int>::min());
}

TEST(TextFile, DoublesAreStrictAndLocaleIndependent) {
  double d = 0.0;
  ASSERT_TRUE(ParseDouble("0.25", &d));
  EXPECT_EQ(d, 0.25);
  ASSERT_TRUE(ParseDouble("+1e-3", &d));
  EXPECT_EQ(d, 1e-3);
  ASSERT_TRUE(ParseDouble("inf", &d));
  EXPECT_TRUE(std::isinf(d));
  ASSERT_TRUE(ParseDouble("1e999", &d));  // Too large: +inf for the caller to refuse.
  EXPECT_TRUE(std::isinf(d));
  for (const char* bad : {"", "0,5", "1.0.0", " 1", "abc"}) {
    EXPECT_FALSE(ParseDouble(bad, &d)) << "'" << bad << "'";
  }
  EXPECT_EQ(FormatDouble(0.1), "0.1");
  ASSERT_TRUE(ParseDouble(FormatDouble(1.0 / 3.0), &d));
  EXPECT_EQ(d, 1.0 / 3.0);
}

}  // namespace
}  // namespace plumb::io
