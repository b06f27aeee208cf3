// Fitting a 2 s, 10 kHz log of a 3+3 rig (goal: <= 5 s wall), and the pieces around it.
#include <benchmark/benchmark.h>

#include "calibration/rig_log_synthesis.h"
#include "calibration/valve_fit.h"

namespace digihyd {
namespace {

const SynthesizedRigLog& TwoSecondLog() {
  static const SynthesizedRigLog log = [] {
    RigLogSynthesisOptions o;
    o.duration_s = 2.0;
    o.rating_perturbation = 0.1;
    o.bulk_modulus_perturbation = 0.1;
    o.glitches.position_dropout_rate = 0.001;
    o.glitches.pressure_spike_rate = 0.001;
    o.seed = 42;
    return SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o);
  }();
  return log;
}

void BM_FitTwoSecondLog3plus3(benchmark::State& state) {
  const SynthesizedRigLog& log = TwoSecondLog();
  const FitModel model = FitModelFromConfig(PlantParams{}, DefaultValveBanksConfig());
  FitOptions o;
  o.num_threads = static_cast<int>(state.range(0));
  double worst = 0.0;
  for (auto _ : state) {
    const FitSummary fit = FitValveBanks(model, {log.log}, o);
    benchmark::DoNotOptimize(fit.bulk_modulus_pa);
    worst = 0.0;
    for (const FitValveEstimate& v : fit.valves) {
      const auto& bank = v.edge == 'P' ? log.true_banks.supply_bank : log.true_banks.tank_bank;
      const double q = bank.valves[static_cast<std::size_t>(v.index - 1)].rating_m3s * 6e4;
      worst = std::max(worst, std::abs(v.rating_lpm - q) / q);
    }
    state.counters["iterations"] = fit.iterations;
    state.counters["bulk_error_pct"] =
        100.0 * std::abs(fit.bulk_modulus_pa - log.true_bulk_modulus_pa) / log.true_bulk_modulus_pa;
  }
  state.counters["worst_rating_error_pct"] = 100.0 * worst;
  state.counters["samples"] = static_cast<double>(log.log.size());
}
BENCHMARK(BM_FitTwoSecondLog3plus3)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kSecond)
    ->UseRealTime()
    ->Iterations(2);

void BM_SynthesizeTwoSecondLog3plus3(benchmark::State& state) {
  RigLogSynthesisOptions o;
  o.duration_s = 2.0;
  for (auto _ : state) {
    const SynthesizedRigLog s = SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o);
    benchmark::DoNotOptimize(s.log.p_a_pa.data());
  }
}
BENCHMARK(BM_SynthesizeTwoSecondLog3plus3)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace digihyd
