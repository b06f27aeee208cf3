#pragma once
// The MBDC cost J of a code c = (c_P, c_T) (mbdc/mbdc_controller.h), written once for every
// search mode. Weights and scales are folded into per-code terms of each edge, so that J is a
// few multiply-adds per code:
//
//   J(c) = (a_T - u_P)^2 + max(0, min(x_P, x_T))^2 + (b_T + z_P)^2 + (s_P + s_T)
//
//   supply code c_P                       tank code c_T
//   u_P = 0 + sqrt(w_v) / A_A * Q_P       a_T = sqrt(w_v) * v_req + sqrt(w_v) / A_A * Q_T
//   x_P = sqrt(w_x) * Q_P                 x_T = sqrt(w_x) * Q_T
//   z_P = 0 + sqrt(w_p) * T / C_A * Q_P   b_T = sqrt(w_p) * (p_A - p_A_ref - T / C_A * A_A v_ref)
//                                                + (-sqrt(w_p) * T / C_A) * Q_T
//   s_P = w_s * switches(c_P, c_P_prev)   s_T = w_s * switches(c_T, c_T_prev)
//
// which is the header's J term by term: velocity (v_req - (Q_P - Q_T)/A_A)^2 w_v, cross-flow
// w_x max(0, min(Q_P, Q_T))^2, pressure w_p (p_A + (Q_P - Q_T - A_A v_ref) T/C_A - p_A_ref)^2
// and switching (w_v, w_x, w_p already divided by their scales squared).
//
// CodeCost() is the one definition, a template over double and over a small vector of doubles
// (GCC/Clang vector extension), so the exhaustive search's vector loop and the scalar
// evaluation of single codes (crossfree, sorted, neighbourhood, Cost()) compute J with the
// same operations in the same order: equal codes give bit-equal J in every mode, and ties
// break the same way everywhere (the library is built with -ffp-contract=off, so no path
// fuses a multiply-add that another path rounds twice).

#include <array>
#include <bit>
#include <cstdint>
#include <limits>

#include "valvebank/coding.h"

namespace digihyd {

// Two doubles: one SSE2 register on x86-64 (the baseline), NEON on AArch64.
using CostVector = double __attribute__((vector_size(16)));
inline constexpr int kCostLanes = 2;
// The exhaustive search also runs 4 (AVX2) or 8 (AVX-512) codes at a time where the CPU has
// them: the term arrays are padded to this many codes with J = +inf.
inline constexpr int kMaxCostLanes = 8;

// Terms of one edge for every code (structure of arrays, index = code). For the supply edge
// velocity, cross_flow, pressure and switching hold u_P, x_P, z_P, s_P; for the tank edge
// a_T, x_T, b_T, s_T. Codes 2^N .. kMaxCostLanes-1 are padding (switching = +inf).
struct EdgeCostTerms {
  alignas(64) std::array<double, kMaxBankCodes> velocity{};
  alignas(64) std::array<double, kMaxBankCodes> cross_flow{};
  alignas(64) std::array<double, kMaxBankCodes> pressure{};
  alignas(64) std::array<double, kMaxBankCodes> switching{};
};

// The four terms of one tank code (a row of the exhaustive search), broadcast to T.
template <class T>
struct TankCodeTerms {
  T a, x, b, s;
};

template <class T>
struct CodeCostParts {
  T velocity, cross_flow, pressure, switching;
};

// J of (c_P, c_T) from the supply terms u, x, z, s of c_P and the tank terms of c_T. Without
// kPressure the pressure term is left out (it is 0 when w_p = 0, and J is then bit-equal).
// Without kClampCross the cross-flow term's clamp at 0 is left out: bit-equal where no flow is
// negative or NaN (the fused search checks that per step).
template <bool kPressure, bool kClampCross = true, class T>
[[gnu::always_inline]] inline T CodeCost(const TankCodeTerms<T>& tank, T u, T x, T z, T s,
                                         CodeCostParts<T>* parts = nullptr) {
  const T e = tank.a - u;
  const T velocity = e * e;
  T m = x < tank.x ? x : tank.x;
  if constexpr (kClampCross) m = m > T{} ? m : T{};
  const T cross_flow = m * m;
  T j = velocity + cross_flow;
  T pressure{};
  if constexpr (kPressure) {
    const T d = tank.b + z;
    pressure = d * d;
    j = j + pressure;
  }
  const T switching = s + tank.s;
  if (parts != nullptr) *parts = {velocity, cross_flow, pressure, switching};
  return j + switching;
}

// The scalar factors of the terms for one step.
struct CostScales {
  double velocity_per_flow = 0.0;  // sqrt(w_v) / A_A
  double velocity_offset = 0.0;    // sqrt(w_v) * v_req
  double cross_per_flow = 0.0;     // sqrt(w_x)
  double pressure_per_flow = 0.0;  // sqrt(w_p) * T / C_A
  double pressure_offset = 0.0;    // sqrt(w_p) * (p_A - p_A_ref - T / C_A * A_A v_ref)
  double switching = 0.0;          // w_s
  bool with_pressure = false;      // w_p > 0 (else the pressure terms are not filled)
};

// Sets the padding codes count .. kMaxCostLanes-1 (J = +inf); once per EdgeCostTerms, before
// the first fill (fills never touch them).
void PadEdgeCostTerms(int count, EdgeCostTerms* out);

// Fills the terms of `count` codes (2^N) of one edge: the predicted flow q[c] = code_k[c] * g
// of every code (code_k: its conductance, g: the edge's orifice function) into q, and the
// terms from q and the previous code. supply_edge selects the u/z or the a/b form.
void FillEdgeCostTerms(const CostScales& k, bool supply_edge, const double* code_k, double g,
                       int count, std::uint32_t previous_code, double* q, EdgeCostTerms* out);

// The kernel FillEdgeCostTerms() runs on this CPU (a caller may keep it and call it directly).
using FillFn = void (*)(const CostScales& k, bool supply_edge, const double* code_k, double g,
                        int count, std::uint32_t previous_code, double* q, EdgeCostTerms* out);
FillFn SelectFillKernel();

inline TankCodeTerms<double> TankTermsOf(const EdgeCostTerms& t, std::uint32_t code) {
  return {t.velocity[code], t.cross_flow[code], t.pressure[code], t.switching[code]};
}

// J of one code: the scalar form used by every mode but the exhaustive inner loop.
template <bool kPressure>
inline double CodeCostOf(const EdgeCostTerms& p, std::uint32_t cp, const EdgeCostTerms& t,
                         std::uint32_t ct, CodeCostParts<double>* parts = nullptr) {
  return CodeCost<kPressure>(TankTermsOf(t, ct), p.velocity[cp], p.cross_flow[cp], p.pressure[cp],
                             p.switching[cp], parts);
}

// Exhaustive search over every (c_P, c_T), np and nt codes: the minimum of J with the common
// tie-break (lower J, then fewer open valves, then the lower combined code c_P | c_T << nP).
// row_buffer holds nt values.
template <bool kPressure>
void ExhaustiveSearch(const EdgeCostTerms& p, int np, const EdgeCostTerms& t, int nt,
                      double* row_buffer, std::uint32_t* best_p, std::uint32_t* best_t);

// The kernel ExhaustiveSearch() runs for np supply codes (per CPU, chosen once by the caller):
// returns the tie-break key of the best code (open valves * 2^16 + c_P | c_T << nP), +inf when
// no J is comparable; DecodeSearchKey() turns it into the codes (0, 0 for +inf).
using SearchKeyFn = double (*)(const EdgeCostTerms& p, int np, const EdgeCostTerms& t, int nt,
                               double* row_buffer);
SearchKeyFn SelectExhaustiveKernel(bool with_pressure, int np);
inline void DecodeSearchKey(double key, int np, std::uint32_t* best_p, std::uint32_t* best_t) {
  // key = open valves * 2^16 + combined code, an exact integer below 2^21.
  const std::uint32_t combined = key < std::numeric_limits<double>::infinity()
                                     ? static_cast<std::uint32_t>(key) & 0xFFFFu
                                     : 0u;
  *best_p = combined & static_cast<std::uint32_t>(np - 1);
  *best_t = combined >> std::countr_zero(static_cast<unsigned>(np));
}

// The exhaustive search fused with the fill of both edges, for the common step: every bit
// free (nothing stuck or held), the settled prediction (code_k = the tables' K_sum) and no
// pressure term. Fills q and the terms of both edges as FillEdgeCostTerms() does (the same
// operations: the arrays are valid afterwards), then evaluates J of every code with the supply
// codes in the lanes and returns the key of the best code as SearchKeyFn does (same J, same
// tie-break: the same code). j_buffer holds np * nt values.
struct FusedExhaustiveArgs {
  const CostScales* scales = nullptr;  // with_pressure must be false
  const double* code_k_p = nullptr;
  const double* code_k_t = nullptr;
  double g_p = 0.0, g_t = 0.0;
  std::uint32_t previous_p = 0, previous_t = 0;
  double* q_p = nullptr;
  double* q_t = nullptr;
  EdgeCostTerms* terms_p = nullptr;
  EdgeCostTerms* terms_t = nullptr;
  double* j_buffer = nullptr;
  // Every code_k finite and >= 0, g_p, g_t >= 0 and the scales finite and >= 0: no flow is
  // negative or NaN, so max(0, min(x_P, x_T)) = min(x_P, x_T) up to the sign of a zero, which
  // the square drops (the cross-flow term is bit-equal without the clamp).
  bool flows_nonnegative = false;
};
using FusedSearchFn = double (*)(const FusedExhaustiveArgs& args);
// The fused kernel for np x nt codes on this CPU, or null (sizes without one, no AVX2).
FusedSearchFn SelectFusedExhaustiveKernel(int np, int nt);

// Crossfree search with every bit free: (c_P, 0) for every c_P and (0, c_T) for every c_T,
// 2^nP + 2^nT - 1 codes, the same tie-break.
template <bool kPressure>
void CrossFreeSearch(const EdgeCostTerms& p, int np, const EdgeCostTerms& t, int nt,
                     std::uint32_t* best_p, std::uint32_t* best_t);

// The widest lane count this CPU runs: 8 (AVX-512), 4 (AVX2) or 2 (the kernels choose per
// search what is fastest, see mbdc_cost.cpp).
int ExhaustiveSearchLanes();

// The same searches on a given lane width (2, 4 or 8; narrower where the CPU lacks it), so
// that tests cover every kernel.
template <bool kPressure>
void ExhaustiveSearchOnLanes(int lanes, const EdgeCostTerms& p, int np, const EdgeCostTerms& t,
                             int nt, double* row_buffer, std::uint32_t* best_p,
                             std::uint32_t* best_t);
template <bool kPressure>
void CrossFreeSearchOnLanes(int lanes, const EdgeCostTerms& p, int np, const EdgeCostTerms& t,
                            int nt, std::uint32_t* best_p, std::uint32_t* best_t);

}  // namespace digihyd
