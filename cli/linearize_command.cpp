#include "cli/linearize_command.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <system_error>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/gnuplot.h"
#include "core/staging_dir.h"
#include "plant/linear_analysis.h"

namespace digihyd {
namespace {

namespace fs = std::filesystem;
// Keys in the order written (model, then results).
using json = nlohmann::ordered_json;

// JSON has no NaN/inf: those become null.
json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json MatrixJson(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

json VectorJson(const Eigen::VectorXd& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v[i]);
  return out;
}

json EigenvaluesJson(const Eigen::VectorXcd& ev) {
  json out = json::array();
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    out.push_back({{"re", ev[i].real()}, {"im", ev[i].imag()}});
  }
  return out;
}

json StateSpaceJson(const SisoStateSpace& s, const std::vector<std::string>& states,
                    const std::string& input) {
  return {
      {"states", states},     {"input", input},       {"output", "y [m]"}, {"A", MatrixJson(s.a)},
      {"B", VectorJson(s.b)}, {"C", MatrixJson(s.c)}, {"D", s.d}};
}

json MarginsJson(const LoopMargins& m) {
  json crossovers = json::array();
  for (const GainCrossover& g : m.gain_crossovers) {
    crossovers.push_back({{"frequency_hz", g.frequency_hz},
                          {"phase_deg", g.phase_deg},
                          {"phase_margin_deg", g.phase_margin_deg},
                          {"direction", g.falling ? "falling" : "rising"}});
  }
  return {{"phase_crossover_hz", Number(m.phase_crossover_hz)},
          {"gain_margin_db", Number(m.gain_margin_db)},
          {"gain_crossover_hz", Number(m.gain_crossover_hz)},
          {"phase_margin_deg", Number(m.phase_margin_deg)},
          {"gain_crossovers", crossovers}};
}

// The nonlinear plant in lumped mode, differenced numerically, against the analytic matrices
// (ehva-model.md §2: lumped mode must reproduce §7). On the seat (y_e = 0) the seat contact
// would enter the differences, so the check runs at y_e = 1 mm or the configured lift if higher.
struct LumpedPlantCheck {
  double lift_m = 0.0;
  double max_relative_deviation = 0.0;  // over the nonzero entries of A and B
  std::string skipped;                  // reason, if the check could not run
};

LumpedPlantCheck CheckLumpedPlant(const LinearModelParams& params) {
  LumpedPlantCheck check;
  LinearModelParams q = params;
  q.equilibrium_position_m = std::max(params.equilibrium_position_m, 1e-3);
  check.lift_m = q.equilibrium_position_m;
  try {
    const LinearActuatorModel model = BuildStateSpace(q);
    const NumericalLinearization lin = LinearizeLumpedPlant(q);
    const Eigen::MatrixXd& a = model.open_loop.a;
    const Eigen::VectorXd& b = model.open_loop.b;
    for (int i = 0; i < 5; ++i) {
      for (int j = 0; j < 5; ++j) {
        if (a(i, j) != 0.0) {
          check.max_relative_deviation =
              std::max(check.max_relative_deviation, std::abs(lin.a(i, j) / a(i, j) - 1.0));
        }
      }
      if (b(i) != 0.0) {
        check.max_relative_deviation =
            std::max(check.max_relative_deviation, std::abs(lin.b(i) / b(i) - 1.0));
      }
    }
  } catch (const InputError& e) {
    check.skipped = e.what();
  }
  return check;
}

json ResultJson(const LinearAnalysisResult& r, const LumpedPlantCheck& check,
                const std::string& config_path) {
  const LinearModelParams& p = r.params;
  const LinearAnalysisOptions& o = r.options;
  json j;
  j["config"] = config_path;
  j["model"] = "thesis-linear (ehva-model.md section 7)";
  j["parameters"] = {{"flow_coefficient_m3s_per_sqrt_pa", p.flow_coefficient_m3s_per_sqrt_pa},
                     {"mass_kg", p.mass_kg},
                     {"bulk_modulus_pa", p.bulk_modulus_pa},
                     {"spring_rate_n_per_m", p.spring_rate_n_per_m},
                     {"dead_volume_a_m3", p.dead_volume_a_m3},
                     {"viscous_damping_n_s_per_m", p.viscous_damping_n_per_m_s},
                     {"area_a_m2", p.area_a_m2},
                     {"spring_preload_n", p.spring_preload_n},
                     {"area_b_m2", p.area_b_m2},
                     {"supply_pressure_pa", p.supply_pressure_pa},
                     {"spool_natural_frequency_rad_s", p.spool_natural_frequency_rad_s},
                     {"spool_damping_ratio", p.spool_damping_ratio},
                     {"equilibrium_position_m", p.equilibrium_position_m}};
  j["analysis"] = {{"target_gain_margin_db", o.target_gain_margin_db},
                   {"evaluation_frequency_hz", o.evaluation_frequency_hz},
                   {"min_frequency_hz", o.min_frequency_hz},
                   {"max_frequency_hz", o.max_frequency_hz},
                   {"points_per_decade", o.points_per_decade}};
  j["equilibrium_pressure_a_pa"] = r.model.equilibrium_pressure_a_pa;
  j["equilibrium_volume_a_m3"] = r.model.equilibrium_volume_a_m3;
  j["actuator"] =
      StateSpaceJson(r.model.actuator, {"y [m]", "v [m/s]", "p_A [Pa]"}, "spool position x_v [-]");
  j["open_loop"] = StateSpaceJson(r.model.open_loop,
                                  {"y [m]", "v [m/s]", "p_A [Pa]", "x_v [-]", "dx_v/dt [1/s]"},
                                  "spool demand u [-] (per unit Kp: Kp = 1 /m)");
  j["actuator_eigenvalues"] = EigenvaluesJson(r.actuator_eigenvalues);
  j["natural_frequency_hz"] = r.natural_frequency_hz;
  j["natural_frequency_closed_form_hz"] = r.natural_frequency_closed_form_hz;
  j["hydraulic_damping_ratio"] = r.hydraulic_damping_ratio;
  j["velocity_gain_m_s"] = r.velocity_gain_m_s;
  j["phase_crossover_hz"] = Number(r.phase_crossover_hz);
  j["gain_margin_unit_kp_db"] = Number(r.gain_margin_unit_kp_db);
  // Headline numbers (at kp_6db).
  j["kp_6db"] = r.kp;
  j["gain_margin_db"] = Number(r.kp_margins.gain_margin_db);
  j["gain_crossover_hz"] = Number(r.kp_margins.gain_crossover_hz);
  j["phase_margin_deg"] = Number(r.kp_margins.phase_margin_deg);
  j["margins_at_kp"] = MarginsJson(r.kp_margins);
  j["closed_loop_eigenvalues"] = EigenvaluesJson(r.closed_loop_eigenvalues);
  j["closed_loop_stable"] = r.closed_loop_stable;
  j["closed_loop_dc_gain_db"] = r.closed_loop_dc_gain_db;
  j["closed_loop_bandwidth_hz"] = Number(r.closed_loop_bandwidth_hz);
  j["closed_loop_peak_db"] = r.closed_loop_peak_db;
  j["closed_loop_peak_hz"] = r.closed_loop_peak_hz;
  j["evaluation_frequency_hz"] = o.evaluation_frequency_hz;
  j["closed_loop_gain_db_at_25hz"] = r.closed_loop_gain_db_at_eval;
  j["closed_loop_phase_deg_at_25hz"] = r.closed_loop_phase_deg_at_eval;
  j["closed_loop_delay_s_at_25hz"] = r.closed_loop_delay_s_at_eval;
  json lumped = {{"equilibrium_lift_m", check.lift_m}};
  if (check.skipped.empty()) {
    lumped["max_relative_deviation"] = check.max_relative_deviation;
  } else {
    lumped["skipped"] = check.skipped;
  }
  j["lumped_plant_check"] = lumped;
  return j;
}

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "n/a";
  return fmt::format("{:.{}f}", v, digits);
}

void PrintTable(const LinearAnalysisResult& r, const LumpedPlantCheck& check,
                const std::string& config_path, std::ostream& out) {
  const double fe = r.options.evaluation_frequency_hz;
  out << fmt::format("thesis-linear model (ehva-model.md §7), {}\n", config_path);
  out << fmt::format("  equilibrium: y_e = {} mm, p_Ae = {} MPa, V_Ae = {:.4g} m^3\n",
                     Fixed(units::ToMm(r.params.equilibrium_position_m), 3),
                     Fixed(units::ToMPa(r.model.equilibrium_pressure_a_pa), 4),
                     r.model.equilibrium_volume_a_m3);
  auto row = [&out](const std::string& name, const std::string& value, const std::string& unit) {
    out << fmt::format("  {:<46} {:>14} {}\n", name, value, unit);
  };
  out << "actuator [y, v, p_A], input spool x_v\n";
  row("hydraulic natural frequency (eigenvalues)", Fixed(r.natural_frequency_hz, 3), "Hz");
  row("  check sqrt(B A^2/(V m) + k/m)", Fixed(r.natural_frequency_closed_form_hz, 3), "Hz");
  row("hydraulic damping ratio", Fixed(r.hydraulic_damping_ratio, 4), "");
  row("velocity gain", Fixed(r.velocity_gain_m_s, 4), "m/s per unit spool");
  out << "open loop, spool demand -> position (spool 2nd order in series)\n";
  row("phase crossover (-180 deg)", Fixed(r.phase_crossover_hz, 3), "Hz");
  row("gain margin at Kp = 1 /m", Fixed(r.gain_margin_unit_kp_db, 3), "dB");
  row(fmt::format("Kp for {} dB gain margin (kp_6db)", r.options.target_gain_margin_db),
      Fixed(r.kp, 4), "spool fraction / m");
  row("gain margin at kp_6db", Fixed(r.kp_margins.gain_margin_db, 4), "dB");
  row("gain crossover at kp_6db", Fixed(r.kp_margins.gain_crossover_hz, 3), "Hz");
  row("phase margin at kp_6db", Fixed(r.kp_margins.phase_margin_deg, 3), "deg");
  if (r.kp_margins.gain_crossovers.size() > 1) {
    out << "    (further |L| = 1 crossings, e.g. around a lightly damped resonance: stability is\n"
           "     decided by the closed-loop eigenvalues below)\n";
  }
  for (std::size_t i = 1; i < r.kp_margins.gain_crossovers.size(); ++i) {
    const GainCrossover& g = r.kp_margins.gain_crossovers[i];
    row(fmt::format("  further |L| = 1 crossing ({})", g.falling ? "falling" : "rising"),
        Fixed(g.frequency_hz, 3), fmt::format("Hz, phase {} deg", Fixed(g.phase_deg, 1)));
  }
  out << "closed loop T = L/(1+L) at kp_6db\n";
  row("stable (all eigenvalues in the left half plane)", r.closed_loop_stable ? "yes" : "NO", "");
  row("gain at 0 Hz", Fixed(r.closed_loop_dc_gain_db, 6), "dB");
  row("-3 dB bandwidth", Fixed(r.closed_loop_bandwidth_hz, 3), "Hz");
  row("resonance peak", Fixed(r.closed_loop_peak_db, 3),
      fmt::format("dB at {} Hz", Fixed(r.closed_loop_peak_hz, 1)));
  row(fmt::format("gain at {} Hz", fe), Fixed(r.closed_loop_gain_db_at_eval, 4), "dB");
  row(fmt::format("phase at {} Hz", fe), Fixed(r.closed_loop_phase_deg_at_eval, 3), "deg");
  row(fmt::format("time delay at {} Hz (-phase/(360 f))", fe),
      Fixed(units::ToMs(r.closed_loop_delay_s_at_eval), 4), "ms");
  out << fmt::format("nonlinear plant, lumped mode, numerically linearized at y = {} mm\n",
                     Fixed(units::ToMm(check.lift_m), 3));
  if (check.skipped.empty()) {
    row("largest relative deviation from A, B", fmt::format("{:.2e}", check.max_relative_deviation),
        "");
  } else {
    out << "  skipped: " << check.skipped << "\n";
  }
}

// Inline gnuplot data block of a Bode curve.
std::string DataBlock(const std::string& name, const BodeData& b) {
  std::string s = "$" + name + " << EOD\n";
  for (std::size_t i = 0; i < b.frequency_hz.size(); ++i) {
    s +=
        fmt::format("{:.9g} {:.9g} {:.9g}\n", b.frequency_hz[i], b.magnitude_db[i], b.phase_deg[i]);
  }
  return s + "EOD\n";
}

std::string BodeScript(const std::string& png, const std::string& title, const BodeData& b,
                       const std::string& mag_marks, const std::string& phase_marks) {
  std::string s = "set terminal pngcairo size 1000,800 noenhanced font ',10'\n";
  s += "set output " + GnuplotQuote(png) + "\n";
  s += DataBlock("bode", b);
  s += "set multiplot layout 2,1 title " + GnuplotQuote(title) + "\n";
  s += "set logscale x\nset grid xtics mxtics ytics\nset format x '%g'\nunset key\n";
  s += "set ylabel 'magnitude [dB]'\n" + mag_marks;
  s += "plot $bode using 1:2 with lines lw 2 lc rgb '#1f77b4'\n";
  s += "unset arrow\nunset label\n";
  s += "set xlabel 'frequency [Hz]'\nset ylabel 'phase [deg]'\n" + phase_marks;
  s += "plot $bode using 1:3 with lines lw 2 lc rgb '#d62728'\n";
  s += "unset multiplot\nset output\n";
  return s;
}

std::string VerticalMark(double f_hz, const std::string& text, int index) {
  if (!std::isfinite(f_hz)) return "";
  return fmt::format(
      "set arrow from {0:.9g}, graph 0 to {0:.9g}, graph 1 nohead dt 2 lc rgb 'gray40'\n"
      "set label {1} {2} at {0:.9g}, graph {3:.2f} offset 0.5,0 tc rgb 'gray20'\n",
      f_hz, index, GnuplotQuote(text), 0.92 - 0.08 * (index - 1));
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw InputError("linearize: cannot write " + path.string());
}

// Writes the output folder; returns a note on the plots.
std::string WriteOutputFolder(const LinearAnalysisResult& r, const json& summary,
                              const std::string& out_dir) {
  StagingDir stage(out_dir);
  const fs::path staging_path(stage.path());
  std::error_code ec;

  const BodeData open_loop = ComputeBode(r.model.open_loop, r.kp, r.options);
  const BodeData closed_loop = ComputeBode(CloseLoop(r.model.open_loop, r.kp), 1.0, r.options);
  const std::string kp_note = fmt::format("Kp = {:.6g} spool fraction per metre", r.kp);
  WriteBodeCsv((staging_path / "bode_open_loop.csv").string(), open_loop,
               {"open loop Kp*L1(jw), spool demand -> position, thesis-linear", kp_note});
  WriteBodeCsv((staging_path / "bode_closed_loop.csv").string(), closed_loop,
               {"closed loop T = L/(1+L), thesis-linear", kp_note});
  WriteText(staging_path / "linearize.json", summary.dump(2) + "\n");

  std::string plot_note;
  if (!GnuplotAvailable()) {
    plot_note = "plots skipped: gnuplot not found on PATH";
  } else {
    const LoopMargins& m = r.kp_margins;
    const std::string ol_title = fmt::format(
        "open loop, {}: GM {:.2f} dB at {:.1f} Hz, PM {:.1f} deg at {:.1f} Hz", kp_note,
        m.gain_margin_db, m.phase_crossover_hz, m.phase_margin_deg, m.gain_crossover_hz);
    const std::string ol_marks =
        "set arrow from graph 0, first 0 to graph 1, first 0 nohead lc rgb 'gray40'\n" +
        VerticalMark(m.phase_crossover_hz, "phase crossover", 1) +
        VerticalMark(m.gain_crossover_hz, "gain crossover", 2);
    const std::string ol_phase =
        "set arrow from graph 0, first -180 to graph 1, first -180 nohead lc rgb 'gray40'\n" +
        VerticalMark(m.phase_crossover_hz, "phase crossover", 1) +
        VerticalMark(m.gain_crossover_hz, "gain crossover", 2);
    const double fe = r.options.evaluation_frequency_hz;
    const std::string cl_title = fmt::format(
        "closed loop, {}: -3 dB bandwidth {:.1f} Hz; at {:g} Hz phase {:.2f} deg, delay {:.3f} ms",
        kp_note, r.closed_loop_bandwidth_hz, fe, r.closed_loop_phase_deg_at_eval,
        units::ToMs(r.closed_loop_delay_s_at_eval));
    const std::string cl_marks =
        "set arrow from graph 0, first -3 to graph 1, first -3 nohead dt 2 lc rgb 'gray40'\n" +
        VerticalMark(r.closed_loop_bandwidth_hz, "-3 dB", 1) +
        VerticalMark(fe, fmt::format("{:g} Hz", fe), 2);
    const std::string cl_phase = VerticalMark(fe, fmt::format("{:g} Hz", fe), 2);
    std::string error;
    // Both figures in one gnuplot run (one start-up, fonts loaded once).
    const bool ok = RunGnuplot(BodeScript((staging_path / "bode_open_loop.png").string(), ol_title,
                                          open_loop, ol_marks, ol_phase) +
                                   "reset\n" +
                                   BodeScript((staging_path / "bode_closed_loop.png").string(),
                                              cl_title, closed_loop, cl_marks, cl_phase),
                               &error);
    if (ok) {
      plot_note = "plots: bode_open_loop.png, bode_closed_loop.png";
    } else {
      plot_note = "plots skipped: " + error;
      fs::remove(staging_path / "bode_open_loop.png", ec);
      fs::remove(staging_path / "bode_closed_loop.png", ec);
    }
  }

  stage.Commit();
  return plot_note;
}

}  // namespace

int RunLinearize(const LinearizeOptions& opts) { return RunLinearize(opts, std::cout); }

int RunLinearize(const LinearizeOptions& opts, std::ostream& out) {
  if (opts.config_path.empty()) throw InputError("linearize: no configuration file given");
  const ConfigNode root = ConfigNode::LoadFile(opts.config_path);
  const ConfigNode linear = root.Section("linear");
  const LinearModelParams params = LoadLinearModelParams(linear);
  const LinearAnalysisOptions options = LoadLinearAnalysisOptions(linear);
  root.Finish();

  const LinearAnalysisResult result = AnalyzeLinearModel(params, options);
  const LumpedPlantCheck check = CheckLumpedPlant(params);
  json summary = ResultJson(result, check, opts.config_path);

  std::string plot_note;
  if (!opts.out_dir.empty()) {
    plot_note = WriteOutputFolder(result, summary, opts.out_dir);
    summary["out_dir"] = opts.out_dir;
    summary["plots"] = plot_note;
  }
  if (opts.json) {
    out << summary.dump(2) << "\n";
  } else {
    PrintTable(result, check, opts.config_path, out);
    if (!opts.out_dir.empty()) {
      out << fmt::format("outputs in {} ({})\n", opts.out_dir, plot_note);
    }
  }
  return 0;
}

}  // namespace digihyd
