#include "core/named_choice.h"

#include <gtest/gtest.h>

#include "error_message.h"

namespace digihyd {
namespace {

using test_support::ErrorOf;

enum class Fruit { kApple, kPear, kPlum };

Fruit Parse(std::string_view v) {
  return NamedChoice<Fruit>(
      "--fruit", v, {{"apple", Fruit::kApple}, {"pear", Fruit::kPear}, {"plum", Fruit::kPlum}});
}

TEST(NamedChoiceTest, EveryNameGivesItsEnumerator) {
  EXPECT_EQ(Parse("apple"), Fruit::kApple);
  EXPECT_EQ(Parse("pear"), Fruit::kPear);
  EXPECT_EQ(Parse("plum"), Fruit::kPlum);
}

TEST(NamedChoiceTest, AnUnknownNameListsTheChoices) {
  // Names are exact (no case folding, no prefixes).
  EXPECT_EQ(ErrorOf([] { Parse("Apple"); }), "--fruit must be apple, pear or plum, got 'Apple'");
  EXPECT_EQ(ErrorOf([] { Parse("pea"); }), "--fruit must be apple, pear or plum, got 'pea'");
}

TEST(NamedChoiceTest, TwoChoicesAndOne) {
  EXPECT_EQ(ErrorOf([] {
              NamedChoice<int>("x", "3", {{"one", 1}, {"two", 2}});
            }),
            "x must be one or two, got '3'");
  EXPECT_EQ(ErrorOf([] { NamedChoice<int>("x", "", {{"one", 1}}); }), "x must be one, got ''");
}

}  // namespace
}  // namespace digihyd
