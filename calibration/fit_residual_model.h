#pragma once
// The residual model of the valve-bank fit (calibration/valve_fit.h), internal to the fit.
// Every element is the plant's or the valve bank's own, templated on the scalar so that Ceres
// Jets run through them:
//
//   dp_A/dt = B / (V_A0 + A_A*y) * (Q_in - Q_out - A_A*v)            plant/chamber.h
//   Q_edge = K_edge g(dp_o) with the actuator line in series          plant/hydraulic_elements.h
//   K_edge = sum_i K_i x_i(t), leakage sum_i L_i (1 - x_i(t))           valvebank/valve_bank.h
//   x_i(t) from the recorded commands                                 valvebank/valve_switching.h
//   one RK4 step                                                      plant/rk4_step.h
//
// Stage 1 (equation error) per sample: r_k = V(y_k)/B * dp_A/dt + A_A v - Q_in + Q_out [m^3/s].
// Stage 2 (output error): p_A re-simulated over a window from the measured inputs, residual
// p_A,sim - p_A,meas [Pa] at every sample after the first.

#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <type_traits>
#include <vector>

#include <ceres/ceres.h>

#include "calibration/log_conditioning.h"
#include "calibration/valve_fit.h"
#include "calibration/valve_response_model.h"
#include "core/orifice.h"
#include "plant/chamber.h"
#include "plant/hydraulic_elements.h"
#include "plant/rk4_step.h"
#include "plant/scalar.h"

namespace digihyd::fit {

using internal::Value;

// Parameter units inside the solver (well scaled, O(1..1000)).
inline constexpr double kPaPerSolverBulk = 1e6;     // bulk modulus in MPa
inline constexpr double kM3PerSolverVolume = 1e-6;  // dead volume in cm^3
inline constexpr double kPaPerSolverDpt = 1e6;      // dp_t in MPa
inline constexpr double kSPerSolverTime = 1e-3;     // switching times (and sensor lag) in ms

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
  bool cubic_position = false;                // stage 2: y cubic between samples (SampleCubic)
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

ModelConstants MakeConstants(const FitModel& m);
// "p1", "t2", ...: the valve's name in parameter names.
std::string ValveName(const ModelConstants& mc, int v);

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

// A run of samples [begin, end) of one log with the valves that act in it.
struct Segment {
  const PreparedLog* log = nullptr;
  int log_index = 0;
  std::size_t begin = 0, end = 0;
  std::vector<ValveTrack> tracks;
  std::vector<std::uint8_t> substeps;  // RK4 substeps per sample interval (stage 2)
  double p_a0 = 0.0;     // window start p_A from the smoothed measurement (or its initial value)
  int start_block = -1;  // stage 2 with a free window start: index of its block, else -1
  // Parameter-block layout: 4 globals (B, V_A0, dp_t, sensor lag), then per track the rating and
  // (if it has edges) timing.
  std::vector<int> rating_block;  // index into the parameter pointer list, per track
  std::vector<int> timing_block;  // -1 when the track has no edges
  std::size_t bulk_index = 0;     // the bulk modulus of this segment (ParameterStore::bulk)
};

// Storage of every parameter in solver units.
struct ParameterStore {
  std::vector<double> bulk;                   // MPa: one per log, or one shared
  double dead_volume = 0.0;                   // cm^3
  double dpt = 0.0;                           // MPa
  double sensor_lag = 0.0;                    // ms: p_A sensor lag (0: an ideal sensor)
  std::vector<std::array<double, 1>> rating;  // L/min
  std::vector<std::array<double, 4>>
      timing;                        // ms: delay_on, transition_on, delay_off, transition_off
  std::vector<double> window_start;  // MPa: p_A at each stage-2 window start (fit_window_start)
};

template <typename T>
void ReadTimes(const T* block, ValveTimes<T>* times) {
  times->delay_on = block[0] * kSPerSolverTime;
  times->transition_on = block[1] * kSPerSolverTime;
  times->delay_off = block[2] * kSPerSolverTime;
  times->transition_off = block[3] * kSPerSolverTime;
}

inline constexpr int kMaxValves = 2 * 8;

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
inline constexpr int kGlobalBlocks = 4;

template <typename T>
void UnpackSegmentParameters(T const* const* p, const Segment& s, const ModelConstants& mc, T* bulk,
                             T* dead_volume, T* dpt,
                             std::array<ValveResponseReplay<T>, kMaxValves>* replay,
                             std::array<T, kMaxValves>* k) {
  *bulk = p[0][0] * kPaPerSolverBulk;
  *dead_volume = p[1][0] * kM3PerSolverVolume;
  *dpt = p[2][0] * kPaPerSolverDpt;  // p[3]: the sensor lag, read by the output error only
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

// A sampled input between samples i and i+1 at the fraction f of the interval: cubic Hermite
// with three-point slopes at both samples (exact for a quadratic, error O(h^3) for a smooth
// signal where linear interpolation leaves O(h^2)), or linear (cubic = false; at an end
// without a neighbour the slope is the secant's). Used for the position; for p_S and p_T the cubic
// changed nothing measurable (the largest tank valve's bias stayed -0.148 %), so they stay linear.
struct SampleCubic {
  double p0 = 0.0, p1 = 0.0, m0 = 0.0, m1 = 0.0;  // values; slopes times the interval
  static SampleCubic Between(const std::vector<double>& t, const std::vector<double>& x,
                             std::size_t i, bool cubic) {
    SampleCubic c;
    c.p0 = x[i];
    c.p1 = x[i + 1];
    const double secant = c.p1 - c.p0;
    c.m0 = c.m1 = secant;
    if (!cubic) return c;
    const double h = t[i + 1] - t[i];
    // Three-point slope at a sample, exact for a quadratic on an irregular grid:
    // x'(t_k) = (a^2 (x_{k+1} - x_k) + b^2 (x_k - x_{k-1})) / (a b (a + b)),
    // a = t_k - t_{k-1}, b = t_{k+1} - t_k.
    auto slope = [&](std::size_t k) {
      const double a = t[k] - t[k - 1], b = t[k + 1] - t[k];
      return (a * a * (x[k + 1] - x[k]) + b * b * (x[k] - x[k - 1])) / (a * b * (a + b));
    };
    if (i > 0 && std::isfinite(x[i - 1]) && std::isfinite(t[i - 1])) c.m0 = slope(i) * h;
    if (i + 2 < x.size() && std::isfinite(x[i + 2]) && std::isfinite(t[i + 2])) {
      c.m1 = slope(i + 1) * h;
    }
    return c;
  }
  double At(double f) const {
    const double f2 = f * f, f3 = f2 * f;
    return (2 * f3 - 3 * f2 + 1) * p0 + (f3 - 2 * f2 + f) * m0 + (-2 * f3 + 3 * f2) * p1 +
           (f3 - f2) * m1;
  }
  // d/df of At (divide by the interval for the time derivative).
  double SlopeAt(double f) const {
    const double f2 = f * f;
    return (6 * f2 - 6 * f) * p0 + (3 * f2 - 4 * f + 1) * m0 + (-6 * f2 + 6 * f) * p1 +
           (3 * f2 - 2 * f) * m1;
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
    // The window start: a nuisance parameter of its own (multiple shooting), or the smoothed
    // measurement. Fixed at the measurement, the start's noise is one offset shared by every
    // residual of the window (for a locked chamber it never decays), which the parameters absorb.
    T pressure = s.start_block >= 0 ? T(p[s.start_block][0] * kPaPerSolverBulk) : T(s.p_a0);
    // The p_A sensor's lag tau: for signals slow against tau a first-order lag is a delay, so the
    // sample at t_k+1 reads p_A(t_k+1 - tau), linear between the simulated samples. Linear in tau
    // (no singularity at 0, an ideal sensor is an interior point), |tau| below a sample interval.
    const T tau = p[3][0] * kSPerSolverTime;
    EdgeConductances<T> edges;
    double t_edges = log.t[s.begin];
    EvaluateEdges(t_edges, s, mc, &replay, k, &edges);
    for (std::size_t i = s.begin; i + 1 < s.end; ++i) {
      const double t0 = log.t[i];
      const double dt = log.t[i + 1] - t0;
      const SampleCubic ps = SampleCubic::Between(log.t, log.ps2, i, false);  // linear
      const SampleCubic pt = SampleCubic::Between(log.t, log.pt2, i, false);
      // Position: piecewise linear (constant velocity, integrates to the measured y exactly) or
      // cubic with the options' cubic inputs; both pass through the measured samples.
      const SampleCubic yc = SampleCubic::Between(log.t, log.y2, i, context->cubic_position);
      const int substeps = s.substeps[i - s.begin];
      const double h = dt / substeps;
      // Edge conductances at the RK4 stage times (t, t + h/2 twice, t + h), each evaluated once
      // and in non-decreasing time as the replay needs; a step's end is the next one's start.
      auto edges_at = [&](double t) -> const EdgeConductances<T>& {
        if (t > t_edges) {
          EvaluateEdges(t, s, mc, &replay, k, &edges);
          t_edges = t;
        }
        return edges;
      };
      auto rate = [&](double t, const T& p_a) {
        const EdgeConductances<T>& e = edges_at(t);
        const double f = (t - t0) / dt;
        const T p_f = Value(p_a) < p_min ? T(p_min) : p_a;
        const T q_net = NetInflow(e, p_f, ps.At(f), pt.At(f), dpt, mc);
        T r = ChamberPressureRate(bulk, dead_volume, T(mc.area_m2), T(yc.At(f)),
                                  T(yc.SlopeAt(f) / dt), q_net);
        if (Value(p_a) <= p_min && Value(r) < 0.0) r = T(0.0);  // cavitation floor
        return r;
      };
      const T p_sample = pressure;
      for (int sub = 0; sub < substeps; ++sub) {
        pressure = Rk4Step(t0 + sub * h, h, pressure, rate);  // plant/rk4_step.h
        if (Value(pressure) < p_min) pressure = T(p_min);
      }
      const T sensor = pressure - (tau / dt) * (pressure - p_sample);
      const double measured = log.pa_meas[i + 1];
      T& out = residuals[i - s.begin];
      if (!std::isfinite(measured)) {
        out = T(0.0);
      } else {
        out = RobustResidual(T((sensor - measured) * inv_scale), context->loss);
      }
    }
    return true;
  }
};

// Runs of usable samples of every log, cut into segments of about `length` samples (no runt
// shorter than `min_length`), with the valves that act in each. bulk_index: the log's own B
// (per_log_bulk) or the shared one.
std::vector<Segment> MakeSegments(const std::vector<PreparedLog>& logs, std::size_t length,
                                  std::size_t min_length, double settle_s, bool per_log_bulk);

// RK4 substeps per sample interval of each stage-2 window from the stiffness of the chamber at
// the current estimates (store), and the window start pressures.
void AssignSubsteps(const ModelConstants& mc, const FitModel& model, const ParameterStore& store,
                    const FitOptions& o, std::vector<Segment>* windows);

}  // namespace digihyd::fit
