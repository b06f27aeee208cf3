#pragma once
// `digihyd compare [--config FILE] [--points default|small|FILE] [--cycles N] [--jobs N]
//                  [--resume] [--no-progress] --out DIR`
//
// Runs a set of controllers over a set of operating points on the study engine (study/) and
// writes DIR/comparison.csv, comparison.md, comparison.json (one row per controller and point)
// and learning_curves.png (max |e| against cycle number per controller at each point; skipped
// without gnuplot). Progress on stderr; DIR.partial holds the finished jobs while it runs and
// `--resume` continues an interrupted run (as `digihyd envelope`).
//
// Controllers (default): p, state, p+ilc, mbc, mbc+ilc, mbdc-3p3, mbdc-3p3+ilc, each a shipped
// configuration (configs/w20-exhaust-{p,state,mbc,3p3}.yaml) with `controller.ilc.enabled=true`
// for the +ilc rows. --config FILE lists other rows:
//
//   controllers:
//     - {name: p, config: w20-exhaust-p.yaml}           # relative to FILE, else shipped
//     - {name: p+ilc, config: w20-exhaust-p.yaml, set: "controller.ilc.enabled=true;
//     controller.ilc.gain=0.2"}
//
// Points: `default` = 17 mm/900 rpm/2.0 MPa/25 MPa (where the controllers are tuned),
// 12.5 mm/900 rpm/1.4 MPa/25 MPa and 17 mm/820 rpm/2.8 MPa/22 MPa; `small` = the first one; a
// CSV file as for envelope (study/operating_grid.h).
//
// Per row: settled (last min(10, N/2) cycles) worst max |e| and mean rms |e|, the first cycle
// (1-based) within +-0.5 mm, worst settled seating velocity, seated in every settled cycle,
// opening/closing timing std after the start-up (sim/repeatability.h), mean settled pump
// energy per cycle, the controller's mean step time over a whole cycle, closed phase included
// (the last cycle's recorded inputs replayed
// through a fresh controller, steady clock over the pass, median of 5 passes; jobs share the
// cores, so it is indicative) and the number of tuning parameters (see TuningParameterCount).

#include <string>

#include "mbdc/controller_config.h"

namespace digihyd {

struct CompareOptions {
  std::string config_path;  // empty: the default controllers
  std::string points = "default";
  int cycles = 30;
  int jobs = 0;
  bool resume = false;
  bool progress = true;
  std::string out_dir;
  std::string command_line;
};

// Gains a user tunes: p 2 (Kp, close factor); state 15 (6 feedback gains, 2 section bounds,
// 6 feedforward gains, estimator bandwidth); mbc 5 per gain-table row + start-boost lift;
// mbdc the mbc count + 4 cost weights + request and prediction leads; +ilc 5 (gain, lead,
// Q-filter cutoff, tolerance, monitor margin).
int TuningParameterCount(const ControllerConfig& c);

// Returns the exit status: 0 done, 130 interrupted (resumable). Throws InputError (exit 2).
int RunCompare(const CompareOptions& options);

}  // namespace digihyd
