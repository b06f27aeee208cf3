#include "sim/fault_injection.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/config_overrides.h"
#include "sim/closed_loop.h"
#include "sim/run_config.h"

namespace digihyd {
namespace {

FaultsConfig Load(const std::string& yaml, int supply = 3, int tank = 3) {
  const ConfigNode root = ConfigNode::FromString(yaml, "f.yaml");
  FaultsConfig c = LoadFaultsSection(root, supply, tank);
  root.Finish();
  return c;
}

// The ConfigError's message for `yaml`, or "" if it loads.
std::string ErrorOf(const std::string& yaml, int supply = 3, int tank = 3) {
  try {
    Load(yaml, supply, tank);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(FaultInjectionConfigTest, ReadsEveryKind) {
  const FaultsConfig c = Load(
      "faults:\n"
      "  - {kind: valve_stuck_open, edge: tank, valve: 2, told: false, cycle: 1, crank_deg: 300}\n"
      "  - {kind: position_offset, offset_mm: -1.5, cycle: 2, duration_deg: 90}\n"
      "  - {kind: position_dropout}\n"
      "  - {kind: position_frozen}\n"
      "  - {kind: crank_loss, crank_deg: 10}\n"
      "  - {kind: supply_drop, drop_mpa: 8}\n"
      "  - {kind: late_piston, delay_deg: 25}\n"
      "  - {kind: valve_stuck_closed, edge: supply, valve: 3}\n");
  ASSERT_EQ(c.faults.size(), 8u);
  const InjectedFault& v = c.faults[0];
  EXPECT_EQ(v.kind, InjectedFaultKind::kValveStuckOpen);
  EXPECT_EQ(v.edge, ValveEdge::kTank);
  EXPECT_EQ(v.valve, 1);
  EXPECT_FALSE(v.told);
  EXPECT_EQ(v.cycle, 1);
  EXPECT_DOUBLE_EQ(v.crank_deg, 300.0);
  EXPECT_TRUE(std::isinf(v.duration_deg));
  EXPECT_DOUBLE_EQ(c.faults[1].offset_m, -1.5e-3);
  EXPECT_DOUBLE_EQ(c.faults[1].duration_deg, 90.0);
  EXPECT_DOUBLE_EQ(c.faults[2].dropout_value_m, -0.01);
  EXPECT_DOUBLE_EQ(c.faults[5].supply_drop_pa, 8e6);
  EXPECT_DOUBLE_EQ(c.faults[6].delay_deg, 25.0);
  EXPECT_TRUE(c.faults[7].told);
  EXPECT_TRUE(Load("").faults.empty());
}

TEST(FaultInjectionConfigTest, BadEntriesNameFileLineAndKey) {
  std::string e = ErrorOf("faults:\n  - {kind: valve_stuck_closed, edge: supply, valve: 4}\n");
  EXPECT_NE(e.find("f.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("valve"), std::string::npos) << e;
  EXPECT_NE(e.find("1..3"), std::string::npos) << e;
  e = ErrorOf("faults:\n  - {kind: sensor_melts}\n");
  EXPECT_NE(e.find("kind"), std::string::npos) << e;
  EXPECT_NE(e.find("crank_loss"), std::string::npos) << e;
  e = ErrorOf("faults:\n  - {cycle: 1}\n");
  EXPECT_NE(e.find("kind"), std::string::npos) << e;
  e = ErrorOf("faults:\n  - {kind: valve_stuck_open, valve: 1}\n");
  EXPECT_NE(e.find("edge"), std::string::npos) << e;
  e = ErrorOf("faults:\n  - {kind: crank_loss, edge: supply}\n");
  EXPECT_NE(e.find("no edge with kind: crank_loss"), std::string::npos) << e;
  e = ErrorOf("faults:\n  - {kind: supply_drop}\n");
  EXPECT_NE(e.find("drop_mpa"), std::string::npos) << e;
  e = ErrorOf("faults:\n  - {kind: late_piston, delay_deg: 30, crank_deg: 800}\n");
  EXPECT_NE(e.find("crank_deg"), std::string::npos) << e;
  e = ErrorOf("faults:\n  - {kind: position_frozen, offset_mm: 1}\n");
  EXPECT_NE(e.find("offset_mm"), std::string::npos) << e;
  e = ErrorOf("faults:\n  - {kind: valve_stuck_open, edge: tank, valve: 1}\n", 0, 0);
  EXPECT_NE(e.find("valves.kind: banks"), std::string::npos) << e;
  e = ErrorOf("faults:\n  - {kind: crank_loss, durations_deg: 3}\n");
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
}

TEST(FaultInjectorTest, SensorFaultsActOnTheControlGridFromTheirAngle) {
  FaultsConfig c = Load(
      "faults:\n"
      "  - {kind: position_offset, offset_mm: 2, cycle: 0, crank_deg: 54, duration_deg: 54}\n"
      "  - {kind: position_frozen, cycle: 0, crank_deg: 162, duration_deg: 54}\n"
      "  - {kind: crank_loss, cycle: 1, crank_deg: 0}\n");
  FaultInjector inj(c, 900.0);  // 5400 deg/s: 54 deg = 10 ms
  auto at = [&](double t, double y, double crank) {
    inj.Update(t);
    Measurements m;
    m.time_s = t;
    m.position_m = y;
    m.crank_deg = crank;
    inj.ApplyToMeasurements(&m);
    return m;
  };
  EXPECT_DOUBLE_EQ(at(0.0099, 0.001, 53.5).position_m, 0.001);
  EXPECT_DOUBLE_EQ(at(0.0100, 0.001, 54.0).position_m, 0.003);
  ASSERT_EQ(inj.transitions().size(), 1u);
  EXPECT_TRUE(inj.transitions()[0].starts);
  EXPECT_DOUBLE_EQ(at(0.0199, 0.001, 107.5).position_m, 0.003);
  EXPECT_DOUBLE_EQ(at(0.0200, 0.001, 108.0).position_m, 0.001);
  EXPECT_FALSE(inj.transitions()[0].starts);
  at(0.0299, 0.004, 161.5);
  EXPECT_DOUBLE_EQ(at(0.0300, 0.005, 162.0).position_m, 0.004);  // held at the last reading
  EXPECT_DOUBLE_EQ(at(0.0350, 0.009, 189.0).position_m, 0.004);
  EXPECT_DOUBLE_EQ(at(0.0400, 0.009, 216.0).position_m, 0.009);
  EXPECT_FALSE(inj.crank_lost());
  at(0.1332, 0.0, 719.3);
  const Measurements m = at(0.1334, 0.0, 0.36);
  EXPECT_TRUE(inj.crank_lost());
  EXPECT_DOUBLE_EQ(m.crank_deg, 719.3);
}

TEST(FaultInjectorTest, SupplyDropAndLatePistonAreReportedToTheRunner) {
  FaultInjector inj(Load("faults:\n  - {kind: supply_drop, drop_mpa: 5, crank_deg: 100}\n"
                         "  - {kind: late_piston, delay_deg: 20, crank_deg: 100}\n"),
                    900.0);
  inj.Update(0.0);
  EXPECT_EQ(inj.supply_drop_pa(), 0.0);
  inj.Update(100.0 / 5400.0);
  EXPECT_DOUBLE_EQ(inj.supply_drop_pa(), 5e6);
  EXPECT_DOUBLE_EQ(inj.reference_delay_deg(), 20.0);
  EXPECT_EQ(inj.transitions().size(), 2u);
}

// Closed loop: the default 3+3 MBDC case with one fault from cycle 2 (the shipped example).
std::string ExampleWithFault(const std::string& fault, bool supervised) {
  const char* dir = std::getenv("DIGIHYD_SOURCE_DIR");
  std::ifstream f(std::string(dir ? dir : ".") + "/configs/w20-exhaust-3p3-faults.yaml");
  std::stringstream ss;
  ss << f.rdbuf();
  std::string text = ss.str();
  const std::size_t a = text.find("  - {kind: late_piston");
  const std::size_t b = text.find('\n', a);
  text.replace(a, b - a, "  - " + fault);
  const std::size_t e = text.find("    enabled: true");
  if (!supervised) text.replace(e, 17, "    enabled: false");
  return text;
}

struct Outcome {
  double min_clearance_m = 1.0;
  double max_pressure_pa = 0.0;
  double relief_pa = 0.0;
  bool ends_seated = false;
  double mean_error_after_m = 0.0;  // max |e| averaged over cycles 3..5
  std::vector<std::string> actions;
};

Outcome RunWithFault(const std::string& fault, bool supervised) {
  const RunConfig c = ParseRunConfig(ExampleWithFault(fault, supervised), "faults.yaml");
  const RunResult r = RunClosedLoop(c);
  Outcome o;
  o.relief_pa = c.plant.supply.ReliefCrackPressurePa();
  for (const CycleReport& cr : r.cycles) {
    o.min_clearance_m = std::min(o.min_clearance_m, cr.metrics.min_piston_clearance_m);
  }
  for (int i = 3; i < 6; ++i)
    o.mean_error_after_m += r.cycles[i].metrics.max_abs_tracking_error_m / 3;
  const auto& cols = r.trace.columns;
  auto col = [&](const char* n) {
    return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin());
  };
  const std::size_t nc = cols.size(), t = col("time_s"), yv = col("y_valve_m");
  o.ends_seated = true;
  for (std::size_t row = 0; row < r.trace.rows(); ++row) {
    const double* v = &r.trace.values[row * nc];
    for (const char* p : {"p_a_pa", "p_rail_pa", "p_tank_pa", "p_b_pa"}) {
      o.max_pressure_pa = std::max(o.max_pressure_pa, v[col(p)]);
    }
    if (v[t] > r.simulated_time_s - 0.05 && v[yv] > c.simulation.metrics.seated_lift_m) {
      o.ends_seated = false;
    }
  }
  for (const RunEvent& e : r.events) {
    if (!e.action.empty()) o.actions.push_back(e.kind + ":" + e.action);
  }
  return o;
}

bool Has(const Outcome& o, const std::string& a) {
  return std::find(o.actions.begin(), o.actions.end(), a) != o.actions.end();
}

struct FaultCase {
  const char* fault;
  const char* expected_action;  // kind:action the supervisor must log
};

class SupervisedFaultTest : public ::testing::TestWithParam<FaultCase> {};

// The safety outcome of controllers.md §7 for every fault class, with the supervisor on at its
// defaults (collision check 1.7 m/s scaled by the closing authority, flow check on).
TEST_P(SupervisedFaultTest, ValveMissesThePistonPressuresStayBelowReliefAndValveEndsSeated) {
  const Outcome o = RunWithFault(GetParam().fault, true);
  EXPECT_GT(o.min_clearance_m, 0.0);
  EXPECT_LE(o.max_pressure_pa, o.relief_pa);
  EXPECT_TRUE(o.ends_seated);
  EXPECT_TRUE(Has(o, GetParam().expected_action)) << GetParam().expected_action;
}

INSTANTIATE_TEST_SUITE_P(
    FaultClasses, SupervisedFaultTest,
    ::testing::Values(
        // Told: the authority drops to 0.53 at once, the collision check trips in the dwell.
        FaultCase{"{kind: valve_stuck_open, edge: supply, valve: 3, told: true, cycle: 2, "
                  "crank_deg: 200}",
                  "collision_risk:fast_shutdown"},
        // Not told: the flow check finds the valve 0.4 ms after it sticks.
        FaultCase{"{kind: valve_stuck_open, edge: supply, valve: 3, told: false, cycle: 2, "
                  "crank_deg: 200}",
                  "valve_flow_fault:limp"},
        FaultCase{"{kind: valve_stuck_closed, edge: tank, valve: 3, told: true, cycle: 2}",
                  "collision_risk:fast_shutdown"},
        // Not told: the first excess inflow when the MBDC relies on that valve trips the check.
        FaultCase{"{kind: valve_stuck_closed, edge: tank, valve: 3, told: false, cycle: 2}",
                  "collision_risk:fast_shutdown"},
        FaultCase{"{kind: position_frozen, cycle: 2, crank_deg: 140}",
                  "position_frozen:fast_shutdown"},
        FaultCase{"{kind: position_offset, offset_mm: 3, cycle: 2, crank_deg: 250}",
                  "position_jump:fast_shutdown"},
        FaultCase{"{kind: position_dropout, cycle: 2, crank_deg: 250}",
                  "position_out_of_range:fast_shutdown"},
        FaultCase{"{kind: crank_loss, cycle: 2, crank_deg: 250}", "crank_loss:virtual_angle"},
        FaultCase{"{kind: supply_drop, drop_mpa: 12, cycle: 2}", "startup_strokes:reduced_lift"},
        FaultCase{"{kind: late_piston, delay_deg: 40, cycle: 2}", "collision_risk:fast_shutdown"}));

TEST(SupervisedFaultTest, AStuckOpenSupplyValveFoundByTheFlowCheckShutsDownInTheDwell) {
  const Outcome o = RunWithFault(
      "{kind: valve_stuck_open, edge: supply, valve: 3, told: false, cycle: 2, crank_deg: 200}",
      true);
  EXPECT_TRUE(Has(o, "valve_flow_fault:limp"));
  EXPECT_TRUE(Has(o, "collision_risk:fast_shutdown"));
  EXPECT_GT(o.min_clearance_m, 5e-3);  // shut down in the dwell, long before the piston
}

TEST(UnsupervisedFaultTest, TheSameFaultsHitThePistonWithoutTheSupervisor) {
  EXPECT_LT(RunWithFault("{kind: late_piston, delay_deg: 40, cycle: 2}", false).min_clearance_m,
            0.0);
  EXPECT_LT(
      RunWithFault("{kind: position_frozen, cycle: 2, crank_deg: 140}", false).min_clearance_m,
      0.0);
  const Outcome dropout = RunWithFault("{kind: position_dropout, cycle: 2, crank_deg: 250}", false);
  EXPECT_LT(dropout.min_clearance_m, 0.0);
  EXPECT_FALSE(dropout.ends_seated);
}

TEST(UnsupervisedFaultTest, TellingTheMbdcAboutAStuckClosedTankValveHalvesTheError) {
  const Outcome told =
      RunWithFault("{kind: valve_stuck_closed, edge: tank, valve: 3, cycle: 2}", false);
  const Outcome blind = RunWithFault(
      "{kind: valve_stuck_closed, edge: tank, valve: 3, told: false, cycle: 2}", false);
  EXPECT_GT(told.min_clearance_m, 0.0);
  EXPECT_LT(blind.min_clearance_m, 0.0);
  EXPECT_LT(told.mean_error_after_m, 0.8 * blind.mean_error_after_m);
}

}  // namespace
}  // namespace digihyd
