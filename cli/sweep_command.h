#pragma once
// `digihyd sweep --config FILE --vary KEY=v1,v2,... [--vary KEY2=...] [--full-factorial]
//                [--set KEY=VALUE ...] [--cycles 8] [--settled 3] [--jobs N] [--resume]
//                [--plot m1,m2] [--no-progress] --out DIR`
//
// One closed-loop run per case (study/sweep.h: one key at a time, or every combination with
// --full-factorial) on the study engine, every core. Each finished run is appended at once to
// DIR.partial/results.jsonl and, as a CSV row, to DIR.partial/sweep.csv (in the order the runs
// finish; sweep.rank<R>.csv per rank under mpirun); DIR is written at the end (core/staging_dir.h)
// with sweep.csv in case order, results.jsonl and sweep_<metric>.png for each --plot metric
// (skipped without gnuplot). After Ctrl-C or a kill, --resume continues from DIR.partial. Every
// case's configuration is checked before anything runs: a bad key or value exits 2 naming it, with
// nothing written.

#include <string>
#include <vector>

namespace digihyd {

struct SweepOptions {
  std::string config_path;
  std::vector<std::string> vary;       // KEY=v1,v2,...
  std::vector<std::string> overrides;  // --set KEY=VALUE, applied to every run first
  bool full_factorial = false;
  int cycles = 8;
  int settled_cycles = 3;
  int jobs = 0;
  bool resume = false;
  std::string plot;  // comma-separated metric names
  bool progress = true;
  std::string out_dir;
  std::string command_line;
};

// Returns the exit status: 0 done, 130 interrupted (resumable). Throws InputError (exit 2).
int RunSweep(const SweepOptions& options);

}  // namespace digihyd
