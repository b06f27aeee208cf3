#pragma once
// `digihyd simulate [--config FILE] [--cycles N] [--out DIR] [--json] [--noise none|default]
//                  [--seed N]`
//
// summary.json has every cycle; trace.csv and the plots show the last 50 cycles.

#include <string>

namespace digihyd {

struct SimulateOptions {
  std::string config_path;
  int cycles = 0;  // 0: the configuration's value
  std::string out_dir = "digihyd-out";
  bool json = false;
  std::string noise;  // "": the configuration's noise section; none | default: noise.level
  long seed = -1;     // < 0: the configuration's noise.seed
};

// Returns the exit status. Throws InputError (exit 2) and SimulationDiverged (exit 3).
int RunSimulate(const SimulateOptions& options);

}  // namespace digihyd
