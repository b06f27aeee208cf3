#include "mbdc/valve_paths.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "mbdc/mbdc_cost.h"
#include "mbdc/valve_prediction.h"
#include "valvebank/valve_switching.h"

namespace digihyd {
namespace {

using V = CostVector;

inline V Splat(double v) { return V{v, v}; }
inline V Min(V a, V b) { return a < b ? a : b; }
inline V Max(V a, V b) { return a > b ? a : b; }
inline const V* Lanes(const std::array<double, kMaxBankValves>& a) {
  return reinterpret_cast<const V*>(a.data());
}

// (The 4-lane instance is inlined into the AVX2 kernel: no call passes a vector across the ABI
// GCC warns about.)
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif
// Integral over [a, b] of the paths in the lanes: the pieces before t0, the first ramp, the
// flat piece, the second ramp and after t3 (a template so that the 2- and 4-lane forms run the
// same operations).
// Every helper is always_inline and no lambda is used: GCC does not give a lambda its enclosing
// function's target("avx2"), so a lambda left out of line (sanitizer builds) passed 4-lane
// vectors across the non-AVX ABI and read garbage.
template <class W>
[[gnu::always_inline]] inline W LaneMin(W p, W q) {
  return p < q ? p : q;
}
template <class W>
[[gnu::always_inline]] inline W LaneMax(W p, W q) {
  return p > q ? p : q;
}
// Integral over [a, b] of the ramp from (tk, xk) with slope mk, clipped to [tk, tk1].
template <class W>
[[gnu::always_inline]] inline W RampIntegral(W a, W b, W tk, W tk1, W xk, W mk) {
  const W lo = LaneMin(LaneMax(a, tk), tk1);
  const W hi = LaneMin(LaneMax(b, tk), tk1);
  return (hi - lo) * (xk + mk * ((W{} + 0.5) * (lo + hi) - tk));
}
template <class W>
[[gnu::always_inline]] inline W PathIntegral(W a, W b, W t0, W t1, W t2, W t3, W x0, W x1, W x3,
                                             W m0, W m2) {
  return x0 * (LaneMin(b, t0) - LaneMin(a, t0)) + RampIntegral(a, b, t0, t1, x0, m0) +
         x1 * (LaneMin(LaneMax(b, t1), t2) - LaneMin(LaneMax(a, t1), t2)) +
         RampIntegral(a, b, t2, t3, x1, m2) + x3 * (LaneMax(b, t3) - LaneMax(a, t3));
}
// Four doubles from `from` into a 4-lane vector (unaligned).
template <class W>
[[gnu::always_inline]] inline W LoadLanes(const double* from) {
  W w;
  std::memcpy(&w, from, sizeof(W));
  return w;
}

}  // namespace

#if defined(__x86_64__) && defined(__GNUC__)
namespace {
// The sum over 4 * kPasses valves, 4 lanes a pass, summed as the 2-lane loop of Mean() sums them
// (lane 0 of that loop accumulates p0, p2, p4, p6 in turn, lane 1 p1, p3, p5, p7; p_i = K_i *
// integral_i), so the result is bit-equal. Not a target function and no vector in its signature:
// the AVX2 functions below call it (inlined) without a vector crossing a call between different
// targets, which clang refuses and GCC compiles to the non-AVX ABI.
// arrays: k, t0, t1, t2, t3, x0, x1, x3, m0, m2.
template <class W, int kPasses>
[[gnu::always_inline]] inline double FourLanePathSum(const double* const* arrays, double a,
                                                     double b) {
  const W wa = W{} + a, wb = W{} + b;
  W pass[kPasses];
  for (int half = 0; half < kPasses; ++half) {
    const int at = 4 * half;
    pass[half] = LoadLanes<W>(arrays[0] + at) *
                 PathIntegral(wa, wb, LoadLanes<W>(arrays[1] + at), LoadLanes<W>(arrays[2] + at),
                              LoadLanes<W>(arrays[3] + at), LoadLanes<W>(arrays[4] + at),
                              LoadLanes<W>(arrays[5] + at), LoadLanes<W>(arrays[6] + at),
                              LoadLanes<W>(arrays[7] + at), LoadLanes<W>(arrays[8] + at),
                              LoadLanes<W>(arrays[9] + at));
  }
  if constexpr (kPasses == 1) {
    const W prod = pass[0];
    return ((0.0 + prod[0]) + prod[2]) + ((0.0 + prod[1]) + prod[3]);
  } else {
    const W lo = pass[0], hi = pass[1];
    return ((((0.0 + lo[0]) + lo[2]) + hi[0]) + hi[2]) +
           ((((0.0 + lo[1]) + lo[3]) + hi[1]) + hi[3]);
  }
}
}  // namespace

// Up to four valves in one AVX2 pass.
__attribute__((target("avx2"))) double BankOpeningPaths::Sum4(const BankOpeningPaths& p, double a,
                                                              double b) {
  using W = double __attribute__((vector_size(32)));
  const double* arrays[10] = {p.k_.data(),  p.t0_.data(), p.t1_.data(), p.t2_.data(), p.t3_.data(),
                              p.x0_.data(), p.x1_.data(), p.x3_.data(), p.m0_.data(), p.m2_.data()};
  return FourLanePathSum<W, 1>(arrays, a, b);
}

// Up to eight valves in two 4-lane passes.
__attribute__((target("avx2"))) double BankOpeningPaths::Sum8(const BankOpeningPaths& p, double a,
                                                              double b) {
  using W = double __attribute__((vector_size(32)));
  static_assert(kMaxBankValves == 8);
  const double* arrays[10] = {p.k_.data(),  p.t0_.data(), p.t1_.data(), p.t2_.data(), p.t3_.data(),
                              p.x0_.data(), p.x1_.data(), p.x3_.data(), p.m0_.data(), p.m2_.data()};
  return FourLanePathSum<W, 2>(arrays, a, b);
}

namespace {
bool HasAvx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
}
}  // namespace
const BankOpeningPaths::SumFn BankOpeningPaths::kSum4 =
    HasAvx2() ? &BankOpeningPaths::Sum4 : nullptr;
const BankOpeningPaths::SumFn BankOpeningPaths::kSum8 =
    HasAvx2() ? &BankOpeningPaths::Sum8 : nullptr;
#else
const BankOpeningPaths::SumFn BankOpeningPaths::kSum4 = nullptr;
const BankOpeningPaths::SumFn BankOpeningPaths::kSum8 = nullptr;
#endif

void BankOpeningPaths::Rebuild(const ValveBank& bank, const ValveBankState& state) {
  n_ = bank.valve_count();
  linear_ = true;
  for (int i = 0; i < kMaxBankValves; ++i) {
    k_[i] = t0_[i] = t1_[i] = t2_[i] = t3_[i] = x0_[i] = x1_[i] = x3_[i] = m0_[i] = m2_[i] = 0.0;
    transition_on_[i] = transition_off_[i] = rate_on_[i] = rate_off_[i] = 0.0;
    delay_on_[i] = delay_off_[i] = 0.0;
  }
  for (int i = 0; i < n_; ++i) {
    const OnOffValveParams& p = bank.valve(i).params();
    linear_ = linear_ && p.ramp == ValveRamp::kLinear;
    transition_on_[i] = p.transition_on_s;
    transition_off_[i] = p.transition_off_s;
    rate_on_[i] = p.transition_on_s > 0.0 ? 1.0 / p.transition_on_s : 0.0;
    rate_off_[i] = p.transition_off_s > 0.0 ? -1.0 / p.transition_off_s : 0.0;
    delay_on_[i] = p.delay_on_s;
    delay_off_[i] = p.delay_off_s;
    RebuildValve(bank, state, i);
  }
  RefreshRest();
}

void BankOpeningPaths::Update(const ValveBank& bank, const ValveBankState& state,
                              std::uint32_t changed) {
  if (changed == 0) return;
  for (std::uint32_t bits = changed; bits != 0; bits &= bits - 1) {
    RebuildValve(bank, state, std::countr_zero(bits));
  }
  RefreshRest();
}

void BankOpeningPaths::RebuildValve(const ValveBank& bank, const ValveBankState& state, int i) {
  const OnOffValveState& s = state.valves[i];
  k_[i] = bank.valve(i).FlowCoefficient(s);
  if (IsStuck(s.fault)) {
    // Constant opening: knots at 0 describe it for any window.
    const double x = s.fault == ValveFault::kStuckOpen ? 1.0 : 0.0;
    t0_[i] = t1_[i] = t2_[i] = t3_[i] = 0.0;
    x0_[i] = x1_[i] = x3_[i] = x;
    m0_[i] = m2_[i] = 0.0;
    return;
  }
  RebuildMotion(s, i);
}

// (Inlined into ApplyCode(), the step's valve-model update: one call less per switching valve.)
[[gnu::always_inline]] inline void BankOpeningPaths::RebuildMotion(const OnOffValveState& s,
                                                                   int i) {
  // The motion in force: from (t0, x0) toward its end at the rate of a full stroke per
  // transition, ending at t0 + transition * |stroke| (the expression OnOffValve::MotionEnd
  // uses).
  const double t0 = s.motion_start_s, x0 = s.motion_start_x;
  const bool up1 = s.motion_toward_open;
  const double target1 = up1 ? 1.0 : 0.0;
  const double end1 = t0 + (up1 ? transition_on_[i] : transition_off_[i]) * std::abs(target1 - x0);
  const double m0 = up1 ? rate_on_[i] : rate_off_[i];
  t0_[i] = t0;
  x0_[i] = x0;
  m0_[i] = m0;
  if (!s.pending) {
    t1_[i] = t2_[i] = t3_[i] = end1;
    x1_[i] = x3_[i] = target1;
    m2_[i] = 0.0;
    return;
  }
  // The pending edge takes over at t_p from where the first motion is then; between the two
  // ramps the opening rests at the first one's end (the flat piece, empty if t_p comes first).
  const double tp = s.pending_effective_s;
  const double xp = tp <= t0 ? x0 : (tp >= end1 ? target1 : x0 + m0 * (tp - t0));
  const bool up2 = s.commanded_open;
  const double target2 = up2 ? 1.0 : 0.0;
  t0_[i] = std::min(t0, tp);
  t1_[i] = std::min(end1, tp);
  x1_[i] = xp;
  t2_[i] = tp;
  t3_[i] = tp + (up2 ? transition_on_[i] : transition_off_[i]) * std::abs(target2 - xp);
  x3_[i] = target2;
  m2_[i] = up2 ? rate_on_[i] : rate_off_[i];
}

[[gnu::always_inline]] inline void BankOpeningPaths::ApplyEdge(const ValveBank& bank,
                                                               std::uint32_t code, double t,
                                                               ValveBankState* state, int i) {
  const bool open = ((code >> i) & 1u) != 0;
  const OnOffValve& valve = bank.valve(i);
  OnOffValveState& s = state->valves[i];
  if (!linear_ || IsStuck(s.fault)) {
    valve.Command(open, t, &s);
    RebuildValve(bank, *state, i);
    return;
  }
  if (open != s.commanded_open) {
    // OnOffValve::Command: SwitchingCommand (valvebank/valve_switching.h), linear ramp.
    if (s.pending && t >= s.pending_effective_s) {
      const bool up = s.motion_toward_open;
      s.motion_start_x =
          SwitchingMotion(up, s.motion_start_s, s.motion_start_x, s.pending_effective_s,
                          up ? transition_on_[i] : transition_off_[i], false);
      s.motion_toward_open = s.commanded_open;
      s.motion_start_s = s.pending_effective_s;
      s.pending = false;
    }
    s.commanded_open = open;
    if (s.pending) {
      s.pending = false;  // withdrawn before its delay elapsed: cancelled
    } else {
      s.pending = true;
      s.pending_effective_s = t + (open ? delay_on_[i] : delay_off_[i]);
    }
    ++s.switch_count;
    s.last_edge_s = t;
  }
  // OnOffValve::FlowCoefficient of a valve not stuck.
  const double k = valve.NominalFlowCoefficient();
  k_[i] = s.fault == ValveFault::kDegraded ? s.degrade_factor * k : k;
  RebuildMotion(s, i);
}

void BankOpeningPaths::ApplyCode(const ValveBank& bank, std::uint32_t code, double t,
                                 ValveBankState* state) {
  const std::uint32_t changed = code ^ state->code;
  for (std::uint32_t bits = changed; bits != 0; bits &= bits - 1) {
    ApplyEdge(bank, code, t, state, std::countr_zero(bits));
  }
  state->code = code;
  if (changed != 0) RefreshRest();
}

void BankOpeningPaths::ApplyCodes(const ValveBank& bank_p, std::uint32_t code_p,
                                  ValveBankState* state_p, BankOpeningPaths* paths_p,
                                  const ValveBank& bank_t, std::uint32_t code_t,
                                  ValveBankState* state_t, BankOpeningPaths* paths_t, double t) {
  // Both edges' changed valves in one loop (bits 0..15 supply, 16..31 tank): the loop's exit
  // depends on the codes the search chose, and one exit is mispredicted less often than two.
  static_assert(kMaxBankValves <= 16);
  const std::uint32_t changed_p = code_p ^ state_p->code, changed_t = code_t ^ state_t->code;
  const ValveBank* banks[2] = {&bank_p, &bank_t};
  ValveBankState* states[2] = {state_p, state_t};
  BankOpeningPaths* paths[2] = {paths_p, paths_t};
  const std::uint32_t codes[2] = {code_p, code_t};
  for (std::uint32_t bits = changed_p | changed_t << 16; bits != 0; bits &= bits - 1) {
    const int bit = std::countr_zero(bits);
    const int e = bit >> 4;  // (indexed, not branched on)
    paths[e]->ApplyEdge(*banks[e], codes[e], t, states[e], bit & 15);
  }
  state_p->code = code_p;
  state_t->code = code_t;
  if (changed_p != 0) paths_p->RefreshRest();
  if (changed_t != 0) paths_t->RefreshRest();
}

void BankOpeningPaths::RefreshRest() {
  // (Sums in locals: stored to the members in the loop, GCC wrote both back every valve.)
  double rest_k = 0.0, rest_from = -1e300;
  for (int i = 0; i < n_; ++i) {
    rest_k += k_[i] * x3_[i];
    rest_from = std::max(rest_from, t3_[i]);
  }
  rest_k_ = rest_k;
  rest_from_ = rest_from;
}

double BankOpeningPaths::MeanOther(const ValveBank& bank, const ValveBankState& state, double a,
                                   double b) const {
  if (!linear_) {
    double k = 0.0;
    for (int i = 0; i < n_; ++i) k += MeanConductance(bank.valve(i), state.valves[i], a, b);
    return k;
  }
  if (a >= rest_from_) return rest_k_;  // every valve at rest over the window
  const V va = Splat(a), vb = Splat(b);
  V sum = Splat(0.0);
  const int lanes = (n_ + kCostLanes - 1) / kCostLanes;
  for (int l = 0; l < lanes; ++l) {
    const V t0 = Lanes(t0_)[l], t1 = Lanes(t1_)[l], t2 = Lanes(t2_)[l], t3 = Lanes(t3_)[l];
    sum = sum + Lanes(k_)[l] * PathIntegral(va, vb, t0, t1, t2, t3, Lanes(x0_)[l], Lanes(x1_)[l],
                                            Lanes(x3_)[l], Lanes(m0_)[l], Lanes(m2_)[l]);
  }
  return (sum[0] + sum[1]) / (b - a);
}

}  // namespace digihyd
