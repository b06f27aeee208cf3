// Valve-bank hot paths: flow-state table rebuild (done by the controller after a fault) and the
// per-step edge evaluation (done by the plant input at every integrator stage).
#include <benchmark/benchmark.h>

#include <cstdint>

#include "core/units.h"
#include "valvebank/flow_state_table.h"
#include "valvebank/valve_bank.h"

namespace digihyd {
namespace {

ValveBankParams BinaryBank(int n) {
  BankCoding c;
  c.scheme = CodingScheme::kBinary;
  c.count = n;
  c.first_rating_m3s = units::Lpm(2.5);
  OnOffValveParams v;
  v.leakage_m3s_per_pa = 1e-14;
  return MakeValveBankParams(c, v);
}

// Rebuild of a Fibonacci-coded table (sorting and merging 2^N codes), one valve stuck closed.
void BM_FlowStateTableBuild(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::array<double, kMaxBankValves> k_open{}, k_closed{};
  const std::vector<double> m = CodingMultiples(CodingScheme::kFibonacci, n);
  for (int i = 0; i < n; ++i) k_open[i] = 1e-7 * m[i];
  k_open[0] = 0.0;  // valve 0 stuck closed
  FlowStateTable table;
  for (auto _ : state) {
    table.Rebuild(std::span<const double>(k_open.data(), static_cast<std::size_t>(n)),
                  std::span<const double>(k_closed.data(), static_cast<std::size_t>(n)));
    benchmark::DoNotOptimize(table.distinct_state_count());
    benchmark::ClobberMemory();
  }
  state.counters["codes"] = static_cast<double>(1 << n);
  state.counters["states"] = table.distinct_state_count();
}
BENCHMARK(BM_FlowStateTableBuild)->DenseRange(1, 8);

// One Evaluate() of a 3-valve (default) and an 8-valve bank while valves are switching: a new
// code every 0.2 ms (controller period), evaluated at 10 us steps (plant step).
void BM_BankEvaluate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const ValveBank bank(BinaryBank(n));
  ValveBankState s = bank.InitialState();
  const std::uint32_t mask = bank.code_count() - 1;
  std::uint32_t code = 0;
  double t = 0.0;
  int step = 0;
  BankEdgeValues e;
  for (auto _ : state) {
    if (step % 20 == 0) {
      code = (code * 1103515245u + 12345u) & mask;
      bank.ApplyCode(code, t, &s);
    }
    bank.Evaluate(t, s, &e);
    benchmark::DoNotOptimize(e);
    t += 10e-6;
    ++step;
  }
}
BENCHMARK(BM_BankEvaluate)->Arg(3)->Arg(8);

// Nearest-state lookup used by the sorted-table fast path of MBDC.
void BM_FlowStateTableNearest(benchmark::State& state) {
  const ValveBank bank(BinaryBank(8));
  const FlowStateTable& table = bank.healthy_table();
  double k = 0.0;
  const double dk = table.full_k() / 997.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(table.NearestIndex(k));
    k += dk;
    if (k > table.full_k()) k = 0.0;
  }
}
BENCHMARK(BM_FlowStateTableNearest);

}  // namespace
}  // namespace digihyd
