#include "sim/run_config.h"

#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

std::string Configs() {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return std::string(s ? s : ".") + "/configs/";
}

TEST(RunConfigTest, ShippedConfigsLoad) {
  for (const char* name : {"w20-exhaust-p.yaml", "w20-exhaust-3p3.yaml"}) {
    SCOPED_TRACE(name);
    const RunConfig c = LoadRunConfig(Configs() + name);
    EXPECT_DOUBLE_EQ(c.engine.rpm, 900.0);
    EXPECT_NEAR(c.profile.MaxLiftM(), 0.017, 1e-12);
    EXPECT_FALSE(c.yaml_text.empty());
  }
  const RunConfig banks = LoadRunConfig(Configs() + "w20-exhaust-3p3.yaml");
  EXPECT_EQ(banks.plant.valve_kind, ValveKind::kBanks);
  EXPECT_EQ(banks.banks.supply_bank.valves.size(), 3u);
  EXPECT_EQ(banks.controller.kind, ControllerKind::kMbdc);
  // The 4+4 design alternative: four valves per edge, the smallest halved, a complete schedule.
  const RunConfig four = LoadRunConfig(Configs() + "w20-exhaust-4p4.yaml");
  ASSERT_EQ(four.banks.supply_bank.valves.size(), 4u);
  ASSERT_EQ(four.banks.tank_bank.valves.size(), 4u);
  EXPECT_NEAR(four.banks.supply_bank.valves[0].rating_m3s,
              0.5 * banks.banks.supply_bank.valves[0].rating_m3s, 1e-12);
  EXPECT_EQ(four.controller.mbc.gain_rows.size(), 27u);
}

TEST(RunConfigTest, EmptyFileIsTheDefaultProportionalRun) {
  const RunConfig c = ParseRunConfig("{}", "empty.yaml");
  EXPECT_EQ(c.plant.valve_kind, ValveKind::kProportional);
  EXPECT_EQ(c.simulation.cycles, 3);
  EXPECT_DOUBLE_EQ(c.simulation.step_s, 10e-6);
  // The default load is the generated curve: dp_evo = 2 MPa at EVO (110 deg).
  EXPECT_NEAR(c.cylinder_pressure.DifferentialPa(110.0), 2.0e6, 1e3);
}

TEST(RunConfigTest, UnknownKeysAnywhereAreErrors) {
  for (const char* text :
       {"simulation:\n  cylces: 3\n", "valves:\n  knid: banks\n", "controllr:\n  kind: p\n",
        "valves:\n  kind: banks\n  supply_bank:\n    cout: 3\n"}) {
    SCOPED_TRACE(text);
    EXPECT_THROW(ParseRunConfig(text, "t.yaml"), ConfigError);
  }
}

TEST(RunConfigTest, ErrorNamesKeyAndExpectation) {
  try {
    ParseRunConfig("valves:\n  kind: digital\n", "k.yaml");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("k.yaml:2"), std::string::npos) << m;
    EXPECT_NE(m.find("kind"), std::string::npos) << m;
    EXPECT_NE(m.find("banks"), std::string::npos) << m;  // lists what was expected
  }
}

TEST(RunConfigTest, PlantStepLongerThanControlPeriodIsRejected) {
  EXPECT_THROW(ParseRunConfig("controller:\n  period_ms: 0.02\nsimulation:\n  step_us: 50\n"
                              "  cycles: 1\n",
                              "s.yaml")
                   .simulation.cycles,
               ConfigError);
  EXPECT_THROW(ParseRunConfig("simulation:\n  step_us: 500\n", "s.yaml"), ConfigError);
}

std::vector<ConfigOverride> Overrides(std::initializer_list<const char*> texts) {
  std::vector<ConfigOverride> v;
  for (const char* t : texts) v.push_back(ParseConfigOverride(t));
  return v;
}

std::string ErrorMessage(const std::string& text, std::initializer_list<const char*> overrides) {
  try {
    ParseRunConfig(text, "base.yaml", Overrides(overrides));
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an InputError";
  return "";
}

TEST(RunConfigTest, OverridesSetTheOperatingPoint) {
  const RunConfig c = ParseRunConfig(
      "engine:\n  rpm: 900\n", "base.yaml",
      Overrides({"engine.rpm=400", "supply.supply_pressure_mpa=28", "profile.max_lift_mm=8.5",
                 "load.dp_evo_mpa=0", "controller.mbdc.request_lead_ms=0.4"}));
  EXPECT_DOUBLE_EQ(c.engine.rpm, 400.0);
  EXPECT_DOUBLE_EQ(c.plant.supply.set_pressure_pa, 28e6);
  EXPECT_NEAR(c.profile.MaxLiftM(), 8.5e-3, 1e-12);
  EXPECT_NEAR(c.cylinder_pressure.DifferentialPa(110.0), 0.0, 1e3);
  EXPECT_EQ(c.source, "base.yaml");
  EXPECT_NE(c.yaml_text.find("400"), std::string::npos);  // the echo is the overridden text
}

TEST(RunConfigTest, UnknownOverriddenKeyNamesTheOverride) {
  const std::string m = ErrorMessage("engine:\n  rpm: 900\n", {"engine.rpmm=400"});
  EXPECT_EQ(m.rfind("override 'engine.rpmm=400': ", 0), 0u) << m;
  EXPECT_NE(m.find("unknown key 'engine.rpmm'"), std::string::npos) << m;
  EXPECT_NE(m.find("rpm"), std::string::npos) << m;  // the keys it expected
  const std::string section = ErrorMessage("", {"enigne.rpm=400"});
  EXPECT_EQ(section.rfind("override 'enigne.rpm=400': ", 0), 0u) << section;
}

TEST(RunConfigTest, BadOverriddenValueNamesTheOverride) {
  const std::string m = ErrorMessage("", {"engine.rpm=400", "supply.supply_pressure_mpa=-3"});
  EXPECT_EQ(m.rfind("override 'supply.supply_pressure_mpa=-3': ", 0), 0u) << m;
  EXPECT_NE(m.find("key 'supply.supply_pressure_mpa'"), std::string::npos) << m;
  EXPECT_EQ(m.find("base.yaml:"), std::string::npos) << m;  // no line of the re-emitted text
  const std::string unit = ErrorMessage("", {"supply.supply_pressure_mpa=25 mm"});
  EXPECT_EQ(unit.rfind("override 'supply.supply_pressure_mpa=25 mm': ", 0), 0u) << unit;
}

TEST(RunConfigTest, ErrorInTheBaseKeepsItsLine) {
  const std::string m =
      ErrorMessage("engine:\n  rpm: 900\nplant:\n  actuator_mas_kg: 1\n", {"engine.rpm=400"});
  EXPECT_EQ(m.rfind("base.yaml:4: ", 0), 0u) << m;
}

TEST(RunConfigTest, ErrorFromTheCombinationNamesTheOverrides) {
  // step_us 50 is valid alone; with a 0.02 ms control period it is not.
  const std::string m = ErrorMessage("simulation:\n  step_us: 50\n", {"controller.period_ms=0.02"});
  EXPECT_NE(m.find("base.yaml with overrides controller.period_ms=0.02"), std::string::npos) << m;
  EXPECT_NE(m.find("step_us"), std::string::npos) << m;
}

}  // namespace
}  // namespace digihyd
