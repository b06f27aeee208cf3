#pragma once
// `digihyd size --config FILE --bank 3+3 [--coding binary|fibonacci|equal|free]
//               [--catalogue FILE] [--grid default|small|between|FILE]
//               [--faults none|stuck-closed|all] [--search optimizer|exhaustive] [--budget N]
//               [--cycles 12] [--settled 5] [--gains rule|config] [--jobs N] [--resume]
//               [--no-progress] --out DIR`
// `digihyd size --config FILE --evaluate "P=2.5,5,10;T=4.5,9,18" [...] --out DIR`
//
// Sizes the nP+nT valve banks of the configuration (size/): each candidate judged over the grid,
// nominally and with one valve stuck at a time, on every core (and across mpirun ranks when
// built with MPI). Writes DIR/ranking.csv, report.md, best.yaml, results.jsonl, heatmap.png and
// pareto.png (size/sizing_report.h). While it runs, each finished candidate-point is appended to
// DIR.partial/results.jsonl; DIR is written at the end; `--resume` continues an interrupted study.

#include <string>

namespace digihyd {

struct SizeOptions {
  std::string config_path;
  std::string bank = "3+3";
  std::string coding = "binary";
  std::string catalogue;  // empty: the default (R20) catalogue
  std::string evaluate;   // "P=...;T=...": judge this bank only
  std::string grid = "default";
  std::string faults = "stuck-closed";
  std::string search = "optimizer";
  std::string gains = "rule";
  int budget = 12;
  int cycles = 12;
  int settled_cycles = 5;
  int jobs = 0;
  bool resume = false;
  bool progress = true;
  std::string out_dir;
  std::string command_line;
};

// Returns 0 done, 130 interrupted (resumable). Throws InputError (exit 2).
int RunSize(const SizeOptions& options);

}  // namespace digihyd
