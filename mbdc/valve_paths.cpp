#include "mbdc/valve_paths.h"

#include <algorithm>
#include <bit>
#include <cmath>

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

// Integral over [lo, hi] = [clamp(a), clamp(b)] of the ramp x_k + m_k (t - t_k) on
// [t_k, t_k1] (zero when the window misses it).
inline V RampIntegral(V a, V b, V tk, V tk1, V xk, V mk) {
  const V lo = Min(Max(a, tk), tk1);
  const V hi = Min(Max(b, tk), tk1);
  return (hi - lo) * (xk + mk * (Splat(0.5) * (lo + hi) - tk));
}

}  // namespace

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
  if (s.fault == ValveFault::kStuckClosed || s.fault == ValveFault::kStuckOpen) {
    // Constant opening: knots at 0 describe it for any window.
    const double x = s.fault == ValveFault::kStuckOpen ? 1.0 : 0.0;
    t0_[i] = t1_[i] = t2_[i] = t3_[i] = 0.0;
    x0_[i] = x1_[i] = x3_[i] = x;
    m0_[i] = m2_[i] = 0.0;
    return;
  }
  RebuildMotion(s, i);
}

void BankOpeningPaths::RebuildMotion(const OnOffValveState& s, int i) {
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

void BankOpeningPaths::ApplyCode(const ValveBank& bank, std::uint32_t code, double t,
                                 ValveBankState* state) {
  const std::uint32_t changed = code ^ state->code;
  for (std::uint32_t bits = changed; bits != 0; bits &= bits - 1) {
    const int i = std::countr_zero(bits);
    const bool open = ((code >> i) & 1u) != 0;
    const OnOffValve& valve = bank.valve(i);
    OnOffValveState& s = state->valves[i];
    if (!linear_ || s.fault == ValveFault::kStuckClosed || s.fault == ValveFault::kStuckOpen) {
      valve.Command(open, t, &s);
      RebuildValve(bank, *state, i);
      continue;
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
  state->code = code;
  if (changed != 0) RefreshRest();
}

void BankOpeningPaths::RefreshRest() {
  rest_k_ = 0.0;
  rest_from_ = -1e300;
  for (int i = 0; i < n_; ++i) {
    rest_k_ += k_[i] * x3_[i];
    rest_from_ = std::max(rest_from_, t3_[i]);
  }
}

double BankOpeningPaths::Mean(const ValveBank& bank, const ValveBankState& state, double a,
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
    const V x0 = Lanes(x0_)[l], x3 = Lanes(x3_)[l];
    const V x1 = Lanes(x1_)[l];
    const V integral =
        x0 * (Min(vb, t0) - Min(va, t0)) + RampIntegral(va, vb, t0, t1, x0, Lanes(m0_)[l]) +
        x1 * (Min(Max(vb, t1), t2) - Min(Max(va, t1), t2)) +
        RampIntegral(va, vb, t2, t3, x1, Lanes(m2_)[l]) + x3 * (Max(vb, t3) - Max(va, t3));
    sum = sum + Lanes(k_)[l] * integral;
  }
  return (sum[0] + sum[1]) / (b - a);
}

}  // namespace digihyd
