#pragma once
// A parameter sweep (`digihyd sweep`): configuration keys varied one at a time (each axis's
// values with every other key at the base configuration) or in full factorial (every
// combination), one closed-loop run per case on the study engine. Each case's metrics are
// means over its last `settled` cycles (sim/run_output.h CycleMetricsJson, the energy per event
// of sim/event_energy.h among them).
//
//   sweep.csv: id, one column per varied key (empty where a one-at-a-time case leaves it at
//              the base), status, then SweepMetricNames() in that order; failed runs have
//              empty metrics and their message in `error`.

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/config_overrides.h"
#include "study/result_store.h"

namespace digihyd {

struct SweepAxis {
  std::string key;                  // dotted configuration key
  std::vector<std::string> values;  // YAML values as typed
  bool Numeric() const;             // every value a plain number
};

// "KEY=v1,v2,..." (commas inside [] or {} do not split). Throws InputError naming the key for
// a missing '=', an empty key or value, or the same value twice.
SweepAxis ParseSweepAxis(std::string_view text);

struct SweepCase {
  std::string id;  // "KEY=v" (one at a time) or "K1=v1;K2=v2" (full factorial): the resume key
  std::vector<ConfigOverride> overrides;
};

// Throws InputError when a key is varied twice or there is no axis.
std::vector<SweepCase> SweepCases(const std::vector<SweepAxis>& axes, bool full_factorial);

// The metrics of sweep.csv (and the names --plot accepts).
const std::vector<std::string>& SweepMetricNames();
// Throws InputError for a name SweepMetricNames() does not hold.
void CheckSweepMetricNames(const std::vector<std::string>& names);
// Top-level CycleMetricsJson keys the sweep's jobs record.
std::vector<std::string> SweepCycleMetrics();
// Means over the recorded cycles of a RunSimulationJob result, in SweepMetricNames() order;
// NaN where a metric is null in every cycle.
std::vector<double> SweepMetricValues(const nlohmann::json& result);

std::string SweepCsvHeader(const std::vector<SweepAxis>& axes);
// One line (with its newline). `record` null: not run.
std::string SweepCsvRow(const std::vector<SweepAxis>& axes, const SweepCase& c,
                        const JobRecord& record);

// gnuplot script drawing each metric of `metrics` against the varied keys into
// `dir`/sweep_<metric>.png: one panel per axis (one at a time), or the first axis on x with one
// line per combination of the others (full factorial).
std::string SweepPlotScript(const std::vector<SweepAxis>& axes, bool full_factorial,
                            const std::vector<SweepCase>& cases,
                            const std::vector<const JobRecord*>& records,
                            const std::vector<std::string>& metrics, const std::string& dir);

}  // namespace digihyd
