#pragma once
// `digihyd fit --config FILE --log A.csv [--log B.csv ...] [--json] [--out DIR]
//               [--loss huber|cauchy|none] [--loss-scale 3] [--fit-dead-volume]
//               [--fit-transition-pressure] [--ideal-sensor] [--opening-shape
//               select|linear|smooth|configured] [--equation-error-only] [--threads N]
//               [--share bulk_modulus]`
//
// Fits the valve banks (ratings at the configured rating dp, switching times) and the effective
// bulk modulus to rig logs (rig-log-format.md) with the geometry and bank layout of the YAML
// configuration (calibration/valve_fit.h). Prints the table, or with --json one JSON object;
// --out writes fit.json, valves_fit.yaml (drops into the configuration's `valves` section),
// residuals.csv, fit_table.txt and residuals.png. Every log is read and checked before
// anything is written. Several logs share the valve parameters and get one bulk modulus each
// (the oil's temperature differs between runs) unless `--share bulk_modulus`; the table shows
// the logs side by side (residual, noise floor, B, file).

#include <string>
#include <vector>

#include "calibration/fit_choices.h"

namespace digihyd {

struct FitCommandOptions {
  std::string config_path;
  std::vector<std::string> log_paths;
  bool json = false;
  std::string out_dir;  // empty: nothing written
  FitChoices choices;   // loss, shape, sensor, threads, sharing (calibration/fit_choices.h)
};

// Returns the exit status (0). Throws InputError (exit 2) for bad input.
int RunFit(const FitCommandOptions& options);

}  // namespace digihyd
