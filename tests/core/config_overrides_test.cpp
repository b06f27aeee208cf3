#include "core/config_overrides.h"

#include <string>

#include <gtest/gtest.h>

#include "core/config.h"
#include "tests/core/error_message.h"

namespace digihyd {
namespace {

using test_support::Contains;
using test_support::ErrorOf;

constexpr const char* kBase =
    "# a comment\n"
    "engine:\n"
    "  rpm: 900\n"
    "supply:\n"
    "  supply_pressure_mpa: \"250 bar\"\n"
    "valves:\n"
    "  kind: banks\n"
    "  supply_bank:\n"
    "    valves: [{rating_lpm: 2.5}, {rating_lpm: 5}]\n"
    "controller:\n"
    "  mbc:\n"
    "    table:\n"
    "      - [0.017, 900, 650, 300, 0.9, 0.85, 0.6]\n";

std::vector<ConfigOverride> Parse(std::initializer_list<const char*> texts) {
  std::vector<ConfigOverride> v;
  for (const char* t : texts) v.push_back(ParseConfigOverride(t));
  return v;
}

TEST(ConfigOverridesTest, ParsesKeyAndValue) {
  const ConfigOverride o = ParseConfigOverride(" supply.supply_pressure_mpa = 28 MPa ");
  EXPECT_EQ(o.key, "supply.supply_pressure_mpa");
  EXPECT_EQ(o.value, "28 MPa");
  EXPECT_EQ(o.Text(), "supply.supply_pressure_mpa=28 MPa");
  // Only the first '=' splits.
  EXPECT_EQ(ParseConfigOverride("a.b=x=y").value, "x=y");
}

TEST(ConfigOverridesTest, SetsExistingAndNewKeysForTheStrictReader) {
  const std::string text = ApplyConfigOverrides(
      kBase, Parse({"engine.rpm=400", "supply.supply_pressure_mpa=28",
                    "controller.mbdc.kp_open_per_s=300", "load.dp_evo_mpa=1.4 MPa"}));
  const ConfigNode root = ConfigNode::FromString(text, "o.yaml");
  EXPECT_DOUBLE_EQ(root.Section("engine").Number("rpm", 0.0), 400.0);
  EXPECT_DOUBLE_EQ(root.Section("supply").Number("supply_pressure_mpa", 0.0), 28.0);
  // A missing section is created.
  EXPECT_DOUBLE_EQ(root.Section("controller").Section("mbdc").Number("kp_open_per_s", 0.0), 300.0);
  EXPECT_DOUBLE_EQ(root.Section("load").Number("dp_evo_mpa", 0.0), 1.4);
  // Everything else is kept.
  EXPECT_EQ(root.Section("valves").String("kind", ""), "banks");
  const auto table = root.Section("controller").Section("mbc").NumberTable("table", {}, 7);
  ASSERT_EQ(table.size(), 1u);
  EXPECT_DOUBLE_EQ(table[0][2], 650.0);
}

TEST(ConfigOverridesTest, ListEntriesByIndexAndWholeValues) {
  const std::string text = ApplyConfigOverrides(
      kBase, Parse({"valves.supply_bank.valves[1].rating_lpm=7.5",
                    "controller.mbc.table=[[0.017, 900, 1, 2, 3, 4, 5], [0.0085, 400, 6, 7, 8, "
                    "9, 10]]"}));
  const ConfigNode root = ConfigNode::FromString(text, "o.yaml");
  const auto valves = root.Section("valves").Section("supply_bank").SectionList("valves");
  ASSERT_EQ(valves.size(), 2u);
  EXPECT_DOUBLE_EQ(valves[0].Number("rating_lpm", 0.0), 2.5);
  EXPECT_DOUBLE_EQ(valves[1].Number("rating_lpm", 0.0), 7.5);
  const auto table = root.Section("controller").Section("mbc").NumberTable("table", {}, 7);
  ASSERT_EQ(table.size(), 2u);
  EXPECT_DOUBLE_EQ(table[1][1], 400.0);
}

TEST(ConfigOverridesTest, EmptyBaseIsAMapping) {
  const std::string text = ApplyConfigOverrides("", Parse({"engine.rpm=820"}));
  EXPECT_DOUBLE_EQ(ConfigNode::FromString(text).Section("engine").Number("rpm", 0.0), 820.0);
  // An empty section in the base becomes a mapping.
  const std::string t2 = ApplyConfigOverrides("engine:\n", Parse({"engine.rpm=820"}));
  EXPECT_DOUBLE_EQ(ConfigNode::FromString(t2).Section("engine").Number("rpm", 0.0), 820.0);
}

TEST(ConfigOverridesTest, OriginalIsUnchangedWithoutOverrides) {
  const std::string text = ApplyConfigOverrides(kBase, {});
  const ConfigNode root = ConfigNode::FromString(text, "o.yaml");
  EXPECT_DOUBLE_EQ(root.Section("supply").Number("supply_pressure_mpa", 0.0), 25.0);
}

TEST(ConfigOverridesTest, MalformedOverridesNameTheOverride) {
  struct Case {
    const char* text;
    const char* expected;
  };
  for (const Case& c :
       {Case{"engine.rpm", "expected KEY=VALUE"}, Case{"=400", "malformed key"},
        Case{"engine..rpm=400", "a name is missing"}, Case{"engine.rpm.=400", "ends with '.'"},
        Case{"engine.r pm=400", "unexpected ' '"}, Case{"a[x].b=1", "not a list index"},
        Case{"a[1.b=1", "'[' without ']'"}, Case{"engine.rpm=", "the value is empty"}}) {
    SCOPED_TRACE(c.text);
    const std::string msg = ErrorOf<ConfigOverrideError>([&] { ParseConfigOverride(c.text); });
    EXPECT_TRUE(Contains(msg, "override '")) << msg;
    EXPECT_TRUE(Contains(msg, c.expected)) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

TEST(ConfigOverridesTest, PathsThatCannotBeSetAreErrors) {
  struct Case {
    const char* text;
    const char* expected;
  };
  for (const Case& c :
       {Case{"engine.rpm.x=1", "'engine.rpm' holds a value ('900'), not a section"},
        Case{"valves.supply_bank.valves[2].rating_lpm=1", "has 2 entries, so [2] does not exist"},
        Case{"engine[0]=1", "'engine' is a section, not a list"},
        Case{"engine.rpm=[1, 2", "is not valid YAML"},
        Case{"engine.rpm=~", "the value is empty"}}) {
    SCOPED_TRACE(c.text);
    const std::string msg = ErrorOf<ConfigOverrideError>(
        [&] { ApplyConfigOverrides(kBase, {ParseConfigOverride(c.text)}); });
    EXPECT_TRUE(Contains(msg, std::string("override '") + c.text + "'")) << msg;
    EXPECT_TRUE(Contains(msg, c.expected)) << msg;
  }
}

TEST(ConfigOverridesTest, SameKeyTwiceIsAnError) {
  const std::string msg = ErrorOf<ConfigOverrideError>([&] {
    ApplyConfigOverrides(kBase, Parse({"engine.rpm=400", "engine.rpm=820"}));
  });
  EXPECT_TRUE(Contains(msg, "override 'engine.rpm=820'")) << msg;
  EXPECT_TRUE(Contains(msg, "already set by 'engine.rpm=400'")) << msg;
}

TEST(ConfigOverridesTest, MalformedBaseNamesItsFileAndLine) {
  const std::string msg = ErrorOf<ConfigError>(
      [&] { ApplyConfigOverrides("a:\n  b: 1\n  [oops\n", Parse({"a.b=2"}), "base.yaml"); });
  EXPECT_TRUE(Contains(msg, "base.yaml:")) << msg;
}

TEST(ConfigOverridesTest, ConcernsKeyAtPathBoundaries) {
  const ConfigOverride o = ParseConfigOverride("valves.supply_bank=x");
  EXPECT_TRUE(OverrideConcernsKey(o, "valves.supply_bank"));
  EXPECT_TRUE(OverrideConcernsKey(o, "valves.supply_bank.count"));
  EXPECT_TRUE(OverrideConcernsKey(o, "valves"));  // the section holding it
  EXPECT_FALSE(OverrideConcernsKey(o, "valves.supply_banks"));
  EXPECT_FALSE(OverrideConcernsKey(o, "valves.tank_bank"));
  EXPECT_FALSE(OverrideConcernsKey(o, ""));
  const ConfigOverride indexed = ParseConfigOverride("valves.supply_bank.valves[1].rating_lpm=1");
  EXPECT_TRUE(OverrideConcernsKey(indexed, "valves.supply_bank.valves[1]"));
  EXPECT_FALSE(OverrideConcernsKey(indexed, "valves.supply_bank.valves[0].rating_lpm"));
}

}  // namespace
}  // namespace digihyd
