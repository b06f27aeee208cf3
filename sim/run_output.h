#pragma once
// Writing a run to its output folder: trace.csv, summary.json and PNG plots (metrics.md,
// "Outputs of a simulation run"). Everything is written into a temporary sibling folder that
// is renamed at the end, so a failed run leaves no partial output behind.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/staging_dir.h"
#include "sim/repeatability.h"
#include "sim/run_result.h"

namespace digihyd {

nlohmann::json CycleMetricsJson(const CycleReport& c);
// The `repeatability` object of summary.json (first_cycle is 1-based).
nlohmann::json RepeatabilityJson(const TimingRepeatability& t);
// summary.json: last_cycle, per_cycle[], settled (mean and worst over the last K cycles),
// repeatability (timing spread and std after the start-up cycles, sim/repeatability.h),
// events[], valve switch counts, and the configuration echo.
nlohmann::json SummaryJson(const RunResult& r, const std::string& config_echo, int settled_cycles);

struct OutputReport {
  std::vector<std::string> written;  // file names
  bool plots_skipped = false;
  std::string plots_note;
};

// The gnuplot script of the plots (lift.png, pressures.png, valves.png of the last cycle,
// energy.png per cycle) written into `dir`. The data is inline: the last cycle's rows only.
std::string RunPlotScript(const RunResult& r, const std::string& dir);

// Throws InputError if the folder cannot be created or written.
OutputReport WriteRunOutputs(const RunResult& r, const std::string& out_dir,
                             const nlohmann::json& summary);

}  // namespace digihyd
