// Split and Trim (s2d/core/text.h): every field is kept, so the parsers that
// use them can name an empty one in their error.
#include <gtest/gtest.h>

#include "s2d/core/text.h"

namespace s2d {
namespace {

using Fields = std::vector<std::string>;

TEST(Text, SplitKeepsEveryFieldEmptyOnesIncluded) {
  EXPECT_EQ(Split("0:350:5", ':'), (Fields{"0", "350", "5"}));
  EXPECT_EQ(Split("uniform+orb", '+'), (Fields{"uniform", "orb"}));
  EXPECT_EQ(Split("a,,b,", ','), (Fields{"a", "", "b", ""}));
  EXPECT_EQ(Split("", ','), (Fields{""}));
  EXPECT_EQ(Split("no separator", ','), (Fields{"no separator"}));
}

TEST(Text, TrimRemovesSpacesTabsAndCarriageReturns) {
  EXPECT_EQ(Trim("  kitchen[0:350]\t\r"), "kitchen[0:350]");
  EXPECT_EQ(Trim("a b"), "a b");
  EXPECT_EQ(Trim(" \t\r "), "");
  EXPECT_EQ(Trim(""), "");
}

}  // namespace
}  // namespace s2d
