#include "valvebank/on_off_valve.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/config.h"
#include "core/crank_angle.h"
#include "core/orifice.h"
#include "valvebank/valve_switching.h"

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

// The switching law of valvebank/valve_switching.h with this valve's times and ramp.
SwitchingLaw<double> LawOf(const OnOffValveParams& p) {
  return {{p.delay_on_s, p.transition_on_s, p.delay_off_s, p.transition_off_s},
          p.ramp == ValveRamp::kSmooth};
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

// One constant-force segment (valvebank/valve_switching.h, the law the fit replays with Jets).
void OnOffValve::MotionAt(bool toward_open, double t0, double x0, double t, double* x,
                          double* rate) const {
  *x = SwitchingMotion(toward_open, t0, x0, t, TransitionS(toward_open),
                       params_.ramp == ValveRamp::kSmooth, rate);
}

double OnOffValve::MotionEnd(bool toward_open, double t0, double x0) const {
  const double target = toward_open ? 1.0 : 0.0;
  return t0 + TransitionS(toward_open) * std::abs(target - x0);
}

// The motion command dynamics give at t, faults not included.
void OnOffValve::ActiveMotion(double t, const OnOffValveState& s, double* x, double* rate) const {
  *x = SwitchingOpening(s, t, LawOf(params_), rate);
}

bool OnOffValve::Command(bool open, double t, OnOffValveState* s) const {
  if (!SwitchingCommand(open, t, LawOf(params_), s)) return false;
  ++s->switch_count;
  s->last_edge_s = t;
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
  if (IsStuck(s.fault)) return kInf;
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
