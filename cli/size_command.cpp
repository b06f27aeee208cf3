#include "cli/size_command.h"

#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>

#include <fmt/format.h>

#include "cli/study_command.h"
#include "core/config.h"
#include "core/gnuplot.h"
#include "core/staging_dir.h"
#include "sim/run_config.h"
#include "size/bank_candidate.h"
#include "size/bank_search.h"
#include "size/sizing_report.h"
#include "size/sizing_study.h"
#include "study/grid_heatmap.h"
#include "study/interrupt.h"
#include "study/operating_grid.h"
#include "study/rank_group.h"
#include "study/simulation_job.h"
#include "study/study_runner.h"

namespace digihyd {

namespace fs = std::filesystem;

int RunSize(const SizeOptions& o) {
  CheckSettledCycles(o.settled_cycles, o.cycles);
  if (o.budget < 1) throw InputError(fmt::format("--budget {}: at least 1 candidate", o.budget));
  const FaultSet faults = ParseFaultSet(o.faults);
  if (o.search != "optimizer" && o.search != "exhaustive") {
    throw InputError(fmt::format("--search '{}': expected optimizer or exhaustive", o.search));
  }
  if (o.gains != "rule" && o.gains != "config") {
    throw InputError(fmt::format("--gains '{}': expected rule or config", o.gains));
  }
  const BankShape shape = ParseBankShape(o.bank, o.coding);
  const RatingCatalogue catalogue =
      o.catalogue.empty() ? DefaultCatalogue() : ReadCatalogueFile(o.catalogue);
  std::optional<BankCandidate> evaluate;
  if (!o.evaluate.empty()) evaluate = ParseCandidate(o.evaluate);

  std::unique_ptr<RankGroup> ranks = JoinLaunchRanks();
  const bool lead = ranks->rank() == 0;

  SizingSettings settings;
  settings.base = std::make_shared<const ConfigSource>(ConfigSource::FromFile(o.config_path));
  const RunConfig base_config = ParseRunConfig(settings.base->yaml_text, settings.base->name);
  if (base_config.plant.valve_kind != ValveKind::kBanks ||
      base_config.controller.kind != ControllerKind::kMbdc) {
    throw InputError(fmt::format(
        "{}: size needs a configuration with valves.kind: banks and controller.kind: mbdc",
        settings.base->name));
  }
  CheckConfigTakesOperatingPoints(settings.base->yaml_text, settings.base->name);
  settings.base_banks = base_config.banks;
  settings.grid = LoadGrid(o.grid);
  settings.faults = faults;
  settings.cycles = o.cycles;
  settings.settled_cycles = o.settled_cycles;
  settings.gains = o.gains == "rule" ? GainsSource::kRule : GainsSource::kConfig;
  const SearchBox box = evaluate ? SearchBox{} : MakeSearchBox(shape, catalogue);
  {
    // Every point's configuration of a first candidate is valid before anything runs.
    const BankCandidate probe =
        evaluate ? *evaluate : ExhaustiveCandidates(shape, box, catalogue, 1).front();
    for (const StudyJob& job : CandidateJobs(settings, probe)) {
      try {
        BuildJobConfig(job);
      } catch (const InputError& e) {
        throw InputError(fmt::format("{}: {}", job.origin, e.what()));
      }
    }
  }

  { StagingDir probe(o.out_dir); }  // the output folder can be written
  const std::string partial = PartialDir(o.out_dir);
  CheckNoLeftoverResults(partial, o.resume, "size study");

  StudyOptions so;
  so.threads = o.jobs;
  so.resume = o.resume;
  so.results_dir = partial;
  so.header = {{"command", "size"},
               {"config", settings.base->name},
               {"config_fingerprint", TextFingerprint(settings.base->yaml_text)},
               {"cycles", o.cycles},
               {"settled_cycles", o.settled_cycles},
               {"gains", o.gains},
               {"format", "size-job/1"}};
  so.ranks = ranks.get();
  StopRequest stop;
  so.stop = &stop;
  so.progress.enabled = o.progress;
  so.progress.label = "size";
  so.progress.unit = "candidate-points";

  const auto wall0 = std::chrono::steady_clock::now();
  const std::clock_t cpu0 = std::clock();
  SizingEvaluator evaluator(settings, so);
  SearchResult result;
  {
    InterruptHandler interrupts(&stop);
    if (evaluate) {
      evaluator.Evaluate({*evaluate}, "evaluate");
      result.method = "evaluate (no search)";
      result.evaluated = 1;
      result.interrupted = evaluator.interrupted();
      result.ranking = RankScored(evaluator);
      result.best = result.ranking.empty() ? -1 : 0;
    } else if (o.search == "exhaustive") {
      result = RunExhaustiveSearch(shape, box, catalogue, o.budget, &evaluator);
    } else {
      result = RunOptimizerSearch(shape, box, catalogue, o.budget, &evaluator);
    }
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const double cpu_s = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
  if (result.interrupted) {
    if (lead) {
      std::fprintf(stderr,
                   "digihyd: size interrupted: %zu candidate(s) complete, kept in %s/\n"
                   "digihyd: resume with: %s\n",
                   evaluator.scored().size(), partial.c_str(),
                   ResumeCommand(o.command_line).c_str());
    }
    return 130;
  }
  if (!lead) return 0;

  SizingStudyInfo info;
  info.config = settings.base->name;
  info.bank = evaluate
                  ? fmt::format("{}+{}", evaluate->supply_lpm.size(), evaluate->tank_lpm.size())
                  : o.bank;
  info.coding = evaluate ? "given" : o.coding;
  info.grid = fmt::format("{} ({} points)", settings.grid.name, settings.grid.points.size());
  info.faults = o.faults;
  info.method = result.method;
  info.catalogue = catalogue.name;
  info.cycles = o.cycles;
  info.settled_cycles = o.settled_cycles;
  info.budget = o.budget;
  info.evaluated = result.evaluated;
  info.wall_s = wall_s;
  info.cpu_s = cpu_s;
  info.threads = ResolveThreadCount(o.jobs);
  info.ranks = ranks->size();

  StagingDir stage(o.out_dir);
  WriteRankingCsv(result.ranking, stage.File("ranking.csv"));
  WriteTextFile(stage.File("report.md"), RankingMarkdown(info, result.ranking, result.best));
  if (result.best >= 0) {
    WriteTextFile(stage.File("best.yaml"),
                  BestYaml(settings, result.ranking[static_cast<std::size_t>(result.best)]));
  }
  {
    ResultStore store(partial, so.header);
    std::string lines;
    for (const auto& [id, rec] : store.ReadAll()) lines += rec.line.dump() + "\n";
    WriteTextFile(stage.File("results.jsonl"), lines);
  }
  std::string plot_note;
  if (!GnuplotAvailable()) {
    plot_note = "gnuplot not found: heatmap.png and pareto.png skipped";
  } else if (result.best >= 0) {
    const CandidateScore& b = result.ranking[static_cast<std::size_t>(result.best)];
    std::vector<OperatingPoint> points;
    std::vector<double> worst_mm;
    for (const PointScore& p : b.nominal) {
      points.push_back(p.point);
      worst_mm.push_back(p.ran ? p.worst_error_m * 1e3 : NAN);
    }
    HeatmapSpec spec;
    spec.title = fmt::format("best {} bank {}: worst settled max |e| [mm]", info.bank, b.id);
    spec.value_label = "worst settled max |e| [mm]";
    spec.threshold = 0.5;
    spec.png_path = stage.File("heatmap.png");
    GnuplotRun heat(GridHeatmapScript(points, worst_mm, spec));
    GnuplotRun pareto(
        ParetoScript(result.ranking, result.best,
                     fmt::format("{} {} candidates: worst-case error against pump energy",
                                 info.bank, info.coding),
                     stage.File("pareto.png")));
    std::string err;
    if (!heat.Wait(&err)) plot_note = "heatmap.png skipped: " + err;
    if (!pareto.Wait(&err))
      plot_note += (plot_note.empty() ? "" : "; ") + ("pareto.png skipped: " + err);
  }
  stage.Commit();
  std::error_code ec;
  fs::remove_all(partial, ec);

  fmt::print("digihyd size: {} {} {} on grid {}, faults {}, {}: {} candidates in {:.1f} s\n",
             settings.base->name, info.bank, info.coding, info.grid, o.faults, result.method,
             result.evaluated, wall_s);
  fmt::print("{}", RankingConsoleTable(result.ranking, result.best, 10));
  fmt::print("outputs in {}: ranking.csv report.md{} results.jsonl{}\n", o.out_dir,
             result.best >= 0 ? " best.yaml" : "",
             plot_note.empty() ? " heatmap.png pareto.png" : "");
  if (!plot_note.empty()) std::fprintf(stderr, "digihyd: %s\n", plot_note.c_str());
  return 0;
}

}  // namespace digihyd
