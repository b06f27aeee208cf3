#include "sim/closed_loop.h"

#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "mbdc/velocity_request.h"
#include "sim/requirements.h"
#include "sim/run_config.h"

namespace digihyd {
namespace {

std::string Configs() {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return std::string(s ? s : ".") + "/configs/";
}

RunResult RunP(int cycles, const std::string& extra = "") {
  const RunConfig c = ParseRunConfig(
      "controller:\n  kind: p\n  p: {kp_open_per_m: 76.3}\n  advance: {open_ms: 3, close_ms: 3}\n" +
          extra,
      "p.yaml");
  RunOptions o;
  o.cycles = cycles;
  return RunClosedLoop(c, o);
}

TEST(ClosedLoopTest, ProportionalValveOpensToFullLiftAndEnergyBalanceCloses) {
  const RunResult r = RunP(2);
  ASSERT_EQ(r.cycles.size(), 2u);
  for (const CycleReport& c : r.cycles) {
    EXPECT_GT(c.metrics.max_lift_m, 0.0165);
    EXPECT_LT(c.metrics.max_lift_m, 0.0185);
    EXPECT_GT(c.energy.balance.pump_j, 10.0);
    // metrics.md: the balance closes within 1 % per cycle.
    EXPECT_LT(std::abs(c.energy.balance.relative_residual), 0.01);
    EXPECT_TRUE(std::isfinite(c.metrics.seating_velocity_m_s));
  }
  // A trace row every 0.1 ms over 2 cycles.
  EXPECT_NEAR(static_cast<double>(r.trace.rows()), 2 * 0.1333333 / 1e-4, 3.0);
}

TEST(ClosedLoopTest, SameSeedSameNumbersWithNoise) {
  const std::string noise =
      "simulation:\n  position_noise_um: 5\n  pressure_noise_kpa: 50\n  seed: 7\n";
  const RunResult a = RunP(1, noise), b = RunP(1, noise);
  EXPECT_EQ(a.cycles[0].metrics.max_abs_tracking_error_m,
            b.cycles[0].metrics.max_abs_tracking_error_m);
  EXPECT_EQ(a.trace.values, b.trace.values);
  const RunResult c = RunP(1,
                           "simulation:\n  position_noise_um: 5\n  pressure_noise_kpa: 50\n"
                           "  seed: 8\n");
  EXPECT_NE(a.cycles[0].metrics.max_abs_tracking_error_m,
            c.cycles[0].metrics.max_abs_tracking_error_m);
}

TEST(ClosedLoopTest, DelayCompensationReducesTheLagOverCycles) {
  // Starting with no advance, the outer loop moves the advances toward the loop's lag.
  const RunConfig cfg = ParseRunConfig(
      "controller:\n  kind: p\n  p: {kp_open_per_m: 76.3}\n  advance: {open_ms: 0, close_ms: 0, "
      "gain: 0.8}\n",
      "p.yaml");
  RunOptions o;
  o.cycles = 4;
  o.record_trace = false;
  const RunResult r = RunClosedLoop(cfg, o);
  EXPECT_GT(r.cycles.back().advance_open_s, 1e-3);
  EXPECT_LT(std::abs(r.cycles.back().metrics.lag_open_s),
            std::abs(r.cycles.front().metrics.lag_open_s));
}

TEST(ClosedLoopTest, BankRunCountsSwitchesAndHandlesAStuckValve) {
  std::string text =
      "valves:\n  kind: banks\n  faults:\n    - {edge: supply, valve: 3, kind: stuck_closed, "
      "at_s: 0.0}\ncontroller:\n  kind: mbdc\n  advance: {open_ms: 1, close_ms: 1}\n";
  const RunConfig cfg = ParseRunConfig(text, "f.yaml");
  RunOptions o;
  o.cycles = 1;
  const RunResult r = RunClosedLoop(cfg, o);
  ASSERT_EQ(r.cycles.size(), 1u);
  const CycleReport& c = r.cycles[0];
  ASSERT_EQ(c.switches_supply.size(), 3u);
  // The stuck valve is never commanded by the fault-tolerant controller.
  EXPECT_EQ(c.switches_supply[2], 0u);
  EXPECT_GT(c.switches_supply[0] + c.switches_supply[1], 0u);
  // The remaining valves still lift the valve substantially.
  EXPECT_GT(c.metrics.max_lift_m, 0.010);
  bool fault_event = false;
  for (const RunEvent& e : r.events) fault_event |= e.kind == "valve_fault";
  EXPECT_TRUE(fault_event);
}

// ehva-model.md §8: GEV seating velocity < 0.5 m/s. The shipped 3+3 MBDC exhaust case (900 rpm,
// dp_evo 2 MPa, 25 MPa supply) after the delay compensation has settled (20 cycles, as
// `scripts/compare 20`). Negative control: the same run with the spec's default gain table
// (Kff_close 1.2, which overdrives the closing in this model) lands the valve well above the
// limit, so the check can fail.
TEST(ClosedLoopTest, TheClosedLoop3p3RunMeetsTheSeatingVelocityRequirement) {
  constexpr double kSeatingLimitMS = 0.5;
  constexpr int kCycles = 20;
  RunConfig cfg = LoadRunConfig(Configs() + "w20-exhaust-3p3.yaml");
  RunOptions o;
  o.cycles = kCycles;
  o.record_trace = false;
  const RunResult r = RunClosedLoop(cfg, o);
  ASSERT_EQ(r.cycles.size(), static_cast<std::size_t>(kCycles));
  const CycleMetrics& last = r.cycles.back().metrics;
  ASSERT_TRUE(std::isfinite(last.seating_velocity_m_s));
  EXPECT_LT(std::abs(last.seating_velocity_m_s), kSeatingLimitMS);
  // It is a real landing: full lift reached and the valve came back to its seat.
  EXPECT_GT(last.max_lift_m, 0.0165);

  cfg.controller.mbc.gain_rows = AdaptiveGainTable::DefaultRows();
  cfg.controller.mbdc.gain_rows = cfg.controller.mbc.gain_rows;
  const RunResult spec_gains = RunClosedLoop(cfg, o);
  EXPECT_GT(std::abs(spec_gains.cycles.back().metrics.seating_velocity_m_s), kSeatingLimitMS);
}

// metrics.md "Seated between events", controllers.md §2 "Closed phase": with the closed-phase
// mode the shipped 3+3 MBDC case has its valve on the seat in every closed phase. Negative
// control: the mode off (the tracking controller "tracks zero" between events) leaves the valve
// hovering a few tenths of a millimetre open, and the metric says so.
TEST(ClosedLoopTest, TheClosedPhaseSeatsTheValveAndTheMetricFlagsTheHover) {
  constexpr int kCycles = 5;
  RunConfig cfg = LoadRunConfig(Configs() + "w20-exhaust-3p3.yaml");
  ASSERT_TRUE(cfg.controller.closed_phase.enabled);
  RunOptions o;
  o.cycles = kCycles;
  o.record_trace = false;
  const RunResult seated = RunClosedLoop(cfg, o);
  for (const CycleReport& c : seated.cycles) {
    const ClosedPhaseMetrics& cp = c.metrics.closed_phase;
    ASSERT_TRUE(cp.judged) << c.metrics.cycle;
    EXPECT_TRUE(cp.seated()) << c.metrics.cycle << ": unseated " << cp.unseated_fraction
                             << ", max lift " << cp.max_valve_lift_m;
    EXPECT_LT(cp.max_valve_lift_m, 20e-6);
    EXPECT_LT(std::abs(c.metrics.seating_velocity_m_s), 0.5);
    EXPECT_EQ(JudgeCycle(c.metrics).of(Requirement::kSeated), Verdict::kMet);
  }
  // Each interval but the last ran up to the next opening (about 450 deg CA = 83 ms).
  EXPECT_TRUE(seated.cycles.front().metrics.closed_phase.complete);
  EXPECT_NEAR(seated.cycles.front().metrics.closed_phase.duration_s, 450.0 / 5400.0, 2e-3);
  EXPECT_FALSE(seated.cycles.back().metrics.closed_phase.complete);

  cfg.controller.closed_phase.enabled = false;
  const RunResult hover = RunClosedLoop(cfg, o);
  int unseated = 0;
  for (const CycleReport& c : hover.cycles) {
    const ClosedPhaseMetrics& cp = c.metrics.closed_phase;
    if (!cp.seated()) ++unseated;
    if (!cp.seated()) {
      EXPECT_GT(cp.max_valve_lift_m, 0.1e-3);
      EXPECT_GT(cp.unseated_fraction, 0.3);
      EXPECT_EQ(JudgeCycle(c.metrics).of(Requirement::kSeated), Verdict::kMissed);
    }
  }
  EXPECT_EQ(unseated, kCycles);
}

}  // namespace
}  // namespace digihyd
