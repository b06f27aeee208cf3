#include "sim/run_output.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>

#include <fmt/format.h>

#include "core/config.h"
#include "core/csv.h"
#include "core/gnuplot.h"
#include "core/number_format.h"
#include "core/version.h"
#include "sim/repeatability.h"
#include "sim/requirements.h"

namespace digihyd {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// JSON has no NaN: report "not reached" as null.
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// One event's energy (sim/event_energy.h), J and fractions of the event's pump energy.
json EventEnergyJson(const EventEnergy& e, const char* hydraulic_key) {
  const EnergyBalance& b = e.balance;
  return {{"start_time_s", e.start_time_s},
          {"end_time_s", e.end_time_s},
          {"pump_j", b.pump_j},
          {hydraulic_key, e.hydraulic_j},
          {"efficiency", Num(e.efficiency)},
          {"loss_relief_j", b.relief_loss_j},
          {"loss_supply_edge_j", e.loss_supply_edge_j},
          {"loss_tank_edge_j", e.loss_tank_edge_j},
          {"share_supply_edge", Num(e.share_supply_edge)},
          {"share_tank_edge", Num(e.share_tank_edge)},
          {"share_relief", Num(e.share_relief)},
          {"loss_supply_edge_b_j", e.loss_supply_edge_b_j},
          {"loss_tank_edge_b_j", e.loss_tank_edge_b_j},
          {"share_supply_edge_b", Num(e.share_supply_edge_b)},
          {"share_tank_edge_b", Num(e.share_tank_edge_b)},
          {"line_loss_j",
           {{"actuator_line", e.line_loss_actuator_j},
            {"pump_line", e.line_loss_pump_j},
            {"tank_line", e.line_loss_tank_j},
            {"chamber_b_line", e.line_loss_b_j}}},
          {"mechanical_accel_j", e.mechanical_accel_j},
          {"recoverable_decel_j", e.recoverable_decel_j},
          {"stored_change_j", b.stored_change_j},
          {"balance_residual_j", b.residual_j},
          {"balance_relative", b.relative_residual}};
}

}  // namespace

json CycleMetricsJson(const CycleReport& c) {
  const CycleMetrics& m = c.metrics;
  json j;
  j["cycle"] = m.cycle;
  j["start_time_s"] = m.start_time_s;
  j["max_abs_tracking_error_m"] = Num(m.max_abs_tracking_error_m);
  j["rms_tracking_error_m"] = Num(m.rms_tracking_error_m);
  j["max_abs_tracking_error_cycle_m"] = Num(m.max_abs_tracking_error_cycle_m);
  j["rms_tracking_error_cycle_m"] = Num(m.rms_tracking_error_cycle_m);
  j["peak_error"] = {{"time_s", Num(m.peak_error_time_s)},
                     {"crank_deg", Num(m.peak_error_crank_deg)},
                     {"target_lift_m", Num(m.peak_error_target_m)},
                     {"signed_error_m", Num(m.peak_error_signed_m)},
                     {"phase", m.peak_error_phase},
                     {"flow_limited", m.peak_error_flow_limited}};
  j["opening_time_deg"] = Num(m.opening_time_deg);
  j["opening_time_s"] = Num(m.opening_time_s);
  j["opening_timing_error_deg"] = Num(m.opening_timing_error_deg);
  j["closing_time_deg"] = Num(m.closing_time_deg);
  j["closing_time_s"] = Num(m.closing_time_s);
  j["closing_timing_error_deg"] = Num(m.closing_timing_error_deg);
  j["opening_duration_s"] = Num(m.opening_duration_s);
  j["closing_duration_s"] = Num(m.closing_duration_s);
  j["target_opening_duration_s"] = Num(m.target_opening_duration_s);
  j["target_closing_duration_s"] = Num(m.target_closing_duration_s);
  j["max_lift_m"] = Num(m.max_lift_m);
  j["target_max_lift_m"] = Num(m.target_max_lift_m);
  j["lag_open_s"] = Num(m.lag_open_s);
  j["lag_close_s"] = Num(m.lag_close_s);
  j["seating_velocity_m_s"] = Num(m.seating_velocity_m_s);
  j["seat_impacts"] = m.seat_impacts;
  j["contact_loss_count"] = m.contact_loss_count;
  j["contact_loss_duration_s"] = m.contact_loss_duration_s;
  j["min_piston_clearance_m"] = Num(m.min_piston_clearance_m);
  const ClosedPhaseMetrics& cp = m.closed_phase;
  j["seated"] = cp.judged ? json(cp.seated()) : json(nullptr);
  j["closed_phase"] = {{"judged", cp.judged},
                       {"complete", cp.complete},
                       {"start_deg", Num(cp.start_deg)},
                       {"end_deg", Num(cp.end_deg)},
                       {"duration_s", cp.duration_s},
                       {"unseated_fraction", Num(cp.unseated_fraction)},
                       {"max_valve_lift_m", Num(cp.max_valve_lift_m)}};
  const CycleVerdict verdict = JudgeCycle(m);
  json missed = json::array(), not_applicable = json::array();
  for (int i = 0; i < kRequirementCount; ++i) {
    const std::string name(RequirementName(static_cast<Requirement>(i)));
    if (verdict.verdicts[i] == Verdict::kMissed) missed.push_back(name);
    if (verdict.verdicts[i] == Verdict::kNotApplicable) not_applicable.push_back(name);
  }
  j["requirements"] = {
      {"met", verdict.met()}, {"missed", missed}, {"not_applicable", not_applicable}};
  j["advance_open_s"] = c.advance_open_s;
  j["advance_close_s"] = c.advance_close_s;
  const CycleEnergy& e = c.energy;
  const EnergyBalance& eb = e.balance;
  j["pump_energy_j"] = eb.pump_j;
  j["energy"] = {{"pump_j", eb.pump_j},
                 {"into_chamber_a_j", e.into_chamber_a_j},
                 {"out_of_chamber_a_j", e.out_of_chamber_a_j},
                 {"loss_supply_edge_j", e.loss_supply_edge_j},
                 {"loss_tank_edge_j", e.loss_tank_edge_j},
                 {"loss_pipes_j", eb.pipe_losses_j},
                 {"loss_relief_j", eb.relief_loss_j},
                 {"reservoir_j", eb.reservoir_j},
                 {"friction_j", eb.friction_loss_j},
                 {"contact_damping_j", eb.contact_damping_loss_j},
                 {"gas_work_j", eb.gas_work_j},
                 {"cavitation_j", eb.cavitation_j},
                 {"stored_change_j", eb.stored_change_j},
                 {"recoverable_j", e.recoverable_j},
                 {"balance_residual_j", eb.residual_j},
                 {"balance_relative", eb.relative_residual}};
  j["energy_per_event"] = {{"split_time_s", c.events.split_time_s},
                           {"efficiency", Num(c.events.efficiency)},
                           {"opening", EventEnergyJson(c.events.opening, "hydraulic_in_a_j")},
                           {"closing", EventEnergyJson(c.events.closing, "hydraulic_in_b_j")}};
  if (!c.switches_supply.empty() || !c.switches_tank.empty()) {
    std::uint64_t total = 0;
    for (auto s : c.switches_supply) total += s;
    for (auto s : c.switches_tank) total += s;
    j["switches"] = {{"supply", c.switches_supply}, {"tank", c.switches_tank}, {"total", total}};
  }
  return j;
}

json RepeatabilityJson(const TimingRepeatability& t) {
  auto timing = [](const TimingStatistics& s) {
    return json{{"cycles", s.cycles},
                {"mean_deg", Num(s.mean_deg)},
                {"spread_deg", Num(s.spread_deg)},
                {"std_deg", Num(s.std_deg)}};
  };
  return json{{"first_cycle", t.first_cycle + 1},
              {"cycles", t.cycles},
              {"opening_timing", timing(t.opening)},
              {"closing_timing", timing(t.closing)},
              {"cycles_meeting_requirements", t.requirements_met},
              {"share_meeting_requirements", Num(t.requirements_met_share)}};
}

json SummaryJson(const RunResult& r, const std::string& config_echo, int settled_cycles) {
  json j;
  j["digihyd_version"] = VersionString();
  j["controller"] = r.controller;
  j["valve_kind"] = r.valve_kind;
  if (r.valve_kind == "banks") j["banks"] = fmt::format("{}+{}", r.supply_valves, r.tank_valves);
  j["cycles"] = static_cast<int>(r.cycles.size());
  j["simulated_time_s"] = r.simulated_time_s;
  j["wall_time_s"] = r.wall_time_s;
  j["real_time_factor"] = r.wall_time_s > 0 ? r.simulated_time_s / r.wall_time_s : 0.0;
  j["integrator"] = {{"method", r.integrator},
                     {"steps", r.integrator_steps},
                     {"quiet_steps", r.integrator_quiet_steps},
                     {"rejected_steps", r.integrator_rejected_steps},
                     {"derivative_calls", r.integrator_derivatives},
                     {"jacobians", r.integrator_jacobians},
                     {"factorizations", r.integrator_factorizations}};
  json per = json::array();
  for (const auto& c : r.cycles) per.push_back(CycleMetricsJson(c));
  j["per_cycle"] = per;
  if (!r.cycles.empty()) {
    j["last_cycle"] = CycleMetricsJson(r.cycles.back());
    // Settled values over the last K cycles: mean and worst.
    const int n = static_cast<int>(r.cycles.size());
    const int k = std::max(1, std::min(settled_cycles, n));
    auto stat = [&](auto get, bool worst_is_max) {
      double sum = 0.0, worst = worst_is_max ? -INFINITY : INFINITY;
      int cnt = 0;
      bool any_nan = false;
      for (int i = n - k; i < n; ++i) {
        const double v = get(r.cycles[i]);
        if (!std::isfinite(v)) {
          any_nan = true;
          continue;
        }
        sum += v;
        ++cnt;
        worst = worst_is_max ? std::max(worst, v) : std::min(worst, v);
      }
      return json{{"mean", cnt ? Num(sum / cnt) : json(nullptr)},
                  {"worst", any_nan ? json(nullptr) : (cnt ? Num(worst) : json(nullptr))}};
    };
    json s;
    s["cycles"] = k;
    s["max_abs_tracking_error_m"] =
        stat([](const CycleReport& c) { return c.metrics.max_abs_tracking_error_m; }, true);
    s["rms_tracking_error_m"] =
        stat([](const CycleReport& c) { return c.metrics.rms_tracking_error_m; }, true);
    s["opening_duration_s"] =
        stat([](const CycleReport& c) { return c.metrics.opening_duration_s; }, true);
    s["closing_duration_s"] =
        stat([](const CycleReport& c) { return c.metrics.closing_duration_s; }, true);
    s["seating_velocity_m_s"] =
        stat([](const CycleReport& c) { return c.metrics.seating_velocity_m_s; }, true);
    s["pump_energy_j"] = stat([](const CycleReport& c) { return c.energy.balance.pump_j; }, true);
    s["pump_energy_opening_j"] =
        stat([](const CycleReport& c) { return c.events.opening.balance.pump_j; }, true);
    s["pump_energy_closing_j"] =
        stat([](const CycleReport& c) { return c.events.closing.balance.pump_j; }, true);
    s["hydraulic_in_a_opening_j"] =
        stat([](const CycleReport& c) { return c.events.opening.hydraulic_j; }, true);
    s["hydraulic_in_b_closing_j"] =
        stat([](const CycleReport& c) { return c.events.closing.hydraulic_j; }, true);
    s["system_efficiency"] = stat([](const CycleReport& c) { return c.events.efficiency; }, false);
    s["closed_phase_unseated_fraction"] =
        stat([](const CycleReport& c) { return c.metrics.closed_phase.unseated_fraction; }, true);
    s["closed_phase_max_valve_lift_m"] =
        stat([](const CycleReport& c) { return c.metrics.closed_phase.max_valve_lift_m; }, true);
    int unseated = 0;
    for (int i = n - k; i < n; ++i) {
      const ClosedPhaseMetrics& cp = r.cycles[i].metrics.closed_phase;
      if (cp.judged && !cp.seated()) ++unseated;
    }
    s["unseated_cycles"] = unseated;
    int met = 0;
    for (int i = n - k; i < n; ++i) met += JudgeCycle(r.cycles[i].metrics).met() ? 1 : 0;
    s["cycles_meeting_requirements"] = met;
    j["settled"] = s;
    j["repeatability"] = RepeatabilityJson(ComputeTimingRepeatability(r.cycles));
  }
  json ev = json::array();
  for (const auto& e : r.events) {
    json je = {
        {"time_s", e.time_s}, {"crank_deg", e.crank_deg}, {"kind", e.kind}, {"detail", e.detail}};
    if (!e.action.empty()) je["action"] = e.action;
    ev.push_back(std::move(je));
  }
  j["events"] = ev;
  if (r.valve_kind == "banks") {
    j["valve_switches"] = {{"supply", r.total_switches_supply}, {"tank", r.total_switches_tank}};
  }
  j["config"] = config_echo;
  return j;
}

namespace {

void WriteTrace(const RunTrace& t, const std::string& path) {
  CsvWriter w(path, t.columns);
  const std::size_t nc = t.columns.size();
  for (std::size_t r = 0; r < t.rows(); ++r) w.WriteRow(&t.values[r * nc]);
  w.Close();
}

int Col(const RunTrace& t, const std::string& name) {
  for (std::size_t i = 0; i < t.columns.size(); ++i) {
    if (t.columns[i] == name) return static_cast<int>(i);
  }
  return -1;
}

// The plots show the last cycle: only its rows go into the script, as inline data blocks in
// plot units, so gnuplot reads only what it draws (the whole trace stays in trace.csv).
//   $C: 1 crank [deg], 2 target, 3 reference, 4 actuator, 5 valve train, 6 error [mm], 7 p_A,
//       8 p_rail, 9 p_T [MPa], and for the proportional valve 10 spool demand, 11 position.
//   $V<2i>, $V<2i+1> (banks): command and opening of valve i (P1.., T1..), crank and value,
//       only the points where the value changes (the ends of every constant run), because
//       a raster line drawn through them is the same line.
struct PlotColumn {
  int trace_column;
  double scale;
};

struct LastCycleRows {
  std::size_t begin = 0, end = 0;
};

LastCycleRows FindLastCycleRows(const RunResult& r) {
  const RunTrace& t = r.trace;
  const std::size_t nc = t.columns.size();
  const int ct = Col(t, "time_s"), ca = Col(t, "crank_deg");
  LastCycleRows rows;
  if (ct < 0 || ca < 0) return rows;
  const double t0 = r.cycles.empty() ? 0.0 : r.cycles.back().metrics.start_time_s;
  rows.begin = t.rows();
  while (rows.begin > 0 && t.values[(rows.begin - 1) * nc + ct] >= t0) --rows.begin;
  rows.end = rows.begin;
  // Stop where the wrapped crank angle starts over (the first sample of a next cycle).
  for (double last = -1.0; rows.end < t.rows(); ++rows.end) {
    const double a = t.values[rows.end * nc + ca];
    if (a < last) break;
    last = a;
  }
  return rows;
}

void AppendNumber(double v, std::string* s) {
  char buf[kMaxFormattedDoubleChars + 1];
  s->append(buf, FormatGeneral(v, 7, buf));
}

void AppendCurveBlock(const RunTrace& t, LastCycleRows rows, const std::vector<PlotColumn>& cols,
                      const std::string& name, std::string* s) {
  const std::size_t nc = t.columns.size();
  *s += "$" + name + " << EOD\n";
  for (std::size_t row = rows.begin; row < rows.end; ++row) {
    const double* v = &t.values[row * nc];
    for (std::size_t j = 0; j < cols.size(); ++j) {
      if (j) *s += ' ';
      AppendNumber(cols[j].trace_column >= 0 ? v[cols[j].trace_column] * cols[j].scale : NAN, s);
    }
    *s += '\n';
  }
  *s += "EOD\n";
}

// Crank angle and one column, without the interior points of constant runs.
void AppendRasterBlock(const RunTrace& t, LastCycleRows rows, int crank_col, int col,
                       const std::string& name, std::string* s) {
  const std::size_t nc = t.columns.size();
  *s += "$" + name + " << EOD\n";
  for (std::size_t row = rows.begin; row < rows.end && col >= 0; ++row) {
    const double v = t.values[row * nc + col];
    const bool interior = row > rows.begin && row + 1 < rows.end &&
                          t.values[(row - 1) * nc + col] == v &&
                          t.values[(row + 1) * nc + col] == v;
    if (interior) continue;
    AppendNumber(t.values[row * nc + crank_col], s);
    *s += ' ';
    AppendNumber(v, s);
    *s += '\n';
  }
  *s += "EOD\n";
}

void AppendLastCycleBlocks(const RunResult& r, std::string* s) {
  const RunTrace& t = r.trace;
  const LastCycleRows rows = FindLastCycleRows(r);
  std::vector<PlotColumn> c = {
      {Col(t, "crank_deg"), 1.0},    {Col(t, "target_m"), 1e3},   {Col(t, "reference_m"), 1e3},
      {Col(t, "y_actuator_m"), 1e3}, {Col(t, "y_valve_m"), 1e3},  {Col(t, "tracking_error_m"), 1e3},
      {Col(t, "p_a_pa"), 1e-6},      {Col(t, "p_rail_pa"), 1e-6}, {Col(t, "p_tank_pa"), 1e-6}};
  if (r.valve_kind != "banks") {
    c.push_back({Col(t, "spool_demand"), 1.0});
    c.push_back({Col(t, "spool_position"), 1.0});
  }
  AppendCurveBlock(t, rows, c, "C", s);
  if (r.valve_kind != "banks") return;
  for (int i = 0; i < r.supply_valves + r.tank_valves; ++i) {
    const bool sup = i < r.supply_valves;
    const int k = sup ? i + 1 : i - r.supply_valves + 1;
    const char* e = sup ? "p" : "t";
    AppendRasterBlock(t, rows, c[0].trace_column, Col(t, fmt::format("cmd_{}{}", e, k)),
                      fmt::format("V{}", 2 * i), s);
    AppendRasterBlock(t, rows, c[0].trace_column, Col(t, fmt::format("x_{}{}", e, k)),
                      fmt::format("V{}", 2 * i + 1), s);
  }
}

}  // namespace

std::string RunPlotScript(const RunResult& r, const std::string& dir) {
  std::string s;
  s.reserve(64 * 1024);
  AppendLastCycleBlocks(r, &s);
  s += "set terminal pngcairo size 1000,600 font ',10'\n";
  s += "set key outside right\nset grid\n";
  // One engine cycle on the crank-angle axis, 0 to 720 deg.
  s += "set xrange [0:720]\nset xtics 90\n";
  // Lift with tracking error.
  s += fmt::format("set output {}\n", GnuplotQuote(dir + "/lift.png"));
  // The stacked panels share the x axis: fixed side margins (the keys differ in width), crank
  // angle labels on the lower panel only.
  s += "set lmargin at screen 0.08\nset rmargin at screen 0.80\n";
  s += "set multiplot layout 2,1 title 'Last cycle: lift and tracking error'\n";
  s += "set ylabel 'lift [mm]'\nunset xlabel\nset format x ''\n";
  s += "plot $C using 1:2 w l lw 2 t 'target', $C using 1:3 w l dt 2 t 'reference', "
       "$C using 1:4 w l t 'actuator', $C using 1:5 w l t 'valve train'\n";
  s += "set ylabel 'error [mm]'\nset xlabel 'crank angle [deg]'\nset format x '% h'\n";
  s += "plot $C using 1:6 w l t 'target - actuator', 0.5 w l dt 3 lc 'red' t '+-0.5 mm', "
       "-0.5 w l dt 3 lc 'red' notitle\n";
  s += "unset multiplot\nset lmargin -1\nset rmargin -1\n";
  // Pressures.
  s += fmt::format("set output {}\n", GnuplotQuote(dir + "/pressures.png"));
  s += "set title 'Last cycle: pressures'\nset ylabel 'pressure [MPa]'\nset xlabel 'crank angle "
       "[deg]'\n";
  s += "plot $C using 1:7 w l t 'p_A', $C using 1:8 w l t 'p_rail', $C using 1:9 w l t 'p_T'\n";
  // Valve states.
  s += fmt::format("set output {}\n", GnuplotQuote(dir + "/valves.png"));
  if (r.valve_kind == "banks") {
    s += "set title 'Last cycle: valve openings (raster, one row per valve)'\n";
    const int n = r.supply_valves + r.tank_valves;
    // Row i spans i .. i + 1 (open at i + 0.9): a fixed range, so the top row is not clipped.
    s += fmt::format("set ylabel ''\nset yrange [0:{}]\nset ytics (", n);
    for (int i = 0; i < n; ++i) {
      const bool sup = i < r.supply_valves;
      s += fmt::format("{}'{}{}' {}", i ? ", " : "", sup ? "P" : "T",
                       sup ? i + 1 : i - r.supply_valves + 1, i + 0.5);
    }
    s += ")\nplot ";
    for (int i = 0; i < n; ++i) {
      s += fmt::format(
          "{}$V{} using 1:({} + 0.8*$2) w l lc {} notitle, $V{} using 1:({} + 0.8*$2) w l dt 2 "
          "lc 'gray' notitle",
          i ? ", " : "", 2 * i + 1, i + 0.1, i < r.supply_valves ? 1 : 2, 2 * i, i + 0.1);
    }
    s += "\n";
  } else {
    s += "set title 'Last cycle: proportional valve'\nset ylabel 'spool [-]'\n";
    s += "plot $C using 1:10 w l t 'demand', $C using 1:11 w l t 'spool'\n";
  }
  // Energy per cycle.
  s += "reset\nset terminal pngcairo size 800,500 font ',10'\nset grid\n";
  s += fmt::format("set output {}\n", GnuplotQuote(dir + "/energy.png"));
  s += "set title 'Energy per cycle'\nset xlabel 'cycle'\nset ylabel 'energy [J]'\n";
  s += "set key outside right\nset style data linespoints\n";
  s += "$E << EOD\n";
  for (const auto& c : r.cycles) {
    s += fmt::format("{} {} {} {} {} {}\n", c.metrics.cycle, c.energy.balance.pump_j,
                     c.energy.into_chamber_a_j, c.energy.loss_supply_edge_j,
                     c.energy.loss_tank_edge_j, c.energy.balance.residual_j);
  }
  s += "EOD\nplot $E u 1:2 t 'pump', $E u 1:3 t 'into chamber A', $E u 1:4 t 'loss P->A', "
       "$E u 1:5 t 'loss A->T', $E u 1:6 t 'balance residual'\nset output\n";
  return s;
}

OutputReport WriteRunOutputs(const RunResult& r, const std::string& out_dir, const json& summary) {
  OutputReport rep;
  StagingDir stage(out_dir);
  // The plot script carries its own data, so gnuplot draws (into the staging folder, before
  // the rename) while trace.csv and summary.json are written.
  std::optional<GnuplotRun> plots;
  if (GnuplotAvailable()) plots.emplace(RunPlotScript(r, stage.path()));
  WriteTrace(r.trace, stage.File("trace.csv"));
  rep.written.push_back("trace.csv");
  {
    std::ofstream f(stage.File("summary.json"));
    f << summary.dump(2) << "\n";
    if (!f) throw InputError("cannot write " + stage.File("summary.json"));
  }
  rep.written.push_back("summary.json");
  if (!plots) {
    rep.plots_skipped = true;
    rep.plots_note = "gnuplot not found: plots skipped";
  } else {
    std::string err;
    if (plots->Wait(&err)) {
      for (const char* p : {"lift.png", "pressures.png", "valves.png", "energy.png"}) {
        rep.written.push_back(p);
      }
    } else {
      rep.plots_skipped = true;
      rep.plots_note = "plots skipped: " + err;
    }
  }
  stage.Commit();
  return rep;
}

}  // namespace digihyd
