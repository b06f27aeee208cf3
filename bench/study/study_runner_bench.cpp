// Parallel efficiency of the study engine (target >= 85 % on 2 cores):
//   efficiency = throughput with N threads / (N x throughput with 1 thread).
//
// Two job kinds: a CPU-bound synthetic job of fixed work (~10 ms), which isolates the engine
// (scheduling, result records appended to the file, the progress thread), and the real job of
// the envelope (a closed-loop simulation of 2 cycles at 900 rpm), which adds whatever the
// simulations share (memory bandwidth, caches). BM_ParallelEfficiency runs the same study with
// 1 and with 2 threads in each iteration and reports the ratio as the counter `efficiency`.
//
// That ratio needs two idle cores. On a shared machine it measures the load as well, so the
// counter `utilization` = (sum of the jobs' own wall times) / (threads x study wall time) is
// also reported for the 2-thread run: the share of time the workers spend inside jobs, i.e.
// what the engine itself loses to scheduling, recording and an uneven tail.

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "study/simulation_job.h"
#include "study/study_runner.h"

namespace digihyd {
namespace {

std::string ConfigPath(const std::string& name) {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return std::string(s ? s : DIGIHYD_SOURCE) + "/configs/" + name;
}

// About 20 ms of floating-point work; the result depends on the job so nothing is hoisted.
nlohmann::json BurnJob(const StudyJob& job, const JobContext&) {
  double x = static_cast<double>(job.id.size());
  for (int i = 0; i < 1'000'000; ++i) x = std::sin(x) + 1.0;
  return {{"x", x}};
}

std::vector<StudyJob> SyntheticJobs(int n) {
  std::vector<StudyJob> jobs;
  for (int i = 0; i < n; ++i) {
    StudyJob j;
    j.id = "job" + std::to_string(i);
    jobs.push_back(j);
  }
  return jobs;
}

std::vector<StudyJob> SimulationJobs(int n) {
  auto base = std::make_shared<const ConfigSource>(
      ConfigSource::FromFile(ConfigPath("w20-exhaust-3p3.yaml")));
  std::vector<StudyJob> jobs;
  for (int i = 0; i < n; ++i) {
    const OperatingPoint p{i % 2 ? 17.0 : 12.5, 900.0, 0.7 * (i / 2), 25.0};
    StudyJob j;
    j.id = PointId(p);
    j.base = base;
    j.point = p;
    j.cycles = 2;
    j.cost_hint = SimulationCostHint(j.cycles, p.rpm);
    jobs.push_back(j);
  }
  return jobs;
}

JobFunction SimulationFunction() {
  SimulationJobOptions o;
  o.recorded_cycles = 2;
  o.metrics = {"max_abs_tracking_error_m", "seating_velocity_m_s"};
  return SimulationJobFunction(o);
}

struct StudyTiming {
  double wall_s = 0.0;      // the whole study
  double job_wall_s = 0.0;  // sum over its jobs
};

// One whole study with `threads` workers, results written to a fresh folder.
StudyTiming TimeStudy(const std::vector<StudyJob>& jobs, const JobFunction& run, int threads) {
  const std::string dir = (std::filesystem::temp_directory_path() / "digihyd-bench-study").string();
  std::filesystem::remove_all(dir);
  StudyOptions o;
  o.threads = threads;
  o.results_dir = dir;
  o.progress.enabled = false;
  const auto t0 = std::chrono::steady_clock::now();
  const StudyOutcome out = RunStudy(jobs, run, o);
  StudyTiming t;
  t.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const auto& r : out.records) t.job_wall_s += r->line.at("wall_s").get<double>();
  std::filesystem::remove_all(dir);
  return t;
}

void Throughput(benchmark::State& state, const std::vector<StudyJob>& jobs,
                const JobFunction& run) {
  const int threads = static_cast<int>(state.range(0));
  double wall = 0.0;
  for (auto _ : state) wall += TimeStudy(jobs, run, threads).wall_s;
  state.counters["jobs_per_s"] =
      benchmark::Counter(static_cast<double>(jobs.size() * state.iterations()) / wall);
}

// The engine's own cost per job: jobs that return at once, so what is timed is taking the job,
// building and appending its record (one write()) and the bookkeeping.
void BM_EngineOverheadPerJob(benchmark::State& state) {
  const std::vector<StudyJob> jobs = SyntheticJobs(2000);
  const JobFunction nothing = [](const StudyJob&, const JobContext&) {
    return nlohmann::json{{"x", 1}};
  };
  const int threads = static_cast<int>(state.range(0));
  double wall = 0.0;
  for (auto _ : state) wall += TimeStudy(jobs, nothing, threads).wall_s;
  state.counters["us_per_job"] = 1e6 * wall / static_cast<double>(jobs.size() * state.iterations());
}
BENCHMARK(BM_EngineOverheadPerJob)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SyntheticThroughput(benchmark::State& state) {
  Throughput(state, SyntheticJobs(16), BurnJob);
}
BENCHMARK(BM_SyntheticThroughput)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SimulationThroughput(benchmark::State& state) {
  Throughput(state, SimulationJobs(8), SimulationFunction());
}
BENCHMARK(BM_SimulationThroughput)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void Efficiency(benchmark::State& state, const std::vector<StudyJob>& jobs,
                const JobFunction& run) {
  double t1 = 0.0, t2 = 0.0, busy2 = 0.0;
  for (auto _ : state) {
    t1 += TimeStudy(jobs, run, 1).wall_s;
    const StudyTiming two = TimeStudy(jobs, run, 2);
    t2 += two.wall_s;
    busy2 += two.job_wall_s;
  }
  state.counters["t1_s"] = t1 / static_cast<double>(state.iterations());
  state.counters["t2_s"] = t2 / static_cast<double>(state.iterations());
  state.counters["efficiency"] = t1 / (2.0 * t2);
  state.counters["utilization"] = busy2 / (2.0 * t2);
}

void BM_ParallelEfficiencySynthetic(benchmark::State& state) {
  Efficiency(state, SyntheticJobs(16), BurnJob);
}
BENCHMARK(BM_ParallelEfficiencySynthetic)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ParallelEfficiencySimulation(benchmark::State& state) {
  Efficiency(state, SimulationJobs(8), SimulationFunction());
}
BENCHMARK(BM_ParallelEfficiencySimulation)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace digihyd

BENCHMARK_MAIN();
