#include "calibration/log_conditioning.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "calibration/signal_conditioning.h"

namespace digihyd::fit {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

double MedianAbs(std::vector<double> v) {
  if (v.empty()) return 0.0;
  for (double& x : v) x = std::abs(x);
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

PreparedLog PrepareLog(const RigLog& log, const FitModel& model, const FitOptions& o) {
  PreparedLog out;
  const std::size_t n = log.size();
  out.t = log.time_s;
  out.usable.resize(n);
  for (std::size_t k = 0; k < n; ++k) out.usable[k] = log.UsableForChamberA(k) ? 1 : 0;
  auto masked = [&](const std::vector<double>& x) {
    std::vector<double> m(x);
    for (std::size_t k = 0; k < n; ++k) {
      if (!out.usable[k]) m[k] = kNaN;
    }
    return m;
  };
  const std::vector<double> t_masked = masked(log.time_s);
  auto clean = [&](const std::vector<double>& raw, std::vector<std::uint8_t>* flags) {
    const std::vector<double> x = masked(raw);
    const double sigma = RobustNoiseSigma(x);
    // Floor: the noise level (a flat, quantised signal has MAD 0), at least a tiny fraction of
    // the signal range so that an exactly noise-free record is not flagged at rounding level.
    double range = 0.0;
    for (double v : x) {
      if (std::isfinite(v)) range = std::max(range, std::abs(v));
    }
    const double floor = std::max(sigma, 1e-6 * range + 1e-300);
    if (!o.reject_input_glitches) {
      flags->assign(x.size(), 0);
      return x;
    }
    std::vector<double> cleaned;
    HampelFilter(x, o.hampel_half_width, o.hampel_threshold, floor, &cleaned, flags);
    return cleaned;
  };
  std::vector<std::uint8_t> fy, fps, fpt;
  const std::vector<double> y = clean(log.position_m, &fy);
  const std::vector<double> ps = clean(log.p_supply_pa, &fps);
  const std::vector<double> pt = clean(log.p_tank_pa, &fpt);
  const std::vector<double> pa = clean(log.p_a_pa, &out.pa_glitch);
  out.input_glitch.resize(n);
  for (std::size_t k = 0; k < n; ++k) out.input_glitch[k] = fy[k] | fps[k] | fpt[k];

  LocalPolynomialFit(t_masked, y, o.derivative_half_width, o.derivative_order, &out.y1, &out.v1);
  LocalPolynomialFit(t_masked, pa, o.derivative_half_width, o.derivative_order, &out.pa1,
                     &out.dpa1);
  LocalPolynomialFit(t_masked, ps, o.derivative_half_width, o.derivative_order, &out.ps1, nullptr);
  LocalPolynomialFit(t_masked, pt, o.derivative_half_width, o.derivative_order, &out.pt1, nullptr);
  auto smooth = [&](const std::vector<double>& x, int half_width, std::vector<double>* value) {
    if (half_width == 0) {
      *value = x;  // Hampel-cleaned only
    } else {
      LocalPolynomialFit(t_masked, x, half_width, o.input_order, value, nullptr);
    }
  };
  smooth(y, o.position_half_width, &out.y2);
  smooth(ps, o.input_half_width, &out.ps2);
  smooth(pt, o.input_half_width, &out.pt2);
  smooth(pa, o.input_half_width, &out.pa2);
  out.pa_meas = masked(log.p_a_pa);

  const int n_supply = static_cast<int>(model.supply_valves.size());
  const int n_valves = n_supply + static_cast<int>(model.tank_valves.size());
  out.edges.resize(static_cast<std::size_t>(n_valves));
  out.initially_open.resize(static_cast<std::size_t>(n_valves));
  for (int v = 0; v < n_valves; ++v) {
    const std::vector<std::uint8_t>& cmd =
        v < n_supply ? log.cmd_supply[static_cast<std::size_t>(v)]
                     : log.cmd_tank[static_cast<std::size_t>(v - n_supply)];
    bool initial = false;
    out.edges[static_cast<std::size_t>(v)] = ExtractCommandEdges(log.time_s, cmd, &initial);
    out.initially_open[static_cast<std::size_t>(v)] = initial;
  }

  // Noise floor of p_A: at rest (|v| below 5 mm/s), every valve commanded closed and no command
  // edge within twice the longest configured closing response (at least 1 ms), p_A is flat and
  // its second differences are the sensor's. Fallback when the log has fewer than 20 quiet
  // samples: fourth differences over every sample (var = 70 sigma^2; a smooth signal leaks far
  // less into them than into second differences).
  double longest = 0.0;
  for (const auto* bank : {&model.supply_valves, &model.tank_valves}) {
    for (const FitValveInitial& v : *bank) {
      longest =
          std::max({longest, v.delay_off_s + v.transition_off_s, v.delay_on_s + v.transition_on_s});
    }
  }
  const double settle = std::max(1e-3, 2.0 * longest);
  std::vector<double> last_edge(n, -1e300);
  {
    std::vector<std::size_t> next(out.edges.size(), 0);
    double latest = -1e300;
    for (std::size_t k = 0; k < n; ++k) {
      for (std::size_t v = 0; v < out.edges.size(); ++v) {
        const auto& e = out.edges[v];
        while (next[v] < e.size() && e[next[v]].time_s <= out.t[k]) {
          latest = std::max(latest, e[next[v]].time_s);
          ++next[v];
        }
      }
      last_edge[k] = latest;
    }
  }
  std::vector<double> quiet(n, kNaN);
  for (std::size_t k = 0; k < n; ++k) {
    bool closed = true;
    for (int v = 0; v < n_valves && closed; ++v) {
      const std::vector<std::uint8_t>& cmd =
          v < n_supply ? log.cmd_supply[static_cast<std::size_t>(v)]
                       : log.cmd_tank[static_cast<std::size_t>(v - n_supply)];
      closed = cmd[k] == 0;
    }
    const bool settled = std::isfinite(out.t[k]) && out.t[k] - last_edge[k] >= settle;
    if (closed && settled && std::isfinite(out.v1[k]) && std::abs(out.v1[k]) < 5e-3) {
      quiet[k] = out.pa_meas[k];
      ++out.quiet_samples;
    }
  }
  if (out.quiet_samples >= 20) {
    out.noise_floor_pa = RobustNoiseSigma(quiet);
  } else {
    out.quiet_samples = 0;
    std::vector<double> d4;
    for (std::size_t k = 2; k + 2 < n; ++k) {
      const double* x = &out.pa_meas[k];
      const double v = x[-2] - 4.0 * x[-1] + 6.0 * x[0] - 4.0 * x[1] + x[2];
      if (std::isfinite(v)) d4.push_back(v);
    }
    out.noise_floor_pa = kMadToSigma * MedianAbs(std::move(d4)) / std::sqrt(70.0);
  }
  return out;
}

std::vector<ValveTrack> TracksFor(const PreparedLog& log, double t_begin, double t_end,
                                  double settle_s) {
  std::vector<ValveTrack> tracks;
  for (std::size_t v = 0; v < log.edges.size(); ++v) {
    const std::vector<CommandEdge>& e = log.edges[v];
    auto after_end = std::upper_bound(e.begin(), e.end(), t_end,
                                      [](double t, const CommandEdge& c) { return t < c.time_s; });
    auto after_begin = std::upper_bound(
        e.begin(), e.end(), t_begin, [](double t, const CommandEdge& c) { return t < c.time_s; });
    std::size_t start = static_cast<std::size_t>(after_begin - e.begin());
    bool initially_open = log.initially_open[v];
    if (start > 0) {
      std::size_t last = start - 1;  // last edge at or before t_begin
      if (t_begin - e[last].time_s >= settle_s) {
        initially_open = e[last].open;  // at rest at its command; edges from start on
      } else {
        while (last > 0 && e[last].time_s - e[last - 1].time_s < settle_s) --last;
        start = last;
        initially_open = !e[last].open;
      }
    }
    const std::size_t stop = static_cast<std::size_t>(after_end - e.begin());
    ValveTrack tr;
    tr.valve = static_cast<int>(v);
    tr.edges = e.data() + start;
    tr.count = stop > start ? stop - start : 0;
    tr.initially_open = initially_open;
    if (tr.count == 0 && !initially_open) continue;  // closed throughout
    tracks.push_back(tr);
  }
  return tracks;
}

double MedianSampleInterval(const PreparedLog& log) {
  std::vector<double> dts;
  for (std::size_t k = 1; k < log.t.size(); ++k) {
    const double d = log.t[k] - log.t[k - 1];
    if (std::isfinite(d)) dts.push_back(d);
  }
  return dts.empty() ? 1e-4 : MedianAbs(dts);
}

}  // namespace digihyd::fit
