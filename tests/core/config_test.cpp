#include "core/config.h"

#include <gtest/gtest.h>

#include "tests/core/error_message.h"

#include <cstdio>
#include <fstream>
#include <string>
#include <utility>

namespace digihyd {
namespace {

using test_support::Contains;
template <typename F>
std::string ErrorOf(F&& f) {
  return test_support::ErrorOf<ConfigError>(std::forward<F>(f));
}

TEST(ConfigTest, ReadsNumbersInTheKeyUnit) {
  const ConfigNode root = ConfigNode::FromString(
      "supply:\n"
      "  supply_pressure_mpa: 25\n"
      "  pump_max_flow_lpm: 40.5\n",
      "run.yaml");
  const ConfigNode supply = root.Section("supply");
  EXPECT_DOUBLE_EQ(supply.Number("supply_pressure_mpa", 0.0), 25.0);
  EXPECT_DOUBLE_EQ(supply.Number("pump_max_flow_lpm", 0.0), 40.5);
  EXPECT_DOUBLE_EQ(supply.Number("accumulator_volume_l", 0.35), 0.35);  // default
  EXPECT_EQ(supply.Path(), "supply");
  EXPECT_EQ(supply.Line(), 1);
  root.Finish();
}

TEST(ConfigTest, ConvertsStringsWithUnitsIntoTheKeyUnit) {
  const ConfigNode root = ConfigNode::FromString(
      "a_mpa: 250 bar\n"
      "b_mpa: \"25 MPa\"\n"
      "c_lpm: 40 L/min\n"
      "d_m: 17 mm\n"
      "e_s: 0.5 ms\n"
      "f_n_m: 60 N/mm\n"
      "g_pa_s: 40 cP\n"
      "h_kpa: 1 bar\n"
      "i_m3: 0.35 L\n"
      "j_hz: 900 rpm\n"
      "k_n_s_m: 100 N/(m/s)\n"
      "l_k: 40 C\n",
      "units.yaml");
  EXPECT_NEAR(root.Number("a_mpa", 0.0), 25.0, 1e-12);
  EXPECT_NEAR(root.Number("b_mpa", 0.0), 25.0, 1e-12);
  EXPECT_NEAR(root.Number("c_lpm", 0.0), 40.0, 1e-12);
  EXPECT_NEAR(root.Number("d_m", 0.0), 0.017, 1e-15);
  EXPECT_NEAR(root.Number("e_s", 0.0), 5e-4, 1e-15);
  EXPECT_NEAR(root.Number("f_n_m", 0.0), 6e4, 1e-9);
  EXPECT_NEAR(root.Number("g_pa_s", 0.0), 0.04, 1e-15);
  EXPECT_NEAR(root.Number("h_kpa", 0.0), 100.0, 1e-12);
  EXPECT_NEAR(root.Number("i_m3", 0.0), 3.5e-4, 1e-15);
  EXPECT_NEAR(root.Number("j_hz", 0.0), 15.0, 1e-12);
  EXPECT_NEAR(root.Number("k_n_s_m", 0.0), 100.0, 1e-12);
  EXPECT_NEAR(root.Number("l_k", 0.0), 313.15, 1e-9);
  root.Finish();
}

TEST(ConfigTest, UnitSuffixOfKey) {
  EXPECT_EQ(UnitSuffixOfKey("supply_pressure_mpa"), "mpa");
  EXPECT_EQ(UnitSuffixOfKey("rating_dp_mpa"), "mpa");
  EXPECT_EQ(UnitSuffixOfKey("contact_damping_n_s_m"), "n_s_m");
  EXPECT_EQ(UnitSuffixOfKey("spring_rate_n_mm"), "n_mm");
  EXPECT_EQ(UnitSuffixOfKey("contact_stiffness_n_m"), "n_m");
  EXPECT_EQ(UnitSuffixOfKey("oil_viscosity_pa_s"), "pa_s");
  EXPECT_EQ(UnitSuffixOfKey("stroke_m"), "m");
  EXPECT_EQ(UnitSuffixOfKey("step_us"), "us");
  EXPECT_EQ(UnitSuffixOfKey("rpm"), "rpm");
  // "_per_" spellings are one unit, not their last token.
  EXPECT_EQ(UnitSuffixOfKey("contact_damping_n_s_per_m"), "n_s_per_m");
  EXPECT_EQ(UnitSuffixOfKey("contact_stiffness_n_per_m"), "n_per_m");
  EXPECT_EQ(UnitSuffixOfKey("spring_stiffness_n_per_mm"), "n_per_mm");
  EXPECT_EQ(UnitSuffixOfKey("leakage_lpm_per_mpa"), "lpm_per_mpa");
  EXPECT_EQ(UnitSuffixOfKey("kp_open_per_m"), "per_m");
  EXPECT_NEAR(ConvertUnit(60.0, "N/mm", "n_per_m"), 6e4, 1e-9);
  EXPECT_THROW(ConvertUnit(2.0, "bar", "lpm_per_mpa"), std::invalid_argument);
  EXPECT_EQ(UnitSuffixOfKey("polytropic_exponent"), "");
  EXPECT_EQ(UnitSuffixOfKey("count"), "");
  EXPECT_EQ(UnitSuffixOfKey("m"), "");  // a bare token is a name, not a unit
}

TEST(ConfigTest, ConvertUnit) {
  EXPECT_NEAR(ConvertUnit(250.0, "bar", "mpa"), 25.0, 1e-12);
  EXPECT_NEAR(ConvertUnit(25.0, "MPa", "pa"), 25e6, 1e-6);
  EXPECT_NEAR(ConvertUnit(60.0, "N/mm", "n_m"), 6e4, 1e-9);
  EXPECT_NEAR(ConvertUnit(1.0, "µm", "mm"), 1e-3, 1e-15);
  EXPECT_NEAR(ConvertUnit(1.0, "m³", "l"), 1000.0, 1e-9);
  EXPECT_NEAR(ConvertUnit(100.0, "N·s/m", "n_s_m"), 100.0, 1e-12);
  EXPECT_THROW(ConvertUnit(1.0, "mm", "mpa"), std::invalid_argument);
  EXPECT_THROW(ConvertUnit(1.0, "furlong", "m"), std::invalid_argument);
  EXPECT_THROW(ConvertUnit(1.0, "m", "nonsense"), std::invalid_argument);
}

TEST(ConfigTest, WrongDimensionNamesKeyAndExpectedUnit) {
  const ConfigNode root =
      ConfigNode::FromString("supply:\n  supply_pressure_mpa: 17 mm\n", "run.yaml");
  const std::string msg =
      ErrorOf([&] { root.Section("supply").Number("supply_pressure_mpa", 25.0); });
  EXPECT_TRUE(Contains(msg, "run.yaml:2:")) << msg;
  EXPECT_TRUE(Contains(msg, "key 'supply.supply_pressure_mpa'")) << msg;
  EXPECT_TRUE(Contains(msg, "MPa")) << msg;
  EXPECT_TRUE(Contains(msg, "got '17 mm'")) << msg;
  EXPECT_TRUE(Contains(msg, "length")) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos);
}

TEST(ConfigTest, UnitOnDimensionlessKeyIsAnError) {
  const ConfigNode root =
      ConfigNode::FromString("load:\n  polytropic_exponent: 1.35 bar\n", "run.yaml");
  const std::string msg =
      ErrorOf([&] { root.Section("load").Number("polytropic_exponent", 1.35); });
  EXPECT_TRUE(Contains(msg, "run.yaml:2: key 'load.polytropic_exponent'")) << msg;
  EXPECT_TRUE(Contains(msg, "plain number")) << msg;
}

TEST(ConfigTest, NonNumericAndOutOfRange) {
  const ConfigNode root = ConfigNode::FromString(
      "engine:\n  rpm: fast\n  bore_m: -0.2\n  stroke_m: [1, 2]\n  rod_length_m: -5 mm\n",
      "e.yaml");
  const ConfigNode engine = root.Section("engine");
  std::string msg = ErrorOf([&] { engine.Number("rpm", 900.0, Range::Positive()); });
  EXPECT_TRUE(Contains(msg, "e.yaml:2: key 'engine.rpm': expected a number > 0")) << msg;
  EXPECT_TRUE(Contains(msg, "got 'fast'")) << msg;
  msg = ErrorOf([&] { engine.Number("bore_m", 0.2, Range::Positive()); });
  EXPECT_TRUE(Contains(msg, "e.yaml:3: key 'engine.bore_m'")) << msg;
  EXPECT_TRUE(Contains(msg, "got '-0.2'")) << msg;
  msg = ErrorOf([&] { engine.Number("stroke_m", 0.28); });
  EXPECT_TRUE(Contains(msg, "e.yaml:4:")) << msg;
  EXPECT_TRUE(Contains(msg, "got a list")) << msg;
  msg = ErrorOf([&] { engine.Number("rod_length_m", 0.58, Range::Positive()); });
  EXPECT_TRUE(Contains(msg, "(= -0.005 m)")) << msg;
}

TEST(ConfigTest, RangeBoundsAreChecked) {
  const ConfigNode root = ConfigNode::FromString("a: 0\nb: 1\nc: 1.5\n", "r.yaml");
  EXPECT_THROW(root.Number("a", 1.0, Range::Positive()), ConfigError);
  EXPECT_DOUBLE_EQ(root.Number("a", 1.0, Range::NonNegative()), 0.0);
  EXPECT_DOUBLE_EQ(root.Number("b", 0.0, Range::Fraction()), 1.0);
  const std::string msg = ErrorOf([&] { root.Number("c", 0.0, Range::Fraction()); });
  EXPECT_TRUE(Contains(msg, "in [0, 1]")) << msg;
}

TEST(ConfigTest, UnknownKeyAtNestedLevelIsCaughtByRootFinish) {
  const ConfigNode root = ConfigNode::FromString(
      "plant:\n"
      "  actuator_mass_kg: 0.5\n"
      "  friction:\n"
      "    stiction_n: 500\n"
      "    coulmb_n: 75\n",
      "plant.yaml");
  const ConfigNode plant = root.Section("plant");
  plant.Number("actuator_mass_kg", 0.5);
  const ConfigNode friction = plant.Section("friction");
  friction.Number("stiction_n", 500.0);
  friction.Number("coulomb_n", 75.0);
  friction.Number("viscous_n_s_m", 100.0);
  const std::string msg = ErrorOf([&] { root.Finish(); });
  EXPECT_TRUE(Contains(msg, "plant.yaml:5: unknown key 'plant.friction.coulmb_n'")) << msg;
  EXPECT_TRUE(Contains(msg, "expected one of: stiction_n, coulomb_n, viscous_n_s_m")) << msg;
}

TEST(ConfigTest, MisspeltKeyInSectionNamesTheExpectedKeys) {
  const ConfigNode root = ConfigNode::FromString("plant:\n  actuator_mas_kg: 0.5\n", "p.yaml");
  const ConfigNode plant = root.Section("plant");
  plant.Number("actuator_mass_kg", 0.5);
  plant.Number("valve_train_mass_kg", 2.2);
  const std::string msg = ErrorOf([&] { root.Finish(); });
  EXPECT_EQ(msg,
            "p.yaml:2: unknown key 'plant.actuator_mas_kg' (expected one of: actuator_mass_kg, "
            "valve_train_mass_kg)");
}

TEST(ConfigTest, UnreadSectionIsReported) {
  const ConfigNode root = ConfigNode::FromString("engine:\n  rpm: 900\nengin:\n  rpm: 1\n", "x");
  root.Section("engine").Number("rpm", 900.0);
  const std::string msg = ErrorOf([&] { root.Finish(); });
  EXPECT_TRUE(Contains(msg, "x:3: unknown key 'engin'")) << msg;
}

TEST(ConfigTest, FinishPassesWhenEverythingWasRead) {
  const ConfigNode root = ConfigNode::FromString(
      "valves:\n  faults:\n    - {edge: supply, valve: 2, kind: stuck_open}\n", "f.yaml");
  const std::vector<ConfigNode> faults = root.Section("valves").SectionList("faults");
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].Path(), "valves.faults[0]");
  EXPECT_EQ(faults[0].Choice("edge", "supply", {"supply", "tank"}), "supply");
  EXPECT_EQ(faults[0].Integer("valve", 1, 1, 16), 2);
  // "kind" is left unread: the error names the list element.
  std::string msg = ErrorOf([&] { root.Finish(); });
  EXPECT_TRUE(Contains(msg, "f.yaml:3: unknown key 'valves.faults[0].kind'")) << msg;
  faults[0].Choice("kind", "stuck_closed", {"stuck_closed", "stuck_open", "degraded"});
  EXPECT_NO_THROW(root.Finish());
}

TEST(ConfigTest, MissingFileAndMalformedYaml) {
  std::string msg = ErrorOf([] { ConfigNode::LoadFile("/nonexistent/dir/run.yaml"); });
  EXPECT_TRUE(Contains(msg, "cannot read config file '/nonexistent/dir/run.yaml'")) << msg;
  msg = ErrorOf([] { ConfigNode::LoadFile(::testing::TempDir()); });  // a directory
  EXPECT_TRUE(Contains(msg, "cannot read config file")) << msg;
  msg =
      ErrorOf([] { ConfigNode::FromString("engine:\n  rpm: 900\n  bore_m: [1, 2\n", "bad.yaml"); });
  EXPECT_TRUE(Contains(msg, "bad.yaml:")) << msg;
  EXPECT_TRUE(Contains(msg, "malformed YAML")) << msg;
  try {
    ConfigNode::FromString("a: 1\nb: 2\n  c: 3\n", "bad2.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "bad2.yaml");
    EXPECT_EQ(e.line(), 3) << e.what();
  }
  msg = ErrorOf([] { ConfigNode::FromString("- 1\n- 2\n", "list.yaml"); });
  EXPECT_TRUE(Contains(msg, "list.yaml:1:")) << msg;
}

TEST(ConfigTest, MessagesStayOnOneLine) {
  const ConfigNode root = ConfigNode::FromString("rpm: |\n  900\n  fast\n", "m.yaml");
  const std::string msg = ErrorOf([&] { root.Number("rpm", 900.0); });
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  EXPECT_TRUE(Contains(msg, "m.yaml:1: key 'rpm'")) << msg;
  EXPECT_TRUE(Contains(msg, "'900\\nfast\\n'")) << msg;
}

TEST(ConfigTest, DuplicateKeyIsAnError) {
  const std::string msg =
      ErrorOf([] { ConfigNode::FromString("engine:\n  rpm: 900\n  rpm: 1000\n", "d.yaml"); });
  EXPECT_TRUE(Contains(msg, "d.yaml:3: duplicate key 'engine.rpm' (first given on line 2)")) << msg;
}

TEST(ConfigTest, LoadFileReadsFromDisk) {
  const std::string path = ::testing::TempDir() + "/digihyd_config_test.yaml";
  {
    std::ofstream out(path);
    out << "# comment\nsimulation:\n  cycles: 3\n  step_us: 10\n";
  }
  const ConfigNode root = ConfigNode::LoadFile(path);
  EXPECT_EQ(root.File(), path);
  const ConfigNode sim = root.Section("simulation");
  EXPECT_EQ(sim.Integer("cycles", 1, 1, 1000), 3);
  EXPECT_DOUBLE_EQ(sim.Number("step_us", 5.0), 10.0);
  EXPECT_EQ(sim.Line(), 2);
  root.Finish();
  std::remove(path.c_str());
}

TEST(ConfigTest, IntegerBooleanStringChoice) {
  const ConfigNode root = ConfigNode::FromString(
      "n: 4\nx: 2.5\nflag: true\noff_flag: no\nname: w20\nkind: mbdc\nbad_kind: pid\nnot_bool: 3\n",
      "c.yaml");
  EXPECT_EQ(root.Integer("n", 0, 1, 10), 4);
  std::string msg = ErrorOf([&] { root.Integer("x", 0, 1, 10); });
  EXPECT_TRUE(Contains(msg, "c.yaml:2: key 'x': expected an integer in [1, 10], got '2.5'")) << msg;
  EXPECT_TRUE(root.Boolean("flag", false));
  EXPECT_FALSE(root.Boolean("off_flag", true));
  EXPECT_TRUE(root.Boolean("absent_flag", true));
  msg = ErrorOf([&] { root.Boolean("not_bool", false); });
  EXPECT_TRUE(Contains(msg, "expected true or false")) << msg;
  EXPECT_EQ(root.String("name", ""), "w20");
  EXPECT_EQ(root.Choice("kind", "p", {"p", "mbc", "mbdc"}), "mbdc");
  msg = ErrorOf([&] { root.Choice("bad_kind", "p", {"p", "mbc", "mbdc"}); });
  EXPECT_TRUE(Contains(msg, "c.yaml:7: key 'bad_kind': expected one of: p, mbc, mbdc")) << msg;
  EXPECT_TRUE(Contains(msg, "'pid'")) << msg;
}

TEST(ConfigTest, NumberListAndTable) {
  const ConfigNode root = ConfigNode::FromString(
      "ratings_lpm: [1, 2, \"0.06 m3/s\"]\n"
      "short_lpm: [1]\n"
      "bad_lpm: [1, x]\n"
      "gains: [[0, 1.5], [1, 2.5]]\n"
      "ragged: [[0, 1], [2]]\n",
      "l.yaml");
  const std::vector<double> r = root.NumberList("ratings_lpm", {}, Range::Positive());
  ASSERT_EQ(r.size(), 3u);
  EXPECT_NEAR(r[2], 3600.0, 1e-9);
  EXPECT_THROW(root.NumberList("short_lpm", {}, {}, 2), ConfigError);
  const std::string msg = ErrorOf([&] { root.NumberList("bad_lpm", {}); });
  EXPECT_TRUE(Contains(msg, "key 'bad_lpm': entry 2:")) << msg;
  EXPECT_EQ(root.NumberList("absent_lpm", {7.0}), std::vector<double>{7.0});
  const auto t = root.NumberTable("gains", {}, 2);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_DOUBLE_EQ(t[1][1], 2.5);
  EXPECT_THROW(root.NumberTable("ragged", {}, 2), ConfigError);
}

TEST(ConfigTest, AbsentAndEmptySectionsGiveDefaults) {
  const ConfigNode root = ConfigNode::FromString("engine:\nload: {}\n", "e.yaml");
  EXPECT_DOUBLE_EQ(root.Section("engine").Number("rpm", 900.0), 900.0);
  EXPECT_DOUBLE_EQ(root.Section("load").Number("dp_evo_mpa", 2.0), 2.0);
  EXPECT_FALSE(root.OptionalSection("profile").has_value());
  EXPECT_DOUBLE_EQ(root.Section("profile").Number("max_lift_mm", 17.0), 17.0);
  root.Finish();
  const ConfigNode scalar = ConfigNode::FromString("engine: 5\n", "s.yaml");
  const std::string msg = ErrorOf([&] { scalar.Section("engine"); });
  EXPECT_TRUE(Contains(msg, "s.yaml:1: key 'engine': expected a section")) << msg;
}

TEST(ConfigTest, RequiredNumberAndFail) {
  const ConfigNode root = ConfigNode::FromString("load:\n  kind: table\n", "t.yaml");
  const ConfigNode load = root.Section("load");
  std::string msg = ErrorOf([&] { load.RequiredNumber("dp_evo_mpa"); });
  EXPECT_TRUE(Contains(msg, "t.yaml:1:")) << msg;
  EXPECT_TRUE(Contains(msg, "missing required key 'dp_evo_mpa'")) << msg;
  msg = ErrorOf([&] { load.Fail("kind", "a table with theta_deg and p_cyl_mpa"); });
  EXPECT_EQ(msg,
            "t.yaml:2: key 'load.kind': expected a table with theta_deg and p_cyl_mpa, got "
            "'table'");
}

TEST(ConfigTest, ConfigErrorComposesLocationAndKey) {
  const ConfigError e("a.yaml", 7, "plant.lash_mm", "must be >= 0");
  EXPECT_STREQ(e.what(), "a.yaml:7: key 'plant.lash_mm': must be >= 0");
  EXPECT_EQ(e.line(), 7);
  EXPECT_EQ(e.key(), "plant.lash_mm");
  const InputError& base = e;  // the CLI catches InputError
  EXPECT_STREQ(base.what(), e.what());
}

}  // namespace
}  // namespace digihyd
