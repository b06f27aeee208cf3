#include "calibration/valve_fit.h"

#include <ceres/ceres.h>
#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/jet.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <memory>
#include <type_traits>

#include "calibration/fit_uncertainty.h"
#include "calibration/signal_conditioning.h"
#include "calibration/valve_response_model.h"
#include "core/config.h"
#include "core/orifice.h"
#include "core/units.h"
#include "plant/chamber.h"
#include "plant/hydraulic_elements.h"
#include "plant/scalar.h"

namespace digihyd {
namespace {

using internal::Value;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMadToSigma = 1.4826;

// Parameter units inside the solver (well scaled, O(1..1000)).
constexpr double kPaPerSolverBulk = 1e6;     // bulk modulus in MPa
constexpr double kM3PerSolverVolume = 1e-6;  // dead volume in cm^3
constexpr double kPaPerSolverDpt = 1e6;      // dp_t in MPa
constexpr double kSPerSolverTime = 1e-3;     // switching times in ms

// ---------------------------------------------------------------------------------------
// Robust residual: psi(r) = sign(r) sqrt(rho(r^2)), so that sum psi^2 = sum rho(r^2) per
// sample. Gauss-Newton on psi minimises the same robust objective Ceres would with the loss
// on one-residual blocks; the windows of stage 2 need it per sample inside one block.
template <typename T>
T RobustResidual(const T& r, const ceres::LossFunction* loss) {
  if (loss == nullptr) return r;
  const double a = Value(r);
  double rho[3];
  loss->Evaluate(a * a, rho);
  const double root = std::sqrt(std::max(rho[0], 0.0));
  const double psi = a >= 0.0 ? root : -root;
  const double dpsi = psi != 0.0 ? rho[1] * a / psi : rho[1];
  if constexpr (std::is_arithmetic_v<T>) {
    return psi;
  } else {
    T out = r * dpsi;
    out.a = psi;
    return out;
  }
}

// Shared by every cost function of one problem; changed between solver passes.
struct ResidualContext {
  double scale = 1.0;                         // robust scale of the raw residual
  const ceres::LossFunction* loss = nullptr;  // null: raw residual / scale
};

// Constants of the model in SI units.
struct ModelConstants {
  double area_m2 = 0.0;
  double p_min_pa = 0.0;
  bool use_line = false;
  PipeConstants line;
  int supply_count = 0;
  int valve_count = 0;
  std::vector<double> k_per_lpm;  // K per unit rating [m^3/s/sqrt(Pa) per L/min]
  std::vector<bool> smooth_ramp;
  std::vector<double> leakage;  // laminar conductance of each closed valve [m^3/s/Pa]
  double leak_supply_closed = 0.0, leak_tank_closed = 0.0;  // all valves of the edge closed
  bool IsSupply(int valve) const { return valve < supply_count; }
};

// A Jet from a value and the partial derivatives with respect to three Jets (chain rule).
template <typename T>
T FromPartials(double value, const T& a, double da, const T& b, double db, const T& c, double dc) {
  if constexpr (std::is_arithmetic_v<T>) {
    return value;
  } else {
    T out;
    out.a = value;
    out.v = da * a.v + db * b.v + dc * c.v;
    return out;
  }
}

// Edge flow Q(K x, dp, dp_t): the orifice in series with the actuator line, solved in double
// exactly as the plant does (SolveSeriesOrificePipe), derivatives by the implicit function
// theorem on q = k g(dp_o), dp_o + P(q) = dp:
//   dq (1 + k g' P') = g dk + k g' d(dp) + k dg/d(dp_t) d(dp_t)
// which costs three scaled adds per Jet instead of Jet Newton iterations.
template <typename T>
T EdgeFlow(const T& k_open, const T& dp, const T& dpt, const ModelConstants& mc) {
  const double k = Value(k_open), d = Value(dp), t = Value(dpt);
  double dp_o = d;
  double q_series = 0.0;
  const bool series = mc.use_line && k > 0.0;
  if (series) {
    const SeriesFlow<double> split = SolveSeriesOrificePipe(k, d, t, mc.line);  // as the plant
    dp_o = split.dp_orifice;
    q_series = split.q;
  }
  // g and g' of the plant's orifice law (plant/hydraulic_elements.h); dg/d(dp_t) =
  // -dp dp_t / (2 s^(5/4)) = -(dp_t / (2 s)) g with s = dp^2 + dp_t^2.
  double g_dp = 0.0;
  const double g = OrificeGWithDerivative(dp_o, t, &g_dp);
  const double g_dpt = -0.5 * t * g / (dp_o * dp_o + t * t);
  const double q = series ? q_series : k * g;
  double pipe_slope = 0.0;
  if (mc.use_line && k > 0.0) PipePressureDrop(mc.line, q, &pipe_slope);
  const double inv = 1.0 / (1.0 + k * g_dp * pipe_slope);
  return FromPartials(q, k_open, g * inv, dp, k * g_dp * inv, dpt, k * g_dpt * inv);
}

// ---------------------------------------------------------------------------------------
// A log after conditioning.
struct PreparedLog {
  std::vector<double> t;
  std::vector<std::uint8_t> usable;        // UsableForChamberA
  std::vector<std::uint8_t> input_glitch;  // Hampel on y, p_S, p_T
  std::vector<std::uint8_t> pa_glitch;     // Hampel on p_A (a regressor in stage 1)
  // Stage 1: smoothed values and slopes.
  std::vector<double> y1, v1, ps1, pt1, pa1, dpa1;
  // Stage 2: smoothed inputs; measured (raw) p_A; smoothed p_A for window starts.
  std::vector<double> y2, ps2, pt2, pa2, pa_meas;
  std::vector<std::vector<CommandEdge>> edges;  // per valve (supply then tank)
  std::vector<bool> initially_open;
  double noise_floor_pa = 0.0;  // p_A sensor noise (RobustNoiseSigma over quiet samples)
  std::size_t quiet_samples = 0;
};

struct ValveTrack {
  int valve = 0;
  const CommandEdge* edges = nullptr;
  std::size_t count = 0;
  bool initially_open = false;
};

// A run of samples [begin, end) of one log with the valves that act in it.
struct Segment {
  const PreparedLog* log = nullptr;
  int log_index = 0;
  std::size_t begin = 0, end = 0;
  std::vector<ValveTrack> tracks;
  std::vector<std::uint8_t> substeps;  // RK4 substeps per sample interval (stage 2)
  double p_a0 = 0.0;
  // Parameter-block layout: 3 globals, then per track the rating and (if it has edges) timing.
  std::vector<int> rating_block;  // index into the parameter pointer list, per track
  std::vector<int> timing_block;  // -1 when the track has no edges
};

// Storage of every parameter in solver units.
struct ParameterStore {
  double bulk = 0.0;                          // MPa
  double dead_volume = 0.0;                   // cm^3
  double dpt = 0.0;                           // MPa
  std::vector<std::array<double, 1>> rating;  // L/min
  std::vector<std::array<double, 4>>
      timing;  // ms: delay_on, transition_on, delay_off, transition_off
};

template <typename T>
void ReadTimes(const T* block, ValveTimes<T>* times) {
  times->delay_on = block[0] * kSPerSolverTime;
  times->transition_on = block[1] * kSPerSolverTime;
  times->delay_off = block[2] * kSPerSolverTime;
  times->transition_off = block[3] * kSPerSolverTime;
}

constexpr int kMaxValves = 2 * 8;

// Edge conductances at one time (valvebank/valve_bank.h): K_edge = sum K_i x_i and the laminar
// leakage L_edge = sum L_i (1 - x_i); valves without a track rest closed.
template <typename T>
struct EdgeConductances {
  T k_supply, k_tank, leak_supply, leak_tank;
};

template <typename T>
void EvaluateEdges(double t, const Segment& s, const ModelConstants& mc,
                   std::array<ValveResponseReplay<T>, kMaxValves>* replay,
                   const std::array<T, kMaxValves>& k, EdgeConductances<T>* out) {
  out->k_supply = T(0.0);
  out->k_tank = T(0.0);
  out->leak_supply = T(mc.leak_supply_closed);
  out->leak_tank = T(mc.leak_tank_closed);
  for (std::size_t j = 0; j < s.tracks.size(); ++j) {
    const int v = s.tracks[j].valve;
    const T x = (*replay)[j].At(t);
    const double leak = mc.leakage[static_cast<std::size_t>(v)];
    if (mc.IsSupply(v)) {
      out->k_supply = out->k_supply + k[j] * x;
      if (leak > 0.0) out->leak_supply = out->leak_supply - leak * x;
    } else {
      out->k_tank = out->k_tank + k[j] * x;
      if (leak > 0.0) out->leak_tank = out->leak_tank - leak * x;
    }
  }
}

// Q_in - Q_out [m^3/s] through both edges (orifice + line, and leakage) at chamber pressure p.
template <typename T>
T NetInflow(const EdgeConductances<T>& e, const T& p_a, double p_supply, double p_tank,
            const T& dpt, const ModelConstants& mc) {
  const T dp_in = p_supply - p_a;
  const T dp_out = p_a - p_tank;
  return EdgeFlow(e.k_supply, dp_in, dpt, mc) + e.leak_supply * dp_in -
         EdgeFlow(e.k_tank, dp_out, dpt, mc) - e.leak_tank * dp_out;
}

// The parameter blocks of one segment: B, V_A0 and dp_t, and each valve's rating and times
// (its command replay started from the segment's first sample).
template <typename T>
void UnpackSegmentParameters(T const* const* p, const Segment& s, const ModelConstants& mc, T* bulk,
                             T* dead_volume, T* dpt,
                             std::array<ValveResponseReplay<T>, kMaxValves>* replay,
                             std::array<T, kMaxValves>* k) {
  *bulk = p[0][0] * kPaPerSolverBulk;
  *dead_volume = p[1][0] * kM3PerSolverVolume;
  *dpt = p[2][0] * kPaPerSolverDpt;
  for (std::size_t j = 0; j < s.tracks.size(); ++j) {
    const ValveTrack& tr = s.tracks[j];
    ValveTimes<T> times{T(0.0), T(0.0), T(0.0), T(0.0)};
    if (s.timing_block[j] >= 0) ReadTimes(p[s.timing_block[j]], &times);
    (*replay)[j].Start(tr.edges, tr.count, tr.initially_open, times, mc.smooth_ramp[tr.valve]);
    (*k)[j] = p[s.rating_block[j]][0] * mc.k_per_lpm[tr.valve];
  }
}

// Stage 1: r_k = V(y_k)/B * dp_A/dt + A_A v - Q_in + Q_out   [m^3/s], per sample.
struct EquationErrorCost {
  const Segment* segment;
  const ModelConstants* model;
  const ResidualContext* context;

  template <typename T>
  bool operator()(T const* const* p, T* residuals) const {
    const Segment& s = *segment;
    const PreparedLog& log = *s.log;
    const ModelConstants& mc = *model;
    T bulk, dead_volume, dpt;
    std::array<ValveResponseReplay<T>, kMaxValves> replay;
    std::array<T, kMaxValves> k;
    UnpackSegmentParameters(p, s, mc, &bulk, &dead_volume, &dpt, &replay, &k);
    const double inv_scale = 1.0 / context->scale;
    for (std::size_t i = s.begin; i < s.end; ++i) {
      T& out = residuals[i - s.begin];
      if (!log.usable[i] || !std::isfinite(log.dpa1[i]) || !std::isfinite(log.v1[i]) ||
          !std::isfinite(log.pa1[i]) || !std::isfinite(log.y1[i])) {
        out = T(0.0);
        continue;
      }
      EdgeConductances<T> edges;
      EvaluateEdges(log.t[i], s, mc, &replay, k, &edges);
      const double pa = std::max(log.pa1[i], mc.p_min_pa);
      const T q_net = NetInflow(edges, T(pa), log.ps1[i], log.pt1[i], dpt, mc);
      const T volume = ChamberVolume(dead_volume, T(mc.area_m2), T(log.y1[i]));
      const T r = volume / bulk * log.dpa1[i] + mc.area_m2 * log.v1[i] - q_net;
      out = RobustResidual(T(r * inv_scale), context->loss);
    }
    return true;
  }
};

// Stage 2: p_A simulated over the window from the measured inputs, residual at every sample
// after the first: (p_A,sim - p_A,meas) [Pa].
struct OutputErrorCost {
  const Segment* segment;
  const ModelConstants* model;
  const ResidualContext* context;

  template <typename T>
  bool operator()(T const* const* p, T* residuals) const {
    const Segment& s = *segment;
    const PreparedLog& log = *s.log;
    const ModelConstants& mc = *model;
    T bulk, dead_volume, dpt;
    std::array<ValveResponseReplay<T>, kMaxValves> replay;
    std::array<T, kMaxValves> k;
    UnpackSegmentParameters(p, s, mc, &bulk, &dead_volume, &dpt, &replay, &k);
    const double inv_scale = 1.0 / context->scale;
    const double p_min = mc.p_min_pa;
    T pressure(s.p_a0);
    EdgeConductances<T> e0, em, e1;
    EvaluateEdges(log.t[s.begin], s, mc, &replay, k, &e0);
    for (std::size_t i = s.begin; i + 1 < s.end; ++i) {
      const double t0 = log.t[i];
      const double dt = log.t[i + 1] - t0;
      const double y0 = log.y2[i], dy = log.y2[i + 1] - y0;
      const double ps0 = log.ps2[i], dps = log.ps2[i + 1] - ps0;
      const double pt0 = log.pt2[i], dpt_tank = log.pt2[i + 1] - pt0;
      const T velocity(dy / dt);  // piecewise-constant: integrates to the measured y exactly
      const int substeps = s.substeps[i - s.begin];
      const double h = dt / substeps;
      auto rate = [&](double t, const T& p_a, const EdgeConductances<T>& e) {
        const double f = (t - t0) / dt;
        const T p_f = Value(p_a) < p_min ? T(p_min) : p_a;
        const T q_net = NetInflow(e, p_f, ps0 + f * dps, pt0 + f * dpt_tank, dpt, mc);
        T r =
            ChamberPressureRate(bulk, dead_volume, T(mc.area_m2), T(y0 + f * dy), velocity, q_net);
        if (Value(p_a) <= p_min && Value(r) < 0.0) r = T(0.0);  // cavitation floor
        return r;
      };
      for (int sub = 0; sub < substeps; ++sub) {
        const double ta = t0 + sub * h;
        EvaluateEdges(ta + 0.5 * h, s, mc, &replay, k, &em);
        EvaluateEdges(sub + 1 == substeps ? log.t[i + 1] : ta + h, s, mc, &replay, k, &e1);
        const T r1 = rate(ta, pressure, e0);
        const T r2 = rate(ta + 0.5 * h, T(pressure + (0.5 * h) * r1), em);
        const T r3 = rate(ta + 0.5 * h, T(pressure + (0.5 * h) * r2), em);
        const T r4 = rate(ta + h, T(pressure + h * r3), e1);
        pressure = pressure + (h / 6.0) * (r1 + 2.0 * r2 + 2.0 * r3 + r4);
        if (Value(pressure) < p_min) pressure = T(p_min);
        e0 = e1;
      }
      const double measured = log.pa_meas[i + 1];
      T& out = residuals[i - s.begin];
      if (!std::isfinite(measured)) {
        out = T(0.0);
      } else {
        out = RobustResidual(T((pressure - measured) * inv_scale), context->loss);
      }
    }
    return true;
  }
};

double MedianAbs(std::vector<double> v) {
  if (v.empty()) return 0.0;
  for (double& x : v) x = std::abs(x);
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// ---------------------------------------------------------------------------------------
// Conditioning of one log.
PreparedLog Prepare(const RigLog& log, const FitModel& model, const FitOptions& o) {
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

// The valves that act in [t_begin, t_end] with the edges a replay needs: back to an edge whose
// predecessor lies at least `settle_s` earlier (the valve was then at rest, since every
// response is shorter than max delay + max transition).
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

ModelConstants MakeConstants(const FitModel& m) {
  ModelConstants c;
  c.area_m2 = m.area_a_m2;
  c.p_min_pa = m.vapour_pressure_pa;
  c.use_line = m.model_actuator_line;
  if (c.use_line) {
    OilParams oil;
    oil.density_kg_m3 = m.oil_density_kg_m3;
    oil.viscosity_pa_s = m.oil_viscosity_pa_s;
    c.line = PipeConstants::From(m.actuator_line, oil);
  }
  c.supply_count = static_cast<int>(m.supply_valves.size());
  c.valve_count = c.supply_count + static_cast<int>(m.tank_valves.size());
  for (int v = 0; v < c.valve_count; ++v) {
    const FitValveInitial& iv = v < c.supply_count
                                    ? m.supply_valves[static_cast<std::size_t>(v)]
                                    : m.tank_valves[static_cast<std::size_t>(v - c.supply_count)];
    c.k_per_lpm.push_back(units::kM3sPerLpm / std::sqrt(iv.rating_dp_pa));
    c.smooth_ramp.push_back(iv.smooth_ramp);
    c.leakage.push_back(iv.leakage_m3s_per_pa);
    (v < c.supply_count ? c.leak_supply_closed : c.leak_tank_closed) += iv.leakage_m3s_per_pa;
  }
  return c;
}

std::string ValveName(const ModelConstants& mc, int v) {
  return mc.IsSupply(v) ? "p" + std::to_string(v + 1)
                        : "t" + std::to_string(v - mc.supply_count + 1);
}

// One least-squares problem (stage 1 or 2) over the segments.
class StageProblem {
 public:
  StageProblem(bool output_error, std::vector<Segment>* segments, const ModelConstants* mc,
               ParameterStore* store, const FitOptions& o, const FitModel& model)
      : output_error_(output_error), segments_(segments), mc_(mc), store_(store) {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_ = std::make_unique<ceres::Problem>(po);
    for (Segment& s : *segments_) {
      std::vector<double*> blocks = {&store_->bulk, &store_->dead_volume, &store_->dpt};
      s.rating_block.clear();
      s.timing_block.clear();
      for (const ValveTrack& tr : s.tracks) {
        s.rating_block.push_back(static_cast<int>(blocks.size()));
        blocks.push_back(store_->rating[static_cast<std::size_t>(tr.valve)].data());
        if (tr.count > 0) {
          s.timing_block.push_back(static_cast<int>(blocks.size()));
          blocks.push_back(store_->timing[static_cast<std::size_t>(tr.valve)].data());
        } else {
          s.timing_block.push_back(-1);
        }
      }
      const int residuals = static_cast<int>(output_error_ ? s.end - s.begin - 1 : s.end - s.begin);
      // Jet width from the number of parameters that get derivatives in this segment.
      int active = 1 + (o.fit_dead_volume ? 1 : 0) + (o.fit_transition_pressure ? 1 : 0);
      for (std::size_t j = 0; j < s.tracks.size(); ++j) {
        active += 1 + (s.timing_block[j] >= 0 && o.fit_timing ? 4 : 0);
      }
      ceres::CostFunction* cost = output_error_ ? MakeCost<OutputErrorCost>(active, s, residuals)
                                                : MakeCost<EquationErrorCost>(active, s, residuals);
      ids_.push_back(problem_->AddResidualBlock(cost, nullptr, blocks));
    }
    // Constant and bounded parameters.
    auto bound = [&](double* block, int index, double lo, double hi) {
      if (!problem_->HasParameterBlock(block)) return;
      problem_->SetParameterLowerBound(block, index, lo);
      problem_->SetParameterUpperBound(block, index, hi);
    };
    bound(&store_->bulk, 0, 50.0, 20000.0);
    if (problem_->HasParameterBlock(&store_->dead_volume)) {
      if (o.fit_dead_volume) {
        bound(&store_->dead_volume, 0, 0.2 * model.dead_volume_a_m3 / kM3PerSolverVolume,
              5.0 * model.dead_volume_a_m3 / kM3PerSolverVolume);
      } else {
        problem_->SetParameterBlockConstant(&store_->dead_volume);
      }
    }
    if (problem_->HasParameterBlock(&store_->dpt)) {
      if (o.fit_transition_pressure) {
        bound(&store_->dpt, 0, 0.002, 2.0);
      } else {
        problem_->SetParameterBlockConstant(&store_->dpt);
      }
    }
    for (std::size_t v = 0; v < store_->rating.size(); ++v) {
      const double initial = store_->rating[v][0];
      bound(store_->rating[v].data(), 0, 0.05 * initial, 20.0 * initial);
      double* tb = store_->timing[v].data();
      if (!problem_->HasParameterBlock(tb)) continue;
      if (!o.fit_timing) {
        problem_->SetParameterBlockConstant(tb);
        continue;
      }
      const double max_delay = o.max_delay_s / kSPerSolverTime;
      const double max_transition = o.max_transition_s / kSPerSolverTime;
      bound(tb, 0, 0.0, max_delay);
      bound(tb, 1, 0.01, max_transition);
      bound(tb, 2, 0.0, max_delay);
      bound(tb, 3, 0.01, max_transition);
    }
  }

  ceres::Problem& problem() { return *problem_; }
  ResidualContext& context() { return context_; }
  const std::vector<ceres::ResidualBlockId>& ids() const { return ids_; }

  // Raw residuals (stage unit) of every sample, in segment order.
  std::vector<double> RawResiduals() {
    const ResidualContext saved = context_;
    context_.scale = 1.0;
    context_.loss = nullptr;
    ceres::Problem::EvaluateOptions eo;
    eo.residual_blocks = ids_;
    double cost = 0.0;
    std::vector<double> r;
    problem_->Evaluate(eo, &cost, &r, nullptr, nullptr);
    context_ = saved;
    return r;
  }

  // Mask of residuals that exist (sample usable) in the same order as RawResiduals.
  std::vector<std::uint8_t> ResidualExists() const {
    std::vector<std::uint8_t> m;
    for (const Segment& s : *segments_) {
      const PreparedLog& log = *s.log;
      const std::size_t first = output_error_ ? s.begin + 1 : s.begin;
      for (std::size_t i = first; i < s.end; ++i) {
        bool ok = log.usable[i] != 0;
        if (output_error_) {
          ok = ok && std::isfinite(log.pa_meas[i]);
        } else {
          ok = ok && std::isfinite(log.dpa1[i]) && std::isfinite(log.v1[i]) &&
               std::isfinite(log.pa1[i]) && std::isfinite(log.y1[i]);
        }
        m.push_back(ok ? 1 : 0);
      }
    }
    return m;
  }

 private:
  template <typename Functor, int kWidth>
  ceres::CostFunction* MakeCostWithStride(const Segment& s, int residuals) {
    auto* c =
        new ceres::DynamicAutoDiffCostFunction<Functor, kWidth>(new Functor{&s, mc_, &context_});
    c->AddParameterBlock(1);
    c->AddParameterBlock(1);
    c->AddParameterBlock(1);
    for (std::size_t j = 0; j < s.tracks.size(); ++j) {
      c->AddParameterBlock(1);
      if (s.timing_block[j] >= 0) c->AddParameterBlock(4);
    }
    c->SetNumResiduals(residuals);
    return c;
  }
  template <typename Functor>
  ceres::CostFunction* MakeCost(int active, const Segment& s, int residuals) {
    if (active <= 4) return MakeCostWithStride<Functor, 4>(s, residuals);
    if (active <= 8) return MakeCostWithStride<Functor, 8>(s, residuals);
    if (active <= 16) return MakeCostWithStride<Functor, 16>(s, residuals);
    return MakeCostWithStride<Functor, 32>(s, residuals);
  }

  bool output_error_;
  std::vector<Segment>* segments_;
  const ModelConstants* mc_;
  ParameterStore* store_;
  ResidualContext context_;
  std::unique_ptr<ceres::Problem> problem_;
  std::vector<ceres::ResidualBlockId> ids_;
};

std::unique_ptr<ceres::LossFunction> MakeLoss(FitLoss loss, double scale) {
  switch (loss) {
    case FitLoss::kNone:
      return nullptr;
    case FitLoss::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case FitLoss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
  }
  return nullptr;
}

double RobustScale(const std::vector<double>& r, const std::vector<std::uint8_t>& exists) {
  std::vector<double> v;
  v.reserve(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (exists[i]) v.push_back(r[i]);
  }
  return kMadToSigma * MedianAbs(std::move(v));
}

struct StageResult {
  int iterations = 0;
  bool converged = false;
  std::string message;
  double final_cost = 0.0;
};

// Solves with the robust scale re-estimated from the residuals before each pass.
StageResult SolveStage(StageProblem* stage, const FitOptions& o, int max_iterations, int passes) {
  StageResult result;
  const std::vector<std::uint8_t> exists = stage->ResidualExists();
  std::unique_ptr<ceres::LossFunction> loss;
  for (int pass = 0; pass < std::max(1, passes); ++pass) {
    const double scale = RobustScale(stage->RawResiduals(), exists);
    if (!(scale > 0.0) || !std::isfinite(scale)) break;  // an exact fit: nothing to do
    loss = MakeLoss(o.loss, o.loss_scale);
    stage->context().scale = scale;
    stage->context().loss = loss.get();
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = max_iterations;
    so.num_threads = o.num_threads;
    so.function_tolerance = o.function_tolerance;
    so.parameter_tolerance = 1e-8;
    so.gradient_tolerance = 1e-10;
    so.logging_type = ceres::SILENT;
    if (std::getenv("DIGIHYD_FIT_TRACE") != nullptr) {
      so.logging_type = ceres::PER_MINIMIZER_ITERATION;
      so.minimizer_progress_to_stdout = true;
    }
    ceres::Solver::Summary summary;
    ceres::Solve(so, &stage->problem(), &summary);
    result.iterations += static_cast<int>(summary.iterations.size());
    result.converged = summary.termination_type == ceres::CONVERGENCE;
    result.message = summary.message;
    result.final_cost = summary.final_cost;
  }
  stage->context().loss = nullptr;  // `loss` dies here; callers install their own
  return result;
}

}  // namespace

// ---------------------------------------------------------------------------------------

const char* FitLossName(FitLoss loss) {
  switch (loss) {
    case FitLoss::kNone:
      return "none";
    case FitLoss::kHuber:
      return "huber";
    case FitLoss::kCauchy:
      return "cauchy";
  }
  return "unknown";
}

bool FitModel::Validate(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why != nullptr) *why = w;
    return false;
  };
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(area_a_m2)) return fail("area_a_m2 must be > 0");
  if (!positive(dead_volume_a_m3)) return fail("dead_volume_a_m3 must be > 0");
  if (!positive(bulk_modulus_pa)) return fail("bulk_modulus_pa must be > 0");
  if (!positive(transition_dp_pa)) return fail("transition_dp_pa must be > 0");
  if (!std::isfinite(vapour_pressure_pa) || vapour_pressure_pa < 0.0) {
    return fail("vapour_pressure_pa must be >= 0");
  }
  if (supply_valves.empty() || tank_valves.empty()) return fail("both banks need valves");
  if (supply_valves.size() > 8 || tank_valves.size() > 8) return fail("at most 8 valves per bank");
  for (const auto* bank : {&supply_valves, &tank_valves}) {
    for (const FitValveInitial& v : *bank) {
      if (!positive(v.rating_lpm) || !positive(v.rating_dp_pa)) {
        return fail("valve ratings and rating dp must be > 0");
      }
      for (double t : {v.delay_on_s, v.transition_on_s, v.delay_off_s, v.transition_off_s}) {
        if (!std::isfinite(t) || t < 0.0) return fail("valve times must be >= 0");
      }
      if (!std::isfinite(v.leakage_m3s_per_pa) || v.leakage_m3s_per_pa < 0.0) {
        return fail("valve leakage must be >= 0");
      }
    }
  }
  if (model_actuator_line &&
      (!positive(actuator_line.diameter_m) || !positive(actuator_line.length_m) ||
       !positive(oil_density_kg_m3) || !positive(oil_viscosity_pa_s))) {
    return fail("actuator line and oil properties must be > 0");
  }
  return true;
}

bool FitOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why != nullptr) *why = w;
    return false;
  };
  if (!(loss_scale > 0.0) || !std::isfinite(loss_scale)) return fail("loss_scale must be > 0");
  if (derivative_order < 1 || derivative_order > 4 || derivative_half_width < derivative_order) {
    return fail("derivative_order must be 1..4 and derivative_half_width >= derivative_order");
  }
  if (input_order < 1 || input_order > 4 ||
      (input_half_width != 0 && input_half_width < input_order) ||
      (position_half_width != 0 && position_half_width < input_order) || input_half_width < 0 ||
      position_half_width < 0) {
    return fail(
        "input_order must be 1..4 and input_half_width, position_half_width 0 (no smoothing) or "
        ">= input_order");
  }
  if (hampel_half_width < 1 || hampel_half_width > 50)
    return fail("hampel_half_width must be 1..50");
  if (!(hampel_threshold > 0.0)) return fail("hampel_threshold must be > 0");
  if (!(window_s > 0.0) || !std::isfinite(window_s)) return fail("window_s must be > 0");
  if (!(max_stiffness_step > 0.0) || max_stiffness_step > 2.5) {
    return fail("max_stiffness_step must be in (0, 2.5] (RK4 stability)");
  }
  if (max_substeps < 1 || max_substeps > 255) return fail("max_substeps must be 1..255");
  if (!(max_delay_s > 0.0) || !(max_transition_s > 0.0) || !std::isfinite(max_delay_s) ||
      !std::isfinite(max_transition_s)) {
    return fail("max_delay_s and max_transition_s must be > 0");
  }
  if (max_iterations < 1 || equation_error_iterations < 1) {
    return fail("max_iterations and equation_error_iterations must be >= 1");
  }
  if (!(function_tolerance > 0.0) || function_tolerance >= 1.0) {
    return fail("function_tolerance must be in (0, 1)");
  }
  if (robust_passes < 1 || robust_passes > 10) return fail("robust_passes must be 1..10");
  if (num_threads < 1) return fail("num_threads must be >= 1");
  if (correlation_pairs < 0) return fail("correlation_pairs must be >= 0");
  return true;
}

FitModel FitModelFromConfig(const PlantParams& plant, const ValveBanksConfig& banks) {
  FitModel m;
  m.area_a_m2 = plant.geometry.area_a_m2;
  m.dead_volume_a_m3 = plant.geometry.dead_volume_a_m3;
  m.bulk_modulus_pa = plant.oil.bulk_modulus_pa;
  m.transition_dp_pa = plant.oil.orifice_transition_pa;
  m.vapour_pressure_pa = plant.oil.vapour_pressure_pa;
  m.model_actuator_line = true;
  m.actuator_line = plant.pipes.actuator_line;
  m.oil_density_kg_m3 = plant.oil.density_kg_m3;
  m.oil_viscosity_pa_s = plant.oil.viscosity_pa_s;
  auto convert = [](const ValveBankParams& bank, std::vector<FitValveInitial>* out) {
    for (const OnOffValveParams& v : bank.valves) {
      FitValveInitial f;
      f.rating_lpm = units::ToLpm(v.rating_m3s);
      f.rating_dp_pa = v.rating_dp_pa;
      f.delay_on_s = v.delay_on_s;
      f.transition_on_s = v.transition_on_s;
      f.delay_off_s = v.delay_off_s;
      f.transition_off_s = v.transition_off_s;
      f.smooth_ramp = v.ramp == ValveRamp::kSmooth;
      f.leakage_m3s_per_pa = v.leakage_m3s_per_pa;
      out->push_back(f);
    }
  };
  convert(banks.supply_bank, &m.supply_valves);
  convert(banks.tank_bank, &m.tank_valves);
  return m;
}

RigLogLayout RigLogLayoutOf(const FitModel& model) {
  return RigLogLayout{static_cast<int>(model.supply_valves.size()),
                      static_cast<int>(model.tank_valves.size()), false};
}

FitSummary FitValveBanks(const FitModel& model, const std::vector<RigLog>& logs,
                         const FitOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw InputError("fit options: " + why);
  if (!model.Validate(&why)) throw InputError("fit model: " + why);
  if (logs.empty()) throw InputError("fit: no rig log given");
  const RigLogLayout layout = RigLogLayoutOf(model);
  for (const RigLog& log : logs) {
    if (log.layout.proportional || log.cmd_supply.size() != model.supply_valves.size() ||
        log.cmd_tank.size() != model.tank_valves.size()) {
      throw InputError(log.file + ": rig log has " + std::to_string(log.cmd_supply.size()) + "+" +
                       std::to_string(log.cmd_tank.size()) +
                       " valve command columns, the configuration has a " +
                       std::to_string(layout.supply_valves) + "+" +
                       std::to_string(layout.tank_valves) + " bank");
    }
  }
  const ModelConstants mc = MakeConstants(model);
  const int n_valves = mc.valve_count;

  ParameterStore store;
  store.bulk = model.bulk_modulus_pa / kPaPerSolverBulk;
  store.dead_volume = model.dead_volume_a_m3 / kM3PerSolverVolume;
  store.dpt = model.transition_dp_pa / kPaPerSolverDpt;
  for (int v = 0; v < n_valves; ++v) {
    const FitValveInitial& iv =
        v < mc.supply_count ? model.supply_valves[static_cast<std::size_t>(v)]
                            : model.tank_valves[static_cast<std::size_t>(v - mc.supply_count)];
    store.rating.push_back({iv.rating_lpm});
    store.timing.push_back({iv.delay_on_s / kSPerSolverTime, iv.transition_on_s / kSPerSolverTime,
                            iv.delay_off_s / kSPerSolverTime,
                            iv.transition_off_s / kSPerSolverTime});
  }
  const ParameterStore initial = store;

  std::vector<PreparedLog> prepared;
  prepared.reserve(logs.size());
  FitSummary summary;
  for (const RigLog& log : logs) {
    prepared.push_back(Prepare(log, model, options));
    summary.samples_total += log.size();
  }
  const double settle_s = options.max_delay_s + options.max_transition_s + 1e-9;

  // Runs of usable samples, cut into segments of about `length` samples.
  auto make_segments = [&](std::size_t length, std::size_t min_length) {
    std::vector<Segment> segments;
    for (std::size_t li = 0; li < prepared.size(); ++li) {
      const PreparedLog& log = prepared[li];
      const std::size_t n = log.t.size();
      std::size_t i = 0;
      while (i < n) {
        while (i < n && !log.usable[i]) ++i;
        std::size_t j = i;
        while (j < n && log.usable[j]) ++j;
        // [i, j) usable run
        std::size_t a = i;
        while (a < j) {
          std::size_t b = std::min(j, a + length);
          if (j - b < min_length) b = j;  // do not leave a runt
          if (b - a >= min_length) {
            Segment s;
            s.log = &log;
            s.log_index = static_cast<int>(li);
            s.begin = a;
            s.end = b;
            s.tracks = TracksFor(log, log.t[a], log.t[b - 1], settle_s);
            segments.push_back(std::move(s));
          }
          a = b;
        }
        i = j;
      }
    }
    return segments;
  };

  // ---- Stage 1: equation error ----
  // Chunks of 5 ms: few valves act in each, so the Jets stay narrow.
  const std::vector<Segment>::size_type chunk_samples = 50;
  std::vector<Segment> chunks = make_segments(chunk_samples, 4);
  if (chunks.empty()) throw InputError("fit: the rig logs have no usable samples");
  StageResult stage_result;
  {
    StageProblem stage1(false, &chunks, &mc, &store, options, model);
    stage_result = SolveStage(
        &stage1, options,
        options.output_error ? options.equation_error_iterations : options.max_iterations,
        options.output_error ? 1 : options.robust_passes);
    const std::vector<double> r = stage1.RawResiduals();
    const std::vector<std::uint8_t> exists = stage1.ResidualExists();
    const double scale = RobustScale(r, exists);
    double sum = 0.0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (exists[i] && std::abs(r[i]) <= options.loss_scale * scale) {
        sum += r[i] * r[i];
        ++count;
      }
    }
    summary.equation_error_rms_m3s = count > 0 ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
  }

  // ---- Stage 2: output error ----
  std::vector<Segment> windows;
  std::unique_ptr<StageProblem> final_stage;
  std::vector<Segment>* final_segments = &chunks;
  if (options.output_error) {
    // Window length in samples from the median sample interval of the first log.
    const PreparedLog& first = prepared.front();
    std::vector<double> dts;
    for (std::size_t k = 1; k < first.t.size(); ++k) {
      const double d = first.t[k] - first.t[k - 1];
      if (std::isfinite(d)) dts.push_back(d);
    }
    const double dt = dts.empty() ? 1e-4 : MedianAbs(dts);
    const std::size_t length = std::max<std::size_t>(
        8, static_cast<std::size_t>(std::llround(options.window_s / std::max(dt, 1e-12))));
    windows = make_segments(length, std::min<std::size_t>(8, length));
    // Substeps from the stiffness of the chamber, lambda = |d(dp_A/dt)/dp_A|
    //   = B/V * (K_s g'(p_S - p_A) + K_t g'(p_A - p_T)),
    // with the edge conductances replayed at the stage-1 estimates, both with a margin for
    // what the refinement may still change, so that lambda*h <= max_stiffness_step.
    const double margin = 1.25;
    const double bulk_hi = margin * store.bulk * kPaPerSolverBulk;
    const double dpt = store.dpt * kPaPerSolverDpt;
    for (Segment& s : windows) {
      const PreparedLog& log = *s.log;
      std::array<ValveResponseReplay<double>, kMaxValves> replay;
      for (std::size_t j = 0; j < s.tracks.size(); ++j) {
        const ValveTrack& tr = s.tracks[j];
        const auto& tb = store.timing[static_cast<std::size_t>(tr.valve)];
        ValveTimes<double> times{tb[0] * kSPerSolverTime, tb[1] * kSPerSolverTime,
                                 tb[2] * kSPerSolverTime, tb[3] * kSPerSolverTime};
        replay[j].Start(tr.edges, tr.count, tr.initially_open, times,
                        mc.smooth_ramp[static_cast<std::size_t>(tr.valve)]);
      }
      auto lambda_at = [&](std::size_t i, double t) {
        double k_s = 0.0, k_t = 0.0;
        for (std::size_t j = 0; j < s.tracks.size(); ++j) {
          const int v = s.tracks[j].valve;
          const double k = margin * store.rating[static_cast<std::size_t>(v)][0] *
                           mc.k_per_lpm[static_cast<std::size_t>(v)] * replay[j].At(t);
          (mc.IsSupply(v) ? k_s : k_t) += k;
        }
        const double volume =
            ChamberVolume(model.dead_volume_a_m3, model.area_a_m2, std::max(log.y2[i], 0.0));
        const double g_s = OrificeGDerivative(log.ps2[i] - log.pa2[i], dpt);
        const double g_t = OrificeGDerivative(log.pa2[i] - log.pt2[i], dpt);
        const double lambda = bulk_hi / volume * (k_s * g_s + k_t * g_t);
        return std::isfinite(lambda) ? lambda : 0.0;
      };
      s.substeps.assign(s.end - s.begin - 1, 1);
      double lambda_prev = lambda_at(s.begin, log.t[s.begin]);
      for (std::size_t i = s.begin; i + 1 < s.end; ++i) {
        const double lambda_next = lambda_at(i + 1, log.t[i + 1]);
        const double h = log.t[i + 1] - log.t[i];
        const double n =
            std::ceil(std::max(lambda_prev, lambda_next) * h / options.max_stiffness_step);
        s.substeps[i - s.begin] =
            static_cast<std::uint8_t>(std::clamp(static_cast<int>(n), 1, options.max_substeps));
        lambda_prev = lambda_next;
      }
      s.p_a0 = std::isfinite(log.pa2[s.begin]) ? log.pa2[s.begin] : log.pa_meas[s.begin];
    }
    final_stage = std::make_unique<StageProblem>(true, &windows, &mc, &store, options, model);
    final_segments = &windows;
    const StageResult r2 =
        SolveStage(final_stage.get(), options, options.max_iterations, options.robust_passes);
    stage_result.iterations += r2.iterations;
    stage_result.converged = r2.converged;
    stage_result.message = r2.message;
    summary.final_stage = "output_error";
    summary.residual_unit = "Pa";
  } else {
    final_stage = std::make_unique<StageProblem>(false, &chunks, &mc, &store, options, model);
    summary.final_stage = "equation_error";
    summary.residual_unit = "m^3/s";
  }

  // ---- Residual statistics, discounted samples ----
  const bool output_error = options.output_error;
  const std::vector<double> raw = final_stage->RawResiduals();
  const std::vector<std::uint8_t> exists = final_stage->ResidualExists();
  const double scale = RobustScale(raw, exists);
  summary.robust_scale = scale;
  std::vector<std::vector<std::uint8_t>> discounted(prepared.size());
  for (std::size_t li = 0; li < prepared.size(); ++li) {
    const PreparedLog& log = prepared[li];
    discounted[li].assign(log.t.size(), 0);
    for (std::size_t k = 0; k < log.t.size(); ++k) {
      if (!log.usable[k]) {
        discounted[li][k] = 1;
        ++summary.samples_unusable;
      } else if (log.input_glitch[k] || (!output_error && log.pa_glitch[k])) {
        discounted[li][k] = 1;
        ++summary.input_glitches;
      }
    }
  }
  double sum_sq = 0.0;
  std::size_t rms_count = 0;
  ResidualSamples rows;  // every residual row, in problem order
  std::vector<double> log_sum_sq(prepared.size(), 0.0);
  std::vector<std::size_t> log_count(prepared.size(), 0);
  summary.logs.resize(prepared.size());
  {
    std::size_t idx = 0;
    for (const Segment& s : *final_segments) {
      const std::size_t first = output_error ? s.begin + 1 : s.begin;
      for (std::size_t i = first; i < s.end; ++i, ++idx) {
        rows.log_index.push_back(s.log_index);
        rows.time_s.push_back(s.log->t[i]);
        rows.residual.push_back(raw[idx]);
        rows.counted.push_back(0);
        if (!exists[idx]) continue;
        ++summary.samples_used;
        ++summary.logs[static_cast<std::size_t>(s.log_index)].samples_used;
        const double r = raw[idx];
        std::uint8_t& d = discounted[static_cast<std::size_t>(s.log_index)][i];
        if (std::abs(r) > options.loss_scale * scale) {
          if (!d) ++summary.residual_outliers;
          d = 1;
        } else if (!d) {
          sum_sq += r * r;
          ++rms_count;
          rows.counted.back() = 1;
          log_sum_sq[static_cast<std::size_t>(s.log_index)] += r * r;
          ++log_count[static_cast<std::size_t>(s.log_index)];
        }
        if (options.keep_residual_trace) {
          const PreparedLog& log = *s.log;
          summary.trace.time_s.push_back(log.t[i]);
          summary.trace.log_index.push_back(s.log_index);
          if (output_error) {
            summary.trace.measured_pa.push_back(log.pa_meas[i]);
            summary.trace.fitted_pa.push_back(log.pa_meas[i] + r);
          } else {
            summary.trace.measured_pa.push_back(log.pa1[i]);
            summary.trace.fitted_pa.push_back(kNaN);
          }
          summary.trace.residual.push_back(r);
        }
      }
    }
  }
  for (const auto& d : discounted) {
    for (std::uint8_t x : d) summary.samples_discounted += x;
  }
  summary.residual_rms = rms_count > 0 ? std::sqrt(sum_sq / static_cast<double>(rms_count)) : 0.0;

  // ---- Noise floor, model mismatch ----
  {
    std::vector<double> floors;
    for (std::size_t li = 0; li < prepared.size(); ++li) {
      FitLogStatistics& ls = summary.logs[li];
      ls.residual_rms =
          log_count[li] > 0 ? std::sqrt(log_sum_sq[li] / static_cast<double>(log_count[li])) : 0.0;
      ls.noise_floor_pa = prepared[li].noise_floor_pa;
      ls.quiet_samples = prepared[li].quiet_samples;
      floors.push_back(ls.noise_floor_pa);
    }
    std::nth_element(floors.begin(),
                     floors.begin() + static_cast<std::ptrdiff_t>(floors.size() / 2), floors.end());
    summary.noise_floor_pa = floors[floors.size() / 2];
    if (output_error && summary.noise_floor_pa > 0.0) {
      summary.residual_to_noise = summary.residual_rms / summary.noise_floor_pa;
      summary.model_mismatch = summary.residual_to_noise > options.mismatch_ratio;
    }
    summary.largest_residual_windows =
        LargestResidualWindows(rows, options.residual_window_s, options.mismatch_windows);
  }

  // ---- Covariance of the fitted parameters (robust objective at the solution) ----
  struct Entry {
    std::string name, unit;
    double* block;
    int index;
    double display_factor;  // solver unit -> display unit
    double initial;
  };
  std::vector<Entry> entries;
  ceres::Problem& problem = final_stage->problem();
  auto fitted = [&](double* block) {
    return problem.HasParameterBlock(block) && !problem.IsParameterBlockConstant(block);
  };
  for (int v = 0; v < n_valves; ++v) {
    const std::string name = ValveName(mc, v);
    entries.push_back(
        {"rating_" + name, "L/min", store.rating[v].data(), 0, 1.0, initial.rating[v][0]});
    static const char* kTimeNames[4] = {"delay_on_", "transition_on_", "delay_off_",
                                        "transition_off_"};
    for (int q = 0; q < 4; ++q) {
      entries.push_back(
          {kTimeNames[q] + name, "ms", store.timing[v].data(), q, 1.0, initial.timing[v][q]});
    }
  }
  entries.push_back({"bulk_modulus", "MPa", &store.bulk, 0, 1.0, initial.bulk});
  entries.push_back({"dead_volume_a", "cm^3", &store.dead_volume, 0, 1.0, initial.dead_volume});
  entries.push_back({"transition_dp", "MPa", &store.dpt, 0, 1.0, initial.dpt});

  std::vector<double*> cov_blocks;
  for (const Entry& e : entries) {
    if (fitted(e.block) &&
        std::find(cov_blocks.begin(), cov_blocks.end(), e.block) == cov_blocks.end()) {
      cov_blocks.push_back(e.block);
    }
  }
  std::vector<double> sigma(entries.size(), kNaN);
  std::vector<double> sigma_sandwich(entries.size(), kNaN);
  if (options.compute_covariance && !cov_blocks.empty() && scale > 0.0) {
    std::unique_ptr<ceres::LossFunction> loss = MakeLoss(options.loss, options.loss_scale);
    final_stage->context().scale = scale;
    final_stage->context().loss = loss.get();
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;
    co.num_threads = options.num_threads;
    ceres::Covariance covariance(co);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (std::size_t a = 0; a < cov_blocks.size(); ++a) {
      for (std::size_t b = a; b < cov_blocks.size(); ++b)
        pairs.emplace_back(cov_blocks[a], cov_blocks[b]);
    }
    if (covariance.Compute(pairs, &problem)) {
      // Offsets of each block in the full matrix.
      std::vector<int> offset(cov_blocks.size());
      int total = 0;
      for (std::size_t a = 0; a < cov_blocks.size(); ++a) {
        offset[a] = total;
        total += problem.ParameterBlockSize(cov_blocks[a]);
      }
      std::vector<const double*> const_blocks(cov_blocks.begin(), cov_blocks.end());
      std::vector<double> c(static_cast<std::size_t>(total) * total);
      covariance.GetCovarianceMatrix(const_blocks, c.data());
      // Scale by the residual variance of the robust objective (reduced chi-square).
      double cost = 0.0;
      problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
      const double dof = static_cast<double>(summary.samples_used) - total;
      const double s2 = dof > 0 ? 2.0 * cost / dof : 1.0;
      std::vector<int> position(entries.size(), -1);
      for (std::size_t e = 0; e < entries.size(); ++e) {
        auto it = std::find(cov_blocks.begin(), cov_blocks.end(), entries[e].block);
        if (it == cov_blocks.end()) continue;
        position[e] = offset[static_cast<std::size_t>(it - cov_blocks.begin())] + entries[e].index;
        const double var = c[static_cast<std::size_t>(position[e]) * total + position[e]] * s2;
        sigma[e] = var >= 0.0 ? std::sqrt(var) : kNaN;
      }
      for (std::size_t a = 0; a < entries.size(); ++a) {
        for (std::size_t b = a + 1; b < entries.size(); ++b) {
          if (position[a] < 0 || position[b] < 0) continue;
          const double caa = c[static_cast<std::size_t>(position[a]) * total + position[a]];
          const double cbb = c[static_cast<std::size_t>(position[b]) * total + position[b]];
          const double cab = c[static_cast<std::size_t>(position[a]) * total + position[b]];
          if (caa > 0.0 && cbb > 0.0) {
            summary.correlations.push_back(
                {entries[a].name, entries[b].name, cab / std::sqrt(caa * cbb)});
          }
        }
      }
      std::sort(summary.correlations.begin(), summary.correlations.end(),
                [](const CorrelatedPair& x, const CorrelatedPair& y) {
                  return std::abs(x.correlation) > std::abs(y.correlation);
                });
      if (summary.correlations.size() > static_cast<std::size_t>(options.correlation_pairs)) {
        summary.correlations.resize(static_cast<std::size_t>(options.correlation_pairs));
      }
    }
    // HAC (Newey-West) sandwich with the same robust weighting.
    {
      ceres::Problem::EvaluateOptions eo;
      eo.residual_blocks = final_stage->ids();
      eo.parameter_blocks = cov_blocks;
      double cost = 0.0;
      std::vector<double> psi;
      ceres::CRSMatrix jacobian;
      problem.Evaluate(eo, &cost, &psi, nullptr, &jacobian);
      // Rows without a sample have psi = 0 and a zero Jacobian row; they keep the lag spacing.
      const std::vector<int>& series = rows.log_index;
      const Eigen::MatrixXd sandwich =
          HacCovariance(jacobian, psi, series, options.hac_bandwidth, &summary.hac_bandwidth);
      std::vector<int> offset(cov_blocks.size());
      int total = 0;
      for (std::size_t a = 0; a < cov_blocks.size(); ++a) {
        offset[a] = total;
        total += problem.ParameterBlockSize(cov_blocks[a]);
      }
      if (sandwich.rows() == total) {
        for (std::size_t e = 0; e < entries.size(); ++e) {
          auto it = std::find(cov_blocks.begin(), cov_blocks.end(), entries[e].block);
          if (it == cov_blocks.end()) continue;
          const int pos =
              offset[static_cast<std::size_t>(it - cov_blocks.begin())] + entries[e].index;
          const double var = sandwich(pos, pos);
          sigma_sandwich[e] = var >= 0.0 ? std::sqrt(var) : kNaN;
        }
      }
    }
    final_stage->context().loss = nullptr;
  }

  // ---- Summary ----
  for (std::size_t e = 0; e < entries.size(); ++e) {
    FitParameter p;
    p.name = entries[e].name;
    p.unit = entries[e].unit;
    p.estimate = entries[e].block[entries[e].index];
    p.sigma = sigma[e];
    p.sigma_sandwich = sigma_sandwich[e];
    p.initial = entries[e].initial;
    p.fitted = fitted(entries[e].block);
    summary.parameters.push_back(p);
  }
  for (int v = 0; v < n_valves; ++v) {
    FitValveEstimate ve;
    ve.edge = mc.IsSupply(v) ? 'P' : 'T';
    ve.index = mc.IsSupply(v) ? v + 1 : v - mc.supply_count + 1;
    ve.rating_lpm = store.rating[v][0];
    const std::size_t base = static_cast<std::size_t>(v) * 5;
    ve.rating_lpm_sigma = sigma[base];
    ve.rating_lpm_sigma_sandwich = sigma_sandwich[base];
    ve.rating_dp_pa =
        v < mc.supply_count
            ? model.supply_valves[static_cast<std::size_t>(v)].rating_dp_pa
            : model.tank_valves[static_cast<std::size_t>(v - mc.supply_count)].rating_dp_pa;
    ve.delay_on_s = store.timing[v][0] * kSPerSolverTime;
    ve.transition_on_s = store.timing[v][1] * kSPerSolverTime;
    ve.delay_off_s = store.timing[v][2] * kSPerSolverTime;
    ve.transition_off_s = store.timing[v][3] * kSPerSolverTime;
    ve.delay_on_s_sigma = sigma[base + 1] * kSPerSolverTime;
    ve.transition_on_s_sigma = sigma[base + 2] * kSPerSolverTime;
    ve.delay_off_s_sigma = sigma[base + 3] * kSPerSolverTime;
    ve.transition_off_s_sigma = sigma[base + 4] * kSPerSolverTime;
    summary.valves.push_back(ve);
  }
  const std::size_t g = static_cast<std::size_t>(n_valves) * 5;
  summary.bulk_modulus_pa = store.bulk * kPaPerSolverBulk;
  summary.bulk_modulus_pa_sigma = sigma[g] * kPaPerSolverBulk;
  summary.bulk_modulus_pa_sigma_sandwich = sigma_sandwich[g] * kPaPerSolverBulk;
  summary.dead_volume_a_m3 = store.dead_volume * kM3PerSolverVolume;
  summary.dead_volume_a_m3_sigma = sigma[g + 1] * kM3PerSolverVolume;
  summary.transition_dp_pa = store.dpt * kPaPerSolverDpt;
  summary.transition_dp_pa_sigma = sigma[g + 2] * kPaPerSolverDpt;
  summary.iterations = stage_result.iterations;
  summary.converged = stage_result.converged;
  summary.solver_message = stage_result.message;
  summary.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return summary;
}

}  // namespace digihyd
