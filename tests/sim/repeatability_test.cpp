#include "sim/repeatability.h"

#include <cmath>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

CycleReport Cycle(double open_deg, double close_deg, double max_error_m) {
  CycleReport c;
  c.metrics.opening_time_deg = open_deg;
  c.metrics.closing_time_deg = close_deg;
  c.metrics.max_abs_tracking_error_m = max_error_m;
  c.metrics.seating_velocity_m_s = 0.1;
  c.metrics.opening_duration_s = c.metrics.closing_duration_s = 10e-3;
  c.metrics.target_opening_duration_s = c.metrics.target_closing_duration_s = 10e-3;
  return c;
}

TEST(RepeatabilityTest, SpreadStdAndShareAfterTheStartUp) {
  std::vector<CycleReport> cycles;
  for (int i = 0; i < 3; ++i) cycles.push_back(Cycle(200.0, 500.0, 5e-3));  // start-up
  for (int i = 0; i < 27; ++i) {
    cycles.push_back(Cycle(i % 2 ? 130.0 : 131.0, i % 2 ? 0.5 : 719.5, i < 18 ? 0.3e-3 : 0.6e-3));
  }
  const TimingRepeatability t = ComputeTimingRepeatability(cycles);
  EXPECT_EQ(t.first_cycle, 3);
  EXPECT_EQ(t.cycles, 27);
  EXPECT_NEAR(t.opening.spread_deg, 1.0, 1e-12);
  EXPECT_NEAR(t.opening.std_deg, std::sqrt(0.25 - 1.0 / (4.0 * 27 * 27)), 1e-9);
  // Across the 720 -> 0 wrap: 719.5 and 0.5 are one degree apart.
  EXPECT_NEAR(t.closing.spread_deg, 1.0, 1e-9);
  EXPECT_EQ(t.requirements_met, 18);
  EXPECT_NEAR(t.requirements_met_share, 18.0 / 27.0, 1e-12);
  EXPECT_EQ(RepeatabilityStartupCycles(1000), 10);
}

}  // namespace
}  // namespace digihyd
