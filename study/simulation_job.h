#pragma once
// The job kind most studies run: one closed-loop simulation of the job's configuration (base,
// then the operating point's overrides, then the job's), returning per-cycle metrics.
//
//   result = {"controller": "mbdc", "cycles_run": 20,
//             "per_cycle": [{"cycle": 10, "max_abs_tracking_error_m": ..., ...}, ...]}
//
// with one entry per recorded cycle (the last `recorded_cycles`) holding the asked-for keys of
// sim/run_output.h's CycleMetricsJson. NaN metrics are null. "cycle" counts from 0, as in
// summary.json.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/run_config.h"
#include "study/study_job.h"

namespace digihyd {

struct SimulationJobOptions {
  int recorded_cycles = 0;           // the last K cycles; 0: every cycle
  std::vector<std::string> metrics;  // top-level keys of CycleMetricsJson; empty: all of them
};

// The job's configuration. Throws InputError naming the override for a bad point or override.
RunConfig BuildJobConfig(const StudyJob& job);

// Throws InputError for a metric name CycleMetricsJson does not have.
void CheckCycleMetricNames(const std::vector<std::string>& metrics);

// Runs the job (without a trace; stops with RunCancelled when context.abandon is set).
nlohmann::json RunSimulationJob(const StudyJob& job, const JobContext& context,
                                const SimulationJobOptions& options);

// RunSimulationJob bound to `options` (checked here) for StudyRunner.
JobFunction SimulationJobFunction(SimulationJobOptions options);

}  // namespace digihyd
