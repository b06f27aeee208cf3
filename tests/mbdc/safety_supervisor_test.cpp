#include "mbdc/safety_supervisor.h"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/lift_profile.h"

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
    out->supply_code = 1;
    out->spool_demand = 0.5;
  }
  void FollowCommand(const Measurements& m, const ReferenceSample& ref,
                     const ValveCommand& applied) override {
    last_m = m;
    last_ref = ref;
    last_followed = applied;
    ++follows;
  }
  void OnValveFault(ValveEdge, int index, ValveFault fault, double) override {
    fault_index = index;
    last_fault = fault;
  }
  Measurements last_m;
  ReferenceSample last_ref;
  ValveCommand last_followed;
  int steps = 0, follows = 0, fault_index = -1;
  ValveFault last_fault = ValveFault::kHealthy;
};

constexpr double kPeriod = 0.2e-3, kRpm = 900.0;

// Consecutive control steps of an engine at constant speed.
struct Fixture {
  explicit Fixture(SupervisorParams p = {}, const ReferenceGenerator* refgen = nullptr) {
    p.enabled = true;
    SupervisorContext c;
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
  ValveCommand Step(double y, const ReferenceSample& ref, double p_supply = 25e6) {
    Measurements m;
    m.time_s = TimeS();
    m.crank_deg = CrankDeg();
    m.rpm = kRpm;
    m.position_m = y;
    m.p_supply_pa = p_supply;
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

TEST(SafetySupervisorTest, ResetForgetsModeAndEvents) {
  Fixture f;
  f.Step(0.002, Closed());
  ASSERT_EQ(f.sup->mode(), SupervisorMode::kSafeState);
  f.sup->Reset();
  EXPECT_EQ(f.sup->mode(), SupervisorMode::kNormal);
  EXPECT_EQ(f.sup->event_count(), 0);
}

TEST(SafetySupervisorTest, SectionLoaderReadsUnitsAndRejectsBadLevels) {
  const ConfigNode ok = ConfigNode::FromString(
      "supervisor: {enabled: true, limp_error_mm: 2, frozen_ms: 3, position_fault_action: "
      "controlled_shutdown}\n",
      "s.yaml");
  const SupervisorParams p = LoadSupervisorSection(ok.Section("supervisor"));
  EXPECT_TRUE(p.enabled);
  EXPECT_DOUBLE_EQ(p.limp_error_m, 2e-3);
  EXPECT_DOUBLE_EQ(p.frozen_s, 3e-3);
  EXPECT_EQ(p.position_fault_action, SupervisorAction::kControlledShutdown);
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
