#pragma once
// The flow the commands already issued to one valve bank will pass: the mean conductance of
// the edge over a window, from the controller's own model of its valves (the dead-time
// compensation of mbdc/mbdc_controller.h),
//
//   K_mean(a, b) = sum_i K_eff_i * 1/(b - a) * integral_a^b x_i(t) dt
//
// the same quantity as summing MeanConductance() (mbdc/valve_prediction.h) over the valves,
// kept incrementally. With linear ramps a valve's opening is piecewise linear: its path is
// stored as four knots t_0 <= t_1 <= t_2 <= t_3 with
//   x = x_0 before t_0, x_0 + m_0 (t - t_0) up to t_1 (the motion in force), x_1 up to t_2,
//   x_1 + m_2 (t - t_2) up to t_3 (the pending edge's motion, if any), x_3 after t_3
// (m = +-1/transition: a full stroke per transition time, on_off_valve.h). A path changes
// only when a command edge or a fault reaches its valve, so Update() rebuilds just those
// valves; Mean() integrates every path over [a, b] with clamps (no branches, structure of
// arrays over the valves), and once every path has ended before a it is the stored sum at
// rest. Smooth ramps fall back to MeanConductance() per valve. No allocation.

#include <array>
#include <cstdint>

#include "valvebank/valve_bank.h"

namespace digihyd {

class BankOpeningPaths {
 public:
  // Paths of every valve of `bank` in `state`.
  void Rebuild(const ValveBank& bank, const ValveBankState& state);
  // Rebuilds the valves whose bit is set in `changed` (their command or fault changed).
  void Update(const ValveBank& bank, const ValveBankState& state, std::uint32_t changed);
  // Commands the valves whose bit of `code` differs from state->code with that bit at t
  // (OnOffValve::Command), sets state->code and rebuilds those valves' paths, as Command()
  // per changed valve and then Update() do (bit-equal), in one pass: for linear ramps and a
  // valve not stuck the command's switching law (valvebank/valve_switching.h) runs inline and
  // the path is built from what it leaves.
  void ApplyCode(const ValveBank& bank, std::uint32_t code, double t, ValveBankState* state);
  // ApplyCode() of a supply and a tank edge at the same t, in one pass over both edges'
  // changed valves (bit-equal to the two calls).
  static void ApplyCodes(const ValveBank& bank_p, std::uint32_t code_p, ValveBankState* state_p,
                         BankOpeningPaths* paths_p, const ValveBank& bank_t, std::uint32_t code_t,
                         ValveBankState* state_t, BankOpeningPaths* paths_t, double t);
  // K_mean(a, b) [m^3/s/sqrt(Pa)], b > a.
  // (The common case inline, in the controller's step: linear ramps, at rest or the AVX2 sum.)
  double Mean(const ValveBank& bank, const ValveBankState& state, double a, double b) const {
    if (linear_) {
      if (a >= rest_from_) return rest_k_;  // every valve at rest over the window
      // (Null before the kernels are chosen at static initialisation, or without AVX2.)
      if (const SumFn sum = n_ <= 4 ? kSum4 : kSum8; sum != nullptr) {
        return sum(*this, a, b) / (b - a);
      }
    }
    return MeanOther(bank, state, a, b);
  }

 private:
  void RebuildValve(const ValveBank& bank, const ValveBankState& state, int i);
  // ApplyCode() for valve i, whose bit of `code` differs from state->code.
  // (Inline: defined in valve_paths.cpp, its only user.)
  inline void ApplyEdge(const ValveBank& bank, std::uint32_t code, double t, ValveBankState* state,
                        int i);
  // Mean() of smooth ramps or without the AVX2 kernels.
  double MeanOther(const ValveBank& bank, const ValveBankState& state, double a, double b) const;

 public:
  // (Implementation detail, public for the kernels' definitions.) sum_i K_i * integral_a^b x_i
  // of up to four (eight) valves in one (two) 4-lane passes, bit-equal to the 2-lane loop;
  // null where the CPU lacks AVX2.
  using SumFn = double (*)(const BankOpeningPaths&, double, double);
  static double Sum4(const BankOpeningPaths& p, double a, double b);
  static double Sum8(const BankOpeningPaths& p, double a, double b);
  static const SumFn kSum4, kSum8;

 private:
  // The path of valve i, not stuck, from its motion in force and pending edge.
  void RebuildMotion(const OnOffValveState& s, int i);
  void RefreshRest();

  int n_ = 0;
  bool linear_ = true;
  // Per valve (padded with k = 0 and empty paths): K_eff, knots, levels and ramp rates.
  alignas(16) std::array<double, kMaxBankValves> k_{};
  alignas(16) std::array<double, kMaxBankValves> t0_{}, t1_{}, t2_{}, t3_{};
  alignas(16) std::array<double, kMaxBankValves> x0_{}, x1_{}, x3_{}, m0_{}, m2_{};
  // The valves' transition times and rates +1/transition_on, -1/transition_off.
  std::array<double, kMaxBankValves> transition_on_{}, transition_off_{}, rate_on_{}, rate_off_{};
  std::array<double, kMaxBankValves> delay_on_{}, delay_off_{};
  double rest_k_ = 0.0;   // sum_i K_eff_i * x_3,i
  double rest_from_ = 0;  // max_i t_3,i: from here on K_mean = rest_k_
};

}  // namespace digihyd
