#pragma once
// The on/off valve's switching law (valve-banks.md §1, valvebank/on_off_valve.h), templated on
// the scalar so that the fit (calibration/) runs Ceres Jets of the four switching times through
// the same code the simulator's valves use:
//
//   an edge at t_e takes effect at t_e + delay (of its direction); from then on x moves from its
//   current value toward the commanded end at a full stroke per transition time (linear), or
//   along the 3-4-5 polynomial over the remaining stroke (smooth); until then the motion in
//   force continues; an edge withdrawn before its delay elapsed is cancelled.
//
// State is any struct with the fields of SwitchingState below (OnOffValveState has them with
// T = double). Branches are taken on the value part (plant/scalar.h), so x(t) is piecewise
// smooth in the times and a Jet follows the branch of the double it extends. No allocation.

#include <cmath>

#include "plant/scalar.h"

namespace digihyd {

// The four switching times of one valve [s]; T = double or ceres::Jet.
template <typename T>
struct ValveTimes {
  T delay_on;
  T transition_on;
  T delay_off;
  T transition_off;
};

// The switching law's parameters: times and ramp shape.
template <typename T>
struct SwitchingLaw {
  ValveTimes<T> times;
  bool smooth_ramp = false;
  const T& Transition(bool toward_open) const {
    return toward_open ? times.transition_on : times.transition_off;
  }
  const T& Delay(bool open) const { return open ? times.delay_on : times.delay_off; }
};

// Command state of one valve (the motion in force and a pending edge).
template <typename T>
struct SwitchingState {
  bool commanded_open = false;
  bool motion_toward_open = false;
  T motion_start_s{};
  T motion_start_x{};
  bool pending = false;
  T pending_effective_s{};
};

// One constant-force segment: x(t) from x0 at t0 toward 1 (open) or 0 at a full stroke per
// transition time, a partial stroke |target - x0| taking transition * |target - x0|;
// *rate = dx/dt (right derivative) when rate is not null.
template <typename T>
T SwitchingMotion(bool toward_open, const T& t0, const T& x0, const T& t, const T& transition,
                  bool smooth_ramp, T* rate = nullptr) {
  using internal::Value;
  const double target = toward_open ? 1.0 : 0.0;
  const double stroke_value = target - Value(x0);
  if (rate != nullptr) *rate = T(0.0);
  // At rest at its end, or asked about the time before the segment starts.
  if (stroke_value == 0.0 || Value(t) < Value(t0)) return x0;
  const T stroke = target - x0;
  const T duration = transition * (stroke_value > 0.0 ? stroke : T(-stroke));
  if (Value(duration) <= 0.0) return T(target);  // zero transition time: a jump at t0
  // t >= t0 + duration is the same expression as the end time OnOffValve::NextKinkTime reports.
  if (Value(t) >= Value(t0) + Value(duration)) return T(target);
  const T tau = (t - t0) / duration;
  if (!smooth_ramp) {
    if (rate != nullptr) *rate = stroke / duration;
    return internal::Clamp(T(x0 + stroke * tau), 0.0, 1.0);
  }
  // 3-4-5 polynomial s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5.
  const T tau2 = tau * tau;
  if (rate != nullptr) *rate = stroke / duration * (30.0 * tau2 * (1.0 + tau * (-2.0 + tau)));
  return internal::Clamp(T(x0 + stroke * (tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau)))), 0.0,
                         1.0);
}

// Opening fraction at t of the valve in state s (faults not included); *rate as above.
template <typename T, typename State>
T SwitchingOpening(const State& s, const T& t, const SwitchingLaw<T>& law, T* rate = nullptr) {
  using internal::Value;
  if (s.pending && Value(t) >= Value(s.pending_effective_s)) {
    // The pending edge has taken over: its motion starts where the old one was at t_p.
    const T x_p = SwitchingMotion(s.motion_toward_open, T(s.motion_start_s), T(s.motion_start_x),
                                  T(s.pending_effective_s), law.Transition(s.motion_toward_open),
                                  law.smooth_ramp);
    return SwitchingMotion(s.commanded_open, T(s.pending_effective_s), x_p, t,
                           law.Transition(s.commanded_open), law.smooth_ramp, rate);
  }
  return SwitchingMotion(s.motion_toward_open, T(s.motion_start_s), T(s.motion_start_x), t,
                         law.Transition(s.motion_toward_open), law.smooth_ramp, rate);
}

// Applies a command at time t (not before the previous one). Returns true for an edge (the
// command differs from the previous one).
template <typename T, typename State>
bool SwitchingCommand(bool open, double t, const SwitchingLaw<T>& law, State* s) {
  using internal::Value;
  if (open == s->commanded_open) return false;
  // An edge whose delay has elapsed becomes the motion in force.
  if (s->pending && t >= Value(s->pending_effective_s)) {
    s->motion_start_x = SwitchingMotion(s->motion_toward_open, T(s->motion_start_s),
                                        T(s->motion_start_x), T(s->pending_effective_s),
                                        law.Transition(s->motion_toward_open), law.smooth_ramp);
    s->motion_toward_open = s->commanded_open;
    s->motion_start_s = s->pending_effective_s;
    s->pending = false;
  }
  s->commanded_open = open;
  if (s->pending) {
    // The previous edge is withdrawn before its force took effect: cancelled. The command is
    // now again the direction of the motion in force (edges alternate).
    s->pending = false;
  } else {
    s->pending = true;
    s->pending_effective_s = T(t) + law.Delay(open);
  }
  return true;
}

// A valve at rest at x = 1 (open) or 0 from time t0 on.
template <typename T, typename State>
void SwitchingRest(bool open, State* s) {
  s->commanded_open = open;
  s->motion_toward_open = open;
  s->motion_start_s = T(0.0);
  s->motion_start_x = T(open ? 1.0 : 0.0);
  s->pending = false;
  s->pending_effective_s = T(0.0);
}

}  // namespace digihyd
