#include "cli/sweep_command.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>

#include <fmt/format.h>

#include "cli/study_command.h"
#include "core/config.h"
#include "core/gnuplot.h"
#include "core/staging_dir.h"
#include "sim/run_config.h"
#include "study/interrupt.h"
#include "study/rank_group.h"
#include "study/simulation_job.h"
#include "study/study_runner.h"
#include "study/sweep.h"

namespace digihyd {

namespace fs = std::filesystem;

namespace {

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : text + ",") {
    if (c != ',') {
      cur += c;
    } else if (!cur.empty()) {
      out.push_back(cur);
      cur.clear();
    }
  }
  return out;
}

// Appends each finished run's row to DIR.partial/sweep.csv as it finishes.
class StreamedCsv {
 public:
  StreamedCsv(std::string path, std::string header)
      : path_(std::move(path)), header_(std::move(header)) {}
  void Append(const std::string& row) {
    std::lock_guard<std::mutex> lock(mutex_);
    const bool fresh = !fs::exists(path_);
    std::ofstream f(path_, std::ios::app);
    if (fresh) f << header_;
    f << row;
  }

 private:
  std::string path_, header_;
  std::mutex mutex_;
};

}  // namespace

int RunSweep(const SweepOptions& o) {
  CheckSettledCycles(o.settled_cycles, o.cycles);
  const std::vector<std::string> plots = SplitList(o.plot);
  CheckSweepMetricNames(plots);
  std::vector<SweepAxis> axes;
  for (const std::string& v : o.vary) axes.push_back(ParseSweepAxis(v));
  const std::vector<SweepCase> cases = SweepCases(axes, o.full_factorial);

  std::unique_ptr<RankGroup> ranks = JoinLaunchRanks();
  const bool lead = ranks->rank() == 0;
  auto base = std::make_shared<const ConfigSource>(ConfigSource::FromFile(o.config_path));
  ParseRunConfig(base->yaml_text, base->name);  // errors of the file itself, with their lines

  std::vector<ConfigOverride> fixed;
  for (const std::string& text : o.overrides) {
    fixed.push_back(ParseConfigOverride(text));
    for (const SweepAxis& a : axes) {
      if (OverrideConcernsKey(fixed.back(), a.key)) {
        throw ConfigOverrideError(fixed.back(), fmt::format("{} is varied by --vary", a.key));
      }
    }
  }
  std::vector<StudyJob> jobs;
  for (const SweepCase& c : cases) {
    StudyJob job;
    job.id = c.id;
    job.base = base;
    job.overrides = fixed;
    job.overrides.insert(job.overrides.end(), c.overrides.begin(), c.overrides.end());
    job.cycles = o.cycles;
    job.origin = c.id;
    BuildJobConfig(job);  // a bad key or value: InputError naming the override, nothing run
    jobs.push_back(std::move(job));
  }

  { StagingDir probe(o.out_dir); }  // the output folder can be written (checked, not kept)
  const std::string partial = PartialDir(o.out_dir);
  CheckNoLeftoverResults(partial, o.resume, "sweep");

  nlohmann::json vary_json = nlohmann::json::array(), set_json = nlohmann::json::array();
  for (const std::string& v : o.vary) vary_json.push_back(v);
  for (const ConfigOverride& c : fixed) set_json.push_back(c.Text());
  StudyOptions so;
  so.threads = o.jobs;
  so.resume = o.resume;
  so.results_dir = partial;
  so.header = {{"command", "sweep"},
               {"config", base->name},
               {"config_fingerprint", TextFingerprint(base->yaml_text)},
               {"vary", vary_json},
               {"set", set_json},
               {"full_factorial", o.full_factorial},
               {"cycles", o.cycles},
               {"settled_cycles", o.settled_cycles}};
  so.ranks = ranks.get();
  StopRequest stop;
  so.stop = &stop;
  so.progress.enabled = o.progress;
  so.progress.label = "sweep";
  so.progress.unit = "runs";

  SimulationJobOptions sim;
  sim.recorded_cycles = o.settled_cycles;
  sim.metrics = SweepCycleMetrics();
  const JobFunction run = SimulationJobFunction(sim);
  // One file per mpirun rank (ranks do not share a lock).
  StreamedCsv streamed(
      partial + (ranks->size() > 1 ? fmt::format("/sweep.rank{}.csv", ranks->rank())
                                   : std::string("/sweep.csv")),
      SweepCsvHeader(axes));
  std::map<std::string, const SweepCase*> by_id;
  for (const SweepCase& c : cases) by_id[c.id] = &c;
  auto run_and_stream = [&](const StudyJob& job, const JobContext& context) {
    nlohmann::json result;
    try {
      result = run(job, context);
    } catch (const std::exception& e) {
      JobRecord failed;
      failed.id = job.id;
      failed.error = e.what();
      streamed.Append(SweepCsvRow(axes, *by_id.at(job.id), failed));
      throw;
    }
    JobRecord rec;
    rec.id = job.id;
    rec.ok = true;
    rec.result = result;
    streamed.Append(SweepCsvRow(axes, *by_id.at(job.id), rec));
    return result;
  };
  StudyOutcome outcome;
  {
    InterruptHandler interrupts(&stop);
    outcome = RunStudy(jobs, run_and_stream, so);
  }
  if (outcome.interrupted || !outcome.Complete()) {
    if (lead) {
      ReportInterrupted("sweep", outcome.Finished(), jobs.size(), "runs", partial, o.command_line);
    }
    return 130;
  }
  if (!lead) return 0;

  StagingDir stage(o.out_dir);
  std::string csv = SweepCsvHeader(axes);
  std::string lines;
  std::vector<const JobRecord*> records;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const JobRecord& r = *outcome.records[i];
    csv += SweepCsvRow(axes, cases[i], r);
    lines += r.line.dump() + "\n";
    records.push_back(&r);
  }
  WriteTextFile(stage.File("sweep.csv"), csv);
  WriteTextFile(stage.File("results.jsonl"), lines);
  std::string plot_note;
  std::vector<std::string> written = {"sweep.csv", "results.jsonl"};
  if (!plots.empty()) {
    std::string err;
    if (!GnuplotAvailable()) {
      plot_note = "gnuplot not found: plots skipped";
    } else if (!RunGnuplot(
                   SweepPlotScript(axes, o.full_factorial, cases, records, plots, stage.path()),
                   &err)) {
      plot_note = "plots skipped: " + err;
    } else {
      for (const std::string& m : plots) written.push_back("sweep_" + m + ".png");
    }
  }
  stage.Commit();
  std::error_code ec;
  fs::remove_all(partial, ec);

  fmt::print("digihyd sweep: {} ({} runs{}), {} cycles, means of the last {}\n", base->name,
             cases.size(), o.full_factorial ? ", full factorial" : "", o.cycles, o.settled_cycles);
  const std::vector<std::string>& names = SweepMetricNames();
  auto column = [&](const char* n) {
    return static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  const std::size_t c_pump = column("pump_energy_j"), c_eff = column("system_efficiency"),
                    c_err = column("max_abs_tracking_error_m");
  fmt::print("  {:<44} {:>10} {:>10} {:>12}\n", "run", "pump [J]", "eta [%]", "max|e| [mm]");
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const JobRecord& r = *outcome.records[i];
    if (!r.ok) {
      fmt::print("  {:<44} failed: {}\n", cases[i].id, r.error);
      continue;
    }
    const std::vector<double> v = SweepMetricValues(r.result);
    fmt::print("  {:<44} {:>10.2f} {:>10.1f} {:>12.3f}\n", cases[i].id, v[c_pump], 100.0 * v[c_eff],
               1e3 * v[c_err]);
  }
  fmt::print("outputs in {}:", o.out_dir);
  for (const std::string& w : written) fmt::print(" {}", w);
  fmt::print("\n");
  if (!plot_note.empty()) std::fprintf(stderr, "digihyd: %s\n", plot_note.c_str());
  return 0;
}

}  // namespace digihyd
