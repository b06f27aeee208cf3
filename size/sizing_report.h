#pragma once
// The outputs of `digihyd size` (issue 9 §4), written into a (staged) folder:
//
//   ranking.csv   one row per candidate, best first: rank, supply_ratings_lpm and
//                 tank_ratings_lpm ("2.5 5 10"), worst_case_error_m, points_meeting,
//                 points_total, fault_worst_case_error_m, fault_points_meeting,
//                 fault_points_total, pump_energy_j, switches_per_cycle,
//                 installed_supply_lpm, installed_tank_lpm, gains_source, origin
//   report.md     the study, the ranking, the best candidate's flow states per edge, where it
//                 fails and why (flow-limited: every valve of the active edge open at the peak;
//                 else controller-limited), and its fault tolerance per scenario
//   best.yaml     the best candidate's `valves` and `controller` sections, as the study ran
//                 them (the base with the candidate's overrides), for `simulate --config`
//   heatmap.png   the best candidate's worst settled max |e| over the grid (gnuplot)
//   pareto.png    worst-case error against pump energy, the non-dominated candidates joined

#include <string>
#include <vector>

#include "size/bank_search.h"
#include "size/sizing_study.h"

namespace digihyd {

struct SizingStudyInfo {
  std::string config, bank, coding, grid, faults, method, catalogue;
  int cycles = 0, settled_cycles = 0, budget = 0, evaluated = 0;
  double wall_s = 0.0, cpu_s = 0.0;
  int threads = 1, ranks = 1;
};

void WriteRankingCsv(const std::vector<CandidateScore>& ranking, const std::string& path);
std::string RankingMarkdown(const SizingStudyInfo& info, const std::vector<CandidateScore>& ranking,
                            int best);
// The console summary: the top rows of the ranking and the best candidate's verdict.
std::string RankingConsoleTable(const std::vector<CandidateScore>& ranking, int best, int rows);
// YAML text of the `valves` and `controller` sections of the best candidate's configuration.
std::string BestYaml(const SizingSettings& settings, const CandidateScore& best);
// Indices of the candidates not dominated in (worst-case error, pump energy), by energy.
std::vector<int> ParetoFront(const std::vector<CandidateScore>& ranking);
std::string ParetoScript(const std::vector<CandidateScore>& ranking, int best,
                         const std::string& title, const std::string& png_path);

}  // namespace digihyd
