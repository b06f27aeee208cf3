#pragma once
// Turbulent orifice with a smooth laminar transition (ehva-model.md §3):
//
//   Q = K * x * g(dp),   g(dp) = dp / (dp^2 + dp_t^2)^(1/4),   K = Q_N / sqrt(dp_N)
//
// g is odd (reverse flow through an open valve), C-infinity, g'(0) = 1/sqrt(dp_t), and
// g(dp) -> sign(dp) * sqrt(|dp|) for |dp| >> dp_t. Templated so that Ceres Jets run through it.

#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

// OrificeG() of two pressure drops at once for the controllers' step, at lower latency: both in
// one pair of lanes, and g = (dp / r) * sqrt(r) with r = sqrt(dp^2 + dp_t^2), so that the
// division and the second square root run side by side instead of one after the other (the
// chained roots and division were the MBDC step's longest latency). Equal to OrificeG() up to
// rounding: within 4 ulps, 3 seen (tests/core/orifice_test.cpp).
inline void OrificeGPair(double dp_a, double dp_b, double dp_t, double* g_a, double* g_b) {
#if defined(__SSE2__)
  const __m128d dp = _mm_set_pd(dp_b, dp_a);
  const __m128d t = _mm_set1_pd(dp_t);
  const __m128d r = _mm_sqrt_pd(_mm_add_pd(_mm_mul_pd(dp, dp), _mm_mul_pd(t, t)));
  const __m128d g = _mm_mul_pd(_mm_div_pd(dp, r), _mm_sqrt_pd(r));
  *g_a = _mm_cvtsd_f64(g);
  *g_b = _mm_cvtsd_f64(_mm_unpackhi_pd(g, g));
#else
  const auto g = [dp_t](double dp) {
    const double r = std::sqrt(dp * dp + dp_t * dp_t);
    return dp / r * std::sqrt(r);
  };
  *g_a = g(dp_a);
  *g_b = g(dp_b);
#endif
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
