// Simulated engine cycles (133 ms at 900 rpm) of the closed loop, plant + valves + controller +
// metrics, for the shipped configurations, with the fast integrator (the default) and the
// fixed-step RK4 reference in the same run.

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

// Each iteration runs kCycles engine cycles from rest; the counters are per cycle, on CPU time:
// ms_per_cycle and realtime_x (simulated seconds per CPU second).
constexpr int kCycles = 5;

void BM_ClosedLoopCycle(benchmark::State& state, const std::string& config, IntegratorKind kind,
                        bool trace) {
  RunConfig cfg = LoadRunConfig(ConfigPath(config));
  cfg.simulation.integrator.kind = kind;
  RunOptions o;
  o.cycles = kCycles;
  o.record_trace = trace;
  double simulated = 0.0, cycles = 0.0;
  for (auto _ : state) {
    const RunResult r = RunClosedLoop(cfg, o);
    simulated += r.simulated_time_s;
    cycles += static_cast<double>(r.cycles.size());
    benchmark::DoNotOptimize(r.cycles.back().metrics.max_abs_tracking_error_m);
  }
  state.counters["ms_per_cycle"] =
      benchmark::Counter(cycles * 1e-3, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["realtime_x"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}

BENCHMARK_CAPTURE(BM_ClosedLoopCycle, p_proportional, std::string("w20-exhaust-p.yaml"),
                  IntegratorKind::kFast, false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ClosedLoopCycle, p_proportional_reference, std::string("w20-exhaust-p.yaml"),
                  IntegratorKind::kReference, false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ClosedLoopCycle, mbdc_3p3, std::string("w20-exhaust-3p3.yaml"),
                  IntegratorKind::kFast, false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ClosedLoopCycle, mbdc_3p3_reference, std::string("w20-exhaust-3p3.yaml"),
                  IntegratorKind::kReference, false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ClosedLoopCycle, mbdc_3p3_traced, std::string("w20-exhaust-3p3.yaml"),
                  IntegratorKind::kFast, true)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace digihyd

BENCHMARK_MAIN();
