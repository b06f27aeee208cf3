#include "cli/envelope_command.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include <fmt/format.h>

#include "cli/study_command.h"
#include "core/config.h"
#include "core/gnuplot.h"
#include "core/staging_dir.h"
#include "sim/run_config.h"
#include "study/envelope.h"
#include "study/grid_heatmap.h"
#include "study/interrupt.h"
#include "study/operating_grid.h"
#include "study/rank_group.h"
#include "study/simulation_job.h"
#include "study/study_runner.h"

namespace digihyd {

namespace fs = std::filesystem;

std::string WriteErrorHeatmap(const std::vector<OperatingPoint>& points,
                              const std::vector<double>& worst_mm, const std::string& title,
                              double threshold_mm, const std::string& png_path) {
  const std::string file = fs::path(png_path).filename().string();
  if (!GnuplotAvailable()) return "gnuplot not found: " + file + " skipped";
  HeatmapSpec spec;
  spec.title = title;
  spec.value_label = "worst settled max |e| [mm]";
  spec.threshold = threshold_mm;
  spec.png_path = png_path;
  std::string err;
  if (!RunGnuplot(GridHeatmapScript(points, worst_mm, spec), &err)) {
    return file + " skipped: " + err;
  }
  return "";
}

int RunEnvelope(const EnvelopeOptions& o) {
  CheckSettledCycles(o.settled_cycles, o.cycles);
  std::unique_ptr<RankGroup> ranks = JoinLaunchRanks();
  const bool lead = ranks->rank() == 0;

  auto base = std::make_shared<const ConfigSource>(ConfigSource::FromFile(o.config_path));
  ParseRunConfig(base->yaml_text, base->name);  // errors of the file itself, with their lines
  CheckConfigTakesOperatingPoints(base->yaml_text, base->name);
  std::vector<ConfigOverride> overrides;
  for (const std::string& text : o.overrides) {
    overrides.push_back(ParseConfigOverride(text));
    for (const ConfigOverride& set_by_point : PointOverrides(OperatingPoint{})) {
      if (OverrideConcernsKey(set_by_point, overrides.back().key)) {
        throw ConfigOverrideError(
            overrides.back(),
            fmt::format("{} is set by each operating point of the grid", set_by_point.key));
      }
    }
  }
  const OperatingGrid grid = LoadGrid(o.grid);

  std::vector<StudyJob> jobs;
  for (std::size_t i = 0; i < grid.points.size(); ++i) {
    StudyJob job;
    job.point = grid.points[i];
    job.id = PointId(grid.points[i]);
    job.base = base;
    job.overrides = overrides;
    job.cycles = o.cycles;
    job.cost_hint = SimulationCostHint(o.cycles, grid.points[i].rpm);
    job.origin = grid.origins[i];
    try {
      BuildJobConfig(job);  // every point's configuration is valid before anything runs
    } catch (const InputError& e) {
      throw InputError(
          fmt::format("point {} ({}): {}", PointLabel(grid.points[i]), grid.origins[i], e.what()));
    }
    jobs.push_back(std::move(job));
  }

  { StagingDir probe(o.out_dir); }  // the output folder can be written (checked, not kept)
  const std::string partial = PartialDir(o.out_dir);
  CheckNoLeftoverResults(partial, o.resume, "envelope run");

  nlohmann::json overrides_json = nlohmann::json::array();
  for (const ConfigOverride& c : overrides) overrides_json.push_back(c.Text());
  StudyOptions so;
  so.threads = o.jobs;
  so.resume = o.resume;
  so.results_dir = partial;
  so.header = {{"command", "envelope"},
               {"config", base->name},
               {"config_fingerprint", TextFingerprint(base->yaml_text)},
               {"overrides", overrides_json},
               {"cycles", o.cycles},
               {"settled_cycles", o.settled_cycles},
               {"metrics", EnvelopeCycleMetrics()}};
  so.ranks = ranks.get();
  StopRequest stop;
  so.stop = &stop;
  so.progress.enabled = o.progress;
  so.progress.label = "envelope";
  so.progress.unit = "points";

  SimulationJobOptions sim;
  sim.recorded_cycles = o.settled_cycles;
  sim.metrics = EnvelopeCycleMetrics();
  StudyOutcome outcome;
  {
    InterruptHandler interrupts(&stop);
    outcome = RunStudy(jobs, SimulationJobFunction(sim), so);
  }
  if (outcome.interrupted || !outcome.Complete()) {
    if (lead) {
      ReportInterrupted("envelope", outcome.Finished(), jobs.size(), "points", partial,
                        o.command_line);
    }
    return 130;
  }
  if (!lead) return 0;

  EnvelopeReport report;
  report.config = base->name;
  report.grid = grid.name;
  report.cycles = o.cycles;
  report.settled_cycles = o.settled_cycles;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    report.points.push_back(
        SummarizeEnvelopePoint(jobs[i], outcome.records[i], report.requirements));
  }

  StagingDir stage(o.out_dir);
  WriteEnvelopeCsv(report, stage.File("envelope.csv"));
  WriteTextFile(stage.File("envelope.json"), EnvelopeJson(report).dump(2) + "\n");
  std::string lines;
  for (const auto& r : outcome.records) lines += r->line.dump() + "\n";
  WriteTextFile(stage.File("results.jsonl"), lines);
  std::vector<OperatingPoint> points;
  std::vector<double> worst_mm;
  for (const EnvelopePoint& p : report.points) {
    points.push_back(p.point);
    worst_mm.push_back(p.worst_max_abs_error_m * 1e3);
  }
  const std::string plot_note =
      WriteErrorHeatmap(points, worst_mm,
                        fmt::format("{}: worst max |e| over settled cycles {}..{} [mm]",
                                    fs::path(base->name).filename().string(),
                                    o.cycles - o.settled_cycles + 1, o.cycles),
                        report.requirements.max_tracking_error_m * 1e3, stage.File("envelope.png"));
  stage.Commit();
  std::error_code ec;
  fs::remove_all(partial, ec);

  fmt::print("digihyd envelope: {} on grid {} ({} points), {} cycles, settled {}\n", base->name,
             grid.name, jobs.size(), o.cycles, o.settled_cycles);
  fmt::print("{}", EnvelopeTable(report));
  fmt::print("outputs in {}: envelope.csv envelope.json results.jsonl{}\n", o.out_dir,
             plot_note.empty() ? " envelope.png" : "");
  if (!plot_note.empty()) std::fprintf(stderr, "digihyd: %s\n", plot_note.c_str());
  return 0;
}

}  // namespace digihyd
