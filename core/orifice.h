#pragma once
// Turbulent orifice with a smooth laminar transition (ehva-model.md §3):
//
//   Q = K * x * g(dp),   g(dp) = dp / (dp^2 + dp_t^2)^(1/4),   K = Q_N / sqrt(dp_N)
//
// g is odd (reverse flow through an open valve), C-infinity, g'(0) = 1/sqrt(dp_t), and
// g(dp) -> sign(dp) * sqrt(|dp|) for |dp| >> dp_t. Templated so that Ceres Jets run through it.

#include <cmath>

namespace digihyd {

template <typename T>
T OrificeG(const T& dp, const T& dp_t) {
  using std::sqrt;
  return dp / sqrt(sqrt(dp * dp + dp_t * dp_t));
}

// dg/d(dp), used for linearization and Newton solves.
template <typename T>
T OrificeGDerivative(const T& dp, const T& dp_t) {
  using std::sqrt;
  const T s = dp * dp + dp_t * dp_t;
  const T q = sqrt(sqrt(s));  // s^(1/4)
  // d/d(dp) [dp * s^(-1/4)] = s^(-1/4) - dp^2/2 * s^(-5/4) = (s - dp^2/2) / s^(5/4)
  return (s - T(0.5) * dp * dp) / (s * q);
}

// Flow coefficient K [m^3/s/sqrt(Pa)] from a rating "q_n_m3s at dp_n_pa".
inline double FlowCoefficientFromRating(double q_n_m3s, double dp_n_pa) {
  return q_n_m3s / std::sqrt(dp_n_pa);
}

// Q = K * x * g(dp) [m^3/s]; positive from the high-pressure side given by dp = p_up - p_down.
template <typename T>
T OrificeFlow(const T& k, const T& x, const T& dp, const T& dp_t) {
  return k * x * OrificeG(dp, dp_t);
}

}  // namespace digihyd
