#include "sim/run_config.h"

#include <cstdlib>
#include <string>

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

}  // namespace
}  // namespace digihyd
