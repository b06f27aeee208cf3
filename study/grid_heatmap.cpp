#include "study/grid_heatmap.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <fmt/format.h>

#include "core/gnuplot.h"

namespace digihyd {

namespace {

using Pair = std::pair<double, double>;

std::vector<Pair> Distinct(std::vector<Pair> v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

int IndexOf(const std::vector<Pair>& v, const Pair& p) {
  return static_cast<int>(std::lower_bound(v.begin(), v.end(), p) - v.begin());
}

}  // namespace

std::string GridHeatmapScript(const std::vector<OperatingPoint>& points,
                              const std::vector<double>& values, const HeatmapSpec& spec) {
  std::vector<Pair> xs, ys;
  for (const OperatingPoint& p : points) {
    xs.push_back({p.lift_mm, p.rpm});
    ys.push_back({p.dp_evo_mpa, p.supply_pressure_mpa});
  }
  xs = Distinct(xs);
  ys = Distinct(ys);
  std::vector<double> cell(xs.size() * ys.size(), NAN);
  for (std::size_t i = 0; i < points.size() && i < values.size(); ++i) {
    const int x = IndexOf(xs, {points[i].lift_mm, points[i].rpm});
    const int y = IndexOf(ys, {points[i].dp_evo_mpa, points[i].supply_pressure_mpa});
    cell[static_cast<std::size_t>(y) * xs.size() + static_cast<std::size_t>(x)] = values[i];
  }
  const int width = std::max(640, 110 * static_cast<int>(xs.size()) + 260);
  const int height = std::max(420, 48 * static_cast<int>(ys.size()) + 200);
  std::string s;
  s += fmt::format("set terminal pngcairo size {},{} font ',10'\n", width, height);
  s += fmt::format("set output {}\n", GnuplotQuote(spec.png_path));
  s += fmt::format("set title {} noenhanced\n", GnuplotQuote(spec.title));
  s += "unset xlabel\nset ylabel 'dp_evo / supply pressure' noenhanced\n";
  s += fmt::format("set cblabel {} noenhanced\n", GnuplotQuote(spec.value_label));
  s += fmt::format("set cbrange [0:{}]\n", 2.0 * spec.threshold);
  s += fmt::format("set palette defined (0 '#1a9850', {} '#fee08b', {} '#d73027')\n",
                   spec.threshold, 2.0 * spec.threshold);
  s += fmt::format("set xrange [-0.5:{}]\nset yrange [-0.5:{}]\n",
                   static_cast<double>(xs.size()) - 0.5, static_cast<double>(ys.size()) - 0.5);
  s += "set xtics (";
  for (std::size_t i = 0; i < xs.size(); ++i) {
    s += fmt::format("{}\"{} mm\\n{} rpm\" {}", i ? ", " : "", xs[i].first, xs[i].second, i);
  }
  s += ")\nset ytics (";
  for (std::size_t j = 0; j < ys.size(); ++j) {
    s += fmt::format("{}\"{} / {} MPa\" {}", j ? ", " : "", ys[j].first, ys[j].second, j);
  }
  s += ")\nset tics scale 0\nunset key\nset bmargin 4\n";  // two-line x tic labels
  s += "$cells << EOD\n";
  for (std::size_t j = 0; j < ys.size(); ++j) {
    for (std::size_t i = 0; i < xs.size(); ++i) {
      const double v = cell[j * xs.size() + i];
      s += fmt::format("{} {} {}\n", i, j, std::isfinite(v) ? fmt::format("{:.4g}", v) : "NaN");
    }
  }
  s += "EOD\n";
  // Boxes rather than `with image`, which needs at least a 2 x 2 grid; NaN cells are skipped.
  s += "set style fill solid 1.0 border lc rgb 'white'\n";
  s += "plot $cells using 1:($3 == $3 ? $2 : 1/0):($1 - 0.5):($1 + 0.5):($2 - 0.5):($2 + 0.5):3 "
       "with boxxyerror lc palette, "
       "$cells using 1:2:($3 == $3 ? sprintf('%.2f', $3) : '') with labels font ',9'\n";
  return s;
}

}  // namespace digihyd
