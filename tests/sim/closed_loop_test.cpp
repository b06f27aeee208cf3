#include "sim/closed_loop.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/crank_angle.h"
#include "mbdc/reference_generator.h"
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

// The runner's metrics take the tracking target as the lift profile at the step's crank angle
// (sim/closed_loop.cpp, OnStep): the reference generator's target, whatever its advances.
TEST(ClosedLoopTest, TheTrackingTargetIsTheLiftProfileAtTheCrankAngle) {
  const RunConfig c = LoadRunConfig(Configs() + "w20-exhaust-3p3.yaml");
  const ReferenceGenerator refgen(c.profile, {1.0e-3, 0.4e-3});
  const CrankClock clock{c.engine.rpm, 0.0};
  const double cycle = CycleDurationS(c.engine.rpm);
  int lifted = 0;
  for (double t = 0.0; t < 2.0 * cycle; t += 17e-6) {
    ReferenceSample ref;
    refgen.SampleAtTime(t, clock, &ref);
    const double lift =
        refgen.profile().Sample(clock.theta0_deg + CrankRateDegPerS(clock.rpm) * t).lift_m;
    ASSERT_EQ(ref.target_m, lift) << "t = " << t;
    if (lift > 1e-3) ++lifted;
  }
  EXPECT_GT(lifted, 1000);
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

TEST(ClosedLoopTest, EnergyPerEventSumsToTheCycleAndEachEventBalances) {
  const RunResult r = RunP(2);
  for (const CycleReport& c : r.cycles) {
    const CycleEventEnergy& ev = c.events;
    EXPECT_NEAR(ev.opening.balance.pump_j + ev.closing.balance.pump_j, c.energy.balance.pump_j,
                1e-9 * c.energy.balance.pump_j);
    for (const EventEnergy* e : {&ev.opening, &ev.closing}) {
      EXPECT_LT(std::abs(e->balance.relative_residual), 0.01);
      EXPECT_GT(e->balance.pump_j, 0.0);
      EXPECT_GE(e->share_supply_edge + e->share_tank_edge, 0.0);
      EXPECT_LT(e->share_supply_edge + e->share_tank_edge, 1.0);  // of the cycle's pump energy
    }
    // The opening fills chamber A from the rail: most of its pump energy goes into A.
    EXPECT_GT(ev.opening.hydraulic_j, 0.3 * ev.opening.balance.pump_j);
    EXPECT_GT(ev.efficiency, 0.0);
    EXPECT_LT(ev.efficiency, 1.0);
    // Closing (3-way, chamber B at the rail): the rail refills the annulus, A_B |v_a|.
    EXPECT_GT(ev.closing.hydraulic_j, 0.0);
    // The opening accelerates the mass with the actuator force.
    EXPECT_GT(ev.opening.mechanical_accel_j, 0.0);
    // Closing (3-way): the spring accelerates the valve, the actuator brakes it (E_acc < 0).
    EXPECT_LT(ev.closing.mechanical_accel_j, 0.0);
    EXPECT_GT(ev.split_time_s, c.metrics.start_time_s);
  }
}

// The shipped 4-way configuration (no return spring, chamber B closes the valve) runs closed
// loop with the P controller: tracks, seats, balances, and its B edges carry flow.
TEST(ClosedLoopTest, FourWayCircuitWithoutSpringTracksWithThePController) {
  const RunConfig cfg = LoadRunConfig(Configs() + "w20-exhaust-4way-p.yaml");
  ASSERT_EQ(cfg.plant.circuit.kind, CircuitKind::k4Way);
  RunOptions o;
  o.cycles = 3;
  o.record_trace = false;
  const RunResult r = RunClosedLoop(cfg, o);
  for (const CycleReport& c : r.cycles) {
    EXPECT_GT(c.metrics.max_lift_m, 0.0165);
    EXPECT_LT(std::abs(c.energy.balance.relative_residual), 0.01);
    EXPECT_GT(c.events.opening.loss_tank_edge_b_j, 0.0);    // B drained while opening
    EXPECT_GT(c.events.closing.loss_supply_edge_b_j, 0.0);  // B filled while closing
    EXPECT_EQ(c.metrics.contact_loss_count, 0);             // one rigid body
  }
  EXPECT_LT(r.cycles.back().metrics.max_abs_tracking_error_m, 0.5e-3);
  EXPECT_TRUE(r.cycles[1].metrics.closed_phase.seated());
}

// The two-stage piston displaces less oil above the switch lift: less pump energy per cycle
// than the single-stage actuator under the same controller, and the balance still closes.
TEST(ClosedLoopTest, TwoStagePistonNeedsLessPumpEnergy) {
  const std::string two_stage = "plant:\n  two_stage: {switch_lift_mm: 5, area_ratio: 0.8}\n";
  const RunResult single = RunP(2), two = RunP(2, two_stage);
  const double e1 = single.cycles.back().energy.balance.pump_j;
  const double e2 = two.cycles.back().energy.balance.pump_j;
  EXPECT_LT(e2, e1);
  EXPECT_GT(e2, 0.7 * e1);
  EXPECT_LT(std::abs(two.cycles.back().energy.balance.relative_residual), 0.01);
  EXPECT_GT(two.cycles.back().metrics.max_lift_m, 0.0165);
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

// --- The fast integrator against the reference (issue 8): the same answers. ---------------

RunResult RunWithIntegrator(const std::string& config_file, IntegratorKind kind, int cycles,
                            double reference_step_s = 10e-6) {
  RunConfig c = LoadRunConfig(Configs() + config_file);
  c.simulation.integrator.kind = kind;
  c.simulation.step_s = reference_step_s;
  c.simulation.integrator.reference_step_s = reference_step_s;
  c.simulation.trace_interval_s = 0.1e-3;
  RunOptions o;
  o.cycles = cycles;
  return RunClosedLoop(c, o);
}

double MaxLiftDifferenceM(const RunResult& a, const RunResult& b) {
  const std::size_t n = a.trace.columns.size();
  std::size_t col = 0;
  while (col < n && a.trace.columns[col] != "y_actuator_m") ++col;
  EXPECT_LT(col, n);
  EXPECT_EQ(a.trace.rows(), b.trace.rows());
  double worst = 0.0;
  for (std::size_t r = 0; r < std::min(a.trace.rows(), b.trace.rows()); ++r) {
    worst = std::max(worst, std::abs(a.trace.values[r * n + col] - b.trace.values[r * n + col]));
  }
  return worst;
}

// The continuous P loop: trajectories agree (the trace rows of both are on the same 0.1 ms grid,
// the fast method's interpolated inside its steps). Its dwell at full lift sticks and breaks
// away under a slowly rising p_A, which is where the two drift apart most.
TEST(ClosedLoopTest, FastIntegratorMatchesTheReferenceOnTheClosedPLoop) {
  const RunResult ref = RunWithIntegrator("w20-exhaust-p.yaml", IntegratorKind::kReference, 3);
  const RunResult fast = RunWithIntegrator("w20-exhaust-p.yaml", IntegratorKind::kFast, 3);
  EXPECT_EQ(ref.integrator, "reference");
  EXPECT_EQ(fast.integrator, "fast");
  const double dy = MaxLiftDifferenceM(fast, ref);
  std::printf("[ measured ] P loop, 3 cycles: lift within %.2f um, %llu vs %llu steps\n", dy * 1e6,
              static_cast<unsigned long long>(fast.integrator_steps),
              static_cast<unsigned long long>(ref.integrator_steps));
  EXPECT_LT(dy, 10e-6);
  for (std::size_t i = 0; i < ref.cycles.size(); ++i) {
    const CycleReport& a = fast.cycles[i];
    const CycleReport& b = ref.cycles[i];
    EXPECT_NEAR(a.metrics.seating_velocity_m_s, b.metrics.seating_velocity_m_s, 0.02) << i;
    EXPECT_NEAR(a.energy.balance.pump_j / b.energy.balance.pump_j, 1.0, 0.005) << i;
    EXPECT_LT(std::abs(a.energy.balance.relative_residual), 0.01) << i;
  }
  EXPECT_LT(fast.integrator_steps * 4, ref.integrator_steps);
}

// MBC (2 % spool steps) and MBDC pick discrete commands: a difference far below the sensor
// resolution flips one decision, after which the trajectories differ as much as two runs of
// the reference with 10 and 5 us steps do (72 um on MBC). Compared on the cycle metrics.
TEST(ClosedLoopTest, FastIntegratorMatchesTheReferenceOnMbcAndMbdcCycleMetrics) {
  for (const char* config : {"w20-exhaust-mbc.yaml", "w20-exhaust-3p3.yaml"}) {
    const int cycles = 8;
    const RunResult ref = RunWithIntegrator(config, IntegratorKind::kReference, cycles);
    const RunResult fast = RunWithIntegrator(config, IntegratorKind::kFast, cycles);
    // Medians of the settled cycles: one cycle of a dwell limit cycle (which both show now and
    // then, in different cycles) should not decide the comparison.
    std::vector<double> er, ef;
    double pump_ref = 0.0, pump_fast = 0.0;
    for (int i = 2; i < cycles; ++i) {
      er.push_back(ref.cycles[i].metrics.max_abs_tracking_error_m);
      ef.push_back(fast.cycles[i].metrics.max_abs_tracking_error_m);
      pump_ref += ref.cycles[i].energy.balance.pump_j / (cycles - 2);
      pump_fast += fast.cycles[i].energy.balance.pump_j / (cycles - 2);
      EXPECT_LT(std::abs(fast.cycles[i].energy.balance.relative_residual), 0.01);
    }
    std::sort(er.begin(), er.end());
    std::sort(ef.begin(), ef.end());
    const double e_ref = 0.5 * (er[2] + er[3]), e_fast = 0.5 * (ef[2] + ef[3]);
    std::printf("[ measured ] %s cycles 2-7: median max|e| %.3f / %.3f mm, pump %.1f / %.1f J\n",
                config, e_fast * 1e3, e_ref * 1e3, pump_fast, pump_ref);
    // The first cycle agrees closely (its decisions are the same; MBC flips one in its second
    // cycle, the 3+3 MBDC in its fourth).
    EXPECT_NEAR(fast.cycles[0].metrics.max_abs_tracking_error_m,
                ref.cycles[0].metrics.max_abs_tracking_error_m, 20e-6)
        << config;
    // The 3+3 seating of cycle 0 is the exception: there the 10 us reference itself flips a
    // late closing decision (131 against 133 switches; 0.496 m/s), while RK4 at 5 and 2 us and
    // the fast method agree (133 switches, 0.517 m/s). Judged against the 5 us reference.
    const bool flips = std::string(config) == "w20-exhaust-3p3.yaml";
    const RunResult ref_fine =
        flips ? RunWithIntegrator(config, IntegratorKind::kReference, 1, 5e-6) : RunResult{};
    EXPECT_NEAR(fast.cycles[0].metrics.seating_velocity_m_s,
                (flips ? ref_fine : ref).cycles[0].metrics.seating_velocity_m_s, 0.02)
        << config;
    // After that, statistically. The MBC loop is regular; the 3+3 MBDC loop of this config
    // falls into a dwell limit cycle now and then (0.38 .. 0.83 mm from cycle to cycle with
    // either integrator), so six cycles say nothing about its median.
    if (std::string(config) == "w20-exhaust-mbc.yaml") {
      EXPECT_NEAR(e_fast, e_ref, 0.05e-3);
      std::vector<double> sr, sf;
      for (int i = 2; i < cycles; ++i) {
        sr.push_back(ref.cycles[i].metrics.seating_velocity_m_s);
        sf.push_back(fast.cycles[i].metrics.seating_velocity_m_s);
      }
      std::sort(sr.begin(), sr.end());
      std::sort(sf.begin(), sf.end());
      EXPECT_NEAR(0.5 * (sf[2] + sf[3]), 0.5 * (sr[2] + sr[3]), 0.03);
    }
    EXPECT_NEAR(pump_fast / pump_ref, 1.0, 0.01) << config;
  }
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
    // Cycle 0 starts from rest with the advance and the crack pressure not yet learned: it
    // seats at 0.517 m/s (RK4 at 5 and 2 us agree). From cycle 1 on the requirement holds.
    if (c.metrics.cycle > 0) {
      EXPECT_LT(std::abs(c.metrics.seating_velocity_m_s), 0.5);
    }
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
