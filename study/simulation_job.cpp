#include "study/simulation_job.h"

#include <algorithm>

#include <fmt/format.h>

#include "sim/closed_loop.h"
#include "sim/run_output.h"

namespace digihyd {

RunConfig BuildJobConfig(const StudyJob& job) {
  if (!job.base) throw InputError(fmt::format("study job '{}' has no configuration", job.id));
  return ParseRunConfig(job.base->yaml_text, job.base->name, job.AllOverrides());
}

void CheckCycleMetricNames(const std::vector<std::string>& metrics) {
  const nlohmann::json known = CycleMetricsJson(CycleReport{});
  for (const std::string& m : metrics) {
    if (known.contains(m)) continue;
    std::string list;
    for (const auto& [k, v] : known.items()) list += (list.empty() ? "" : ", ") + k;
    throw InputError(fmt::format("unknown cycle metric '{}' (expected one of: {})", m, list));
  }
}

nlohmann::json RunSimulationJob(const StudyJob& job, const JobContext& context,
                                const SimulationJobOptions& options) {
  const RunConfig config = BuildJobConfig(job);
  RunOptions run;
  run.cycles = job.cycles;
  run.record_trace = false;
  run.cancel = context.abandon;
  const RunResult r = RunClosedLoop(config, run);
  const int n = static_cast<int>(r.cycles.size());
  const int k = options.recorded_cycles > 0 ? std::min(options.recorded_cycles, n) : n;
  nlohmann::json cycles = nlohmann::json::array();
  for (int i = n - k; i < n; ++i) {
    const nlohmann::json all = CycleMetricsJson(r.cycles[static_cast<std::size_t>(i)]);
    if (options.metrics.empty()) {
      cycles.push_back(all);
      continue;
    }
    nlohmann::json picked;
    picked["cycle"] = all.at("cycle");
    for (const std::string& m : options.metrics) picked[m] = all.at(m);
    cycles.push_back(std::move(picked));
  }
  return {{"controller", r.controller}, {"cycles_run", n}, {"per_cycle", std::move(cycles)}};
}

JobFunction SimulationJobFunction(SimulationJobOptions options) {
  CheckCycleMetricNames(options.metrics);
  return [options](const StudyJob& job, const JobContext& context) {
    return RunSimulationJob(job, context, options);
  };
}

}  // namespace digihyd
