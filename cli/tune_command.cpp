#include "cli/tune_command.h"

#include <cstdio>
#include <filesystem>
#include <memory>

#include <fmt/format.h>

#include "cli/envelope_command.h"
#include "cli/study_command.h"
#include "core/config.h"
#include "core/staging_dir.h"
#include "sim/run_config.h"
#include "study/interrupt.h"
#include "study/operating_grid.h"
#include "study/rank_group.h"
#include "study/tune.h"

namespace digihyd {

namespace fs = std::filesystem;

namespace {

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

std::string Mm(double m) { return std::isfinite(m) ? fmt::format("{:.3f}", m * 1e3) : "-"; }

nlohmann::json TuningJson(const TuneResult& r, const std::string& config, const std::string& grid,
                          const TuneOptions& o) {
  nlohmann::json nodes = nlohmann::json::array();
  for (const TunedNode& n : r.nodes) {
    nlohmann::json points = nlohmann::json::array();
    for (const TunedPointResult& p : n.points) points.push_back(TunedPointJson(p));
    nodes.push_back({{"lift_mm", n.tuned.lift_m * 1e3},
                     {"rpm", n.tuned.rpm},
                     {"dp_evo_mpa", n.tuned.dp_evo_pa * 1e-6},
                     {"tuned", n.tuned_here},
                     {"start_gains", GainsAsArray(n.start.gains)},
                     {"gains", GainsAsArray(n.tuned.gains)},
                     {"evaluations", n.evaluations},
                     {"start_objective", Num(n.start_objective)},
                     {"objective", Num(n.objective)},
                     {"points", points}});
  }
  return {{"config", config},
          {"grid", grid},
          {"cycles", o.cycles},
          {"settled_cycles", o.settled_cycles},
          {"budget", o.budget},
          {"gain_columns",
           {"kp_open_per_s", "kp_close_per_s", "kff_open", "kff_close", "start_velocity_m_s"}},
          {"nodes", nodes}};
}

std::string TuningTable(const TuneResult& r) {
  std::string s = fmt::format("{:<40} {:>26}  {:>12}  {}\n", "point", "gains Kp o/c Kff o/c v0",
                              "max|e| mm", "seat m/s, unseated cycles");
  for (const TunedNode& n : r.nodes) {
    const ModelBasedGains& g = n.tuned.gains;
    const std::string gains =
        fmt::format("{:.0f}/{:.0f} {:.2f}/{:.2f} {:.2f}", g.kp_open_per_s, g.kp_close_per_s,
                    g.kff_open, g.kff_close, g.start_velocity_m_s);
    if (!n.tuned_here) {
      s += fmt::format("{:<40} {:>26}  (node without grid points: filled from its neighbours)\n",
                       fmt::format("node {} mm, {} rpm, dp_evo {} MPa", n.tuned.lift_m * 1e3,
                                   n.tuned.rpm, n.tuned.dp_evo_pa * 1e-6),
                       gains);
      continue;
    }
    for (const auto* points : {&n.points, &n.between}) {
      for (const TunedPointResult& p : *points) {
        s += fmt::format("{:<40} {:>26}  {:>5} -> {:<5}  {:.3f}, {}{}{}\n", PointLabel(p.point),
                         gains, Mm(p.start_worst_error_m), Mm(p.worst_error_m), p.worst_seating_m_s,
                         p.cycles_unseated, points == &n.between ? " (between)" : "",
                         p.ran ? "" : " (run failed: " + p.error + ")");
      }
    }
  }
  return s;
}

}  // namespace

int RunTune(const TuneCommandOptions& c) {
  if (c.evaluate) {
    EnvelopeOptions e;
    e.config_path = c.config_path;
    e.grid = c.grid;
    if (c.cycles > 0) e.cycles = c.cycles;
    if (c.settled_cycles > 0) e.settled_cycles = c.settled_cycles;
    e.overrides = c.overrides;
    e.jobs = c.jobs;
    e.resume = c.resume;
    e.progress = c.progress;
    e.out_dir = c.out_dir;
    e.command_line = c.command_line;
    return RunEnvelope(e);
  }
  TuneOptions o;
  if (c.cycles > 0) o.cycles = c.cycles;
  if (c.settled_cycles > 0) o.settled_cycles = c.settled_cycles;
  o.budget = c.budget;
  o.threads = c.jobs;
  o.resume = c.resume;
  o.between_points = c.between;
  CheckSettledCycles(o.settled_cycles, o.cycles);
  std::unique_ptr<RankGroup> ranks = JoinLaunchRanks();
  const bool lead = ranks->rank() == 0;

  auto base = std::make_shared<const ConfigSource>(ConfigSource::FromFile(c.config_path));
  ParseRunConfig(base->yaml_text, base->name);  // errors of the file itself, with their lines
  CheckConfigTakesOperatingPoints(base->yaml_text, base->name);
  std::vector<ConfigOverride> overrides;
  std::vector<ConfigOverride> set_by_tune = PointOverrides(OperatingPoint{});
  set_by_tune.push_back({"controller.schedule", ""});
  set_by_tune.push_back({"controller.mbc.table", ""});
  for (const std::string& text : c.overrides) {
    overrides.push_back(ParseConfigOverride(text));
    for (const ConfigOverride& k : set_by_tune) {
      if (OverrideConcernsKey(k, overrides.back().key)) {
        throw ConfigOverrideError(overrides.back(),
                                  fmt::format("{} is set by tune at each grid point", k.key));
      }
    }
  }
  StartingSchedule(*base, overrides);  // mbc or mbdc
  const OperatingGrid grid = LoadGrid(c.grid);

  { StagingDir probe(c.out_dir); }  // the output folder can be written (checked, not kept)
  const std::string partial = PartialDir(c.out_dir);
  CheckNoLeftoverResults(partial, o.resume, "tune run");
  o.results_dir = partial;
  o.ranks = ranks.get();
  StopRequest stop;
  o.stop = &stop;
  o.progress.enabled = c.progress;
  o.progress.label = "tune";
  o.progress.unit = "nodes";

  TuneResult result;
  {
    InterruptHandler interrupts(&stop);
    result = TuneGains(base, overrides, grid, o);
  }
  if (!result.complete) {
    if (lead) {
      std::fprintf(stderr,
                   "digihyd: tune interrupted: finished nodes kept in %s/\n"
                   "digihyd: resume with: %s\n",
                   partial.c_str(), ResumeCommand(c.command_line).c_str());
    }
    return 130;
  }
  if (!lead) return 0;

  const std::string config_file = fs::path(base->name).filename().string();
  StagingDir stage(c.out_dir);
  const std::vector<std::string> comment = {
      fmt::format("digihyd tune: {} on grid {} ({} points), {} cycles, settled {}, budget {}",
                  config_file, fs::path(grid.name).filename().string(), grid.points.size(),
                  o.cycles, o.settled_cycles, o.budget),
      "the configuration's controller section with the tuned controller.schedule (replace the "
      "config's controller section with it)"};
  WriteTextFile(stage.File("tuned.yaml"), TunedControllerYaml(*base, result.schedule, comment));
  WriteTuningCsv(result, grid.name, base->name, stage.File("tuning.csv"));
  WriteTextFile(stage.File("tuning.json"),
                TuningJson(result, base->name, grid.name, o).dump(2) + "\n");
  std::vector<OperatingPoint> points;
  std::vector<double> worst_mm;
  for (const TunedNode& n : result.nodes) {
    for (const TunedPointResult& p : n.points) {
      points.push_back(p.point);
      worst_mm.push_back(p.worst_error_m * 1e3);
    }
  }
  const std::string plot_note =
      WriteErrorHeatmap(points, worst_mm,
                        fmt::format("{} tuned: worst max |e| over settled cycles {}..{} [mm]",
                                    config_file, o.cycles - o.settled_cycles + 1, o.cycles),
                        o.requirements.max_tracking_error_m * 1e3, stage.File("tuning.png"));
  stage.Commit();
  std::error_code ec;
  fs::remove_all(partial, ec);

  fmt::print("digihyd tune: {} on grid {} ({} points), {} cycles, settled {}, budget {}\n",
             base->name, grid.name, grid.points.size(), o.cycles, o.settled_cycles, o.budget);
  fmt::print("{}", TuningTable(result));
  fmt::print("outputs in {}: tuned.yaml tuning.csv tuning.json{}\n", c.out_dir,
             plot_note.empty() ? " tuning.png" : "");
  if (!plot_note.empty()) std::fprintf(stderr, "digihyd: %s\n", plot_note.c_str());
  return 0;
}

}  // namespace digihyd
