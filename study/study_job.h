#pragma once
// One unit of work of a study (envelope, tune, size, sweep, compare, repeatability): a base
// configuration, the overrides that make this job, an optional operating point and a cycle
// count. What a job computes is the study's JobFunction; the engine only schedules, records
// and resumes jobs by their id.

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/config_overrides.h"
#include "study/operating_grid.h"

namespace digihyd {

// A configuration's text and the file it came from (relative table files resolve against it).
struct ConfigSource {
  std::string name;
  std::string yaml_text;
  // Throws InputError when the file cannot be read (its YAML is judged by the loader).
  static ConfigSource FromFile(const std::string& path);
};

struct StudyJob {
  std::string id;  // stable: the same job has the same id in every run; the resume key
  std::shared_ptr<const ConfigSource> base;
  std::optional<OperatingPoint> point;    // applied first (operating_grid.h)
  std::vector<ConfigOverride> overrides;  // then these (gains, ratings, ...)
  int cycles = 0;                         // 0: the configuration's simulation.cycles
  double cost_hint = 1.0;  // relative run time: larger jobs start first (shorter tail)
  std::string origin;      // where the job came from, for messages: "points.csv:4"

  // The point's overrides followed by the job's own.
  std::vector<ConfigOverride> AllOverrides() const;
};

// What a running job may look at.
struct JobContext {
  // Set when the study abandons its running jobs (second Ctrl-C): a long job should stop
  // (sim: RunOptions::cancel). Whatever it then throws or returns is not recorded.
  const std::atomic<bool>* abandon = nullptr;
};

// Computes one job's result. Throwing records the job as failed with the message (a diverged
// plant, a bad override); the study goes on.
using JobFunction = std::function<nlohmann::json(const StudyJob&, const JobContext&)>;

// A short stable fingerprint of a text (FNV-1a, 16 hex digits), for study headers: a resumed
// study must run the same configuration.
std::string TextFingerprint(const std::string& text);

// Relative cost of a simulation job: cycles x cycle duration (120/rpm s at the job's rpm).
double SimulationCostHint(int cycles, double rpm);

}  // namespace digihyd
