// Throughput of the sizing study: candidate-points per second (one candidate-point = one
// closed-loop simulation of a candidate bank at one operating point and fault scenario, judged
// on its settled cycles), through the study engine with 1 and 2 worker threads. The counter
// `candidate_points_per_s` is per wall-clock second; on a shared machine it measures the load
// too (compare with `cpu_s_per_candidate_point`).
//
//   BM_SizingCandidatePoints/<threads>/<cycles>   one 3+3 candidate (rule gains) over the small
//                                                 grid (4 points) with every stuck-closed
//                                                 valve (7 scenarios): 28 candidate-points

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>

#include "sim/run_config.h"
#include "size/sizing_study.h"
#include "study/study_runner.h"

namespace digihyd {
namespace {

std::string ConfigPath(const std::string& name) {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return std::string(s ? s : DIGIHYD_SOURCE) + "/configs/" + name;
}

void BM_SizingCandidatePoints(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  SizingSettings s;
  s.base = std::make_shared<const ConfigSource>(
      ConfigSource::FromFile(ConfigPath("w20-exhaust-3p3.yaml")));
  s.base_banks = ParseRunConfig(s.base->yaml_text, s.base->name).banks;
  s.grid = SmallGrid();
  s.faults = FaultSet::kStuckClosed;
  s.cycles = static_cast<int>(state.range(1));
  s.settled_cycles = std::min(5, s.cycles);
  const std::vector<StudyJob> jobs = CandidateJobs(s, {{2.5, 5, 10}, {4.5, 9, 18}});
  const auto dir = std::filesystem::temp_directory_path() / "digihyd-bench-size";
  const JobFunction run = SizingJobFunction(s.settled_cycles);
  double wall = 0.0, cpu = 0.0;
  for (auto _ : state) {
    std::filesystem::remove_all(dir);
    StudyOptions o;
    o.threads = threads;
    o.results_dir = dir.string();
    o.header = {{"command", "bench"}};
    o.progress.enabled = false;
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    const StudyOutcome out = RunStudy(jobs, run, o);
    cpu += static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    benchmark::DoNotOptimize(out.records.size());
  }
  std::filesystem::remove_all(dir);
  const double n = static_cast<double>(jobs.size()) * static_cast<double>(state.iterations());
  state.counters["candidate_points_per_s"] = n / wall;
  state.counters["cpu_s_per_candidate_point"] = cpu / n;
  state.SetItemsProcessed(static_cast<std::int64_t>(n));
}
BENCHMARK(BM_SizingCandidatePoints)
    ->ArgNames({"threads", "cycles"})
    ->Args({1, 12})
    ->Args({2, 12})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace
}  // namespace digihyd

BENCHMARK_MAIN();
