#include "valvebank/on_off_valve.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/config.h"
#include "core/crank_angle.h"
#include "core/orifice.h"

namespace digihyd {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void RequireFiniteNonNegative(double v, const char* name) {
  if (!std::isfinite(v) || v < 0.0) {
    throw InputError(std::string("on/off valve: ") + name + " must be finite and >= 0, got " +
                     std::to_string(v));
  }
}

void RequireFinitePositive(double v, const char* name) {
  if (!std::isfinite(v) || v <= 0.0) {
    throw InputError(std::string("on/off valve: ") + name + " must be finite and > 0, got " +
                     std::to_string(v));
  }
}

}  // namespace

std::string_view ValveFaultName(ValveFault fault) {
  switch (fault) {
    case ValveFault::kHealthy:
      return "healthy";
    case ValveFault::kStuckClosed:
      return "stuck_closed";
    case ValveFault::kStuckOpen:
      return "stuck_open";
    case ValveFault::kDegraded:
      return "degraded";
  }
  return "unknown";
}

OnOffValve::OnOffValve(const OnOffValveParams& params) : params_(params), k_nominal_(0.0) {
  RequireFinitePositive(params.rating_m3s, "rating_m3s");
  RequireFinitePositive(params.rating_dp_pa, "rating_dp_pa");
  RequireFiniteNonNegative(params.delay_on_s, "delay_on_s");
  RequireFiniteNonNegative(params.transition_on_s, "transition_on_s");
  RequireFiniteNonNegative(params.delay_off_s, "delay_off_s");
  RequireFiniteNonNegative(params.transition_off_s, "transition_off_s");
  RequireFiniteNonNegative(params.leakage_m3s_per_pa, "leakage_m3s_per_pa");
  RequireFinitePositive(params.rated_switching_cycles, "rated_switching_cycles");
  k_nominal_ = FlowCoefficientFromRating(params.rating_m3s, params.rating_dp_pa);
}

// One constant-force segment: from x0 at t0 toward 1 (open) or 0 at a full stroke per
// transition time; a partial stroke |target - x0| takes transition * |target - x0|.
void OnOffValve::MotionAt(bool toward_open, double t0, double x0, double t, double* x,
                          double* rate) const {
  const double target = toward_open ? 1.0 : 0.0;
  const double stroke = target - x0;
  const double duration = TransitionS(toward_open) * std::abs(stroke);
  if (stroke == 0.0) {
    *x = x0;
    *rate = 0.0;
    return;
  }
  if (t < t0) {  // before the segment starts (only reachable when asked about the past)
    *x = x0;
    *rate = 0.0;
    return;
  }
  if (duration <= 0.0) {  // zero transition time: a jump at t0
    *x = target;
    *rate = 0.0;
    return;
  }
  // The same expression as MotionEnd(), so that at the kink time NextKinkTime() reports the
  // motion has ended exactly (rate 0), whatever the rounding.
  if (t >= t0 + duration) {
    *x = target;
    *rate = 0.0;
    return;
  }
  const double tau = std::min((t - t0) / duration, 1.0);
  if (params_.ramp == ValveRamp::kLinear) {
    *x = x0 + stroke * tau;
    *rate = stroke / duration;
  } else {
    // 3-4-5 polynomial s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5.
    const double tau2 = tau * tau;
    const double s = tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
    const double ds = 30.0 * tau2 * (1.0 + tau * (-2.0 + tau));
    *x = x0 + stroke * s;
    *rate = stroke / duration * ds;
  }
  *x = std::clamp(*x, 0.0, 1.0);
}

double OnOffValve::MotionEnd(bool toward_open, double t0, double x0) const {
  const double target = toward_open ? 1.0 : 0.0;
  return t0 + TransitionS(toward_open) * std::abs(target - x0);
}

// The motion command dynamics give at t, faults not included.
void OnOffValve::ActiveMotion(double t, const OnOffValveState& s, double* x, double* rate) const {
  if (s.pending && t >= s.pending_effective_s) {
    // The pending edge has taken over: its motion starts where the old one was at t_p.
    double x_p = 0.0, rate_p = 0.0;
    MotionAt(s.motion_toward_open, s.motion_start_s, s.motion_start_x, s.pending_effective_s, &x_p,
             &rate_p);
    MotionAt(s.commanded_open, s.pending_effective_s, x_p, t, x, rate);
    return;
  }
  MotionAt(s.motion_toward_open, s.motion_start_s, s.motion_start_x, t, x, rate);
}

bool OnOffValve::Command(bool open, double t, OnOffValveState* s) const {
  if (open == s->commanded_open) return false;
  // An edge whose delay has elapsed becomes the motion in force.
  if (s->pending && t >= s->pending_effective_s) {
    double x_p = 0.0, rate_p = 0.0;
    MotionAt(s->motion_toward_open, s->motion_start_s, s->motion_start_x, s->pending_effective_s,
             &x_p, &rate_p);
    s->motion_toward_open = s->commanded_open;
    s->motion_start_s = s->pending_effective_s;
    s->motion_start_x = x_p;
    s->pending = false;
  }
  ++s->switch_count;
  s->last_edge_s = t;
  s->commanded_open = open;
  if (s->pending) {
    // The previous edge is withdrawn before its force took effect: cancelled. The command is
    // now again the direction of the motion in force (edges alternate).
    s->pending = false;
  } else {
    s->pending = true;
    s->pending_effective_s = t + (open ? params_.delay_on_s : params_.delay_off_s);
  }
  return true;
}

void OnOffValve::OpeningAndRate(double t, const OnOffValveState& s, double* x,
                                double* x_rate) const {
  switch (s.fault) {
    case ValveFault::kStuckClosed:
      *x = 0.0;
      *x_rate = 0.0;
      return;
    case ValveFault::kStuckOpen:
      *x = 1.0;
      *x_rate = 0.0;
      return;
    case ValveFault::kHealthy:
    case ValveFault::kDegraded:
      break;
  }
  ActiveMotion(t, s, x, x_rate);
}

double OnOffValve::Opening(double t, const OnOffValveState& s) const {
  double x = 0.0, rate = 0.0;
  OpeningAndRate(t, s, &x, &rate);
  return x;
}

double OnOffValve::OpeningRate(double t, const OnOffValveState& s) const {
  double x = 0.0, rate = 0.0;
  OpeningAndRate(t, s, &x, &rate);
  return rate;
}

double OnOffValve::FlowCoefficient(const OnOffValveState& s) const {
  switch (s.fault) {
    case ValveFault::kHealthy:
    case ValveFault::kStuckOpen:
      return k_nominal_;
    case ValveFault::kStuckClosed:
      return 0.0;
    case ValveFault::kDegraded:
      return s.degrade_factor * k_nominal_;
  }
  return k_nominal_;
}

double OnOffValve::Conductance(double t, const OnOffValveState& s) const {
  return FlowCoefficient(s) * Opening(t, s);
}

double OnOffValve::LeakageConductance(double t, const OnOffValveState& s) const {
  return params_.leakage_m3s_per_pa * (1.0 - Opening(t, s));
}

double OnOffValve::NextKinkTime(double t, const OnOffValveState& s) const {
  if (s.fault == ValveFault::kStuckClosed || s.fault == ValveFault::kStuckOpen) return kInf;
  double next = kInf;
  auto consider = [&](double tk) {
    if (tk > t) next = std::min(next, tk);
  };
  auto consider_motion = [&](bool toward_open, double t0, double x0) {
    if (x0 == (toward_open ? 1.0 : 0.0)) return;  // at rest at its end
    consider(t0);
    consider(MotionEnd(toward_open, t0, x0));
  };
  if (s.pending) {
    double x_p = 0.0, rate_p = 0.0;
    MotionAt(s.motion_toward_open, s.motion_start_s, s.motion_start_x, s.pending_effective_s, &x_p,
             &rate_p);
    if (t < s.pending_effective_s) {
      // The old motion may start or end before the force reverses.
      if (s.motion_start_x != (s.motion_toward_open ? 1.0 : 0.0)) {
        consider(s.motion_start_s);
        consider(std::min(MotionEnd(s.motion_toward_open, s.motion_start_s, s.motion_start_x),
                          s.pending_effective_s));
      }
      if (x_p != (s.commanded_open ? 1.0 : 0.0)) consider(s.pending_effective_s);
    }
    consider_motion(s.commanded_open, s.pending_effective_s, x_p);
  } else {
    consider_motion(s.motion_toward_open, s.motion_start_s, s.motion_start_x);
  }
  return next;
}

void OnOffValve::SetFault(ValveFault fault, double factor, double t, OnOffValveState* s) const {
  if (fault == ValveFault::kDegraded && (!std::isfinite(factor) || factor < 0.0)) {
    throw std::invalid_argument("on/off valve: degraded factor must be finite and >= 0, got " +
                                std::to_string(factor));
  }
  s->fault = fault;
  s->degrade_factor = fault == ValveFault::kDegraded ? factor : 1.0;
  s->fault_since_s = t;
}

double OnOffValve::MaxSwitchingFrequencyHz() const {
  const double period = ResponseTimeOnS() + ResponseTimeOffS();
  return period > 0.0 ? 1.0 / period : kInf;
}

double EngineCyclesPerHour(double rpm) { return 3600.0 / CycleDurationS(rpm); }

double ValveLifetimeHours(double switches_per_engine_cycle, double engine_cycles_per_hour,
                          double rated_switching_cycles) {
  const double switching_cycles_per_hour = 0.5 * switches_per_engine_cycle * engine_cycles_per_hour;
  if (switching_cycles_per_hour <= 0.0) return kInf;
  return rated_switching_cycles / switching_cycles_per_hour;
}

}  // namespace digihyd
