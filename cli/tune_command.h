#pragma once
// `digihyd tune --config FILE [--grid default|small|between|FILE] [--budget 40] [--cycles 16]
//               [--settled 8] [--set KEY=VALUE ...] [--jobs N] [--resume] [--no-progress]
//               [--between] [--evaluate] --out DIR`
//
// --between: each node is also judged at the midpoints to its neighbouring nodes (study/tune.h).
//
// Fills the configuration's adaptive gain table (mbdc/gain_schedule.h) by closed-loop search
// at every node of the grid (study/tune.h) and writes DIR/tuned.yaml (the `controller` section
// with the tuned controller.schedule: drops into the config in place of its controller
// section), tuning.csv (one row per grid point), tuning.json and tuning.png (a
// heat map of the worst settled max |e| at the tuned gains; skipped without gnuplot).
// Finished nodes are kept in DIR.partial/ while it runs; `--resume` continues from there.
//
// --evaluate: no tuning; runs the configuration over the grid and writes the envelope table
// (the same as `digihyd envelope`, with --cycles 20 --settled 10 unless given).

#include <string>
#include <vector>

namespace digihyd {

struct TuneCommandOptions {
  std::string config_path;
  std::string grid = "default";
  int budget = 40;
  int cycles = 0;          // 0: 16 (tuning) or 20 (--evaluate)
  int settled_cycles = 0;  // 0: 8 (tuning) or 10 (--evaluate)
  std::vector<std::string> overrides;
  int jobs = 0;
  bool resume = false;
  bool between = false;  // also judge each node at the midpoints to its neighbours
  bool progress = true;
  bool evaluate = false;
  std::string out_dir;
  std::string command_line;
};

// Returns the exit status: 0 done, 130 interrupted (resumable). Throws InputError (exit 2).
int RunTune(const TuneCommandOptions& options);

}  // namespace digihyd
