#pragma once
// Timing repeatability over a run (metrics.md "Repeatability"): the spread (max - min) and the
// standard deviation of the opening and closing timing (10 % lift, deg CA) over the run's
// cycles after the start-up, and the share of those cycles that meet every requirement
// (sim/requirements.h). The first min(10, n / 10) cycles are start-up (the advance loop and
// any learning settle there) and are left out.

#include <vector>

#include "sim/run_result.h"

namespace digihyd {

struct TimingStatistics {
  int cycles = 0;  // cycles with a valid timing
  double mean_deg = CycleMetrics::kNaN;
  double spread_deg = CycleMetrics::kNaN;  // max - min
  double std_deg = CycleMetrics::kNaN;     // population standard deviation
};

struct TimingRepeatability {
  int first_cycle = 0;  // 0-based index of the first cycle judged
  int cycles = 0;       // cycles judged
  TimingStatistics opening, closing;
  int requirements_met = 0;
  double requirements_met_share = CycleMetrics::kNaN;
};

// Start-up cycles left out of a run of n cycles.
int RepeatabilityStartupCycles(int n);
TimingRepeatability ComputeTimingRepeatability(const std::vector<CycleReport>& cycles);

}  // namespace digihyd
