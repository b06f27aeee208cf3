#include "cli/compare_command.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>

#include <fmt/format.h>

#include "cli/study_command.h"
#include "core/config.h"
#include "core/data_dir.h"
#include "core/gnuplot.h"
#include "core/staging_dir.h"
#include "sim/closed_loop.h"
#include "sim/repeatability.h"
#include "sim/run_config.h"
#include "study/interrupt.h"
#include "study/operating_grid.h"
#include "study/simulation_job.h"
#include "study/study_runner.h"
#include "valvebank/valve_bank.h"

namespace digihyd {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct ControllerRow {
  std::string name;
  std::shared_ptr<const ConfigSource> base;
  std::vector<ConfigOverride> overrides;
};

std::vector<ControllerRow> DefaultRows() {
  auto src = [](const char* file) {
    return std::make_shared<const ConfigSource>(ConfigSource::FromFile(ShippedConfigPath(file)));
  };
  const auto p = src("w20-exhaust-p.yaml"), state = src("w20-exhaust-state.yaml");
  const auto mbc = src("w20-exhaust-mbc.yaml"), mbdc = src("w20-exhaust-3p3.yaml");
  const std::vector<ConfigOverride> ilc = {{"controller.ilc.enabled", "true"}};
  // On the 3+3 MBDC the error is not repeatable from cycle to cycle (switching decisions): the
  // ILC learns only what the last two cycles agree on, which halves the effective gain, so
  // q = 0.2. Settled max / rms error at the default point, 30 cycles: MBDC 0.480 / 0.145 mm,
  // plain ILC 0.508 / 0.151, this 0.490 / 0.130 (40 cycles: 0.480 / 0.148, 0.507 / 0.146,
  // 0.350 / 0.111).
  const std::vector<ConfigOverride> ilc_mbdc = {{"controller.ilc.enabled", "true"},
                                                {"controller.ilc.repeatable_only", "true"},
                                                {"controller.ilc.gain", "0.2"}};
  return {{"p", p, {}},
          {"state", state, {}},
          {"p+ilc", p, ilc},
          {"mbc", mbc, {}},
          {"mbc+ilc", mbc, ilc},
          {"mbdc-3p3", mbdc, {}},
          {"mbdc-3p3+ilc", mbdc, ilc_mbdc}};
}

std::vector<ControllerRow> RowsFromFile(const std::string& path) {
  const ConfigNode root = ConfigNode::LoadFile(path);
  std::vector<ControllerRow> rows;
  const std::vector<ConfigNode> list = root.SectionList("controllers");
  if (list.empty()) root.Fail("controllers", "a list of {name, config, set} rows");
  for (const ConfigNode& c : list) {
    ControllerRow row;
    row.name = c.String("name", "");
    if (row.name.empty() || row.name.find_first_of("|,\n") != std::string::npos) {
      c.Fail("name", "a controller name without '|', ',' or line breaks");
    }
    for (const ControllerRow& r : rows) {
      if (r.name == row.name) c.Fail("name", "a name not used by another row");
    }
    const std::string file = c.String("config", "");
    if (file.empty()) c.Fail("config", "a run configuration file");
    fs::path f = fs::path(path).parent_path() / file;
    if (fs::path(file).is_absolute()) f = file;
    if (!fs::exists(f)) f = ShippedConfigPath(file);
    row.base = std::make_shared<const ConfigSource>(ConfigSource::FromFile(f.string()));
    std::stringstream sets(c.String("set", ""));
    std::string item;
    while (std::getline(sets, item, ';')) {
      const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
      if (b == std::string::npos) continue;
      try {
        row.overrides.push_back(ParseConfigOverride(item.substr(b, e - b + 1)));
      } catch (const InputError& err) {
        c.Fail("set", std::string("KEY=VALUE overrides separated by ';' (") + err.what() + ")");
      }
    }
    rows.push_back(std::move(row));
  }
  root.Finish();
  return rows;
}

OperatingGrid ComparePoints(const std::string& spec) {
  OperatingGrid g;
  g.name = spec;
  if (spec == "default" || spec == "small") {
    g.points = {{17.0, 900.0, 2.0, 25.0}};
    if (spec == "default") g.points.push_back({12.5, 900.0, 1.4, 25.0});
    if (spec == "default") g.points.push_back({17.0, 820.0, 2.8, 22.0});
    for (std::size_t i = 0; i < g.points.size(); ++i) {
      g.origins.push_back(fmt::format("points {} #{}", spec, i + 1));
    }
    return g;
  }
  return ReadGridFile(spec);
}

std::string RowName(const StudyJob& job) { return job.id.substr(0, job.id.find('|')); }

int SettledCycles(int cycles) { return std::max(1, std::min(10, cycles / 2)); }

// Mean Step() time over `inputs`, steady clock around the whole pass (the clock's cost shared
// by every step), median of `passes` passes each from Reset().
double MeanStepNs(Controller& c, const std::vector<ControllerInput>& inputs, int passes) {
  if (inputs.empty()) return CycleMetrics::kNaN;
  ValveCommand out;
  std::vector<double> ns;
  for (int p = 0; p <= passes; ++p) {
    c.Reset();
    const auto t0 = std::chrono::steady_clock::now();
    for (const ControllerInput& in : inputs) c.Step(in.measurements, in.reference, &out);
    const auto t1 = std::chrono::steady_clock::now();
    if (p > 0) {  // the first pass warms the caches
      ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() /
                   static_cast<double>(inputs.size()));
    }
  }
  std::nth_element(ns.begin(), ns.begin() + static_cast<long>(ns.size() / 2), ns.end());
  return ns[ns.size() / 2];
}

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json RunCompareJob(const StudyJob& job, const JobContext& context) {
  const RunConfig cfg = BuildJobConfig(job);
  RunOptions ro;
  ro.cycles = job.cycles;
  ro.record_trace = false;
  ro.cancel = context.abandon;
  std::vector<ControllerInput> inputs;
  ro.controller_inputs = &inputs;
  const RunResult r = RunClosedLoop(cfg, ro);
  const int n = static_cast<int>(r.cycles.size());
  const int k = SettledCycles(n);

  json per = json::array();
  int first_within = -1;
  for (int i = 0; i < n; ++i) {
    const CycleMetrics& m = r.cycles[i].metrics;
    per.push_back({Num(m.max_abs_tracking_error_m), Num(m.rms_tracking_error_m)});
    if (first_within < 0 && m.max_abs_tracking_error_m <= 0.5e-3) first_within = i + 1;
  }
  double worst = 0.0, rms = 0.0, seat = 0.0, energy = 0.0;
  bool seated = true;
  for (int i = n - k; i < n; ++i) {
    const CycleMetrics& m = r.cycles[i].metrics;
    worst = std::max(
        worst, std::isfinite(m.max_abs_tracking_error_m) ? m.max_abs_tracking_error_m : INFINITY);
    rms += m.rms_tracking_error_m / k;
    seat = std::max(seat, std::isfinite(m.seating_velocity_m_s) ? m.seating_velocity_m_s : 0.0);
    seated = seated && (!m.closed_phase.judged || m.closed_phase.seated());
    energy += r.cycles[i].energy.balance.pump_j / k;
  }
  const TimingRepeatability rep = ComputeTimingRepeatability(r.cycles);

  // The last cycle's inputs through a fresh controller of the same configuration.
  const std::size_t per_cycle = inputs.size() / static_cast<std::size_t>(std::max(1, n));
  const std::vector<ControllerInput> last(inputs.end() - static_cast<long>(per_cycle),
                                          inputs.end());
  std::optional<ValveBank> supply, tank;
  if (cfg.plant.valve_kind == ValveKind::kBanks) {
    supply.emplace(cfg.banks.supply_bank);
    tank.emplace(cfg.banks.tank_bank);
  }
  const std::unique_ptr<Controller> c = MakeController(
      cfg.controller,
      RunControllerContext(cfg, supply ? &*supply : nullptr, tank ? &*tank : nullptr));
  const double step_ns = MeanStepNs(*c, last, 5);

  return {{"controller", RowName(job)},
          {"kind", r.controller},
          {"cycles_run", n},
          {"settled_cycles", k},
          {"per_cycle_max_rms_m", per},
          {"settled_max_abs_error_m", Num(worst)},
          {"settled_rms_error_m", Num(rms)},
          {"cycles_to_half_mm", first_within > 0 ? json(first_within) : json(nullptr)},
          {"seating_velocity_m_s", Num(seat)},
          {"seated", seated},
          {"opening_timing_std_deg", Num(rep.opening.std_deg)},
          {"closing_timing_std_deg", Num(rep.closing.std_deg)},
          {"share_meeting_requirements", Num(rep.requirements_met_share)},
          {"pump_energy_per_cycle_j", Num(energy)},
          {"step_time_ns", Num(step_ns)},
          {"tuning_parameters", TuningParameterCount(cfg.controller)}};
}

// A value of a row as text: fixed decimals, "n/a" for null.
std::string Cell(const json& v, int decimals, double scale = 1.0) {
  if (v.is_null()) return "n/a";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number_integer()) return std::to_string(v.get<long>());
  return fmt::format("{:.{}f}", v.get<double>() * scale, decimals);
}

struct Column {
  const char* header;  // CSV / JSON name
  const char* title;   // Markdown
  const char* key;     // in the job result
  int decimals;
  double scale;
};

const std::vector<Column>& Columns() {
  static const std::vector<Column> c = {
      {"settled_max_abs_error_mm", "settled max \\|e\\| [mm]", "settled_max_abs_error_m", 3, 1e3},
      {"settled_rms_error_mm", "settled rms e [mm]", "settled_rms_error_m", 3, 1e3},
      {"cycles_to_half_mm", "cycles to ±0.5 mm", "cycles_to_half_mm", 0, 1.0},
      {"seating_velocity_m_s", "seating [m/s]", "seating_velocity_m_s", 3, 1.0},
      {"seated", "seated", "seated", 0, 1.0},
      {"opening_timing_std_deg", "opening std [deg CA]", "opening_timing_std_deg", 3, 1.0},
      {"closing_timing_std_deg", "closing std [deg CA]", "closing_timing_std_deg", 3, 1.0},
      {"pump_energy_per_cycle_j", "pump [J/cycle]", "pump_energy_per_cycle_j", 1, 1.0},
      {"step_time_ns", "mean step [ns]", "step_time_ns", 0, 1.0},
      {"tuning_parameters", "tuning parameters", "tuning_parameters", 0, 1.0}};
  return c;
}

std::string LearningCurveScript(const std::vector<StudyJob>& jobs,
                                const std::vector<std::optional<JobRecord>>& records,
                                const OperatingPoint& point, const std::string& png) {
  std::string s;
  s += "set terminal pngcairo noenhanced size 1000,900 font ',10'\n";
  s += fmt::format("set output {}\n", GnuplotQuote(png));
  std::vector<std::string> names;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (!jobs[i].point || !(*jobs[i].point == point) || !records[i] || !records[i]->ok) continue;
    const json& per = records[i]->result["per_cycle_max_rms_m"];
    s += fmt::format("$c{} << EOD\n", names.size());
    for (std::size_t c = 0; c < per.size(); ++c) {
      if (per[c][0].is_null() || per[c][1].is_null()) continue;
      s += fmt::format("{} {:.6f} {:.6f}\n", c + 1, per[c][0].get<double>() * 1e3,
                       per[c][1].get<double>() * 1e3);
    }
    s += "EOD\n";
    names.push_back(RowName(jobs[i]));
  }
  s += "set multiplot layout 2,1 title " + GnuplotQuote("Learning curves at " + PointLabel(point)) +
       "\n";
  s += "set xlabel 'cycle'\nset logscale y\nset grid\nset key outside right\n";
  for (int panel = 0; panel < 2; ++panel) {
    s += panel == 0 ? "set ylabel 'max |e| [mm]'\n" : "set ylabel 'rms e [mm]'\n";
    std::string plot =
        panel == 0 ? "plot 0.5 with lines dt 2 lc rgb 'black' title '0.5 mm'" : "plot 1/0 notitle";
    for (std::size_t b = 0; b < names.size(); ++b) {
      plot += fmt::format(", $c{} using 1:{} with linespoints pt 7 ps 0.5 title {}", b, panel + 2,
                          GnuplotQuote(names[b]));
    }
    s += plot + "\n";
  }
  return s + "unset multiplot\n";
}

}  // namespace

int TuningParameterCount(const ControllerConfig& c) {
  int n = 0;
  switch (c.kind) {
    case ControllerKind::kP:
      n = 2;
      break;
    case ControllerKind::kState:
      n = 15;
      break;
    case ControllerKind::kMbc:
      n = 5 * static_cast<int>(c.mbc.gain_rows.size()) + 1;
      break;
    case ControllerKind::kMbdc:
      n = 5 * static_cast<int>(c.mbdc.gain_rows.size()) + 1 + 4 + 2;
      break;
  }
  return n + (c.ilc_enabled ? 5 : 0);
}

int RunCompare(const CompareOptions& o) {
  const std::vector<ControllerRow> rows =
      o.config_path.empty() ? DefaultRows() : RowsFromFile(o.config_path);
  const OperatingGrid grid = ComparePoints(o.points);
  for (const ControllerRow& row : rows) {
    ParseRunConfig(row.base->yaml_text, row.base->name);  // the file's own errors, with lines
    CheckConfigTakesOperatingPoints(row.base->yaml_text, row.base->name);
  }
  std::vector<StudyJob> jobs;
  for (std::size_t i = 0; i < grid.points.size(); ++i) {
    for (const ControllerRow& row : rows) {
      StudyJob job;
      job.point = grid.points[i];
      job.id = row.name + "|" + PointId(grid.points[i]);
      job.base = row.base;
      job.overrides = row.overrides;
      job.cycles = o.cycles;
      job.cost_hint = SimulationCostHint(o.cycles, grid.points[i].rpm);
      job.origin = grid.origins[i];
      try {
        BuildJobConfig(job);  // every job's configuration is valid before anything runs
      } catch (const InputError& e) {
        throw InputError(fmt::format("controller {} at point {} ({}): {}", row.name,
                                     PointLabel(grid.points[i]), grid.origins[i], e.what()));
      }
      jobs.push_back(std::move(job));
    }
  }
  { StagingDir probe(o.out_dir); }  // the output folder can be written (checked, not kept)
  const std::string partial = PartialDir(o.out_dir);
  CheckNoLeftoverResults(partial, o.resume, "compare run");
  json names = json::array();
  for (const ControllerRow& r : rows) {
    json sets = json::array();
    for (const ConfigOverride& c : r.overrides) sets.push_back(c.Text());
    names.push_back({{"name", r.name},
                     {"config", r.base->name},
                     {"fingerprint", TextFingerprint(r.base->yaml_text)},
                     {"set", sets}});
  }
  StudyOptions so;
  so.threads = o.jobs;
  so.resume = o.resume;
  so.results_dir = partial;
  so.header = {{"command", "compare"}, {"controllers", names}, {"cycles", o.cycles}};
  StopRequest stop;
  so.stop = &stop;
  so.progress.enabled = o.progress;
  so.progress.label = "compare";
  so.progress.unit = "runs";
  StudyOutcome outcome;
  {
    InterruptHandler interrupts(&stop);
    outcome = RunStudy(jobs, RunCompareJob, so);
  }
  if (outcome.interrupted || !outcome.Complete()) {
    ReportInterrupted("compare", outcome.Finished(), jobs.size(), "runs", partial, o.command_line);
    return 130;
  }

  // One row per controller and point.
  json out_rows = json::array();
  std::string csv = "controller,lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa";
  for (const Column& c : Columns()) csv += std::string(",") + c.header;
  csv += ",status\n";
  std::string md = "| controller | point |";
  std::string rule = "|---|---|";
  for (const Column& c : Columns()) {
    md += fmt::format(" {} |", c.title);
    rule += "---|";
  }
  md += "\n" + rule + "\n";
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const OperatingPoint& p = *jobs[i].point;
    const JobRecord& rec = *outcome.records[i];
    json row = {{"controller", RowName(jobs[i])},
                {"lift_mm", p.lift_mm},
                {"rpm", p.rpm},
                {"dp_evo_mpa", p.dp_evo_mpa},
                {"supply_pressure_mpa", p.supply_pressure_mpa},
                {"status", rec.ok ? "ok" : "failed"}};
    csv += fmt::format("{},{},{},{},{}", RowName(jobs[i]), p.lift_mm, p.rpm, p.dp_evo_mpa,
                       p.supply_pressure_mpa);
    md += fmt::format("| {} | {} |", RowName(jobs[i]), PointLabel(p));
    for (const Column& c : Columns()) {
      const json v = rec.ok ? rec.result[c.key] : json(nullptr);
      const std::string text = Cell(v, c.decimals, c.scale);
      csv += "," + (text == "n/a" ? std::string() : text);
      md += " " + text + " |";
      row[c.header] = v.is_number_float() ? json(v.get<double>() * c.scale) : v;
    }
    csv += fmt::format(",{}\n", rec.ok ? "ok" : "failed");
    if (!rec.ok) {
      row["error"] = rec.error;
      md += " failed: " + rec.error;
    } else {
      row["per_cycle_max_abs_error_m"] = json::array();
      for (const json& c : rec.result["per_cycle_max_rms_m"]) {
        row["per_cycle_max_abs_error_m"].push_back(c[0]);
      }
    }
    md += "\n";
    out_rows.push_back(row);
  }
  json doc = {{"command", "compare"}, {"points", grid.name},
              {"cycles", o.cycles},   {"settled_cycles", SettledCycles(o.cycles)},
              {"controllers", names}, {"rows", out_rows}};

  StagingDir stage(o.out_dir);
  WriteTextFile(stage.File("comparison.csv"), csv);
  WriteTextFile(stage.File("comparison.md"), md);
  WriteTextFile(stage.File("comparison.json"), doc.dump(2) + "\n");
  std::string plot_note;
  if (!GnuplotAvailable()) {
    plot_note = "gnuplot not found: learning_curves.png skipped";
  } else {
    std::string script;
    for (std::size_t i = 0; i < grid.points.size(); ++i) {
      const std::string name =
          i == 0 ? "learning_curves.png" : fmt::format("learning_curves_{}.png", i + 1);
      script += LearningCurveScript(jobs, outcome.records, grid.points[i], stage.File(name));
      script += "reset\n";
    }
    std::string err;
    if (!RunGnuplot(script, &err)) plot_note = "learning curves skipped: " + err;
  }
  stage.Commit();
  std::error_code ec;
  fs::remove_all(partial, ec);

  fmt::print("digihyd compare: {} controllers at {} points ({}), {} cycles, settled {}\n",
             rows.size(), grid.points.size(), grid.name, o.cycles, SettledCycles(o.cycles));
  fmt::print("{}", md);
  fmt::print("outputs in {}: comparison.csv comparison.md comparison.json{}\n", o.out_dir,
             plot_note.empty() ? " learning_curves*.png" : "");
  if (!plot_note.empty()) std::fprintf(stderr, "digihyd: %s\n", plot_note.c_str());
  return 0;
}

}  // namespace digihyd
