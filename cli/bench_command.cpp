#include "cli/bench_command.h"

#include <unistd.h>
#if defined(__linux__)
#include <sched.h>
#endif
#if defined(__x86_64__) || defined(__i386__)
#include <x86intrin.h>
#endif

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

// The one operator new hook of the digihyd program: counts allocations inside Step().
#include "core/allocation_counter.h"
#include "core/config.h"
#include "core/gnuplot.h"
#include "core/staging_dir.h"
#include "mbdc/closed_phase.h"
#include "mbdc/computation_delay.h"
#include "mbdc/controller_config.h"
#include "mbdc/ilc.h"
#include "sim/closed_loop.h"
#include "sim/run_config.h"
#include "valvebank/valve_bank.h"

namespace digihyd {

namespace {

using nlohmann::json;

struct BankSize {
  int supply = 0, tank = 0;
  std::string Name() const { return fmt::format("{}+{}", supply, tank); }
  bool operator==(const BankSize&) const = default;
};

[[noreturn]] void Bad(const std::string& what) { throw InputError("bench: " + what); }

// "2+2,3+3": N+M with N and M in 1 .. kMaxBankValves.
std::vector<BankSize> ParseBanks(const std::string& text) {
  std::vector<BankSize> banks;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    std::string item = text.substr(start, comma == std::string::npos ? comma : comma - start);
    item.erase(0, item.find_first_not_of(' '));
    item.erase(item.find_last_not_of(' ') + 1);
    BankSize b;
    char plus = 0, extra = 0;
    const bool ok = std::sscanf(item.c_str(), "%d%c%d%c", &b.supply, &plus, &b.tank, &extra) == 3 &&
                    plus == '+' && item.find_first_not_of("0123456789+") == std::string::npos &&
                    b.supply >= 1 && b.supply <= kMaxBankValves && b.tank >= 1 &&
                    b.tank <= kMaxBankValves;
    if (!ok) {
      Bad(
          fmt::format("--banks: '{}' is not N+M with valve counts N, M in 1..{} (e.g. --banks "
                      "2+2,3+3)",
                      item, kMaxBankValves));
    }
    banks.push_back(b);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return banks;
}

std::vector<MbdcSearch> ParseSearch(const std::string& text) {
  const std::vector<MbdcSearch> all = {MbdcSearch::kExhaustive, MbdcSearch::kCrossFree,
                                       MbdcSearch::kSorted, MbdcSearch::kNeighbourhood};
  if (text == "all") return all;
  for (const MbdcSearch m : all) {
    if (text == MbdcSearchName(m)) return {m};
  }
  Bad(
      fmt::format("--search: unknown mode '{}' (all, exhaustive, crossfree, sorted, "
                  "neighbourhood)",
                  text));
}

// Sum of the ratings of an edge at its first valve's rating dp [m^3/s].
double EdgeCapacity(const ValveBankParams& bank) {
  const double dp0 = bank.valves.front().rating_dp_pa;
  double q = 0.0;
  for (const OnOffValveParams& v : bank.valves) q += v.rating_m3s * std::sqrt(dp0 / v.rating_dp_pa);
  return q;
}

// A binary-coded bank of n valves with the capacity and the valve timing of `like`.
ValveBankParams BinaryBankLike(const ValveBankParams& like, int n) {
  BankCoding c;
  c.scheme = CodingScheme::kBinary;
  c.count = n;
  c.first_rating_m3s = EdgeCapacity(like) / ((1 << n) - 1);
  ValveBankParams p = MakeValveBankParams(c, like.valves.front());
  p.merge_tolerance = like.merge_tolerance;
  return p;
}

// Per-step clock: the TSC where there is one (fenced so the step cannot move across the
// reads; ticks calibrated against the steady clock), else the steady clock. The median cost of
// reading it twice is subtracted from every sample.
class StepClock {
 public:
  StepClock() {
#if defined(__x86_64__) || defined(__i386__)
    const auto c0 = std::chrono::steady_clock::now();
    const std::uint64_t r0 = Now();
    auto c1 = c0;
    while (c1 - c0 < std::chrono::milliseconds(20)) c1 = std::chrono::steady_clock::now();
    const std::uint64_t r1 = Now();
    ns_per_tick_ =
        std::chrono::duration<double, std::nano>(c1 - c0).count() / static_cast<double>(r1 - r0);
    name_ = "TSC";
    // Some hypervisors advance the TSC in coarse steps: the smallest change seen.
    std::uint64_t step = ~0ull;
    for (std::uint64_t prev = __rdtsc(), i = 0; i < 20000; ++i) {
      const std::uint64_t t = __rdtsc();
      if (t != prev) step = std::min(step, t - prev);
      prev = t;
    }
    resolution_ns_ = static_cast<double>(step) * ns_per_tick_;
#else
    name_ = "steady clock";
    resolution_ns_ = 1.0;
#endif
    std::vector<std::uint64_t> d(2001);
    for (auto& x : d) {
      const std::uint64_t a = Now();
      x = Now() - a;
    }
    std::nth_element(d.begin(), d.begin() + 1000, d.end());
    overhead_ticks_ = static_cast<double>(d[1000]);
  }

  std::uint64_t Now() const {
#if defined(__x86_64__) || defined(__i386__)
    _mm_lfence();
    const std::uint64_t t = __rdtsc();
    _mm_lfence();
    return t;
#else
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                          std::chrono::steady_clock::now().time_since_epoch())
                                          .count());
#endif
  }
  double StepNs(std::uint64_t ticks) const {
    return std::max(0.0, (static_cast<double>(ticks) - overhead_ticks_) * ns_per_tick_);
  }
  double overhead_ns() const { return overhead_ticks_ * ns_per_tick_; }
  double ns_per_tick() const { return ns_per_tick_; }
  double resolution_ns() const { return resolution_ns_; }
  const std::string& name() const { return name_; }

 private:
  double ns_per_tick_ = 1.0;
  double overhead_ticks_ = 0.0;
  double resolution_ns_ = 1.0;
  std::string name_;
};

// Pins the process to the CPU it is on; returns the CPU or -1 and why not.
int PinToCurrentCpu(std::string* why_not) {
#if defined(__linux__)
  const int cpu = sched_getcpu();
  if (cpu < 0) {
    *why_not = std::strerror(errno);
    return -1;
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof(set), &set) != 0) {
    *why_not = std::strerror(errno);
    return -1;
  }
  return cpu;
#else
  *why_not = "no sched_setaffinity on this system";
  return -1;
#endif
}

struct Row {
  std::string banks = "-";  // N+M, or "-" for a proportional valve
  std::string search = "-";
  bool config_bank = false;
  int total_valves = 0;
  double median_ns = 0.0, p99_ns = 0.0, p999_ns = 0.0, max_ns = 0.0;
  double spread = 0.0;        // (max - min) / median of the repeated medians
  double codes = 0.0;         // codes evaluated per searching step (mean)
  double search_share = 0.0;  // share of the steps that ran the search
  long allocations = 0;       // inside Step(), over every timed replay
  double allocations_per_step = 0.0;
};

double Quantile(std::vector<double>* v, double q) {
  const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v->size())) - 1);
  const std::size_t i = std::min(v->size() - 1, k);
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(i), v->end());
  return (*v)[i];
}

// Replays `inputs` through c.Step(): one untimed pass, then `repeat` timed ones, each from
// Reset(). Allocations are counted inside the timed passes only.
void Replay(Controller& c, const std::vector<ControllerInput>& inputs, int repeat,
            const StepClock& clock, Row* row) {
  const MbdcController* mbdc = nullptr;
  Controller* inner = &c;
  // The searching controller sits inside the ILC, closed-phase and computation-delay wrappers.
  for (;;) {
    if (auto* d = dynamic_cast<ComputationDelayController*>(inner)) {
      inner = &d->inner();
    } else if (auto* cp = dynamic_cast<ClosedPhaseController*>(inner)) {
      inner = &cp->inner();
    } else if (auto* il = dynamic_cast<IlcController*>(inner)) {
      inner = &il->inner();
    } else {
      break;
    }
  }
  mbdc = dynamic_cast<const MbdcController*>(inner);
  const auto* mbc = dynamic_cast<const MbcController*>(inner);
  ValveCommand out;
  c.Reset();
  for (const ControllerInput& in : inputs) c.Step(in.measurements, in.reference, &out);

  const std::size_t n = inputs.size();
  std::vector<std::uint64_t> ticks(n * static_cast<std::size_t>(repeat));
  long codes = 0, searched = 0;  // searched: steps in which the MBDC ran its search
  for (int r = 0; r < repeat; ++r) {
    c.Reset();
    std::uint64_t* t = ticks.data() + static_cast<std::size_t>(r) * n;
    allocation_count::Window window;
    for (std::size_t k = 0; k < n; ++k) {
      const ControllerInput& in = inputs[k];
      const std::uint64_t t0 = clock.Now();
      c.Step(in.measurements, in.reference, &out);
      t[k] = clock.Now() - t0;
      if (mbdc != nullptr && mbdc->last_evaluated_codes() > 0) {
        codes += mbdc->last_evaluated_codes();
        ++searched;
      }
    }
    row->allocations += window.Stop();
  }
  std::vector<double> ns(ticks.size()), medians;
  for (std::size_t i = 0; i < ticks.size(); ++i) ns[i] = clock.StepNs(ticks[i]);
  for (int r = 0; r < repeat; ++r) {
    std::vector<double> one(ns.begin() + static_cast<std::ptrdiff_t>(r * n),
                            ns.begin() + static_cast<std::ptrdiff_t>((r + 1) * n));
    medians.push_back(Quantile(&one, 0.5));
  }
  row->median_ns = Quantile(&ns, 0.5);
  row->p99_ns = Quantile(&ns, 0.99);
  row->p999_ns = Quantile(&ns, 0.999);
  row->max_ns = *std::max_element(ns.begin(), ns.end());
  const auto [lo, hi] = std::minmax_element(medians.begin(), medians.end());
  row->spread = row->median_ns > 0.0 ? (*hi - *lo) / row->median_ns : 0.0;
  const double steps = static_cast<double>(ticks.size());
  row->allocations_per_step = static_cast<double>(row->allocations) / steps;
  // Per searching step: in the closed phase the wrapper sends its vent/pre-fill command and the
  // MBDC follows it without a search.
  if (mbdc != nullptr && searched > 0) {
    row->codes = static_cast<double>(codes) / static_cast<double>(searched);
    row->search_share = static_cast<double>(searched) / steps;
  }
  if (mbc != nullptr) row->codes = mbc->params().states;
}

std::string Duration(double ns) {
  if (ns < 1e3) return fmt::format("{:.0f} ns", ns);
  if (ns < 1e6) return fmt::format("{:.2f} us", ns * 1e-3);
  return fmt::format("{:.2f} ms", ns * 1e-6);
}

std::string Percent(double share) {
  return share < 0.001 ? fmt::format("{:.3f} %", 100.0 * share)
                       : fmt::format("{:.2f} %", 100.0 * share);
}

json RowJson(const Row& r, double period_s) {
  return {{"banks", r.banks},
          {"search", r.search},
          {"config_bank", r.config_bank},
          {"median_ns", r.median_ns},
          {"p99_ns", r.p99_ns},
          {"p99_9_ns", r.p999_ns},
          {"max_ns", r.max_ns},
          {"share_of_period_median", r.median_ns * 1e-9 / period_s},
          {"share_of_period_p99_9", r.p999_ns * 1e-9 / period_s},
          {"share_of_period_max", r.max_ns * 1e-9 / period_s},
          {"codes_per_step", r.codes},
          {"search_share", r.search_share},
          {"allocations", r.allocations},
          {"allocations_per_step", r.allocations_per_step},
          {"median_spread", r.spread}};
}

std::string CsvText(const std::vector<Row>& rows, double period_s) {
  std::string s =
      "banks,search,config_bank,median_ns,p99_ns,p99_9_ns,max_ns,period_s,share_median,"
      "share_p99_9,share_max,codes_per_step,search_share,allocations_per_step,median_spread\n";
  for (const Row& r : rows) {
    s += fmt::format(
        "{},{},{},{:.1f},{:.1f},{:.1f},{:.1f},{:g},{:.6g},{:.6g},{:.6g},{:g},{:.4f},{:g},{:.4f}\n",
        r.banks, r.search, r.config_bank ? 1 : 0, r.median_ns, r.p99_ns, r.p999_ns, r.max_ns,
        period_s, r.median_ns * 1e-9 / period_s, r.p999_ns * 1e-9 / period_s,
        r.max_ns * 1e-9 / period_s, r.codes, r.search_share, r.allocations_per_step, r.spread);
  }
  return s;
}

// bench.png: median (solid) and p99.9 (dashed) step time per search mode against N+M.
std::string PlotScript(const std::vector<Row>& rows, const std::vector<BankSize>& banks,
                       const std::vector<std::string>& modes, const std::string& title,
                       const std::string& png) {
  std::string s;
  for (std::size_t m = 0; m < modes.size(); ++m) {
    s += fmt::format("$M{} << EOD\n", m);
    for (const Row& r : rows) {
      if (r.search != modes[m]) continue;
      const auto it = std::find_if(banks.begin(), banks.end(),
                                   [&](const BankSize& b) { return b.Name() == r.banks; });
      s += fmt::format("{} {:.1f} {:.1f}\n", it - banks.begin(), r.median_ns, r.p999_ns);
    }
    s += "EOD\n";
  }
  s += "set terminal pngcairo size 900,600 noenhanced font ',10'\n";
  s += "set output " + GnuplotQuote(png) + "\n";
  s += "set title " + GnuplotQuote(title) + "\n";
  s += "set logscale y\nset grid\nset key outside right\nset format y '%.0s %cs'\n";
  s += "set xlabel 'banks (N+M)'\nset ylabel 'step time'\nset xtics (";
  for (std::size_t i = 0; i < banks.size(); ++i) {
    s += fmt::format("{}'{}' {}", i ? ", " : "", banks[i].Name(), i);
  }
  s += fmt::format(")\nset xrange [-0.3:{}]\nplot ", static_cast<double>(banks.size()) - 0.7);
  for (std::size_t m = 0; m < modes.size(); ++m) {
    s += fmt::format(
        "{}$M{} using 1:($2*1e-9) with linespoints lw 2 lc {} title '{} median', $M{} using "
        "1:($3*1e-9) with lines dt 2 lc {} title '{} p99.9'",
        m ? ", " : "", m, m + 1, modes[m], m, m + 1, modes[m]);
  }
  return s + "\nset output\n";
}

}  // namespace

int RunBench(const BenchOptions& o) {
  if (o.repeat < 2 || o.repeat > 100) Bad("--repeat must be in 2..100");
  if (o.cycles < 0 || o.cycles > 10000) Bad("--cycles must be in 1..10000");
  const std::vector<MbdcSearch> modes = ParseSearch(o.search);
  std::vector<BankSize> banks = o.banks.empty()
                                    ? std::vector<BankSize>{{2, 2}, {3, 3}, {4, 4}, {5, 5}, {6, 6}}
                                    : ParseBanks(o.banks);
  const RunConfig cfg = LoadRunConfig(o.config_path);
  const bool mbdc = cfg.controller.kind == ControllerKind::kMbdc;
  if (mbdc && cfg.plant.valve_kind != ValveKind::kBanks) {
    Bad(cfg.source + ": controller.kind mbdc needs valves.kind banks");
  }
  if (!mbdc && (!o.banks.empty() || o.search != "all")) {
    Bad(fmt::format("--banks and --search apply to the MBDC controller; {} uses {}", cfg.source,
                    ControllerKindName(cfg.controller.kind)));
  }
  if (!o.out_dir.empty()) {
    const StagingDir probe(o.out_dir);  // fails now, not after the run, if it cannot be made
  }

  // The controller inputs of a real closed-loop run of the configuration.
  std::vector<ControllerInput> inputs;
  RunOptions ro;
  ro.cycles = o.cycles;
  ro.record_trace = false;
  ro.controller_inputs = &inputs;
  const RunResult run = RunClosedLoop(cfg, ro);
  const double period_s = cfg.controller.period_s;

  std::string pin_note;
  const int cpu = PinToCurrentCpu(&pin_note);
  const StepClock clock;
  double load[3] = {-1.0, -1.0, -1.0};
  if (getloadavg(load, 3) < 1) load[0] = -1.0;

  ControllerContext ctx;
  ctx.area_a_m2 = cfg.plant.geometry.area_a_m2;
  ctx.transition_dp_pa = cfg.plant.oil.orifice_transition_pa;
  ctx.proportional_k = cfg.plant.proportional_valve.FlowCoefficient();
  const BankSize own = mbdc ? BankSize{static_cast<int>(cfg.banks.supply_bank.valves.size()),
                                       static_cast<int>(cfg.banks.tank_bank.valves.size())}
                            : BankSize{};
  std::vector<Row> rows;
  const bool progress = isatty(STDERR_FILENO) != 0 && !o.json;
  const auto t_start = std::chrono::steady_clock::now();
  const std::size_t total = mbdc ? banks.size() * modes.size() : 1;
  auto report_progress = [&](std::size_t done) {
    if (!progress) return;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    const double eta =
        done ? elapsed / static_cast<double>(done) * static_cast<double>(total - done) : 0.0;
    std::fprintf(stderr, "\rbench: %zu/%zu rows, ETA %.0f s   ", done, total, eta);
    if (done == total) std::fputs("\r                                   \r", stderr);
  };
  if (mbdc) {
    for (const BankSize& b : banks) {
      const bool config_bank = b == own;
      const ValveBank supply(config_bank ? cfg.banks.supply_bank
                                         : BinaryBankLike(cfg.banks.supply_bank, b.supply));
      const ValveBank tank(config_bank ? cfg.banks.tank_bank
                                       : BinaryBankLike(cfg.banks.tank_bank, b.tank));
      ctx.supply_bank = &supply;
      ctx.tank_bank = &tank;
      for (const MbdcSearch mode : modes) {
        ControllerConfig cc = cfg.controller;
        cc.mbdc.search = mode;
        if (mode == MbdcSearch::kSorted) cc.mbdc.weights.switching = cc.mbdc.weights.pressure = 0.0;
        cc.mbdc.hamming_distance = std::min(cc.mbdc.hamming_distance, b.supply + b.tank);
        const std::unique_ptr<Controller> c = MakeController(cc, ctx);
        Row row;
        row.banks = b.Name();
        row.search = std::string(MbdcSearchName(mode));
        row.config_bank = config_bank;
        row.total_valves = b.supply + b.tank;
        Replay(*c, inputs, o.repeat, clock, &row);
        rows.push_back(row);
        report_progress(rows.size());
      }
    }
  } else {
    const std::unique_ptr<Controller> c = MakeController(cfg.controller, ctx);
    Row row;
    row.search = cfg.controller.kind == ControllerKind::kMbc ? "linear scan" : "-";
    Replay(*c, inputs, o.repeat, clock, &row);
    rows.push_back(row);
    report_progress(1);
  }

  std::vector<double> spreads;
  for (const Row& r : rows) spreads.push_back(r.spread);
  std::sort(spreads.begin(), spreads.end());
  const double spread_median = spreads[spreads.size() / 2], spread_worst = spreads.back();
  const std::string controller(ControllerKindName(cfg.controller.kind));
  const std::string bank_note =
      mbdc ? fmt::format(
                 "banks other than the configuration's {} are binary-coded with its capacity "
                 "per edge (P {:.3g}, T {:.3g} L/min at {:g} MPa) and its valve timing",
                 own.Name(), EdgeCapacity(cfg.banks.supply_bank) * 6e4,
                 EdgeCapacity(cfg.banks.tank_bank) * 6e4,
                 cfg.banks.supply_bank.valves.front().rating_dp_pa * 1e-6)
           : "";
  json j;
  j["config"] = cfg.source;
  j["controller"] = controller;
  j["period_s"] = period_s;
  j["recorded_cycles"] = static_cast<int>(run.cycles.size());
  j["steps"] = inputs.size();
  j["repetitions"] = o.repeat;
  j["timer"] = {{"clock", clock.name()},
                {"ns_per_tick", clock.ns_per_tick()},
                {"resolution_ns", clock.resolution_ns()},
                {"overhead_ns", clock.overhead_ns()}};
  j["cpu_pinned"] = cpu >= 0 ? json(cpu) : json(nullptr);
  if (cpu < 0) j["cpu_pin_error"] = pin_note;
  j["load_average"] = load[0] >= 0.0 ? json(load[0]) : json(nullptr);
  j["noise"] = {{"median_spread", spread_median}, {"worst_spread", spread_worst}};
  if (mbdc) {
    j["banks_note"] = bank_note;
    j["sorted_note"] = "sorted runs with the switching and pressure weights set to 0";
  }
  json jr = json::array();
  for (const Row& r : rows) jr.push_back(RowJson(r, period_s));
  j["rows"] = jr;

  if (o.json) {
    std::puts(j.dump(2).c_str());
  } else {
    fmt::print("digihyd bench: {} ({}), control period {}\n", cfg.source, controller,
               Duration(period_s * 1e9));
    fmt::print(
        "inputs: {} control steps recorded in a {}-cycle closed-loop run, each row replays them "
        "{} times\n",
        inputs.size(), run.cycles.size(), o.repeat);
    fmt::print("timer: {} ({:.1f} ns steps, {:.1f} ns overhead subtracted); {}; load average {}\n",
               clock.name(), clock.resolution_ns(), clock.overhead_ns(),
               cpu >= 0 ? fmt::format("pinned to CPU {}", cpu) : "not pinned: " + pin_note,
               load[0] >= 0.0 ? fmt::format("{:.2f}", load[0]) : "unknown");
    fmt::print("{:<6} {:<14} {:>9} {:>9} {:>9} {:>9}  {:>17}  {:>7}  {:>11}  {:>7}\n", "banks",
               "search", "median", "p99", "p99.9", "max", "share med/p99.9", "codes", "allocs/step",
               "spread");
    for (const Row& r : rows) {
      fmt::print(
          "{:<6} {:<14} {:>9} {:>9} {:>9} {:>9}  {:>17}  {:>7}  {:>11}  {:>7}\n",
          r.banks + (r.config_bank ? "*" : ""), r.search, Duration(r.median_ns), Duration(r.p99_ns),
          Duration(r.p999_ns), Duration(r.max_ns),
          Percent(r.median_ns * 1e-9 / period_s) + " / " + Percent(r.p999_ns * 1e-9 / period_s),
          r.codes > 0.0 ? fmt::format("{:.0f}", r.codes) : "-",
          fmt::format("{:g}", r.allocations_per_step), Percent(r.spread));
    }
    if (mbdc) {
      fmt::print("* the configuration's own bank; {}; sorted runs with w_s = w_p = 0\n", bank_note);
    }
    fmt::print(
        "machine noise: spread (max - min) / median of the {} repeated medians of a row: median "
        "{}, worst {}\n",
        o.repeat, Percent(spread_median), Percent(spread_worst));
  }

  if (!o.out_dir.empty()) {
    StagingDir stage(o.out_dir);
    std::vector<std::string> written;
    auto write = [&](const std::string& name, const std::string& text) {
      std::ofstream f(stage.File(name), std::ios::binary);
      f << text;
      f.close();
      if (!f) throw InputError("bench: cannot write " + stage.File(name));
      written.push_back(name);
    };
    write("bench.csv", CsvText(rows, period_s));
    write("bench.json", j.dump(2) + "\n");
    std::string plot_note;
    if (!mbdc) {
      plot_note = "bench.png skipped: one controller, nothing to plot against N+M";
    } else if (!GnuplotAvailable()) {
      plot_note = "bench.png skipped: gnuplot not found on PATH";
    } else {
      std::vector<std::string> mode_names;
      for (const MbdcSearch m : modes) mode_names.emplace_back(MbdcSearchName(m));
      std::string error;
      // (The file's name only: the console and bench.json give the whole path.)
      const std::string title = fmt::format("MBDC step time, {} (control period {})",
                                            std::filesystem::path(cfg.source).filename().string(),
                                            Duration(period_s * 1e9));
      if (RunGnuplot(PlotScript(rows, banks, mode_names, title, stage.File("bench.png")), &error)) {
        written.push_back("bench.png");
      } else {
        plot_note = "bench.png skipped: " + error;
      }
    }
    stage.Commit();
    if (!o.json) {
      fmt::print("outputs in {}:", o.out_dir);
      for (const std::string& w : written) fmt::print(" {}", w);
      fmt::print("\n");
    }
    if (!plot_note.empty()) std::fprintf(stderr, "digihyd: %s\n", plot_note.c_str());
  }
  return 0;
}

}  // namespace digihyd
