#pragma once
// `digihyd linearize`: the "thesis-linear" analyses of ehva-model.md §7 (natural frequency,
// open-loop margins, the P gain for 6 dB gain margin, closed-loop bandwidth and lag at 25 Hz),
// computed from the state-space matrices by plant/linear_analysis.h.

#include <ostream>
#include <string>

namespace digihyd {

struct LinearizeOptions {
  // YAML file with a `linear` section; the caller passes <source dir>/configs/thesis-linear.yaml
  // as the default.
  std::string config_path;
  bool json = false;  // one JSON object on stdout instead of the table
  // Empty: no files. Otherwise a folder with bode_open_loop.{csv,png},
  // bode_closed_loop.{csv,png} and linearize.json, staged in a temporary folder next to it and
  // renamed into place at the end (an existing folder of that name is replaced).
  std::string out_dir;
};

// Returns 0. Bad input (config file, parameters without equilibrium or phase crossover,
// unwritable output folder) throws InputError/ConfigError; the main program exits 2 on those.
// A missing gnuplot is not an error: the PNGs are skipped and the output says so.
int RunLinearize(const LinearizeOptions& opts);
int RunLinearize(const LinearizeOptions& opts, std::ostream& out);

}  // namespace digihyd
