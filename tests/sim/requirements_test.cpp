#include "sim/requirements.h"

#include <gtest/gtest.h>

namespace digihyd {
namespace {

// A cycle that meets every requirement (the settled 3+3 default run, rounded).
CycleMetrics GoodCycle() {
  CycleMetrics m;
  m.max_abs_tracking_error_m = 0.41e-3;
  m.seating_velocity_m_s = 0.10;
  m.opening_duration_s = 10.1e-3;
  m.closing_duration_s = 10.6e-3;
  m.target_opening_duration_s = 10.8e-3;
  m.target_closing_duration_s = 10.8e-3;
  m.closed_phase.judged = true;
  m.closed_phase.complete = true;
  m.closed_phase.duration_s = 0.083;
  m.closed_phase.unseated_s = 0.0;
  m.closed_phase.unseated_fraction = 0.0;
  m.closed_phase.max_valve_lift_m = 0.0;
  return m;
}

TEST(RequirementsTest, AGoodCycleMeetsEverything) {
  const CycleVerdict v = JudgeCycle(GoodCycle());
  EXPECT_TRUE(v.met());
  EXPECT_EQ(v.MissedNames(), "");
  for (const Verdict x : v.verdicts) EXPECT_EQ(x, Verdict::kMet);
}

TEST(RequirementsTest, AnUnseatedClosedPhaseIsAMiss) {
  CycleMetrics m = GoodCycle();
  m.closed_phase.unseated_s = 0.066;  // the 3+3 hovering 0.3 mm for 80 % of the interval
  m.closed_phase.unseated_fraction = 0.8;
  m.closed_phase.max_valve_lift_m = 0.3e-3;
  const CycleVerdict v = JudgeCycle(m);
  EXPECT_FALSE(v.met());
  EXPECT_EQ(v.of(Requirement::kSeated), Verdict::kMissed);
  EXPECT_EQ(v.MissedNames(), "seated");
  // Judged up to the end of the run (last cycle) still counts.
  m.closed_phase.complete = false;
  EXPECT_EQ(JudgeCycle(m).of(Requirement::kSeated), Verdict::kMissed);
  // Not judged (no interval): not applicable, not a pass of the whole cycle by default.
  m.closed_phase = ClosedPhaseMetrics{};
  EXPECT_EQ(JudgeCycle(m).of(Requirement::kSeated), Verdict::kNotApplicable);
  EXPECT_TRUE(JudgeCycle(m).met());
}

TEST(RequirementsTest, EachLimitAndItsEdge) {
  CycleMetrics m = GoodCycle();
  m.max_abs_tracking_error_m = 0.5e-3;  // <= 0.5 mm
  EXPECT_EQ(JudgeCycle(m).of(Requirement::kTracking), Verdict::kMet);
  m.max_abs_tracking_error_m = 0.51e-3;
  EXPECT_EQ(JudgeCycle(m).MissedNames(), "tracking");
  m = GoodCycle();
  m.seating_velocity_m_s = 0.5;  // strictly below 0.5 m/s
  EXPECT_EQ(JudgeCycle(m).of(Requirement::kSeatingVelocity), Verdict::kMissed);
  m.seating_velocity_m_s = -0.2;  // sign does not matter
  EXPECT_EQ(JudgeCycle(m).of(Requirement::kSeatingVelocity), Verdict::kMet);
  m = GoodCycle();
  m.opening_duration_s = 15.5e-3;
  m.closing_duration_s = 16e-3;
  EXPECT_EQ(JudgeCycle(m).MissedNames(), "opening_duration, closing_duration");
  Requirements loose;
  loose.max_duration_s = 20e-3;
  EXPECT_TRUE(JudgeCycle(m, loose).met());
}

TEST(RequirementsTest, MissingMetricsOfAnEventAreMisses) {
  CycleMetrics m = GoodCycle();
  m.seating_velocity_m_s = CycleMetrics::kNaN;  // never seated after the event
  m.opening_duration_s = CycleMetrics::kNaN;    // never reached 98 %
  const CycleVerdict v = JudgeCycle(m);
  EXPECT_EQ(v.of(Requirement::kSeatingVelocity), Verdict::kMissed);
  EXPECT_EQ(v.of(Requirement::kOpeningDuration), Verdict::kMissed);
}

TEST(RequirementsTest, DurationsOnlyWhereTheProfileAsksForThem) {
  // 80 deg CA at 400 rpm: the target itself takes 33 ms.
  CycleMetrics m = GoodCycle();
  m.target_opening_duration_s = m.target_closing_duration_s = 32e-3;
  m.opening_duration_s = m.closing_duration_s = 31e-3;
  const CycleVerdict v = JudgeCycle(m);
  EXPECT_EQ(v.of(Requirement::kOpeningDuration), Verdict::kNotApplicable);
  EXPECT_EQ(v.of(Requirement::kClosingDuration), Verdict::kNotApplicable);
  EXPECT_TRUE(v.met());
}

TEST(RequirementsTest, ACycleWithoutAnEventJudgesOnlyTheClosedPhase) {
  CycleMetrics m;  // every metric NaN
  const CycleVerdict v = JudgeCycle(m);
  EXPECT_TRUE(v.met());
  for (const Verdict x : v.verdicts) EXPECT_EQ(x, Verdict::kNotApplicable);
}

}  // namespace
}  // namespace digihyd
