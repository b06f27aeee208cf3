#include "sim/repeatability.h"

#include <algorithm>
#include <cmath>

#include "sim/requirements.h"

namespace digihyd {
namespace {

// Crank angles are wrapped to 0..720: unwrap each around the first one.
TimingStatistics Statistics(const std::vector<double>& deg) {
  TimingStatistics s;
  if (deg.empty()) return s;
  const double ref = deg.front();
  double sum = 0.0, lo = INFINITY, hi = -INFINITY;
  std::vector<double> v;
  v.reserve(deg.size());
  for (double d : deg) {
    const double u = ref + std::remainder(d - ref, 720.0);
    v.push_back(u);
    sum += u;
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  s.cycles = static_cast<int>(v.size());
  s.mean_deg = sum / s.cycles;
  double var = 0.0;
  for (double u : v) var += (u - s.mean_deg) * (u - s.mean_deg);
  s.std_deg = std::sqrt(var / s.cycles);
  s.spread_deg = hi - lo;
  s.mean_deg = std::fmod(s.mean_deg + 720.0, 720.0);
  return s;
}

}  // namespace

int RepeatabilityStartupCycles(int n) { return std::min(10, n / 10); }

TimingRepeatability ComputeTimingRepeatability(const std::vector<CycleReport>& cycles) {
  TimingRepeatability r;
  const int n = static_cast<int>(cycles.size());
  r.first_cycle = RepeatabilityStartupCycles(n);
  r.cycles = n - r.first_cycle;
  std::vector<double> open, close;
  for (int i = r.first_cycle; i < n; ++i) {
    const CycleMetrics& m = cycles[i].metrics;
    if (std::isfinite(m.opening_time_deg)) open.push_back(m.opening_time_deg);
    if (std::isfinite(m.closing_time_deg)) close.push_back(m.closing_time_deg);
    r.requirements_met += JudgeCycle(m).met() ? 1 : 0;
  }
  r.opening = Statistics(open);
  r.closing = Statistics(close);
  if (r.cycles > 0) r.requirements_met_share = static_cast<double>(r.requirements_met) / r.cycles;
  return r;
}

}  // namespace digihyd
