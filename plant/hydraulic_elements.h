#pragma once
// Lumped hydraulic elements of the plant (ehva-model.md §3), templated on the scalar so that
// Ceres Jets run through them. No allocation; iterative solves use a fixed iteration count.
//
// Pipe (Darcy-Weisbach):  dp = lambda(Re, rr) * (L/D) * rho*Q*|Q| / (2*A^2),
//                         Re = rho*|Q|*D / (mu*A).
// Written as dp = phi(Re) * mu*L/(2*A*D^2) * Q with phi = lambda*Re, which is smooth through
// Q = 0 (phi = 64 in laminar flow: dp = 32*mu*L*v/D^2, Hagen-Poiseuille).
//   lambda = 64/Re                                     Re <= 2300
//   lambda = Haaland: 1/sqrt(lambda) = -1.8 log10((rr/3.7)^1.11 + 6.9/Re)   Re >= 4000
//   in between: phi = (1-s)*64 + s*Re*lambda_Haaland, s = smoothstep((Re-2300)/1700), so phi
//   and lambda are C1 across the transition and dp(Q) stays monotone.
//
// Series orifice + pipe (control edge + control-valve-to-actuator line): the branch pressure
// drop splits into dp_o over the orifice and dp_p over the pipe,
//   dp_total = dp_o + dp_pipe(Q),  Q = K*g(dp_o)        (core/orifice.h)
// solved for dp_o by Newton from the closed-form split of a square-root orifice and a laminar
// pipe, a fixed maximum of iterations with an exit once the residual is at rounding level.

#include <cmath>
#include <type_traits>

#include "core/orifice.h"
#include "plant/plant_params.h"
#include "plant/scalar.h"

namespace digihyd {

inline constexpr double kLaminarReynolds = 2300.0;
inline constexpr double kTurbulentReynolds = 4000.0;

// Constants of one pipe, precomputed at construction.
struct PipeConstants {
  double area_m2 = 0.0;
  double volume_m3 = 0.0;
  double reynolds_per_flow = 0.0;       // Re / |Q| = rho*D/(mu*A)  [s/m^3]
  double laminar_coefficient = 0.0;     // mu*L/(2*A*D^2): dp = phi * this * Q  [Pa s/m^3]
  double haaland_roughness_term = 0.0;  // (rr/3.7)^1.11
  // Lower bound of lambda for Re < 3e5 in a hydraulically smooth pipe, used for the starting
  // point of the inverse solve (see PipeFlowFromDrop).
  double turbulent_coefficient_min = 0.0;  // 0.015*(L/D)*rho/(2A^2)

  static PipeConstants From(const PipeParams& pipe, const OilParams& oil);
};

// Friction factor lambda(Re) (Darcy) and phi(Re) = lambda*Re with d(phi)/d(Re).
template <typename T>
T FrictionPhi(const T& re, double haaland_roughness_term, T* dphi_dre) {
  using std::log10;
  if (internal::Value(re) <= kLaminarReynolds) {
    *dphi_dre = T(0.0);
    return T(64.0);
  }
  // Haaland and its derivative.
  const double ln10 = 2.302585092994046;
  const T arg = haaland_roughness_term + 6.9 / re;
  const T lg = log10(arg);
  const T lambda_t = 1.0 / (3.24 * lg * lg);  // 1.8^2 = 3.24
  const T dlg_dre = (-6.9 / (re * re)) / (arg * ln10);
  const T dlambda_dre = -2.0 * lambda_t / lg * dlg_dre;
  const T phi_t = re * lambda_t;
  const T dphi_t = lambda_t + re * dlambda_dre;
  if (internal::Value(re) >= kTurbulentReynolds) {
    *dphi_dre = dphi_t;
    return phi_t;
  }
  const double width = kTurbulentReynolds - kLaminarReynolds;
  const T u = (re - kLaminarReynolds) / width;
  const T s = u * u * (3.0 - 2.0 * u);
  const T ds_dre = 6.0 * u * (1.0 - u) / width;
  *dphi_dre = ds_dre * (phi_t - 64.0) + s * dphi_t;
  return (1.0 - s) * 64.0 + s * phi_t;
}

// Darcy friction factor lambda(Re) (for reports and tests). Re > 0.
template <typename T>
T DarcyFrictionFactor(const T& re, double relative_roughness) {
  using std::pow;
  T dphi;
  return FrictionPhi(re, pow(relative_roughness / 3.7, 1.11), &dphi) / re;
}

// Pressure drop over the pipe at flow q (sign follows q) and its slope d(dp)/dq > 0.
template <typename T>
T PipePressureDrop(const PipeConstants& c, const T& q, T* slope) {
  const T re = c.reynolds_per_flow * internal::Abs(q);
  T dphi;
  const T phi = FrictionPhi(re, c.haaland_roughness_term, &dphi);
  // d/dq [phi(Re(q)) * q] = phi + q * dphi/dRe * dRe/dq = phi + Re * dphi/dRe
  *slope = c.laminar_coefficient * (phi + re * dphi);
  return c.laminar_coefficient * phi * q;
}

// Flow through the pipe for a given pressure drop (inverse of PipePressureDrop). Laminar flow
// (Re <= 2300 at the Hagen-Poiseuille flow) is returned directly; otherwise Newton from
// the smaller of the laminar and the lowest-friction turbulent estimate: both overestimate
// |q|, dp(q) is convex in |q|, so the iteration approaches the root monotonically from above.
template <typename T>
T PipeFlowFromDrop(const PipeConstants& c, const T& dp, int iterations = 6) {
  using std::sqrt;
  const double sign = internal::Sign(dp);
  if (sign == 0.0) return dp / (64.0 * c.laminar_coefficient);
  const T abs_dp = dp * sign;
  const T q_laminar = abs_dp / (64.0 * c.laminar_coefficient);
  // Laminar at the laminar estimate: Hagen-Poiseuille is the exact inverse (value and Jet part).
  if (c.reynolds_per_flow * internal::Value(q_laminar) <= kLaminarReynolds) return q_laminar * sign;
  const T q_turbulent = sqrt(abs_dp / c.turbulent_coefficient_min);
  T q = internal::Value(q_laminar) < internal::Value(q_turbulent) ? q_laminar : q_turbulent;
  for (int i = 0; i < iterations; ++i) {
    T slope;
    const T r = PipePressureDrop(c, q, &slope) - abs_dp;
    q = q - r / slope;
    // Converged to rounding: further iterations change nothing (value or Jet part).
    if (std::abs(internal::Value(r)) <= 1e-13 * internal::Value(abs_dp)) break;
  }
  return q * sign;
}

// Result of a series orifice + pipe branch.
template <typename T>
struct SeriesFlow {
  T q;           // flow, positive from the upstream side of dp_total
  T dp_orifice;  // drop across the orifice (the control edge)
  T dp_pipe;     // drop across the pipe = dp_total - dp_orifice (exact split for energies)
};

// g(dp) and g'(dp) of the orifice law (core/orifice.h) sharing s = dp^2 + dp_t^2 and s^(1/4):
// the same values as OrificeG and OrificeGDerivative at half the square roots.
template <typename T>
T OrificeGWithDerivative(const T& dp, const T& dp_t, T* dg_ddp) {
  using std::sqrt;
  const T s = dp * dp + dp_t * dp_t;
  const T q = sqrt(sqrt(s));
  *dg_ddp = (s - T(0.5) * dp * dp) / (s * q);
  return dp / q;
}

// Flow through orifice (conductance k_open = K*x >= 0) and pipe in series under dp_total.
// The loss split dp_orifice*q + dp_pipe*q equals dp_total*q exactly, whatever the residual of
// the fixed Newton iterations.
//
// Start: the exact split for a square-root orifice (dp_t = 0) and a laminar pipe (dp = R*q,
// R = 64*mu*L/(2*A*D^2)): q^2 + K^2 R q - K^2 dp_total = 0. Away from the orifice transition
// and in laminar flow (the actuator line mostly is) it is already close; Newton corrects the
// rest. Exit with doubles: Newton's error after a step of size d is about
// |f''/(2 f')| d^2 <= (pipe share / |dp_total|) d^2 / 8 (the curvature comes from the pipe
// term only), so a step with (pipe share) (d/dp_total)^2 <= 1e-15 leaves the residual at
// rounding level and is taken as the last one, without another evaluation to confirm it (the
// flow then follows the step to first order, exact to rounding as well).
// Jets keep iterating to a residual at rounding and then take one more Newton step, so their
// derivative parts are those of the converged solution (implicit function theorem).
template <typename T>
SeriesFlow<T> SolveSeriesOrificePipe(const T& k_open, const T& dp_total, double dp_t,
                                     const PipeConstants& pipe, int iterations = 8) {
  using std::sqrt;
  constexpr bool kPlainDouble = std::is_arithmetic_v<T>;
  SeriesFlow<T> out;
  const T dpt(dp_t);
  if (internal::Value(k_open) <= 0.0) {
    // Closed edge: no flow, the whole drop is over the orifice. Q = K*g keeps dQ/dK for Jets.
    if constexpr (kPlainDouble) {
      out.q = 0.0;
    } else {
      out.q = k_open * OrificeG(dp_total, dpt);
    }
    out.dp_orifice = dp_total;
    out.dp_pipe = T(0.0);
    return out;
  }
  const double total = internal::Value(dp_total);
  const double abs_total = std::abs(total);
  if (abs_total == 0.0) {
    out.q = k_open * OrificeG(dp_total, dpt);
    out.dp_orifice = dp_total;
    out.dp_pipe = T(0.0);
    return out;
  }
  const double sign = total > 0.0 ? 1.0 : -1.0;
  const T abs_dp = sign * dp_total;
  const double r_laminar = 64.0 * pipe.laminar_coefficient;
  const T k2 = k_open * k_open;
  const T a = k2 * r_laminar;
  const T q_start = 2.0 * k2 * abs_dp / (a + sqrt(a * a + 4.0 * k2 * abs_dp));
  T dp_o = sign * (abs_dp - r_laminar * q_start);
  for (int i = 0; i < iterations; ++i) {
    T dg;
    const T q = k_open * OrificeGWithDerivative(dp_o, dpt, &dg);
    T pipe_slope;
    const T dp_p = PipePressureDrop(pipe, q, &pipe_slope);
    const T r = dp_o + dp_p - dp_total;
    const T step = r / (1.0 + pipe_slope * k_open * dg);
    dp_o = dp_o - step;
    if constexpr (kPlainDouble) {
      const double d = step / abs_total;
      const double pipe_share = std::abs(total - dp_o) / abs_total;
      if (pipe_share * d * d <= 1e-15) {
        // Last step. For a small one the flow follows to first order (the second-order term is
        // about q d^2/8, below rounding for d^2 <= 1e-16), saving another evaluation of g.
        out.q = d * d <= 1e-16 ? q - k_open * dg * step : k_open * OrificeG(dp_o, dpt);
        out.dp_orifice = dp_o;
        out.dp_pipe = dp_total - dp_o;
        return out;
      }
    } else {
      if (std::abs(internal::Value(r)) <= 1e-13 * abs_total) break;
    }
    // The root lies between 0 and dp_total (both drops have the sign of the flow).
    if (total >= 0.0) {
      if (internal::Value(dp_o) < 0.0) dp_o = T(0.0);
      if (internal::Value(dp_o) > total) dp_o = dp_total;
    } else {
      if (internal::Value(dp_o) > 0.0) dp_o = T(0.0);
      if (internal::Value(dp_o) < total) dp_o = dp_total;
    }
  }
  out.q = k_open * OrificeG(dp_o, dpt);
  out.dp_orifice = dp_o;
  out.dp_pipe = dp_total - dp_o;
  return out;
}

}  // namespace digihyd
