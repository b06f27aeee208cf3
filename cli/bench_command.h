#pragma once
// `digihyd bench [--config FILE] [--banks 2+2,3+3,...] [--search all|MODE] [--cycles N]
//                [--repeat R] [--json] [--out DIR]`
//
// The controller-step benchmark a user runs to choose controller, bank and search mode for
// the control period of the target hardware. It simulates the configuration in closed loop
// (its cycles, or --cycles), records the controller inputs of every control step (Measurements
// and ReferenceSample), and replays them through a fresh controller's Step() R times (default
// 5) for every combination of bank size and MBDC search mode; each step is timed on its own.
// Per combination it reports the median, p99, p99.9 and maximum step time, the allocations
// per step (counted by an operator new hook, core/allocation_counter.h; must be 0), the
// control period and the share of it the step uses, and the codes searched per step.
//
// Banks: the configuration's own bank for its N+M; every other N+M is binary-coded with the
// same total capacity per edge (sum of Q_N at the first valve's rating dp) and the timing of
// the edge's first valve. Default: 2+2 .. 6+6. Search: all four modes, or one; "sorted" runs
// with the switching and pressure weights set to 0 (what it requires). A P or MBC
// configuration gives one row (its controller as configured).
//
// Timing: the process pins itself to the CPU it runs on (sched_setaffinity) where it can; each
// step is timed with the TSC (x86, calibrated against the steady clock, fenced) or the steady
// clock, minus the timer's own median overhead. The noise of the machine is reported as the
// spread (max - min) / median of the R repeated medians, with the load average.
//
// --out writes bench.csv, bench.json and bench.png (median and p99.9 step time against N+M per
// search mode, log scale). Bad input (malformed --banks, unknown search mode, bad
// configuration, options that do not apply to the configuration's controller): one message,
// exit status 2, no output folder.

#include <string>

namespace digihyd {

struct BenchOptions {
  std::string config_path;
  std::string banks;           // "2+2,3+3"; empty: 2+2 .. 6+6 (MBDC)
  std::string search = "all";  // all | exhaustive | crossfree | sorted | neighbourhood
  int cycles = 0;              // closed-loop cycles recorded; 0: the configuration's
  int repeat = 5;              // replays per combination
  bool json = false;
  std::string out_dir;  // empty: nothing written
};

// Returns the exit status (0). Throws InputError (exit 2) for bad input.
int RunBench(const BenchOptions& options);

}  // namespace digihyd
