#include "calibration/fit_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "core/config.h"
#include "core/csv.h"
#include "core/gnuplot.h"
#include "core/number_format.h"
#include "core/staging_dir.h"
#include "core/units.h"
#include "core/version.h"

namespace digihyd {
namespace {

std::string Number(double v, const char* format = "%.6g") {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, v);
  return buffer;
}

nlohmann::json JsonNumber(double v) {
  if (!std::isfinite(v)) return nullptr;
  return v;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  if (n == 0) return 0.0;
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

std::string ModelMismatchWarning(const FitSummary& s) {
  if (!s.model_mismatch) return "";
  std::ostringstream out;
  out << "model mismatch: residual " << Number(s.residual_to_noise, "%.1f")
      << "x the noise floor, estimates biased; see residuals.png";
  if (!s.largest_residual_windows.empty()) {
    out << "; largest residuals at";
    for (std::size_t i = 0; i < s.largest_residual_windows.size(); ++i) {
      const ResidualWindow& w = s.largest_residual_windows[i];
      out << (i > 0 ? "," : "") << " " << Number(w.t_begin_s, "%.3f") << "-"
          << Number(w.t_end_s, "%.3f") << " s";
      if (s.logs.size() > 1) out << " (log " << w.log_index + 1 << ")";
      out << " (RMS " << Number(w.rms * 1e-3, "%.0f") << " kPa)";
    }
  }
  return out.str();
}

std::string FitSummaryTable(const FitSummary& s) {
  std::ostringstream out;
  char line[256];
  std::snprintf(line, sizeof(line), "%-22s %14s %12s %12s %12s  %s\n", "parameter", "estimate",
                "+-1 sigma GN", "+-1 sigma HAC", "initial", "unit");
  out << line;
  for (const FitParameter& p : s.parameters) {
    if (!p.fitted) continue;
    std::snprintf(line, sizeof(line), "%-22s %14s %12s %12s %12s  %s\n", p.name.c_str(),
                  Number(p.estimate).c_str(), Number(p.sigma, "%.3g").c_str(),
                  Number(p.sigma_sandwich, "%.3g").c_str(), Number(p.initial).c_str(),
                  p.unit.c_str());
    out << line;
  }
  out << "sigma GN: Gauss-Newton (white residuals); sigma HAC: Newey-West sandwich over "
      << s.hac_bandwidth << " lags (time-correlated residuals)\n";
  bool fixed_header = false;
  for (const FitParameter& p : s.parameters) {
    if (p.fitted) continue;
    if (!fixed_header) {
      out << "held at the configured value (not fitted or not excited):";
      fixed_header = true;
    }
    out << " " << p.name;
  }
  if (fixed_header) out << "\n";
  out << "final stage: " << s.final_stage << ", residual RMS " << Number(s.residual_rms, "%.4g")
      << " " << s.residual_unit << " (robust scale " << Number(s.robust_scale, "%.4g") << ")\n";
  if (!s.opening_shape.empty()) {
    out << "valve opening shape: " << s.opening_shape;
    if (std::isfinite(s.residual_rms_linear) && std::isfinite(s.residual_rms_smooth)) {
      out << " (both tried, clipped residual RMS: linear ramp "
          << Number(s.residual_rms_linear, "%.4g") << " Pa, smooth "
          << Number(s.residual_rms_smooth, "%.4g") << " Pa"
          << (s.opening_shape_screened ? "; the other after a 3-iteration screening" : "") << ")";
    } else {
      out << " (given, not selected)";
    }
    out << "\n";
  }
  if (s.noise_floor_pa > 0.0) {
    out << "noise floor (p_A sensor, from the log): " << Number(s.noise_floor_pa, "%.4g")
        << " Pa; residual " << Number(s.residual_to_noise, "%.2f") << "x the noise floor\n";
  }
  if (s.model_mismatch) out << ModelMismatchWarning(s) << "\n";
  if (s.logs.size() > 1) {
    // The logs side by side: residual against its own noise floor, and each log's B.
    out << "per log:      samples used   residual RMS [Pa]   noise floor [Pa]   ratio   "
        << (s.bulk_modulus_per_log ? "B own" : "B shared") << " [MPa] +-1 sigma HAC   file\n";
    for (std::size_t i = 0; i < s.logs.size(); ++i) {
      const FitLogStatistics& l = s.logs[i];
      std::snprintf(
          line, sizeof(line), "  log %-3zu %16zu %18s %18s %7s %14s %10s", i + 1, l.samples_used,
          Number(l.residual_rms, "%.4g").c_str(), Number(l.noise_floor_pa, "%.4g").c_str(),
          Number(l.noise_floor_pa > 0 ? l.residual_rms / l.noise_floor_pa : NAN, "%.2f").c_str(),
          Number(units::ToMPa(l.bulk_modulus_pa), "%.5g").c_str(),
          Number(units::ToMPa(l.bulk_modulus_pa_sigma_sandwich), "%.3g").c_str());
      out << line << "   " << l.file << "\n";  // a path may be longer than the line buffer
    }
  }
  out << "samples: " << s.samples_total << " in the logs, " << s.samples_used << " used, "
      << s.samples_discounted << " discounted (" << s.samples_unusable << " unusable, "
      << s.input_glitches << " input glitches, " << s.residual_outliers
      << " beyond the robust threshold)\n";
  if (!s.correlations.empty()) {
    out << "strongest correlations:";
    for (const CorrelatedPair& c : s.correlations) {
      out << " " << c.first << "/" << c.second << " " << Number(c.correlation, "%+.3f") << ";";
    }
    out << "\n";
  }
  out << "solver: " << s.iterations << " iterations, "
      << (s.converged ? "converged" : "not converged") << " (" << s.solver_message << ")\n";
  return out.str();
}

std::string FitSummaryJson(const FitSummary& s, int indent) {
  nlohmann::json j;
  j["digihyd_version"] = VersionString();
  nlohmann::json valves = nlohmann::json::array();
  for (const FitValveEstimate& v : s.valves) {
    valves.push_back({{"edge", std::string(1, v.edge)},
                      {"index", v.index},
                      {"rating_lpm", v.rating_lpm},
                      {"rating_dp_mpa", units::ToMPa(v.rating_dp_pa)},
                      {"rating_lpm_sigma", JsonNumber(v.rating_lpm_sigma)},
                      {"rating_lpm_sigma_sandwich", JsonNumber(v.rating_lpm_sigma_sandwich)},
                      {"delay_on_s", v.delay_on_s},
                      {"transition_on_s", v.transition_on_s},
                      {"delay_off_s", v.delay_off_s},
                      {"transition_off_s", v.transition_off_s},
                      {"delay_on_s_sigma", JsonNumber(v.delay_on_s_sigma)},
                      {"transition_on_s_sigma", JsonNumber(v.transition_on_s_sigma)},
                      {"delay_off_s_sigma", JsonNumber(v.delay_off_s_sigma)},
                      {"transition_off_s_sigma", JsonNumber(v.transition_off_s_sigma)}});
  }
  j["valves"] = valves;
  j["bulk_modulus_per_log"] = s.bulk_modulus_per_log;
  j["bulk_modulus_pa"] = s.bulk_modulus_pa;
  j["bulk_modulus_pa_sigma"] = JsonNumber(s.bulk_modulus_pa_sigma);
  j["bulk_modulus_pa_sigma_sandwich"] = JsonNumber(s.bulk_modulus_pa_sigma_sandwich);
  j["hac_bandwidth"] = s.hac_bandwidth;
  j["noise_floor_pa"] = s.noise_floor_pa;
  j["residual_to_noise"] = s.residual_to_noise;
  j["model_mismatch"] = s.model_mismatch;
  if (s.model_mismatch) j["warning"] = ModelMismatchWarning(s);
  nlohmann::json windows = nlohmann::json::array();
  for (const ResidualWindow& w : s.largest_residual_windows) {
    windows.push_back({{"log", w.log_index + 1},
                       {"t_begin_s", w.t_begin_s},
                       {"t_end_s", w.t_end_s},
                       {"rms", w.rms}});
  }
  j["largest_residual_windows"] = windows;
  nlohmann::json logs = nlohmann::json::array();
  for (const FitLogStatistics& l : s.logs) {
    logs.push_back(
        {{"file", l.file},
         {"bulk_modulus_pa", l.bulk_modulus_pa},
         {"bulk_modulus_pa_sigma", JsonNumber(l.bulk_modulus_pa_sigma)},
         {"bulk_modulus_pa_sigma_sandwich", JsonNumber(l.bulk_modulus_pa_sigma_sandwich)},
         {"samples_used", l.samples_used},
         {"residual_rms", l.residual_rms},
         {"noise_floor_pa", l.noise_floor_pa},
         {"quiet_samples", l.quiet_samples}});
  }
  j["logs"] = logs;
  j["dead_volume_a_m3"] = s.dead_volume_a_m3;
  j["dead_volume_a_m3_sigma"] = JsonNumber(s.dead_volume_a_m3_sigma);
  j["transition_dp_pa"] = s.transition_dp_pa;
  j["transition_dp_pa_sigma"] = JsonNumber(s.transition_dp_pa_sigma);
  j["pressure_sensor_lag_s"] = s.pressure_sensor_lag_s;
  j["pressure_sensor_lag_s_sigma"] = JsonNumber(s.pressure_sensor_lag_s_sigma);
  j["opening_shape"] = s.opening_shape;
  j["residual_rms_linear_pa"] = JsonNumber(s.residual_rms_linear);
  j["residual_rms_smooth_pa"] = JsonNumber(s.residual_rms_smooth);
  j["opening_shape_screened"] = s.opening_shape_screened;
  j["samples_total"] = s.samples_total;
  j["samples_used"] = s.samples_used;
  j["samples_discounted"] = s.samples_discounted;
  j["samples_unusable"] = s.samples_unusable;
  j["input_glitches"] = s.input_glitches;
  j["residual_outliers"] = s.residual_outliers;
  j["residual_rms"] = s.residual_rms;
  j["residual_unit"] = s.residual_unit;
  j["robust_scale"] = s.robust_scale;
  j["final_stage"] = s.final_stage;
  nlohmann::json params = nlohmann::json::array();
  for (const FitParameter& p : s.parameters) {
    params.push_back({{"name", p.name},
                      {"unit", p.unit},
                      {"estimate", p.estimate},
                      {"sigma", JsonNumber(p.sigma)},
                      {"sigma_sandwich", JsonNumber(p.sigma_sandwich)},
                      {"initial", p.initial},
                      {"fitted", p.fitted}});
  }
  j["parameters"] = params;
  nlohmann::json corr = nlohmann::json::array();
  for (const CorrelatedPair& c : s.correlations) {
    corr.push_back({{"first", c.first}, {"second", c.second}, {"correlation", c.correlation}});
  }
  j["correlations"] = corr;
  j["solver"] = {
      {"iterations", s.iterations}, {"converged", s.converged}, {"message", s.solver_message}};
  return j.dump(indent);
}

std::string FitYamlFragment(const FitSummary& s, const FitModel& model) {
  std::ostringstream out;
  out << "# Valve banks fitted by `digihyd fit` (" << s.final_stage << ", residual RMS "
      << Number(s.residual_rms, "%.4g") << " " << s.residual_unit << ").\n"
      << "# Effective bulk modulus " << Number(units::ToMPa(s.bulk_modulus_pa), "%.6g") << " MPa"
      << (s.bulk_modulus_per_log ? " (log 1; each log has its own, see fit.json)" : "")
      << ": plant.bulk_modulus_mpa.\n"
      << "valves:\n  kind: banks\n";
  auto bank = [&](const char* name, char edge, const std::vector<FitValveInitial>& initial) {
    std::vector<const FitValveEstimate*> v;
    for (const FitValveEstimate& e : s.valves) {
      if (e.edge == edge) v.push_back(&e);
    }
    out << "  " << name << ":\n    coding: custom\n    ratings_lpm: [";
    for (std::size_t i = 0; i < v.size(); ++i) {
      out << (i ? ", " : "") << Number(v[i]->rating_lpm, "%.6g");
    }
    out << "]\n";
    const double dp = v.empty() ? 0.5e6 : v[0]->rating_dp_pa;
    out << "    rating_dp_mpa: " << Number(units::ToMPa(dp), "%.6g") << "\n";
    std::vector<double> t[4];
    for (const FitValveEstimate* e : v) {
      t[0].push_back(units::ToMs(e->delay_on_s));
      t[1].push_back(units::ToMs(e->transition_on_s));
      t[2].push_back(units::ToMs(e->delay_off_s));
      t[3].push_back(units::ToMs(e->transition_off_s));
    }
    const char* keys[4] = {"delay_on_ms", "transition_on_ms", "delay_off_ms", "transition_off_ms"};
    for (int q = 0; q < 4; ++q) {
      out << "    " << keys[q] << ": " << Number(Median(t[q]), "%.4g") << "  # per valve:";
      for (double x : t[q]) out << " " << Number(x, "%.4g");
      out << "\n";
    }
    const bool smooth = s.opening_shape.empty() ? !initial.empty() && initial[0].smooth_ramp
                                                : s.opening_shape == "smooth";
    out << "    ramp: " << (smooth ? "smooth" : "linear") << "\n";
  };
  bank("supply_bank", 'P', model.supply_valves);
  bank("tank_bank", 'T', model.tank_valves);
  return out.str();
}

namespace {

// residuals.png: p_A measured (and fitted) and the residual against time.
std::string ResidualPlotScript(const FitSummary& s, const std::string& png) {
  const FitResidualTrace& t = s.trace;
  const bool oe = s.residual_unit == "Pa";
  const double residual_scale = oe ? 1e-3 : 6e4;  // kPa, or L/min
  const std::vector<std::size_t> keep = EnvelopeSampleIndices(
      {t.measured_pa.data(), t.fitted_pa.data(), t.residual.data()}, t.time_s.size(), 2000);
  std::string script = "$R << EOD\n";
  char buf[kMaxFormattedDoubleChars + 1];
  for (const std::size_t i : keep) {
    for (const double v : {t.time_s[i], t.measured_pa[i] * 1e-6, t.fitted_pa[i] * 1e-6,
                           t.residual[i] * residual_scale}) {
      script.append(buf, FormatGeneral(v, 7, buf));
      script += ' ';
    }
    script += '\n';
  }
  script += "EOD\nset terminal pngcairo size 1000,700 font ',10'\nset output " + GnuplotQuote(png) +
            "\nset multiplot layout 2,1\nset grid\nset xlabel 'time [s]'\n";
  if (oe) {
    script +=
        "set ylabel 'p_A [MPa]'\nplot $R using 1:2 with lines title 'measured', "
        "$R using 1:3 with lines title 'fitted'\n";
    script +=
        "set ylabel 'residual [kPa]'\nplot $R using 1:4 with lines title 'fitted - measured'\n";
  } else {
    script += "set ylabel 'p_A [MPa]'\nplot $R using 1:2 with lines title 'measured (smoothed)'\n";
    script +=
        "set ylabel 'residual [L/min]'\nplot $R using 1:4 with lines title 'continuity "
        "residual'\n";
  }
  return script + "unset multiplot\nset output\n";
}

}  // namespace

FitOutputFiles WriteFitOutputs(const std::string& out_dir, const FitSummary& s,
                               const FitModel& model) {
  FitOutputFiles result;
  StagingDir staging(out_dir);  // all or nothing (core/staging_dir.h)
  auto write_text = [&](const std::string& name, const std::string& text) {
    std::ofstream f(staging.File(name), std::ios::binary);
    f << text;
    f.close();
    if (!f) throw InputError(out_dir + "/" + name + ": cannot write");
    result.files.push_back(name);
  };
  write_text("fit.json", FitSummaryJson(s) + "\n");
  write_text("valves_fit.yaml", FitYamlFragment(s, model));
  write_text("fit_table.txt", FitSummaryTable(s));
  // The residual plot draws from an inline data block of the samples that show on a
  // 1000-pixel axis; gnuplot runs while residuals.csv is written.
  std::optional<GnuplotRun> plot;
  if (!GnuplotAvailable()) {
    result.plot_message = "gnuplot not found on PATH: residual plot skipped";
  } else {
    plot.emplace(ResidualPlotScript(s, staging.File("residuals.png")));
  }
  {
    const std::string unit = s.residual_unit == "Pa" ? "pa" : "m3s";
    CsvWriter csv(staging.File("residuals.csv"),
                  {"time_s", "log", "measured_p_a_pa", "fitted_p_a_pa", "residual_" + unit},
                  {"final_stage = " + s.final_stage});
    double row[5];
    for (std::size_t i = 0; i < s.trace.time_s.size(); ++i) {
      row[0] = s.trace.time_s[i];
      row[1] = s.trace.log_index[i];
      row[2] = s.trace.measured_pa[i];
      row[3] = s.trace.fitted_pa[i];
      row[4] = s.trace.residual[i];
      csv.WriteRow(row);
    }
    csv.Close();
    result.files.push_back("residuals.csv");
  }
  if (plot) {
    std::string error;
    if (plot->Wait(&error)) {
      result.plot_written = true;
      result.files.push_back("residuals.png");
    } else {
      result.plot_message = "residual plot skipped: " + error;
    }
  }
  staging.Commit();
  return result;
}

}  // namespace digihyd
