#pragma once
// A heat map of one value per operating point over a grid (envelope, tune, size): columns are
// the (lift, rpm) pairs, rows the (dp_evo, supply pressure) pairs found in the points, each
// sorted; a cell without a point (or with a NaN value) stays blank. Every cell is labelled with
// its value, and the colour scale runs green - yellow (at `threshold`) - red (at 2 x threshold
// and above), so a cell over the requirement shows at a glance.

#include <string>
#include <vector>

#include "study/operating_grid.h"

namespace digihyd {

struct HeatmapSpec {
  std::string title;
  std::string value_label;  // colour-bar label, e.g. "worst settled max |e| [mm]"
  double threshold = 0.5;   // in the value's unit
  std::string png_path;
};

// A gnuplot script (data inline) for core/gnuplot.h's RunGnuplot.
std::string GridHeatmapScript(const std::vector<OperatingPoint>& points,
                              const std::vector<double>& values, const HeatmapSpec& spec);

}  // namespace digihyd
