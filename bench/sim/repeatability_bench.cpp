// The repeatability run (metrics.md: 1000 cycles with noise, target under one minute): the
// MBDC 3+3 default case with `noise.level: default` (sensor noise, cylinder-pressure and
// supply variation, supply ripple rebuilding the plant at every control step), 50 cycles per
// iteration. Counters on CPU time: ms_per_cycle and s_per_1000_cycles.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>

#include "sim/closed_loop.h"
#include "sim/run_config.h"
#include "sim/variability.h"

namespace digihyd {
namespace {

std::string ConfigPath(const std::string& name) {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return std::string(s ? s : DIGIHYD_SOURCE) + "/configs/" + name;
}

void BM_RepeatabilityRun(benchmark::State& state, bool noise) {
  RunConfig cfg = LoadRunConfig(ConfigPath("w20-exhaust-3p3.yaml"));
  if (noise) cfg.noise = DefaultNoise(1);
  RunOptions o;
  o.cycles = static_cast<int>(state.range(0));
  o.record_trace = false;
  double cycles = 0.0;
  for (auto _ : state) {
    const RunResult r = RunClosedLoop(cfg, o);
    cycles += static_cast<double>(r.cycles.size());
    benchmark::DoNotOptimize(r.cycles.back().metrics.opening_time_deg);
  }
  state.counters["ms_per_cycle"] =
      benchmark::Counter(cycles * 1e-3, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["s_per_1000_cycles"] = benchmark::Counter(
      cycles / 1000.0, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

BENCHMARK_CAPTURE(BM_RepeatabilityRun, mbdc_3p3_noise_default, true)
    ->Arg(50)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_RepeatabilityRun, mbdc_3p3_no_noise, false)
    ->Arg(50)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace digihyd
