#include "size/sizing_report.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "core/config.h"
#include "core/config_overrides.h"
#include "core/gnuplot.h"

namespace digihyd {

namespace {

std::string Ratings(const std::vector<double>& v, const char* sep = " ") {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{}", i ? sep : "", v[i]);
  return s;
}

std::string Mm(double m) {
  if (std::isnan(m)) return "-";
  if (!std::isfinite(m)) return "run failed";
  return fmt::format("{:.3f}", m * 1e3);
}

std::string Csv(double v) { return std::isfinite(v) ? fmt::format("{}", v) : ""; }

std::string Cause(const PointScore& p) {
  if (!p.ran) return "run failed: " + p.error;
  return p.worst_flow_limited ? "flow-limited" : "controller-limited";
}

std::string Missed(const PointScore& p) {
  std::string s;
  for (const std::string& m : p.missed) s += (s.empty() ? "" : ", ") + m;
  return s.empty() ? "-" : s;
}

}  // namespace

void WriteRankingCsv(const std::vector<CandidateScore>& ranking, const std::string& path) {
  std::ofstream f(path);
  f << "rank,supply_ratings_lpm,tank_ratings_lpm,worst_case_error_m,points_meeting,points_total,"
       "fault_worst_case_error_m,fault_points_meeting,fault_points_total,pump_energy_j,"
       "switches_per_cycle,installed_supply_lpm,installed_tank_lpm,gains_source,origin\n";
  for (std::size_t i = 0; i < ranking.size(); ++i) {
    const CandidateScore& c = ranking[i];
    f << fmt::format(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", i + 1, Ratings(c.candidate.supply_lpm),
        Ratings(c.candidate.tank_lpm),
        std::isinf(c.worst_case_error_m) ? "inf" : Csv(c.worst_case_error_m), c.points_meeting,
        c.points_total,
        std::isinf(c.fault_worst_case_error_m) ? "inf" : Csv(c.fault_worst_case_error_m),
        c.fault_points_meeting, c.fault_points_total, Csv(c.pump_energy_j),
        Csv(c.switches_per_cycle), c.installed_supply_lpm(), c.installed_tank_lpm(),
        GainsSourceName(c.gains), c.origin);
  }
  f.close();
  if (!f) throw InputError("cannot write " + path);
}

std::string RankingConsoleTable(const std::vector<CandidateScore>& ranking, int best, int rows) {
  std::string s = fmt::format("{:>4}  {:<22} {:<22} {:>10} {:>9} {:>10} {:>9} {:>8} {:>9}\n",
                              "rank", "P->A [L/min]", "A->T [L/min]", "worst [mm]", "meeting",
                              "fault [mm]", "f.meeting", "pump [J]", "sw/cycle");
  for (int i = 0; i < static_cast<int>(ranking.size()) && i < rows; ++i) {
    const CandidateScore& c = ranking[static_cast<std::size_t>(i)];
    s += fmt::format("{:>4}{} {:<22} {:<22} {:>10} {:>9} {:>10} {:>9} {:>8.1f} {:>9.1f}\n", i + 1,
                     i == best ? "*" : " ", Ratings(c.candidate.supply_lpm),
                     Ratings(c.candidate.tank_lpm), Mm(c.worst_case_error_m),
                     fmt::format("{}/{}", c.points_meeting, c.points_total),
                     Mm(c.fault_worst_case_error_m),
                     fmt::format("{}/{}", c.fault_points_meeting, c.fault_points_total),
                     c.pump_energy_j, c.switches_per_cycle);
  }
  if (best >= 0) {
    const CandidateScore& b = ranking[static_cast<std::size_t>(best)];
    s += fmt::format(
        "best: {}: worst-case error {} mm, {} of {} points meeting every "
        "requirement\n",
        b.id, Mm(b.worst_case_error_m), b.points_meeting, b.points_total);
  }
  return s;
}

std::string RankingMarkdown(const SizingStudyInfo& info, const std::vector<CandidateScore>& ranking,
                            int best) {
  std::string s = fmt::format("# Valve-bank sizing: {} {} bank\n\n", info.bank, info.coding);
  s += fmt::format(
      "- configuration: `{}`\n- grid: {}; faults: {}; {} cycles per point, the last {} "
      "judged (JudgeCycle: tracking <= 0.5 mm, seating < 0.5 m/s, seated, durations <= 15 ms)\n"
      "- search: {}, budget {}, {} candidates evaluated; catalogue: {}\n"
      "- gains: {}\n- study time: {:.1f} s wall, {:.1f} s CPU ({} thread(s){})\n\n",
      info.config, info.grid, info.faults, info.cycles, info.settled_cycles, info.method,
      info.budget, info.evaluated, info.catalogue,
      ranking.empty() ? "-"
                      : std::string(GainsSourceName(ranking.front().gains)) +
                            (ranking.front().gains == GainsSource::kRule
                                 ? " (size/gain_rule.h: from the bank's flow-state resolution)"
                                 : " (the configuration's own)"),
      info.wall_s, info.cpu_s, info.threads,
      info.ranks > 1 ? fmt::format(" x {} ranks", info.ranks) : "");
  s += "## Ranking\n\n| rank | P->A [L/min] | A->T [L/min] | worst-case error [mm] | points "
       "meeting | fault worst-case [mm] | fault points meeting | pump [J/cycle] | switches/cycle "
       "| installed P/T [L/min] | gains | origin "
       "|\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < ranking.size(); ++i) {
    const CandidateScore& c = ranking[i];
    s += fmt::format(
        "| {}{} | {} | {} | {} | {}/{} | {} | {}/{} | {:.1f} | {:.1f} | {:.1f} / {:.1f} "
        "| {} | {} |\n",
        i + 1, static_cast<int>(i) == best ? " (best)" : "", Ratings(c.candidate.supply_lpm, ", "),
        Ratings(c.candidate.tank_lpm, ", "), Mm(c.worst_case_error_m), c.points_meeting,
        c.points_total, Mm(c.fault_worst_case_error_m), c.fault_points_meeting,
        c.fault_points_total, c.pump_energy_j, c.switches_per_cycle, c.installed_supply_lpm(),
        c.installed_tank_lpm(), GainsSourceName(c.gains), c.origin);
  }
  if (best < 0) {
    s += "\nNo candidate with catalogue ratings was scored.\n";
    return s;
  }
  const CandidateScore& b = ranking[static_cast<std::size_t>(best)];
  s += fmt::format("\n## Best candidate: {}\n\n", b.id);
  s += "| edge | valves [L/min] | installed [L/min] | flow states | resolution (largest gap / "
       "full) | smallest step [L/min] |\n|---|---|---|---|---|---|\n";
  for (const auto& [name, ratings] :
       {std::pair{"P->A", b.candidate.supply_lpm}, std::pair{"A->T", b.candidate.tank_lpm}}) {
    const EdgeFlowStates e = FlowStatesOfEdge(ratings);
    s += fmt::format("| {} | {} | {:.2f} | {} | {:.3f} | {:.3f} |\n", name, Ratings(ratings, ", "),
                     e.installed_lpm, e.distinct_states, e.resolution, e.smallest_step_lpm);
  }
  std::vector<const PointScore*> failing;
  for (const PointScore& p : b.nominal) {
    if (!p.Meets()) failing.push_back(&p);
  }
  s += fmt::format("\n### Where it fails ({} of {} points)\n\n", failing.size(), b.nominal.size());
  if (!failing.empty()) {
    int flow = 0;
    for (const PointScore* p : failing) flow += (p->ran && p->worst_flow_limited) ? 1 : 0;
    s += fmt::format(
        "{} flow-limited (every valve of the active edge open at the peak error: a larger edge "
        "is needed), {} controller-limited or failed runs.\n\n",
        flow, failing.size() - static_cast<std::size_t>(flow));
    s += "| point | worst max \\|e\\| [mm] | cycle | peak | missed | cause |\n"
         "|---|---|---|---|---|---|\n";
    for (const PointScore* p : failing) {
      s += fmt::format("| {} | {} | {} | {} | {} | {} |\n", PointLabel(p->point),
                       Mm(p->worst_error_m), p->worst_cycle,
                       std::isfinite(p->worst_crank_deg)
                           ? fmt::format("{:.0f} deg ({})", p->worst_crank_deg, p->worst_phase)
                           : "-",
                       Missed(*p), Cause(*p));
    }
  }
  if (!b.faulted.empty()) {
    s += "\n### Fault tolerance (one valve stuck at a time)\n\n| scenario | worst max \\|e\\| [mm] "
         "| points meeting | worst point | cause there |\n|---|---|---|---|---|\n";
    std::map<std::string, std::vector<const PointScore*>> by;
    std::vector<std::string> order;
    for (const PointScore& p : b.faulted) {
      if (!by.count(p.scenario)) order.push_back(p.scenario);
      by[p.scenario].push_back(&p);
    }
    for (const std::string& name : order) {
      const PointScore* worst = nullptr;
      int meeting = 0;
      for (const PointScore* p : by[name]) {
        meeting += p->Meets() ? 1 : 0;
        if (!worst || p->WorstErrorOrInf() > worst->WorstErrorOrInf()) worst = p;
      }
      s += fmt::format("| {} | {} | {}/{} | {} | {} |\n", name, Mm(worst->WorstErrorOrInf()),
                       meeting, by[name].size(), PointLabel(worst->point), Cause(*worst));
    }
  }
  return s;
}

std::string BestYaml(const SizingSettings& settings, const CandidateScore& best) {
  const std::vector<ConfigOverride> o =
      CandidateScenarioOverrides(settings, best.candidate, FaultScenario{"none", "", 0, ""});
  const YAML::Node root =
      YAML::Load(ApplyConfigOverrides(settings.base->yaml_text, o, settings.base->name));
  YAML::Node out(YAML::NodeType::Map);
  out["valves"] = root["valves"];
  out["controller"] = root["controller"];
  YAML::Emitter e;
  e << out;
  return fmt::format(
      "# digihyd size: best candidate {} ({} gains). The valves and controller sections for a\n"
      "# configuration (digihyd simulate --config this file runs it at the default point).\n{}\n",
      best.id, GainsSourceName(best.gains), e.c_str());
}

std::vector<int> ParetoFront(const std::vector<CandidateScore>& ranking) {
  std::vector<int> idx;
  for (int i = 0; i < static_cast<int>(ranking.size()); ++i) {
    const CandidateScore& a = ranking[static_cast<std::size_t>(i)];
    if (!std::isfinite(a.worst_case_error_m) || !std::isfinite(a.pump_energy_j)) continue;
    bool dominated = false;
    for (const CandidateScore& b : ranking) {
      if (!std::isfinite(b.worst_case_error_m) || !std::isfinite(b.pump_energy_j)) continue;
      if (b.worst_case_error_m <= a.worst_case_error_m && b.pump_energy_j <= a.pump_energy_j &&
          (b.worst_case_error_m < a.worst_case_error_m || b.pump_energy_j < a.pump_energy_j)) {
        dominated = true;
        break;
      }
    }
    if (!dominated) idx.push_back(i);
  }
  std::sort(idx.begin(), idx.end(), [&](int a, int b) {
    return ranking[static_cast<std::size_t>(a)].pump_energy_j <
           ranking[static_cast<std::size_t>(b)].pump_energy_j;
  });
  return idx;
}

std::string ParetoScript(const std::vector<CandidateScore>& ranking, int best,
                         const std::string& title, const std::string& png_path) {
  std::string s = "set terminal pngcairo size 900,600 font ',10'\n";
  s += fmt::format("set output {}\nset title {} noenhanced\n", GnuplotQuote(png_path),
                   GnuplotQuote(title));
  s += "set xlabel 'pump energy per cycle [J]'\nset ylabel 'worst-case max |e| [mm]' noenhanced\n"
       "set grid\nset key top right\n";
  // From 0, so that the 0.5 mm requirement line shows also when every candidate misses it.
  s += "set yrange [0:*]\n";
  s += "$all << EOD\n";
  for (const CandidateScore& c : ranking) {
    if (std::isfinite(c.worst_case_error_m) && std::isfinite(c.pump_energy_j)) {
      s += fmt::format("{} {}\n", c.pump_energy_j, c.worst_case_error_m * 1e3);
    }
  }
  s += "EOD\n$front << EOD\n";
  for (int i : ParetoFront(ranking)) {
    const CandidateScore& c = ranking[static_cast<std::size_t>(i)];
    s += fmt::format("{} {}\n", c.pump_energy_j, c.worst_case_error_m * 1e3);
  }
  s += "EOD\n$best << EOD\n";
  if (best >= 0) {
    const CandidateScore& c = ranking[static_cast<std::size_t>(best)];
    if (std::isfinite(c.worst_case_error_m) && std::isfinite(c.pump_energy_j)) {
      s += fmt::format("{} {} \"{}\"\n", c.pump_energy_j, c.worst_case_error_m * 1e3, c.id);
    }
  }
  s += "EOD\n";
  s += "plot $all using 1:2 with points pt 7 ps 0.8 lc rgb '#888888' title 'candidates', "
       "$front using 1:2 with linespoints pt 7 lw 2 lc rgb '#1f77b4' title 'Pareto front', "
       "$best using 1:2 with points pt 9 ps 2 lc rgb '#d62728' title 'best', "
       "$best using 1:2:3 with labels left offset 1.5,-0.8 font ',8' notitle noenhanced, "
       "0.5 with lines dt 2 lc rgb '#2ca02c' title '0.5 mm requirement'\n";
  return s;
}

}  // namespace digihyd
