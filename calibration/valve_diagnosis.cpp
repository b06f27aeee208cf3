#include "calibration/valve_diagnosis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "calibration/signal_conditioning.h"
#include "calibration/valve_response_model.h"
#include "core/config.h"
#include "core/orifice.h"
#include "core/units.h"

namespace digihyd {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Mean of q over samples with t in [a, b); NaN if none.
double MeanOver(const std::vector<double>& t, const std::vector<double>& q, double a, double b) {
  auto lo = std::lower_bound(t.begin(), t.end(), a);
  double sum = 0.0;
  int n = 0;
  for (auto it = lo; it != t.end() && *it < b; ++it) {
    const double v = q[static_cast<std::size_t>(it - t.begin())];
    if (std::isfinite(v)) {
      sum += v;
      ++n;
    }
  }
  return n > 0 ? sum / n : kNaN;
}

std::string Fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof(b), f, v);
  return b;
}

}  // namespace

const char* ValveHealthName(ValveHealth h) {
  switch (h) {
    case ValveHealth::kHealthy:
      return "healthy";
    case ValveHealth::kDegraded:
      return "degraded";
    case ValveHealth::kStuckClosed:
      return "stuck_closed";
    case ValveHealth::kStuckOpen:
      return "stuck_open";
  }
  return "unknown";
}

bool DiagnosisOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* w) {
    if (why != nullptr) *why = w;
    return false;
  };
  if (!(rating_threshold > 0.0 && rating_threshold < 1.0)) {
    return fail("rating_threshold must be in (0, 1)");
  }
  if (!(delay_threshold_s > 0.0)) return fail("delay_threshold_s must be > 0");
  if (!(answer_threshold > 0.0 && answer_threshold < 1.0)) {
    return fail("answer_threshold must be in (0, 1)");
  }
  if (!(unanswered_fraction > 0.0 && unanswered_fraction <= 1.0)) {
    return fail("unanswered_fraction must be in (0, 1]");
  }
  if (!(window_s > 0.0)) return fail("window_s must be > 0");
  return fit.IsValid(why);
}

bool DiagnosisReport::AnyFault() const {
  return std::any_of(valves.begin(), valves.end(),
                     [](const ValveDiagnosis& v) { return v.health != ValveHealth::kHealthy; });
}

DiagnosisReport DiagnoseValves(const FitModel& nominal, const RigLog& log,
                               const DiagnosisOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("diagnose options: " + why);
  DiagnosisReport report;
  report.fit = FitValveBanks(nominal, {log}, o.fit);
  // Stuck-open hypotheses: when the residual is well above the noise floor, refit with each
  // valve's command held at 1 (a valve stuck open behaves as one always commanded open); a
  // hypothesis that brings the residual below half is taken, and the other valves are judged
  // from that fit.
  int stuck_open = -1;
  const int n_sup = static_cast<int>(nominal.supply_valves.size());
  if (report.fit.model_mismatch) {
    double best = 0.5 * report.fit.residual_to_noise;
    const FitSummary base = report.fit;
    for (int i = 0; i < n_sup + static_cast<int>(nominal.tank_valves.size()); ++i) {
      // Candidates: valves whose fitted rating or switching time is off in the first fit.
      const FitValveInitial& fv = i < n_sup
                                      ? nominal.supply_valves[static_cast<std::size_t>(i)]
                                      : nominal.tank_valves[static_cast<std::size_t>(i - n_sup)];
      const FitValveEstimate& fe = base.valves[static_cast<std::size_t>(i)];
      const double growth = std::max(
          fe.delay_on_s + 0.5 * fe.transition_on_s - fv.delay_on_s - 0.5 * fv.transition_on_s,
          fe.delay_off_s + 0.5 * fe.transition_off_s - fv.delay_off_s - 0.5 * fv.transition_off_s);
      if (std::abs(fe.rating_lpm / fv.rating_lpm - 1.0) <= o.rating_threshold &&
          growth <= o.delay_threshold_s) {
        report.hypotheses.push_back(kNaN);
        continue;
      }
      RigLog forced = log;
      auto& cmd = i < n_sup ? forced.cmd_supply[static_cast<std::size_t>(i)]
                            : forced.cmd_tank[static_cast<std::size_t>(i - n_sup)];
      std::fill(cmd.begin(), cmd.end(), std::uint8_t{1});
      // Screening fit: one robust pass, fewer iterations; the taken hypothesis is refitted in
      // full below.
      FitOptions screen = o.fit;
      screen.robust_passes = 1;
      screen.max_iterations = std::min(screen.max_iterations, 10);
      screen.compute_covariance = false;
      const FitSummary f = FitValveBanks(nominal, {forced}, screen);
      report.hypotheses.push_back(f.residual_to_noise);
      if (f.residual_to_noise < best) {
        best = f.residual_to_noise;
        stuck_open = i;
      }
    }
    if (stuck_open >= 0) {
      RigLog forced = log;
      auto& cmd = stuck_open < n_sup
                      ? forced.cmd_supply[static_cast<std::size_t>(stuck_open)]
                      : forced.cmd_tank[static_cast<std::size_t>(stuck_open - n_sup)];
      std::fill(cmd.begin(), cmd.end(), std::uint8_t{1});
      report.fit_without_hypothesis_residual_to_noise = report.fit.residual_to_noise;
      report.fit = FitValveBanks(nominal, {forced}, o.fit);
    }
  }
  const FitSummary& fit = report.fit;

  // Smoothed signals and the measured net inflow Q_m.
  const std::size_t n = log.size();
  std::vector<double> t(log.time_s), y(n), v(n), pa(n), dpa(n), ps(n), pt(n);
  std::vector<double> pa_raw(log.p_a_pa), y_raw(log.position_m);
  for (std::size_t k = 0; k < n; ++k) {
    if (!log.UsableForChamberA(k)) pa_raw[k] = y_raw[k] = kNaN;
  }
  LocalPolynomialFit(t, y_raw, 6, 3, &y, &v);
  LocalPolynomialFit(t, pa_raw, 6, 3, &pa, &dpa);
  LocalPolynomialFit(t, log.p_supply_pa, 6, 3, &ps, nullptr);
  LocalPolynomialFit(t, log.p_tank_pa, 6, 3, &pt, nullptr);
  std::vector<double> q(n, kNaN);
  for (std::size_t k = 0; k < n; ++k) {
    const double volume = fit.dead_volume_a_m3 + nominal.area_a_m2 * y[k];
    q[k] = volume / fit.bulk_modulus_pa * dpa[k] + nominal.area_a_m2 * v[k];
  }

  const int n_supply = static_cast<int>(nominal.supply_valves.size());
  const int n_valves = n_supply + static_cast<int>(nominal.tank_valves.size());
  std::vector<std::vector<CommandEdge>> edges(static_cast<std::size_t>(n_valves));
  std::vector<double> all_edges;
  for (int i = 0; i < n_valves; ++i) {
    const auto& cmd = i < n_supply ? log.cmd_supply[static_cast<std::size_t>(i)]
                                   : log.cmd_tank[static_cast<std::size_t>(i - n_supply)];
    bool initial = false;
    edges[static_cast<std::size_t>(i)] = ExtractCommandEdges(log.time_s, cmd, &initial);
    for (const CommandEdge& e : edges[static_cast<std::size_t>(i)]) all_edges.push_back(e.time_s);
  }
  std::sort(all_edges.begin(), all_edges.end());
  auto other_edge_in = [&](double a, double b, double own) {
    auto it = std::upper_bound(all_edges.begin(), all_edges.end(), a);
    int own_count = 0;
    for (; it != all_edges.end() && *it <= b; ++it) {
      if (*it == own && own_count++ == 0) continue;
      return true;
    }
    return false;
  };

  // Flow with every valve commanded closed and settled.
  {
    std::vector<double> closed;
    std::vector<double> dp_s, dp_t;
    std::size_t next = 0;
    double last = -1e300;
    for (std::size_t k = 0; k < n; ++k) {
      while (next < all_edges.size() && all_edges[next] <= t[k]) last = all_edges[next++];
      bool all_closed = true;
      for (const auto& c : log.cmd_supply) all_closed = all_closed && c[k] == 0;
      for (const auto& c : log.cmd_tank) all_closed = all_closed && c[k] == 0;
      if (all_closed && t[k] - last >= 2e-3 && std::isfinite(q[k])) {
        closed.push_back(q[k]);
        dp_s.push_back(ps[k] - pa[k]);
        dp_t.push_back(pa[k] - pt[k]);
      }
    }
    report.closed_samples = closed.size();
    report.closed_flow_m3s = Median(closed);
    const double g_s = OrificeG(std::max(Median(dp_s), 0.0), nominal.transition_dp_pa);
    const double g_t = OrificeG(std::max(Median(dp_t), 0.0), nominal.transition_dp_pa);
    // Smallest nominal K per edge.
    double k_s = 1e300, k_t = 1e300;
    for (const auto& fv : nominal.supply_valves) {
      k_s = std::min(k_s, units::Lpm(fv.rating_lpm) / std::sqrt(fv.rating_dp_pa));
    }
    for (const auto& fv : nominal.tank_valves) {
      k_t = std::min(k_t, units::Lpm(fv.rating_lpm) / std::sqrt(fv.rating_dp_pa));
    }
    report.valves.resize(static_cast<std::size_t>(n_valves));
    for (int i = 0; i < n_valves; ++i) {
      ValveDiagnosis& d = report.valves[static_cast<std::size_t>(i)];
      d.edge = i < n_supply ? 'P' : 'T';
      d.index = i < n_supply ? i + 1 : i - n_supply + 1;
    }
    const double qc = report.closed_flow_m3s;
    const bool inflow = std::isfinite(qc) && report.closed_samples >= 20 && qc > 0.3 * k_s * g_s;
    const bool outflow = std::isfinite(qc) && report.closed_samples >= 20 && qc < -0.3 * k_t * g_t;
    // Edge answers.
    for (int i = 0; i < n_valves; ++i) {
      ValveDiagnosis& d = report.valves[static_cast<std::size_t>(i)];
      const bool supply = i < n_supply;
      const FitValveInitial& fv = supply
                                      ? nominal.supply_valves[static_cast<std::size_t>(i)]
                                      : nominal.tank_valves[static_cast<std::size_t>(i - n_supply)];
      const FitValveEstimate& fe = fit.valves[static_cast<std::size_t>(i)];
      const double k_nom = units::Lpm(fv.rating_lpm) / std::sqrt(fv.rating_dp_pa);
      d.nominal_rating_lpm = fv.rating_lpm;
      d.fitted_rating_lpm = fe.rating_lpm;
      d.rating_sigma_hac_lpm = fe.rating_lpm_sigma_sandwich;
      d.rating_sigma_gn_lpm = fe.rating_lpm_sigma;
      d.nominal_mid_stroke_on_s = fv.delay_on_s + 0.5 * fv.transition_on_s;
      d.nominal_mid_stroke_off_s = fv.delay_off_s + 0.5 * fv.transition_off_s;
      d.fitted_mid_stroke_on_s = fe.delay_on_s + 0.5 * fe.transition_on_s;
      d.fitted_mid_stroke_off_s = fe.delay_off_s + 0.5 * fe.transition_off_s;
      std::vector<double> answers;
      for (const CommandEdge& e : edges[static_cast<std::size_t>(i)]) {
        const double response =
            e.open ? fv.delay_on_s + fv.transition_on_s : fv.delay_off_s + fv.transition_off_s;
        const double a0 = e.time_s - o.window_s, a1 = e.time_s;
        const double b0 = e.time_s + response, b1 = b0 + o.window_s;
        if (other_edge_in(a0, b1, e.time_s)) continue;
        const double before = MeanOver(t, q, a0, a1);
        const double after = MeanOver(t, q, b0, b1);
        const double p_s = MeanOver(t, ps, e.open ? b0 : a0, e.open ? b1 : a1);
        const double p_a = MeanOver(t, pa, e.open ? b0 : a0, e.open ? b1 : a1);
        const double p_t = MeanOver(t, pt, e.open ? b0 : a0, e.open ? b1 : a1);
        const double dp = supply ? p_s - p_a : p_a - p_t;
        // Predicted change of the net inflow: +K g(dp) for a P valve opening, -K g for a T
        // valve opening; closing the reverse.
        const double predicted = (e.open ? 1.0 : -1.0) * (supply ? 1.0 : -1.0) * k_nom *
                                 OrificeG(dp, nominal.transition_dp_pa);
        if (!std::isfinite(before) || !std::isfinite(after) || !std::isfinite(predicted) ||
            std::abs(predicted) < 1e-9) {
          continue;
        }
        const double answer = (after - before) / predicted;
        answers.push_back(answer);
        ++d.isolated_edges;
        if (answer < o.answer_threshold) {
          ++d.unanswered_edges;
          d.unanswered_times_s.push_back(e.time_s);
        }
      }
      d.median_answer = Median(answers);
      const bool unanswered =
          d.unanswered_edges >= 2 && d.unanswered_edges >= o.unanswered_fraction * d.isolated_edges;
      const double ratio = d.fitted_rating_lpm / d.nominal_rating_lpm;
      const double sigma = std::isfinite(d.rating_sigma_hac_lpm)
                               ? std::max(d.rating_sigma_hac_lpm, d.rating_sigma_gn_lpm)
                               : d.rating_sigma_gn_lpm;
      const double delay_growth = std::max(d.fitted_mid_stroke_on_s - d.nominal_mid_stroke_on_s,
                                           d.fitted_mid_stroke_off_s - d.nominal_mid_stroke_off_s);
      if (i == stuck_open) {
        d.health = ValveHealth::kStuckOpen;
        d.reason = "held open, the fit residual falls from " +
                   Fmt("%.1f", report.fit_without_hypothesis_residual_to_noise) + "x to " +
                   Fmt("%.1f", fit.residual_to_noise) + "x the noise floor";
        if (d.unanswered_edges > 0) {
          d.reason += "; " + std::to_string(d.unanswered_edges) + " of " +
                      std::to_string(d.isolated_edges) + " isolated switchings unanswered";
        }
      } else if (unanswered && (supply ? inflow : outflow)) {
        d.health = ValveHealth::kStuckOpen;
        d.reason = std::to_string(d.unanswered_edges) + " of " + std::to_string(d.isolated_edges) +
                   " isolated switchings unanswered, and " +
                   Fmt("%.2f", units::ToLpm(std::abs(qc))) + " L/min " +
                   (supply ? "flow in" : "flow out") + " with every valve closed";
      } else if ((unanswered && ratio < 0.5) || ratio < 0.15) {
        d.health = ValveHealth::kStuckClosed;
        d.reason = unanswered
                       ? std::to_string(d.unanswered_edges) + " of " +
                             std::to_string(d.isolated_edges) + " isolated switchings unanswered"
                       : "fitted rating " + Fmt("%.0f", 100 * ratio) + " % of nominal";
      } else if (std::abs(ratio - 1.0) > o.rating_threshold &&
                 std::abs(d.fitted_rating_lpm - d.nominal_rating_lpm) > 2.0 * sigma) {
        d.health = ValveHealth::kDegraded;
        d.reason = "rating " + Fmt("%.3g", d.fitted_rating_lpm) + " +- " + Fmt("%.2g", sigma) +
                   " L/min against nominal " + Fmt("%.3g", d.nominal_rating_lpm) + " (" +
                   Fmt("%+.0f", 100 * (ratio - 1.0)) + " %)";
      } else if (delay_growth > o.delay_threshold_s) {
        d.health = ValveHealth::kDegraded;
        d.reason = "switching time grown by " + Fmt("%.2f", delay_growth * 1e3) + " ms";
      } else {
        d.health = ValveHealth::kHealthy;
        d.reason = "rating " + Fmt("%+.1f", 100 * (ratio - 1.0)) + " % of nominal";
      }
    }
  }
  return report;
}

std::string DiagnosisTable(const DiagnosisReport& r) {
  std::ostringstream out;
  char line[320];
  std::snprintf(line, sizeof(line), "%-6s %-13s %10s %10s %10s %9s  %s\n", "valve", "verdict",
                "nominal", "fitted", "+-1s HAC", "answered", "evidence");
  out << line;
  for (const ValveDiagnosis& d : r.valves) {
    const std::string name = std::string(1, d.edge) + std::to_string(d.index);
    const std::string answered = std::to_string(d.isolated_edges - d.unanswered_edges) + "/" +
                                 std::to_string(d.isolated_edges);
    std::snprintf(line, sizeof(line), "%-6s %-13s %10.3g %10.3g %10.2g %9s  %s\n", name.c_str(),
                  ValveHealthName(d.health), d.nominal_rating_lpm, d.fitted_rating_lpm,
                  d.rating_sigma_hac_lpm, answered.c_str(), d.reason.c_str());
    out << line;
    if (!d.unanswered_times_s.empty() && d.health != ValveHealth::kHealthy) {
      out << "       no pressure answer at t =";
      for (std::size_t i = 0; i < d.unanswered_times_s.size() && i < 6; ++i) {
        out << " " << Fmt("%.4f", d.unanswered_times_s[i]);
      }
      if (d.unanswered_times_s.size() > 6) out << " ...";
      out << " s\n";
    }
  }
  out << "ratings in L/min at the configured rating dp; flow with every valve closed: "
      << (std::isfinite(r.closed_flow_m3s) ? Fmt("%.3f", units::ToLpm(r.closed_flow_m3s)) : "-")
      << " L/min over " << r.closed_samples << " samples; fit residual "
      << Fmt("%.3g", r.fit.residual_to_noise) << "x the noise floor\n";
  out << (r.AnyFault() ? "FAULT: at least one valve is not healthy\n" : "all valves healthy\n");
  return out.str();
}

std::string DiagnosisJson(const DiagnosisReport& r, int indent) {
  nlohmann::json j;
  nlohmann::json valves = nlohmann::json::array();
  auto num = [](double v) -> nlohmann::json {
    if (!std::isfinite(v)) return nullptr;
    return v;
  };
  for (const ValveDiagnosis& d : r.valves) {
    valves.push_back({{"edge", std::string(1, d.edge)},
                      {"index", d.index},
                      {"verdict", ValveHealthName(d.health)},
                      {"reason", d.reason},
                      {"nominal_rating_lpm", d.nominal_rating_lpm},
                      {"fitted_rating_lpm", d.fitted_rating_lpm},
                      {"rating_sigma_hac_lpm", num(d.rating_sigma_hac_lpm)},
                      {"rating_sigma_gn_lpm", num(d.rating_sigma_gn_lpm)},
                      {"nominal_mid_stroke_on_s", d.nominal_mid_stroke_on_s},
                      {"fitted_mid_stroke_on_s", d.fitted_mid_stroke_on_s},
                      {"nominal_mid_stroke_off_s", d.nominal_mid_stroke_off_s},
                      {"fitted_mid_stroke_off_s", d.fitted_mid_stroke_off_s},
                      {"isolated_edges", d.isolated_edges},
                      {"unanswered_edges", d.unanswered_edges},
                      {"median_answer", num(d.median_answer)},
                      {"unanswered_times_s", d.unanswered_times_s}});
  }
  j["valves"] = valves;
  j["closed_flow_m3s"] = num(r.closed_flow_m3s);
  j["closed_samples"] = r.closed_samples;
  j["any_fault"] = r.AnyFault();
  j["fit_residual_to_noise"] = r.fit.residual_to_noise;
  j["fit_model_mismatch"] = r.fit.model_mismatch;
  j["bulk_modulus_pa"] = r.fit.bulk_modulus_pa;
  return j.dump(indent);
}

}  // namespace digihyd
