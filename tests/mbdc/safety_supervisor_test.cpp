#include "mbdc/safety_supervisor.h"

#include <cmath>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/lift_profile.h"
#include "core/orifice.h"
#include "valvebank/bank_config.h"
#include "valvebank/valve_bank.h"

namespace digihyd {
namespace {

// Records what it was given; commands supply code 1 and tank code 0.
class RecordingController final : public Controller {
 public:
  std::string_view Name() const override { return "recording"; }
  void Reset() override { steps = follows = 0; }
  void Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) override {
    last_m = m;
    last_ref = ref;
    ++steps;
    *out = ValveCommand{};
    out->supply_code = supply_code;
    out->tank_code = tank_code;
    out->spool_demand = 0.5;
  }
  void FollowCommand(const Measurements& m, const ReferenceSample& ref,
                     const ValveCommand& applied) override {
    last_m = m;
    last_ref = ref;
    last_followed = applied;
    ++follows;
  }
  void OnValveFault(ValveEdge edge, int index, ValveFault fault, double) override {
    fault_edge = edge;
    fault_index = index;
    last_fault = fault;
  }
  Measurements last_m;
  ReferenceSample last_ref;
  ValveCommand last_followed;
  int steps = 0, follows = 0, fault_index = -1;
  std::uint32_t supply_code = 1, tank_code = 0;
  ValveEdge fault_edge = ValveEdge::kSupply;
  ValveFault last_fault = ValveFault::kHealthy;
};

constexpr double kPeriod = 0.2e-3, kRpm = 900.0, kTankPa = 0.2e6;

// Consecutive control steps of an engine at constant speed.
struct Fixture {
  explicit Fixture(SupervisorParams p = {}, const ReferenceGenerator* refgen = nullptr,
                   bool with_banks = false) {
    p.enabled = true;
    SupervisorContext c;
    if (with_banks) {
      c.supply_bank = &banks.supply;
      c.tank_bank = &banks.tank;
    }
    c.period_s = kPeriod;
    c.supply_pressure_pa = 25e6;
    c.supply_valves = 3;
    c.tank_valves = 3;
    c.reference = refgen;
    auto inner = std::make_unique<RecordingController>();
    rec = inner.get();
    sup = std::make_unique<SafetySupervisor>(p, c, std::move(inner));
  }
  double TimeS() const { return static_cast<double>(k) * kPeriod; }
  double CrankDeg() const { return WrapCrankAngleDeg(CrankRateDegPerS(kRpm) * TimeS()); }
  ValveCommand Step(double y, const ReferenceSample& ref, double p_supply = 25e6,
                    double p_a = 8e6) {
    Measurements m;
    m.time_s = TimeS();
    m.crank_deg = CrankDeg();
    m.rpm = kRpm;
    m.position_m = y;
    m.p_supply_pa = p_supply;
    m.p_a_pa = p_a;
    m.p_tank_pa = kTankPa;
    ValveCommand out;
    sup->Step(m, ref, &out);
    ++k;
    return out;
  }
  // Closed steps on the seat until step index `until`.
  void Idle(long until) {
    while (k < until) Step(0.0, ReferenceSample{});
  }
  bool Logged(SupervisorEventKind kind, SupervisorAction action) const {
    for (int i = 0; i < sup->event_count(); ++i) {
      if (sup->event(i).kind == kind && sup->event(i).action == action) return true;
    }
    return false;
  }
  // Every event as text (failure messages).
  std::string Events() const {
    std::string s;
    for (int i = 0; i < sup->event_count(); ++i) {
      s += std::string(SupervisorEventKindName(sup->event(i).kind)) + ": " +
           DescribeSupervisorEvent(sup->event(i)) + "\n";
    }
    return s;
  }
  struct Banks {
    ValveBank supply{DefaultValveBanksConfig().supply_bank};
    ValveBank tank{DefaultValveBanksConfig().tank_bank};
  } banks;
  long k = 0;
  RecordingController* rec = nullptr;
  std::unique_ptr<SafetySupervisor> sup;
};

ReferenceSample Closed() { return ReferenceSample{}; }

ReferenceSample Lift(double y, double v = 0.0, ProfilePhase phase = ProfilePhase::kDwell) {
  ReferenceSample r;
  r.target_m = r.position_m = y;
  r.velocity_m_s = v;
  r.phase = phase;
  return r;
}

// Position plausibility off (no jump or frozen faults from the test's step sequences).
SupervisorParams Lenient(int startup_strokes = 0) {
  SupervisorParams p;
  p.startup_strokes = startup_strokes;
  p.max_speed_m_s = 1e3;
  p.frozen_min_speed_m_s = 1e3;
  return p;
}

// Lenient, and the run may start with the valve open (the flow-check tests start at a lift).
SupervisorParams StartsOpen() {
  SupervisorParams p = Lenient();
  p.startup_offset_tolerance_m = 0.02;
  return p;
}

TEST(SafetySupervisorTest, FirstStrokesRunAtReducedLiftThenFull) {
  SupervisorParams p = Lenient(1);
  p.startup_lift_fraction = 0.5;
  Fixture f(p);
  f.Idle(100);  // 108 deg: far from the piston
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kStartupStrokes, SupervisorAction::kReducedLift));
  f.Step(0.004, Lift(0.010, 1.0, ProfilePhase::kOpening));
  EXPECT_DOUBLE_EQ(f.rec->last_ref.position_m, 0.005);
  EXPECT_DOUBLE_EQ(f.rec->last_ref.velocity_m_s, 0.5);
  f.Step(0.0, Closed());  // the first event has ended
  f.Step(0.004, Lift(0.010, 1.0, ProfilePhase::kOpening));
  EXPECT_DOUBLE_EQ(f.rec->last_ref.position_m, 0.010);
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kNormal);
}

TEST(SafetySupervisorTest, StartupOffsetKeepsTheValvesInTheSafeState) {
  Fixture f;
  const ValveCommand c = f.Step(0.002, Closed());  // 2 mm on a closed valve
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kSafeState);
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kStartupCheck, SupervisorAction::kFastShutdown));
  EXPECT_EQ(c.supply_code, 0u);
  EXPECT_EQ(c.tank_code, 7u);
  EXPECT_DOUBLE_EQ(c.spool_demand, -1.0);
  EXPECT_EQ(f.rec->steps, 0);
  EXPECT_EQ(f.rec->follows, 1);  // the tracking controller follows the safe command
}

TEST(SafetySupervisorTest, LowSupplyAtStartIsAFailedCheck) {
  Fixture f;
  f.Step(0.0, Closed(), 15e6);
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kStartupCheck, SupervisorAction::kFastShutdown));
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kSafeState);
}

TEST(SafetySupervisorTest, ReferenceAbovePistonCurveIsClippedWithAnAlert) {
  Fixture f(Lenient());
  f.Idle(333);  // 359.6 deg: gas-exchange TDC inside the lead window
  const double cap = f.sup->PistonLimitM(f.CrankDeg(), kRpm);
  EXPECT_NEAR(cap, 0.006 - 0.001, 1e-9);  // clearance at TDC less the safety zone
  f.Step(0.002, Lift(0.008, -1.0, ProfilePhase::kClosing));
  EXPECT_DOUBLE_EQ(f.rec->last_ref.position_m, cap);
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kReferenceClipped, SupervisorAction::kClip));
  EXPECT_FALSE(f.Logged(SupervisorEventKind::kPistonZone, SupervisorAction::kContinue));
  // A measured lift inside the zone raises an alert.
  f.Step(0.0055, Lift(0.008, -1.0, ProfilePhase::kClosing));
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kPistonZone, SupervisorAction::kContinue));
  // Far from TDC nothing is clipped.
  f.Step(0.0, Closed());
  f.Idle(806);  // 150 deg of the next cycle
  f.Step(0.017, Lift(0.017));
  EXPECT_DOUBLE_EQ(f.rec->last_ref.position_m, 0.017);
}

TEST(SafetySupervisorTest, PositionJumpLeadsToFastShutdown) {
  Fixture f;
  f.Idle(2);
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kNormal);
  const ValveCommand c = f.Step(0.003, Closed());  // 3 mm in 0.2 ms = 15 m/s
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kPositionJump, SupervisorAction::kFastShutdown));
  EXPECT_EQ(c.tank_code, 7u);
  EXPECT_EQ(c.supply_code, 0u);
}

TEST(SafetySupervisorTest, OutOfRangeAndFrozenReadingsAreFaults) {
  {
    Fixture f;
    f.Idle(1);
    f.Step(-0.0009, Closed());
    EXPECT_EQ(f.sup->mode(), SupervisorMode::kNormal);
    f.Step(-0.0015, Closed());
    EXPECT_TRUE(
        f.Logged(SupervisorEventKind::kPositionOutOfRange, SupervisorAction::kFastShutdown));
  }
  {
    SupervisorParams p;
    p.startup_strokes = 0;
    Fixture f(p);
    f.Idle(100);
    // Reference moving at 1 m/s, the reading rising 1 mm per step, then stuck at 1 mm: a fault
    // after frozen_ms (2 ms = 10 steps).
    f.Step(0.001, Lift(0.001, 1.0, ProfilePhase::kOpening));
    for (int i = 0; i < 9; ++i) f.Step(0.001, Lift(0.001, 1.0, ProfilePhase::kOpening));
    EXPECT_EQ(f.sup->mode(), SupervisorMode::kNormal);
    f.Step(0.001, Lift(0.001, 1.0, ProfilePhase::kOpening));
    EXPECT_TRUE(f.Logged(SupervisorEventKind::kPositionFrozen, SupervisorAction::kFastShutdown));
  }
}

TEST(SafetySupervisorTest, TrackingErrorEscalatesThroughLimpAndShutdown) {
  Fixture f(Lenient());
  f.Idle(100);
  // 3.5 mm error for 1 ms (5 steps): limp, applied from the next closed period.
  for (int i = 0; i < 4; ++i) f.Step(0.0065, Lift(0.010));
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kNormal);
  f.Step(0.0065, Lift(0.010));
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kLimp);
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kTrackingError, SupervisorAction::kLimp));
  f.Step(0.010, Lift(0.010));
  EXPECT_DOUBLE_EQ(f.rec->last_ref.position_m, 0.010);  // not in the middle of an event
  f.Step(0.0, Closed());
  f.Step(0.003, Lift(0.010));
  EXPECT_DOUBLE_EQ(f.rec->last_ref.position_m, 0.006);  // 60 % lift
  // 5.5 mm below the 6 mm limp lift for 1 ms: controlled shutdown; the reference is held closed
  // from the next closed period, and the safe state follows once the valve has settled on its
  // seat (5 ms).
  for (int i = 0; i < 5; ++i) f.Step(0.0005, Lift(0.010));
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kControlledShutdown);
  f.Step(0.0, Closed());
  f.Step(0.0, Lift(0.010, 1.0, ProfilePhase::kOpening));
  EXPECT_DOUBLE_EQ(f.rec->last_ref.position_m, 0.0);
  for (int i = 0; i < 30; ++i) f.Step(0.0, Lift(0.010, 1.0, ProfilePhase::kOpening));
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kSafeState);
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kShutdownComplete, SupervisorAction::kSafeState));
}

TEST(SafetySupervisorTest, LargeTrackingErrorIsAFastShutdown) {
  Fixture f(Lenient());
  f.Idle(100);
  for (int i = 0; i < 5; ++i) f.Step(0.0015, Lift(0.010));
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kSafeState);
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kTrackingError, SupervisorAction::kFastShutdown));
}

TEST(SafetySupervisorTest, CrankLossTakesAVirtualAngleForABoundedTime) {
  PolynomialProfileParams pp;
  const ReferenceGenerator refgen(LiftProfile::Polynomial(pp));
  SupervisorParams p = Lenient();
  p.crank_loss_max_deg = 90.0;
  Fixture f(p, &refgen);
  f.Idle(50);
  const double rate = CrankRateDegPerS(kRpm);
  // The sensor freezes at step 49's angle; the supervisor extrapolates from the last rpm.
  Measurements m;
  m.rpm = kRpm;
  m.p_supply_pa = 25e6;
  m.crank_deg = WrapCrankAngleDeg(rate * 49 * kPeriod);
  ValveCommand out;
  for (long k = 50; k < 60; ++k) {
    m.time_s = static_cast<double>(k) * kPeriod;
    f.sup->Step(m, Closed(), &out);
    EXPECT_NEAR(f.rec->last_m.crank_deg, rate * m.time_s, 1e-9);
  }
  EXPECT_TRUE(f.sup->crank_virtual());
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kCrankLoss, SupervisorAction::kVirtualAngle));
  EXPECT_FALSE(
      f.Logged(SupervisorEventKind::kCrankVirtualLimit, SupervisorAction::kControlledShutdown));
  // The reference comes from the generator at the virtual angle (in the rise at 150 deg); past
  // 90 deg of virtual angle the loss leads to a controlled shutdown.
  for (long k = 60; k <= 139; ++k) {
    m.time_s = static_cast<double>(k) * kPeriod;
    f.sup->Step(m, Closed(), &out);
  }
  ReferenceSample expected;
  refgen.Sample(rate * m.time_s, kRpm, &expected);

  EXPECT_GT(expected.position_m, 0.001);
  EXPECT_DOUBLE_EQ(f.rec->last_ref.position_m, expected.position_m);
  EXPECT_TRUE(
      f.Logged(SupervisorEventKind::kCrankVirtualLimit, SupervisorAction::kControlledShutdown));
  // The sensor comes back: the measured angle takes over again.
  m.time_s = 140 * kPeriod;
  m.crank_deg = rate * m.time_s;
  f.sup->Step(m, Closed(), &out);  // a jump from the frozen value: still implausible
  m.time_s = 141 * kPeriod;
  m.crank_deg = rate * m.time_s;
  f.sup->Step(m, Closed(), &out);
  EXPECT_FALSE(f.sup->crank_virtual());
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kCrankRestored, SupervisorAction::kResume));
}

TEST(SafetySupervisorTest, LowSupplyPressureGoesToLimp) {
  Fixture f;
  f.Idle(1);
  for (int i = 0; i < 4; ++i) f.Step(0.0, Closed(), 16e6);
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kNormal);
  f.Step(0.0, Closed(), 16e6);
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kLimp);
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kSupplyLow, SupervisorAction::kLimp));
}

TEST(SafetySupervisorTest, FaultHookReachesTheTrackingController) {
  Fixture f;
  f.sup->OnValveFault(ValveEdge::kSupply, 2, ValveFault::kStuckClosed, 1.0);
  EXPECT_EQ(f.rec->fault_index, 2);
  EXPECT_EQ(f.rec->last_fault, ValveFault::kStuckClosed);
}

// a = (K_T,avail g(p_c - p_T) - K_P,stuck g(p_S - p_c)) / (K_T,all g(p_c - p_T)).
TEST(SafetySupervisorTest, StuckValvesLowerTheClosingAuthorityByTheSafeStatesFlow) {
  Fixture f(Lenient(), nullptr, true);
  EXPECT_DOUBLE_EQ(f.sup->closing_authority(), 1.0);
  const ValveBank& t = f.banks.tank;
  const ValveBank& s = f.banks.supply;
  const double k_all = t.FullFlowCoefficient();
  f.sup->OnValveFault(ValveEdge::kTank, 2, ValveFault::kStuckClosed, 1.0);
  EXPECT_EQ(f.rec->fault_index, 2);  // still forwarded
  const double k3 = t.valve(2).NominalFlowCoefficient();
  EXPECT_NEAR(f.sup->closing_authority(), (k_all - k3) / k_all, 1e-12);
  f.sup->OnValveFault(ValveEdge::kTank, 2, ValveFault::kHealthy, 1.0);
  EXPECT_DOUBLE_EQ(f.sup->closing_authority(), 1.0);
  f.sup->OnValveFault(ValveEdge::kSupply, 2, ValveFault::kStuckOpen, 1.0);
  const double pc = SupervisorParams{}.closing_pressure_pa, dpt = 0.05e6;
  const double p_t = 101325.0;  // before the first step: atmospheric
  const double g_t = OrificeG(pc - p_t, dpt), g_p = OrificeG(25e6 - pc, dpt);
  EXPECT_NEAR(f.sup->closing_authority(),
              (k_all * g_t - s.valve(2).NominalFlowCoefficient() * g_p) / (k_all * g_t), 1e-12);
  EXPECT_EQ(f.sup->stuck_open(ValveEdge::kSupply), 4u);
  EXPECT_LT(f.sup->closing_authority(), 0.6);
}

TEST(SafetySupervisorTest, LowAuthorityTripsTheCollisionCheckEarlier) {
  // A lift the healthy bank can still close in front of the piston but one with its largest
  // tank valve stuck closed cannot.
  auto trips = [](bool fault) {
    SupervisorParams p = Lenient();
    p.flow_check = false;  // the test's lift jump is no flow evidence
    Fixture f(p, nullptr, true);
    if (fault) f.sup->OnValveFault(ValveEdge::kTank, 2, ValveFault::kStuckClosed, 1.0);
    const double a = f.sup->closing_authority();
    while (f.CrankDeg() < 250.0) f.Step(0.0, Closed());
    const double healthy = f.sup->PistonLimitM(f.CrankDeg(), kRpm, 1.7);
    const double faulty = f.sup->PistonLimitM(f.CrankDeg(), kRpm, 1.7 * (fault ? a : 0.43));
    EXPECT_GT(healthy, faulty + 1e-3);
    const double y = 0.5 * (healthy + faulty);
    f.rec->tank_code = 0;
    f.Step(y, Lift(0.017));
    return f.Logged(SupervisorEventKind::kCollisionRisk, SupervisorAction::kFastShutdown);
  };
  EXPECT_FALSE(trips(false));
  EXPECT_TRUE(trips(true));
}

// Chamber A sees no outflow (lift and p_A constant) while the largest tank valve is commanded
// open alone: that valve is stuck closed.
TEST(SafetySupervisorTest, FlowCheckFindsATankValveThatDoesNotOpen) {
  Fixture f(StartsOpen(), nullptr, true);
  f.k = 167;  // 180 deg: the piston far away
  f.rec->supply_code = 0;
  f.rec->tank_code = 4;
  for (int i = 0; i < 20; ++i) f.Step(0.010, Lift(0.010), 25e6, 8e6);
  EXPECT_EQ(f.sup->stuck_closed(ValveEdge::kTank), 4u) << f.Events();
  EXPECT_EQ(f.rec->fault_edge, ValveEdge::kTank);  // told
  EXPECT_EQ(f.rec->fault_index, 2);
  EXPECT_EQ(f.rec->last_fault, ValveFault::kStuckClosed);
  EXPECT_TRUE(f.Logged(SupervisorEventKind::kValveFlowFault, SupervisorAction::kLimp));
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kLimp);
  EXPECT_LT(f.sup->closing_authority(), 0.5);
}

TEST(SafetySupervisorTest, FlowCheckAcceptsAClosingThatPassesTheCommandedFlow) {
  Fixture f(StartsOpen(), nullptr, true);
  f.k = 167;  // 180 deg: the piston far away
  f.rec->supply_code = 0;
  f.rec->tank_code = 4;
  const double pa = 8e6;
  const double v =
      -f.banks.tank.valve(2).NominalFlowCoefficient() * OrificeG(pa - kTankPa, 0.05e6) / 7.07e-4;
  double y = 0.015;
  // The valve, commanded at the first step, opens after its delay, along its ramp: the lift
  // falls at x(t) Q_T / A_A.
  const OnOffValve& valve = f.banks.tank.valve(2);
  OnOffValveState state;
  valve.Command(true, f.TimeS(), &state);
  for (int i = 0; i < 20; ++i) {
    const double t = f.TimeS();
    y += v * 0.5 * (valve.Opening(t, state) + valve.Opening(t - kPeriod, state)) * kPeriod;
    f.Step(y, Lift(y), 25e6, pa);
  }
  EXPECT_LT(y, 0.015 - 10 * kPeriod * std::abs(v));  // it did close
  EXPECT_EQ(f.sup->stuck_closed(ValveEdge::kTank), 0u);
  EXPECT_EQ(f.sup->event_count(), 0) << f.Events();
  EXPECT_DOUBLE_EQ(f.sup->closing_authority(), 1.0);
}

// Nothing commanded open, yet the valve opens at the flow of the largest supply valve.
TEST(SafetySupervisorTest, FlowCheckFindsASupplyValveStuckOpen) {
  Fixture f(StartsOpen(), nullptr, true);
  f.k = 167;  // 180 deg: the piston far away
  f.rec->supply_code = 0;
  f.rec->tank_code = 0;
  const double pa = 10e6;
  const double v =
      f.banks.supply.valve(2).NominalFlowCoefficient() * OrificeG(25e6 - pa, 0.05e6) / 7.07e-4;
  double y = 0.005;
  for (int i = 0; i < 10; ++i) {
    y += v * kPeriod;
    f.Step(y, Lift(0.005), 25e6, pa);
  }
  EXPECT_EQ(f.sup->stuck_open(ValveEdge::kSupply), 4u) << f.Events();
  EXPECT_EQ(f.rec->last_fault, ValveFault::kStuckOpen);
  EXPECT_LT(f.sup->closing_authority(), 0.6);
}

// Near tank pressure chamber A cavitates: a valve coasting open with nothing commanded is no
// evidence of a stuck-open supply valve there.
TEST(SafetySupervisorTest, FlowCheckSaysNothingWhileChamberAIsAtTankPressure) {
  Fixture f(StartsOpen(), nullptr, true);
  f.k = 167;
  f.rec->supply_code = 0;
  f.rec->tank_code = 0;
  double y = 0.010;
  for (int i = 0; i < 10; ++i) {
    y += 1.5 * kPeriod;  // 1.5 m/s overshoot on the valve train's momentum
    f.Step(y, Lift(0.012), 25e6, 0.3e6);
  }
  EXPECT_EQ(f.sup->stuck_open(ValveEdge::kSupply), 0u) << f.Events();
  EXPECT_DOUBLE_EQ(f.sup->closing_authority(), 1.0);
}

TEST(SafetySupervisorTest, ResetForgetsModeAndEvents) {
  Fixture f;
  f.Step(0.002, Closed());
  ASSERT_EQ(f.sup->mode(), SupervisorMode::kSafeState);
  f.sup->OnValveFault(ValveEdge::kTank, 2, ValveFault::kStuckClosed, 1.0);
  f.sup->Reset();
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kNormal);
  EXPECT_EQ(f.sup->stuck_closed(ValveEdge::kTank), 0u);
  EXPECT_EQ(f.sup->event_count(), 0);
}

TEST(SafetySupervisorTest, SectionLoaderReadsUnitsAndRejectsBadLevels) {
  const ConfigNode ok = ConfigNode::FromString(
      "supervisor: {enabled: true, limp_error_mm: 2, frozen_ms: 3, position_fault_action: "
      "controlled_shutdown, closing_pressure_mpa: 7, flow_check_ms: 0.6, valve_fault_action: "
      "fast_shutdown}\n",
      "s.yaml");
  const SupervisorParams p = LoadSupervisorSection(ok.Section("supervisor"));
  EXPECT_TRUE(p.enabled);
  EXPECT_DOUBLE_EQ(p.limp_error_m, 2e-3);
  EXPECT_DOUBLE_EQ(p.frozen_s, 3e-3);
  EXPECT_EQ(p.position_fault_action, SupervisorAction::kControlledShutdown);
  EXPECT_DOUBLE_EQ(p.closing_pressure_pa, 7e6);
  EXPECT_DOUBLE_EQ(p.flow_check_s, 0.6e-3);
  EXPECT_EQ(p.valve_fault_action, SupervisorAction::kFastShutdown);
  const ConfigNode bad =
      ConfigNode::FromString("supervisor:\n  warn_error_mm: 4\n  limp_error_mm: 2\n", "s.yaml");
  try {
    LoadSupervisorSection(bad.Section("supervisor"));
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("s.yaml:3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("limp_error_mm"), std::string::npos) << e.what();
  }
  const ConfigNode action =
      ConfigNode::FromString("supervisor: {crank_loss_action: explode}\n", "s.yaml");
  EXPECT_THROW(LoadSupervisorSection(action.Section("supervisor")), ConfigError);
}

}  // namespace
}  // namespace digihyd
