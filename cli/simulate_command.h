#pragma once
// `digihyd simulate [--config FILE] [--cycles N] [--out DIR] [--json]`

#include <string>

namespace digihyd {

struct SimulateOptions {
  std::string config_path;
  int cycles = 0;  // 0: the configuration's value
  std::string out_dir = "digihyd-out";
  bool json = false;
};

// Returns the exit status. Throws InputError (exit 2) and SimulationDiverged (exit 3).
int RunSimulate(const SimulateOptions& options);

}  // namespace digihyd
