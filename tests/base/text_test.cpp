// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/base/text.h"

#include <gtest/gtest.h>

namespace wood3d {
namespace {

TEST(Text, TrimRemovesWhitespaceAtBothEndsOnly) {
  EXPECT_EQ(trim("  a b\t\r\n"), "a b");
  EXPECT_EQ(trim(" \t "), "");
  EXPECT_EQ(trim(""), "");
}

TEST(Text, SplitKeepsEveryFieldTrimmed) {
  const std::vector<std::string_view> f = split(" a, b ,,c,", ',');
  ASSERT_EQ(f.size(), 5u);
  EXPECT_EQ(f[0], "a");
  EXPECT_EQ(f[1], "b");
  EXPECT_EQ(f[2], "");
  EXPECT_EQ(f[3], "c");
  EXPECT_EQ(f[4], "");
  EXPECT_TRUE(split("", ',').empty());
}

TEST(Text, NumbersAreReadWholeOrNotAtAll) {
  EXPECT_EQ(parse_double(" 0.47 "), 0.47);
  EXPECT_EQ(parse_double("-3e2"), -300.0);
  EXPECT_FALSE(parse_double("0.47um"));
  EXPECT_FALSE(parse_double(""));
  EXPECT_FALSE(parse_double("nan"));
  EXPECT_FALSE(parse_double("inf"));
}

TEST(Text, NumberListNeedsExactlyTheCount) {
  const std::optional<std::vector<double>> v = parse_number_list("1, 2.5,3", 3);
  ASSERT_TRUE(v);
  EXPECT_EQ(*v, (std::vector<double>{1, 2.5, 3}));
  EXPECT_FALSE(parse_number_list("1,2", 3));
  EXPECT_FALSE(parse_number_list("1,2,3,", 3));
  EXPECT_FALSE(parse_number_list("1,,3", 3));
  EXPECT_FALSE(parse_number_list("1,x,3", 3));
}

}  // namespace
}  // namespace wood3d
