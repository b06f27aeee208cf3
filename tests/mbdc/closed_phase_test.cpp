#include "mbdc/closed_phase.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/orifice.h"
#include "mbdc/controller_config.h"
#include "mbdc/mbdc_controller.h"
#include "mbdc/p_controller.h"
#include "mbdc/reference_generator.h"
#include "valvebank/bank_config.h"

namespace digihyd {
namespace {

constexpr double kRpm = 900.0;
constexpr double kDegPerS = 6.0 * kRpm;
constexpr double kPeriodS = 0.2e-3;

// The W20 exhaust event (110 .. 370 deg) with a 0.2 ms reference advance.
const ReferenceGenerator& Reference() {
  static const ReferenceGenerator gen(LiftProfile::Polynomial(PolynomialProfileParams{}),
                                      {0.2e-3, 0.4e-3});
  return gen;
}

ClosedPhaseParams Params() {
  ClosedPhaseParams p;
  p.vent_after_close_deg = -5.0;
  p.prefill_before_open_deg = 30.0;
  p.prefill_fraction = 0.6;
  p.initial_crack_pressure_pa = 15e6;  // pre-fill target 9 MPa
  p.crack_lift_m = 0.3e-3;
  p.seated_compliance_m_per_n = 0.0;  // position = lift (the tappet correction: its own test)
  return p;
}

Measurements At(double crank_deg, double position_m, double p_a_pa) {
  Measurements m;
  m.time_s = crank_deg / kDegPerS;
  m.crank_deg = WrapCrankAngleDeg(crank_deg);
  m.rpm = kRpm;
  m.position_m = position_m;
  m.p_supply_pa = 25e6;
  m.p_a_pa = p_a_pa;
  m.p_tank_pa = 0.3e6;
  m.has_spool_position = true;  // spool at 0
  return m;
}

ReferenceSample RefAt(double crank_deg) {
  ReferenceSample r;
  Reference().Sample(crank_deg, kRpm, &r);
  return r;
}

TEST(ClosedPhaseTest, ModesFollowTheConfiguredCrankAngles) {
  const ClosedPhaseController c(Params(), std::make_unique<PController>(PControllerParams{}));
  auto mode = [&](double deg) { return c.ModeAt(deg, RefAt(deg).phase); };
  EXPECT_EQ(mode(150.0), CommandMode::kTrack);  // rise
  EXPECT_EQ(mode(250.0), CommandMode::kTrack);  // dwell
  EXPECT_EQ(mode(340.0), CommandMode::kTrack);  // fall
  EXPECT_EQ(mode(364.9), CommandMode::kTrack);  // close end 370 - 5 deg not reached
  EXPECT_EQ(mode(365.1), CommandMode::kVent);   // the end of the fall is vented
  EXPECT_EQ(mode(600.0), CommandMode::kVent);
  EXPECT_EQ(mode(79.9), CommandMode::kVent);     // open start 110 - 30 deg
  EXPECT_EQ(mode(80.1), CommandMode::kPrefill);  // (crank angles wrap at 720)
  EXPECT_EQ(mode(800.1), CommandMode::kPrefill);
  // The reference rises 0.2 ms (1.08 deg) before the profile: tracking takes over.
  EXPECT_EQ(mode(109.5), CommandMode::kTrack);
  // Disabled: always tracking.
  ClosedPhaseParams off = Params();
  off.enabled = false;
  const ClosedPhaseController d(off, std::make_unique<PController>(PControllerParams{}));
  EXPECT_EQ(d.ModeAt(600.0, ProfilePhase::kClosed), CommandMode::kTrack);
}

TEST(ClosedPhaseTest, RejectsAVentThatComesAfterThePrefill) {
  ClosedPhaseParams p = Params();
  p.vent_after_close_deg = 300.0;  // 370 + 300 = 670 deg: after the pre-fill at 110 + 720 - 200
  p.prefill_before_open_deg = 200.0;
  EXPECT_THROW(ClosedPhaseController(p, std::make_unique<PController>(PControllerParams{})),
               InputError);
  p = Params();
  p.prefill_fraction = 1.5;
  EXPECT_THROW(ValidateClosedPhaseParams(p), InputError);
}

TEST(ClosedPhaseTest, ProportionalValveVentsToTankAndPrefillsTowardsTheTarget) {
  ClosedPhaseController c(Params(), std::make_unique<PController>(PControllerParams{76.3, 1.0}));
  ValveCommand out;
  c.Step(At(400.0, 0.0, 6e6), RefAt(400.0), &out);
  EXPECT_EQ(out.mode, CommandMode::kVent);
  EXPECT_DOUBLE_EQ(out.spool_demand, -0.1);
  // Pre-fill towards the 9 MPa target: the flow that closes the gap in 1.5 ms, as an opening.
  const ClosedPhaseParams& p = c.params();
  // The spool still passes its flow for its lag (0.8 ms) after the demand goes to 0.
  auto opening = [&](double p_a, double dp, double spool) {
    const double settles = p_a + p.proportional_k * OrificeG(25e6 - p_a, p.transition_dp_pa) *
                                     spool * 0.8e-3 / p.chamber_capacitance_m3_per_pa;
    return p.chamber_capacitance_m3_per_pa * (9e6 - settles) / 1.5e-3 /
           (p.proportional_k * OrificeG(dp, p.transition_dp_pa));
  };
  c.Step(At(800.0, 0.0, 0.3e6), RefAt(800.0), &out);
  EXPECT_EQ(out.mode, CommandMode::kPrefill);
  EXPECT_NEAR(out.spool_demand, opening(0.3e6, 24.7e6, 0.0), 1e-12);
  EXPECT_GT(out.spool_demand, 0.05);
  Measurements open = At(800.5, 0.0, 3e6);
  open.spool_position = 0.02;
  c.Step(open, RefAt(800.5), &out);
  EXPECT_NEAR(out.spool_demand, opening(3e6, 22e6, 0.02), 1e-12);
  EXPECT_LT(out.spool_demand, opening(3e6, 22e6, 0.0));
  c.Step(At(801.0, 0.0, 5e6), RefAt(801.0), &out);
  EXPECT_NEAR(out.spool_demand, opening(5e6, 20e6, 0.0), 1e-12);
  EXPECT_GT(out.spool_demand, 0.0);
  c.Step(At(802.0, 0.0, 10e6), RefAt(802.0), &out);  // above: back through A->T
  EXPECT_NEAR(out.spool_demand, std::max(-0.1, opening(10e6, 9.7e6, 0.0)), 1e-12);
  EXPECT_LT(out.spool_demand, 0.0);
  c.Step(At(803.0, 0.0, 5e6), RefAt(803.0), &out);  // reached once: it never fills again
  EXPECT_EQ(out.spool_demand, 0.0);
  // The rise: the P controller's own command.
  const ReferenceSample r = RefAt(830.0);
  c.Step(At(830.0, 0.0, 9e6), r, &out);
  EXPECT_EQ(out.mode, CommandMode::kTrack);
  EXPECT_NEAR(out.spool_demand, 76.3 * r.position_m, 1e-12);
}

// A chamber A driven by the banks the wrapper commands: dp_A/dt = (Q_P - Q_T) / C_A.
struct Chamber {
  ValveBank supply, tank;
  ValveBankState ps{}, ts{};
  double p_a = 6e6;
  double capacitance = 4.7e-5 / 1.2e9;
  void Advance(double t0, double dt) {
    BankEdgeValues p, q;
    supply.Evaluate(t0, ps, &p);
    tank.Evaluate(t0, ts, &q);
    const double qp = p.k_sum * OrificeG(25e6 - p_a, 0.05e6);
    const double qt = q.k_sum * OrificeG(p_a - 0.3e6, 0.05e6);
    p_a += (qp - qt) * dt / capacitance;
  }
};

TEST(ClosedPhaseTest, BanksVentThenPrefillToTheTargetAndTheTrackerFollows) {
  const ValveBanksConfig cfg = DefaultValveBanksConfig();
  const ValveBank supply(cfg.supply_bank), tank(cfg.tank_bank);
  auto tracker = std::make_unique<MbdcController>(MbdcParams{}, supply, tank);
  const MbdcController& mbdc = *tracker;
  ClosedPhaseController c(Params(), std::move(tracker), supply, tank);
  Chamber ch{supply, tank};
  ValveCommand out;
  bool vented = false, prefilled = false, tracked = false;
  double p_at_handover = 0.0;
  const double dt = 10e-6;
  const double t0 = 365.5 / kDegPerS, t1 = 830.0 / kDegPerS;
  CommandMode last = CommandMode::kVent;
  int k = 0;
  for (double t = t0; t < t1; t += dt, ++k) {
    if (k % 20 == 0) {
      const double deg = t * kDegPerS;
      c.Step(At(deg, 0.0, ch.p_a), RefAt(deg), &out);
      ch.supply.ApplyCode(out.supply_code, t, &ch.ps);
      ch.tank.ApplyCode(out.tank_code, t, &ch.ts);
      if (out.mode == CommandMode::kVent) {
        vented = true;
        EXPECT_EQ(out.supply_code, 0u);
        EXPECT_EQ(out.tank_code, 1u);              // the smallest tank valve
        EXPECT_EQ(mbdc.previous_tank_code(), 1u);  // the tracker followed
      }
      if (out.mode == CommandMode::kPrefill) {
        prefilled = true;
        EXPECT_EQ(out.tank_code, 0u);
        EXPECT_LE(out.supply_code, 1u);  // the smallest supply valve or nothing
        EXPECT_EQ(mbdc.previous_supply_code(), out.supply_code);
      }
      if (out.mode == CommandMode::kTrack && last == CommandMode::kPrefill) {
        tracked = true;
        p_at_handover = ch.p_a;
      }
      last = out.mode;
      if (deg > 420.0 && deg < 700.0) {
        EXPECT_LT(ch.p_a, 0.4e6) << deg;  // vented
      }
    }
    ch.Advance(t, dt);
  }
  EXPECT_TRUE(vented);
  EXPECT_TRUE(prefilled);
  EXPECT_TRUE(tracked);
  // 0.6 * 15 MPa, within about one control period of the smallest valve's flow.
  EXPECT_NEAR(p_at_handover, 9e6, 1.5e6);
}

TEST(ClosedPhaseTest, LearnsTheCrackingPressureAndAbortsAPrefillThatLiftsTheValve) {
  ClosedPhaseParams p = Params();
  p.initial_crack_pressure_pa = 0.0;
  ClosedPhaseController c(p, std::make_unique<PController>(PControllerParams{}));
  ValveCommand out;
  // No cracking pressure yet: the pre-fill angle keeps venting.
  c.Step(At(400.0, 0.0, 0.3e6), RefAt(400.0), &out);
  c.Step(At(800.0, 0.0, 0.3e6), RefAt(800.0), &out);
  EXPECT_EQ(out.mode, CommandMode::kVent);
  // The rise passes 0.3 mm at 18 MPa; the valve was still at rest (below 0.15 mm) at 15 MPa:
  // that is the pressure it cracked from.
  c.Step(At(835.0, 0.1e-3, 15e6), RefAt(835.0), &out);
  c.Step(At(836.0, 0.4e-3, 18e6), RefAt(836.0), &out);
  EXPECT_DOUBLE_EQ(c.crack_pressure_pa(), 15e6);
  EXPECT_DOUBLE_EQ(c.prefill_pressure_pa(), 0.6 * 15e6);  // below p_crack - 2 MPa
  // Higher in the next cycle: learned with gain 0.5.
  c.Step(At(1120.0, 0.0, 0.3e6), RefAt(1120.0), &out);
  c.Step(At(1554.0, 0.1e-3, 17e6), RefAt(1554.0), &out);
  c.Step(At(1555.0, 0.5e-3, 20e6), RefAt(1555.0), &out);
  EXPECT_DOUBLE_EQ(c.crack_pressure_pa(), 16e6);
  // Next closed phase: the load fell and the pre-fill lifts the valve from 5 MPa.
  c.Step(At(1840.0, 0.0, 0.3e6), RefAt(1840.0), &out);
  c.Step(At(2240.0, 0.0, 5e6), RefAt(2240.0), &out);
  EXPECT_EQ(out.mode, CommandMode::kPrefill);
  c.Step(At(2241.0, 0.35e-3, 8e6), RefAt(2241.0), &out);
  EXPECT_EQ(out.mode, CommandMode::kVent);  // aborted for the rest of this closed phase
  EXPECT_LT(out.spool_demand, 0.0);
  EXPECT_DOUBLE_EQ(c.crack_pressure_pa(), 10.5e6);
  c.Step(At(2242.0, 0.1e-3, 1e6), RefAt(2242.0), &out);
  EXPECT_EQ(out.mode, CommandMode::kVent);
  // A small pressure margin caps the target: min(0.6 * 10.5, 10.5 - 5) MPa.
  ClosedPhaseParams q = p;
  q.prefill_margin_pa = 5e6;
  q.initial_crack_pressure_pa = 10.5e6;
  const ClosedPhaseController d(q, std::make_unique<PController>(PControllerParams{}));
  EXPECT_DOUBLE_EQ(d.prefill_pressure_pa(), 5.5e6);
}

TEST(ClosedPhaseTest, TheTappetCompressionOfTheSeatedActuatorIsNotLift) {
  ClosedPhaseParams p = Params();
  p.crack_lift_m = 0.05e-3;
  p.seated_compliance_m_per_n = 1e-8;  // 1e8 N/m
  ClosedPhaseController c(p, std::make_unique<PController>(PControllerParams{}));
  ValveCommand out;
  c.Step(At(400.0, 0.0, 0.3e6), RefAt(400.0), &out);
  // F = p_A * 7.07e-4 - 25e6 * 9.1e-5 press the yoke: 17 MPa, 0.0974 mm of compression, 23 um
  // of lift (at rest, below 25 um); 18 MPa, 0.1045 mm, 45 um: not cracked yet.
  c.Step(At(834.5, 0.120e-3, 17e6), RefAt(834.5), &out);
  c.Step(At(835.0, 0.150e-3, 18e6), RefAt(835.0), &out);
  EXPECT_DOUBLE_EQ(c.crack_pressure_pa(), 15e6);
  c.Step(At(835.5, 0.160e-3, 18.2e6), RefAt(835.5), &out);  // 54 um: cracked, from 17 MPa
  EXPECT_DOUBLE_EQ(c.crack_pressure_pa(), 15e6 + 0.5 * (17e6 - 15e6));
}

TEST(ClosedPhaseTest, VentAllAndFaultsChooseTheValves) {
  const ValveBanksConfig cfg = DefaultValveBanksConfig();
  const ValveBank supply(cfg.supply_bank), tank(cfg.tank_bank);
  ClosedPhaseParams p = Params();
  p.vent_tank_valves = VentTankValves::kAll;
  ClosedPhaseController all(p, std::make_unique<MbdcController>(MbdcParams{}, supply, tank), supply,
                            tank);
  ValveCommand out;
  all.Step(At(400.0, 0.0, 6e6), RefAt(400.0), &out);
  EXPECT_EQ(out.tank_code, tank.code_count() - 1);
  ClosedPhaseController smallest(
      Params(), std::make_unique<MbdcController>(MbdcParams{}, supply, tank), supply, tank);
  smallest.SetValveFault(false, 0, ValveFault::kStuckClosed, 1.0);
  smallest.SetValveFault(true, 0, ValveFault::kStuckClosed, 1.0);
  smallest.Step(At(400.0, 0.0, 6e6), RefAt(400.0), &out);
  EXPECT_EQ(out.tank_code, 2u);  // the next smallest tank valve
  smallest.Step(At(800.0, 0.0, 0.3e6), RefAt(800.0), &out);
  EXPECT_EQ(out.supply_code, 2u);
}

TEST(ClosedPhaseTest, FactoryWrapsEveryKindUnlessDisabledAndReadsTheKeys) {
  const ConfigNode root = ConfigNode::FromString(
      "controller:\n  kind: p\n  closed_phase: {vent_after_close_deg: -8, "
      "prefill_before_open_deg: 25, prefill_fraction: 0.55, crack_lift_mm: 0.25, "
      "vent_tank_valves: all, vent_spool_opening: 0.2, prefill_time_constant_ms: 3}\n",
      "c.yaml");
  const ControllerConfig cfg = LoadControllerConfig(root);
  root.Finish();
  EXPECT_DOUBLE_EQ(cfg.closed_phase.vent_after_close_deg, -8.0);
  EXPECT_DOUBLE_EQ(cfg.closed_phase.prefill_before_open_deg, 25.0);
  EXPECT_DOUBLE_EQ(cfg.closed_phase.prefill_fraction, 0.55);
  EXPECT_DOUBLE_EQ(cfg.closed_phase.crack_lift_m, 0.25e-3);
  EXPECT_EQ(cfg.closed_phase.vent_tank_valves, VentTankValves::kAll);
  EXPECT_DOUBLE_EQ(cfg.closed_phase.vent_spool_opening, 0.2);
  EXPECT_DOUBLE_EQ(cfg.closed_phase.prefill_time_constant_s, 3e-3);
  ControllerContext ctx;
  auto c = MakeController(cfg, ctx);
  EXPECT_NE(dynamic_cast<ClosedPhaseController*>(c.get()), nullptr);
  EXPECT_EQ(c->Name(), "p");
  ControllerConfig off = cfg;
  off.closed_phase.enabled = false;
  EXPECT_EQ(dynamic_cast<ClosedPhaseController*>(MakeController(off, ctx).get()), nullptr);
  EXPECT_THROW(LoadControllerConfig(ConfigNode::FromString(
                   "controller:\n  closed_phase: {prefill_fraction: 2}\n", "bad.yaml")),
               ConfigError);
}

}  // namespace
}  // namespace digihyd
