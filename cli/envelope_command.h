#pragma once
// `digihyd envelope --config FILE [--grid default|small|between|FILE] [--cycles 20] [--settled 10]
//                   [--set KEY=VALUE ...] [--jobs N] [--resume] [--no-progress] --out DIR`
//
// Runs the configuration at every point of the grid (study/operating_grid.h) on every core
// (and across mpirun ranks when built with MPI), judges every settled cycle of each point
// (study/envelope.h) and writes DIR/envelope.csv, envelope.json, results.jsonl and
// envelope.png (a heat map of the worst settled max |e|; skipped without gnuplot).
//
// While it runs, each finished point is appended to DIR.partial/results.jsonl; DIR itself is
// written only at the end (core/staging_dir.h), and DIR.partial is then removed. After Ctrl-C
// or a kill, `--resume` continues from DIR.partial and skips the finished points.

#include <string>
#include <vector>

#include "study/operating_grid.h"

namespace digihyd {

struct EnvelopeOptions {
  std::string config_path;
  std::string grid = "default";
  int cycles = 20;
  int settled_cycles = 10;
  std::vector<std::string> overrides;  // KEY=VALUE, applied at every point
  int jobs = 0;                        // worker threads per process; 0: every core
  bool resume = false;
  bool progress = true;
  std::string out_dir;
  std::string command_line;  // as typed, for the resume hint
};

// A heat map of the worst settled max |e| per point (study/grid_heatmap.h) as png_path; returns
// "" or the note why it was skipped (no gnuplot, gnuplot failed).
std::string WriteErrorHeatmap(const std::vector<OperatingPoint>& points,
                              const std::vector<double>& worst_mm, const std::string& title,
                              double threshold_mm, const std::string& png_path);

// Returns the exit status: 0 done, 130 interrupted (resumable). Throws InputError (exit 2).
int RunEnvelope(const EnvelopeOptions& options);

}  // namespace digihyd
