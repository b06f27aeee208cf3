// Writing the outputs of `digihyd simulate --cycles 100` on the default configuration: the
// part of the command that is not the simulation. The run itself is simulated once, before
// the timings.
//
//   BM_TraceCsv/100        trace.csv alone (every trace row, %.9g)
//   BM_SummaryJson/100     summary.json: building the JSON and dumping it
//   BM_WriteRunOutputs/100 the whole output folder as simulate writes it: trace.csv,
//                          summary.json and the four plots (gnuplot runs as a child process,
//                          so this one is timed by wall clock; it is skipped without gnuplot)

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

#include "core/csv.h"
#include "core/gnuplot.h"
#include "sim/closed_loop.h"
#include "sim/run_config.h"
#include "sim/run_output.h"

namespace digihyd {
namespace {

namespace fs = std::filesystem;

std::string ConfigPath(const std::string& name) {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return std::string(s ? s : DIGIHYD_SOURCE) + "/configs/" + name;
}

struct Run {
  RunConfig config;
  RunResult result;
};

const Run& DefaultRun(int cycles) {
  static std::map<int, Run> runs;
  auto it = runs.find(cycles);
  if (it == runs.end()) {
    Run run{LoadRunConfig(ConfigPath("w20-exhaust-3p3.yaml")), {}};
    RunOptions o;
    o.cycles = cycles;
    run.result = RunClosedLoop(run.config, o);
    it = runs.emplace(cycles, std::move(run)).first;
  }
  return it->second;
}

fs::path ScratchDir() {
  const fs::path dir = fs::temp_directory_path() / "digihyd-bench-run-output";
  fs::create_directories(dir);
  return dir;
}

void BM_TraceCsv(benchmark::State& state) {
  const RunTrace& t = DefaultRun(static_cast<int>(state.range(0))).result.trace;
  const std::string path = (ScratchDir() / "trace.csv").string();
  const std::size_t nc = t.columns.size();
  for (auto _ : state) {
    CsvWriter w(path, t.columns);
    for (std::size_t r = 0; r < t.rows(); ++r) w.WriteRow(&t.values[r * nc]);
    w.Close();
  }
  state.counters["rows"] = static_cast<double>(t.rows());
  state.counters["bytes"] = static_cast<double>(fs::file_size(path));
  fs::remove(path);
}
BENCHMARK(BM_TraceCsv)->Arg(100)->Unit(benchmark::kMillisecond);

void BM_SummaryJson(benchmark::State& state) {
  const Run& run = DefaultRun(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    const nlohmann::json j =
        SummaryJson(run.result, run.config.yaml_text, run.config.simulation.settled_cycles);
    const std::string text = j.dump(2);
    benchmark::DoNotOptimize(text.data());
  }
}
BENCHMARK(BM_SummaryJson)->Arg(100)->Unit(benchmark::kMillisecond);

void BM_WriteRunOutputs(benchmark::State& state) {
  if (!GnuplotAvailable()) {
    state.SkipWithError("gnuplot not found on PATH");
    return;
  }
  const Run& run = DefaultRun(static_cast<int>(state.range(0)));
  const std::string out = (ScratchDir() / "out").string();
  for (auto _ : state) {
    const nlohmann::json j =
        SummaryJson(run.result, run.config.yaml_text, run.config.simulation.settled_cycles);
    const OutputReport rep = WriteRunOutputs(run.result, out, j);
    if (rep.plots_skipped) {
      state.SkipWithError(rep.plots_note.c_str());
      break;
    }
  }
  fs::remove_all(out);
}
BENCHMARK(BM_WriteRunOutputs)->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace digihyd
