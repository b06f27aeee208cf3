// One simulated engine cycle (133 ms at 900 rpm) of the closed loop, plant + valves +
// controller + metrics, for the shipped configurations. The counter realtime_x is simulated
// time / wall time.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>

#include "sim/closed_loop.h"
#include "sim/run_config.h"

namespace digihyd {
namespace {

std::string ConfigPath(const std::string& name) {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return std::string(s ? s : DIGIHYD_SOURCE) + "/configs/" + name;
}

void BM_ClosedLoopCycle(benchmark::State& state, const std::string& config, bool trace) {
  const RunConfig cfg = LoadRunConfig(ConfigPath(config));
  RunOptions o;
  o.cycles = 1;
  o.record_trace = trace;
  double simulated = 0.0;
  for (auto _ : state) {
    const RunResult r = RunClosedLoop(cfg, o);
    simulated += r.simulated_time_s;
    benchmark::DoNotOptimize(r.cycles.back().metrics.max_abs_tracking_error_m);
  }
  state.counters["realtime_x"] =
      benchmark::Counter(simulated, benchmark::Counter::kIsRate);  // simulated s per wall s
}

BENCHMARK_CAPTURE(BM_ClosedLoopCycle, p_proportional, std::string("w20-exhaust-p.yaml"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ClosedLoopCycle, mbdc_3p3, std::string("w20-exhaust-3p3.yaml"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ClosedLoopCycle, mbdc_3p3_traced, std::string("w20-exhaust-3p3.yaml"), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace digihyd

BENCHMARK_MAIN();
