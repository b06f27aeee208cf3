// Controller step times (controllers.md: the step takes bounded time; the controller turnaround
// requirement is < 0.2 ms, ehva-model.md §8).
//
//   BM_MbdcStep/<mode>/<nP>/<nT>  one MBDC Step(): gains, velocity request, prediction of every
//                                 code, the search, and the update of the controller's own
//                                 valve models. Binary banks, P 2.5 and T 4.5 L/min first.
//   BM_MbdcSearch/<mode>/<nP>/<nT> the code search alone (Search()).
//   BM_MbcStep/<states>           one MBC Step() over `states` spool openings.
//
// Measurement sequences (positions, pressures, reference velocities and phases) are drawn
// once, outside the timing loop; the loop cycles through them with increasing time.
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "mbdc/mbc_controller.h"
#include "mbdc/mbdc_controller.h"

namespace digihyd {
namespace {

constexpr int kSequence = 4096;  // power of two

struct Sequence {
  std::vector<Measurements> m;
  std::vector<ReferenceSample> r;
};

Sequence MakeSequence(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> y(0.0, 0.017), e(-1e-3, 1e-3), v(-3.0, 3.0),
      ps(22e6, 28e6), pa(2e6, 18e6), pt(0.1e6, 0.6e6);
  std::uniform_int_distribution<int> phase(0, 3);
  Sequence s;
  for (int k = 0; k < kSequence; ++k) {
    Measurements m;
    m.rpm = 900.0;
    m.position_m = y(rng);
    m.p_supply_pa = ps(rng);
    m.p_a_pa = pa(rng);
    m.p_tank_pa = pt(rng);
    ReferenceSample r;
    r.position_m = m.position_m + e(rng);
    r.target_m = r.position_m;
    r.velocity_m_s = v(rng);
    r.phase = static_cast<ProfilePhase>(phase(rng));
    r.max_lift_m = 0.017;
    s.m.push_back(m);
    s.r.push_back(r);
  }
  return s;
}

ValveBank BinaryBank(int n, double q1_lpm) {
  BankCoding c;
  c.scheme = CodingScheme::kBinary;
  c.count = n;
  c.first_rating_m3s = units::Lpm(q1_lpm);
  return ValveBank(MakeValveBankParams(c, OnOffValveParams{}));
}

void RunSteps(benchmark::State& state, Controller& c, const Sequence& s, double period_s) {
  ValveCommand out;
  double t = 0.0;
  std::size_t k = 0;
  for (auto _ : state) {
    Measurements m = s.m[k];
    m.time_s = t;
    c.Step(m, s.r[k], &out);
    benchmark::DoNotOptimize(out);
    t += period_s;
    k = (k + 1) & (kSequence - 1);
  }
}

void BM_MbdcStep(benchmark::State& state, MbdcSearch mode, int n_p, int n_t) {
  MbdcParams p;
  p.search = mode;
  if (mode == MbdcSearch::kSorted) p.weights = {1.0, 1000.0, 0.0, 0.0};
  const ValveBank supply = BinaryBank(n_p, 2.5), tank = BinaryBank(n_t, 4.5);
  MbdcController c(p, supply, tank);
  const Sequence s = MakeSequence(42);
  RunSteps(state, c, s, p.period_s);
  state.counters["codes"] = c.last_evaluated_codes();
}

// The code search alone (Search() from a settled previous code), without the request and the
// valve-model update: what the search modes cost by themselves.
void BM_MbdcSearch(benchmark::State& state, MbdcSearch mode, int n) {
  MbdcParams p;
  p.search = mode;
  if (mode == MbdcSearch::kSorted) p.weights = {1.0, 1000.0, 0.0, 0.0};
  const ValveBank supply = BinaryBank(n, 2.5), tank = BinaryBank(n, 4.5);
  MbdcController c(p, supply, tank);
  c.SetSettledCode((1u << n) / 2, 0);
  const Sequence s = MakeSequence(44);
  std::vector<MbdcSearchInput> in(kSequence);
  for (int k = 0; k < kSequence; ++k) {
    in[k].v_req_m_s = s.r[k].velocity_m_s;
    in[k].v_ref_m_s = s.r[k].velocity_m_s;
    in[k].p_supply_pa = s.m[k].p_supply_pa;
    in[k].p_a_pa = s.m[k].p_a_pa;
    in[k].p_tank_pa = s.m[k].p_tank_pa;
  }
  std::uint32_t cp = 0, ct = 0;
  std::size_t k = 0;
  for (auto _ : state) {
    c.Search(in[k], mode, &cp, &ct);
    benchmark::DoNotOptimize(cp);
    benchmark::DoNotOptimize(ct);
    k = (k + 1) & (kSequence - 1);
  }
  state.counters["codes"] = c.last_evaluated_codes();
}

void BM_MbcStep(benchmark::State& state) {
  MbcParams p;
  p.states = static_cast<int>(state.range(0));
  MbcController c(p);
  const Sequence s = MakeSequence(43);
  RunSteps(state, c, s, 0.2e-3);
}
BENCHMARK(BM_MbcStep)->Arg(50)->Arg(100)->Arg(101);

const bool kRegistered = [] {
  for (MbdcSearch mode : {MbdcSearch::kExhaustive, MbdcSearch::kCrossFree, MbdcSearch::kSorted,
                          MbdcSearch::kNeighbourhood}) {
    for (int n = 2; n <= 6; ++n) {
      const std::string name = "BM_MbdcStep/" + std::string(MbdcSearchName(mode)) + "/" +
                               std::to_string(n) + "/" + std::to_string(n);
      benchmark::RegisterBenchmark(
          name.c_str(), [mode, n](benchmark::State& st) { BM_MbdcStep(st, mode, n, n); });
      const std::string search = "BM_MbdcSearch/" + std::string(MbdcSearchName(mode)) + "/" +
                                 std::to_string(n) + "/" + std::to_string(n);
      benchmark::RegisterBenchmark(search.c_str(),
                                   [mode, n](benchmark::State& st) { BM_MbdcSearch(st, mode, n); });
    }
  }
  return true;
}();

}  // namespace
}  // namespace digihyd
