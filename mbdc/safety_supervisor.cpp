#include "mbdc/safety_supervisor.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <fmt/format.h>

#include "core/units.h"

namespace digihyd {

namespace {

constexpr double kFrozenStepM = 1e-7;  // a reading that moves less than this has not changed

// Time constant of the clipped closing's approach to the seat.
constexpr double kRampTimeConstantS = 1e-3;

// A timer summed from control periods has reached `limit` (summation rounding allowed).
bool Reached(double timer_s, double limit_s) { return timer_s > 0.0 && timer_s >= limit_s - 1e-9; }

std::string ActionText(SupervisorAction a) { return std::string(SupervisorActionName(a)); }

SupervisorAction ActionFromName(const std::string& s) {
  if (s == "continue") return SupervisorAction::kContinue;
  if (s == "limp") return SupervisorAction::kLimp;
  if (s == "controlled_shutdown") return SupervisorAction::kControlledShutdown;
  return SupervisorAction::kFastShutdown;
}

SupervisorAction ReadAction(const ConfigNode& s, std::string_view key, SupervisorAction d) {
  return ActionFromName(
      s.Choice(key, ActionText(d), {"continue", "limp", "controlled_shutdown", "fast_shutdown"}));
}

// How far an action goes (actions only escalate).
int Severity(SupervisorAction a) {
  switch (a) {
    case SupervisorAction::kLimp:
      return 1;
    case SupervisorAction::kControlledShutdown:
      return 2;
    case SupervisorAction::kFastShutdown:
    case SupervisorAction::kSafeState:
      return 3;
    default:
      return 0;
  }
}

int Severity(SupervisorMode m) { return static_cast<int>(m); }

}  // namespace

std::string_view SupervisorActionName(SupervisorAction a) {
  switch (a) {
    case SupervisorAction::kContinue:
      return "continue";
    case SupervisorAction::kReducedLift:
      return "reduced_lift";
    case SupervisorAction::kClip:
      return "clip";
    case SupervisorAction::kVirtualAngle:
      return "virtual_angle";
    case SupervisorAction::kResume:
      return "resume";
    case SupervisorAction::kLimp:
      return "limp";
    case SupervisorAction::kControlledShutdown:
      return "controlled_shutdown";
    case SupervisorAction::kFastShutdown:
      return "fast_shutdown";
    case SupervisorAction::kSafeState:
      return "safe_state";
  }
  return "unknown";
}

std::string_view SupervisorEventKindName(SupervisorEventKind k) {
  switch (k) {
    case SupervisorEventKind::kStartupCheck:
      return "startup_check";
    case SupervisorEventKind::kStartupStrokes:
      return "startup_strokes";
    case SupervisorEventKind::kReferenceClipped:
      return "reference_clipped";
    case SupervisorEventKind::kPistonZone:
      return "piston_zone";
    case SupervisorEventKind::kCollisionRisk:
      return "collision_risk";
    case SupervisorEventKind::kCrankLoss:
      return "crank_loss";
    case SupervisorEventKind::kCrankVirtualLimit:
      return "crank_virtual_limit";
    case SupervisorEventKind::kCrankRestored:
      return "crank_restored";
    case SupervisorEventKind::kPositionOutOfRange:
      return "position_out_of_range";
    case SupervisorEventKind::kPositionJump:
      return "position_jump";
    case SupervisorEventKind::kPositionFrozen:
      return "position_frozen";
    case SupervisorEventKind::kTrackingError:
      return "tracking_error";
    case SupervisorEventKind::kSupplyLow:
      return "supply_low";
    case SupervisorEventKind::kShutdownComplete:
      return "shutdown_complete";
  }
  return "unknown";
}

std::string DescribeSupervisorEvent(const SupervisorEvent& e) {
  const double v = e.value, l = e.limit;
  switch (e.kind) {
    case SupervisorEventKind::kStartupCheck:
      return fmt::format("start-up check failed: {:.3f} against {:.3f} (mm or MPa)",
                         v < 1.0 ? v * 1e3 : v * 1e-6, l < 1.0 ? l * 1e3 : l * 1e-6);
    case SupervisorEventKind::kStartupStrokes:
      return fmt::format("first {:.0f} strokes at {:.0f} % lift", v, 100.0 * l);
    case SupervisorEventKind::kReferenceClipped:
      return fmt::format("reference clipped by {:.3f} mm to the piston limit {:.3f} mm", v * 1e3,
                         l * 1e3);
    case SupervisorEventKind::kPistonZone:
      return fmt::format("measured lift {:.3f} mm inside the safety zone (limit {:.3f} mm)",
                         v * 1e3, l * 1e3);
    case SupervisorEventKind::kCollisionRisk:
      return fmt::format(
          "measured lift {:.3f} mm above {:.3f} mm: the valve cannot close in "
          "front of the piston any more",
          v * 1e3, l * 1e3);
    case SupervisorEventKind::kCrankLoss:
      return fmt::format(
          "crank angle advanced {:.2f} deg in one step (expected {:.2f}): virtual "
          "angle from the last rpm",
          v, l);
    case SupervisorEventKind::kCrankVirtualLimit:
      return fmt::format("virtual angle ran {:.0f} deg (limit {:.0f} deg)", v, l);
    case SupervisorEventKind::kCrankRestored:
      return fmt::format("crank angle plausible again after {:.0f} deg virtual", v);
    case SupervisorEventKind::kPositionOutOfRange:
      return fmt::format("position {:.3f} mm out of range (limit {:.3f} mm)", v * 1e3, l * 1e3);
    case SupervisorEventKind::kPositionJump:
      return fmt::format("position jumped {:.3f} mm in one step (limit {:.3f} mm)", v * 1e3,
                         l * 1e3);
    case SupervisorEventKind::kPositionFrozen:
      return fmt::format(
          "position unchanged for {:.2f} ms while the reference moves (limit "
          "{:.2f} ms)",
          v * 1e3, l * 1e3);
    case SupervisorEventKind::kTrackingError:
      return fmt::format(
          "|tracking error| {:.3f} mm above {:.3f} mm{}", v * 1e3, l * 1e3,
          e.action == SupervisorAction::kLimp ? ", reduced engine load requested" : "");
    case SupervisorEventKind::kSupplyLow:
      return fmt::format(
          "supply pressure {:.2f} MPa below {:.2f} MPa{}", v * 1e-6, l * 1e-6,
          e.action == SupervisorAction::kLimp ? ", reduced engine load requested" : "");
    case SupervisorEventKind::kShutdownComplete:
      return fmt::format("valve at {:.3f} mm for {:.1f} ms: all valves to the safe state", v * 1e3,
                         l * 1e3);
  }
  return "";
}

SupervisorParams LoadSupervisorSection(const ConfigNode& s) {
  SupervisorParams p;
  const Range frac{0.0, 1.0, true};
  p.enabled = s.Boolean("enabled", p.enabled);
  p.startup_strokes = s.Integer("startup_strokes", p.startup_strokes, 0, 1000);
  p.startup_lift_fraction = s.Number("startup_lift_fraction", p.startup_lift_fraction, frac);
  p.startup_offset_tolerance_m = units::Mm(s.Number(
      "startup_offset_tolerance_mm", units::ToMm(p.startup_offset_tolerance_m), Range::Positive()));
  p.min_supply_fraction = s.Number("min_supply_fraction", p.min_supply_fraction, {0.0, 1.0});
  p.clip_lead_deg = s.Number("clip_lead_deg", p.clip_lead_deg, {0.0, 90.0});
  p.clip_horizon_deg = s.Number("clip_horizon_deg", p.clip_horizon_deg, {0.0, 360.0});
  p.clip_closing_speed_m_s =
      s.Number("clip_closing_speed_m_s", p.clip_closing_speed_m_s, Range::Positive());
  p.piston_zone_action = ReadAction(s, "piston_zone_action", p.piston_zone_action);
  p.collision_check_speed_m_s =
      s.Number("collision_check_speed_m_s", p.collision_check_speed_m_s, Range::Positive());
  p.collision_action = ReadAction(s, "collision_action", p.collision_action);
  p.crank_tolerance = s.Number("crank_tolerance", p.crank_tolerance, frac);
  p.crank_loss_max_deg = s.Number("crank_loss_max_deg", p.crank_loss_max_deg, {0.0, 7200.0});
  p.crank_loss_action = ReadAction(s, "crank_loss_action", p.crank_loss_action);
  p.position_min_m =
      units::Mm(s.Number("position_min_mm", units::ToMm(p.position_min_m), {-100.0, 100.0}));
  p.position_max_m =
      units::Mm(s.Number("position_max_mm", units::ToMm(p.position_max_m), {-100.0, 100.0}));
  if (p.position_max_m <= p.position_min_m) {
    s.Fail("position_max_mm", "a value above position_min_mm");
  }
  p.max_speed_m_s = s.Number("max_speed_m_s", p.max_speed_m_s, Range::Positive());
  p.frozen_s = units::Ms(s.Number("frozen_ms", units::ToMs(p.frozen_s), Range::Positive()));
  p.frozen_min_speed_m_s =
      s.Number("frozen_min_speed_m_s", p.frozen_min_speed_m_s, Range::Positive());
  p.position_fault_action = ReadAction(s, "position_fault_action", p.position_fault_action);
  auto mm = [&](std::string_view key, double dflt) {
    return units::Mm(s.Number(key, units::ToMm(dflt), Range::Positive()));
  };
  p.warn_error_m = mm("warn_error_mm", p.warn_error_m);
  p.limp_error_m = mm("limp_error_mm", p.limp_error_m);
  p.shutdown_error_m = mm("shutdown_error_mm", p.shutdown_error_m);
  p.fast_shutdown_error_m = mm("fast_shutdown_error_mm", p.fast_shutdown_error_m);
  if (p.limp_error_m < p.warn_error_m) s.Fail("limp_error_mm", "a level >= warn_error_mm");
  if (p.shutdown_error_m < p.limp_error_m) s.Fail("shutdown_error_mm", "a level >= limp_error_mm");
  if (p.fast_shutdown_error_m < p.shutdown_error_m) {
    s.Fail("fast_shutdown_error_mm", "a level >= shutdown_error_mm");
  }
  p.trigger_s = units::Ms(s.Number("trigger_ms", units::ToMs(p.trigger_s), Range::NonNegative()));
  p.supply_limp_fraction = s.Number("supply_limp_fraction", p.supply_limp_fraction, {0.0, 1.0});
  p.supply_shutdown_fraction =
      s.Number("supply_shutdown_fraction", p.supply_shutdown_fraction, {0.0, 1.0});
  p.limp_lift_fraction = s.Number("limp_lift_fraction", p.limp_lift_fraction, frac);
  p.seated_position_m = mm("seated_position_mm", p.seated_position_m);
  p.settle_s = units::Ms(s.Number("settle_ms", units::ToMs(p.settle_s), Range::NonNegative()));
  return p;
}

SafetySupervisor::SafetySupervisor(const SupervisorParams& params, const SupervisorContext& context,
                                   std::unique_ptr<Controller> inner)
    : params_(params), context_(context), inner_(std::move(inner)) {
  if (!inner_) throw InputError("safety supervisor: no controller to supervise");
  if (!(context_.period_s > 0.0) || !(context_.supply_pressure_pa > 0.0)) {
    throw InputError("safety supervisor: control period and supply pressure must be > 0");
  }
  if (params_.position_max_m <= params_.position_min_m) {
    throw InputError("safety supervisor: position_max must be above position_min");
  }
  if (!(params_.clip_closing_speed_m_s > 0.0)) {
    throw InputError("safety supervisor: clip_closing_speed_m_s must be > 0");
  }
  for (std::size_t i = 0; i < piston_table_m_.size(); ++i) {
    piston_table_m_[i] = PistonCurveM(context_.geometry, static_cast<double>(i));
  }
  Reset();
}

void SafetySupervisor::Reset() {
  inner_->Reset();
  event_count_ = dropped_events_ = 0;
  steps_ = 0;
  mode_ = SupervisorMode::kNormal;
  limp_requested_ = shutdown_requested_ = holding_closed_ = false;
  lift_scale_ = params_.startup_strokes > 0 ? params_.startup_lift_fraction : 1.0;
  seated_since_s_ = -1.0;
  strokes_started_ = 0;
  was_closed_ = true;
  reference_modified_ = false;
  ramp_active_ = false;
  ramp_start_s_ = ramp_start_m_ = 0.0;
  clipped_this_stroke_ = zone_this_stroke_ = warned_this_stroke_ = false;
  logged_kinds_ = 0;
  crank_lost_ = false;
  last_crank_deg_ = last_time_s_ = good_crank_deg_ = good_time_s_ = good_rpm_ = 0.0;
  last_position_m_ = frozen_for_s_ = 0.0;
  warn_for_s_ = limp_for_s_ = shutdown_for_s_ = fast_for_s_ = 0.0;
  supply_limp_for_s_ = supply_shutdown_for_s_ = 0.0;
}

double SafetySupervisor::PistonCurveAtM(double theta_deg) const {
  const double w = WrapCrankAngleDeg(theta_deg);
  const auto i = std::min(static_cast<std::size_t>(w), piston_table_m_.size() - 2);
  const double f = w - static_cast<double>(i);
  return piston_table_m_[i] + f * (piston_table_m_[i + 1] - piston_table_m_[i]);
}

double SafetySupervisor::PistonLimitM(double theta_deg, double rpm,
                                      double closing_speed_m_s) const {
  const double zone = context_.geometry.safety_zone_m;
  const double slope = closing_speed_m_s / CrankRateDegPerS(rpm);  // m per deg
  auto limit_at = [&](double phi) {
    return PistonCurveAtM(phi) - zone +
           slope * std::max(0.0, phi - theta_deg - params_.clip_lead_deg);
  };
  const double end = theta_deg + params_.clip_horizon_deg;
  double c = std::min(limit_at(theta_deg), limit_at(end));
  // Whole degrees in between (the table's knots, where the piecewise-linear curve has its
  // minimum), TDCs included.
  for (double phi = std::ceil(theta_deg); phi < end; phi += 1.0) c = std::min(c, limit_at(phi));
  return c;
}

void SafetySupervisor::ClosingRamp(double since_s, double* y_m, double* v_m_s) const {
  // dy/dt = -min(v_close, y / tau): linear at v_close, then exponential onto the seat.
  const double v = params_.clip_closing_speed_m_s, tau = kRampTimeConstantS;
  const double y_knee = v * tau;
  const double t_knee = std::max(0.0, (ramp_start_m_ - y_knee) / v);
  if (since_s < t_knee) {
    *y_m = ramp_start_m_ - v * since_s;
    *v_m_s = -v;
    return;
  }
  *y_m = std::min(ramp_start_m_, y_knee) * std::exp(-(since_s - t_knee) / tau);
  *v_m_s = -*y_m / tau;
}

void SafetySupervisor::Log(double t, double crank, SupervisorEventKind kind,
                           SupervisorAction action, double value, double limit) {
  if (event_count_ >= kEventCapacity) {
    ++dropped_events_;
    return;
  }
  events_[event_count_++] = {t, crank, kind, action, value, limit};
}

void SafetySupervisor::Request(double t, double crank, SupervisorEventKind kind,
                               SupervisorAction action, double value, double limit) {
  const std::uint32_t bit = 1u << static_cast<int>(kind);
  const bool escalates = Severity(action) > Severity(mode_);
  if (!escalates && (logged_kinds_ & bit) != 0) return;
  logged_kinds_ |= bit;
  Log(t, crank, kind, escalates || Severity(action) == 0 ? action : SupervisorAction::kContinue,
      value, limit);
  if (!escalates) return;
  switch (action) {
    case SupervisorAction::kLimp:
      mode_ = SupervisorMode::kLimp;
      limp_requested_ = true;
      break;
    case SupervisorAction::kControlledShutdown:
      mode_ = SupervisorMode::kControlledShutdown;
      shutdown_requested_ = true;
      break;
    case SupervisorAction::kFastShutdown:
    case SupervisorAction::kSafeState:
      mode_ = SupervisorMode::kSafeState;
      break;
    default:
      break;
  }
}

void SafetySupervisor::CheckCrank(const Measurements& m, double* crank_deg) {
  const double dt = m.time_s - last_time_s_;
  const double expected = CrankRateDegPerS(good_rpm_) * dt;
  double d = WrapCrankAngleDeg(m.crank_deg - last_crank_deg_);
  if (d >= 360.0) d -= 720.0;
  const bool plausible = std::abs(d - expected) <= params_.crank_tolerance * expected;
  const double t = m.time_s;
  if (plausible) {
    if (crank_lost_) {
      crank_lost_ = false;
      Log(t, m.crank_deg, SupervisorEventKind::kCrankRestored, SupervisorAction::kResume,
          CrankRateDegPerS(good_rpm_) * (t - good_time_s_), params_.crank_loss_max_deg);
    }
    good_crank_deg_ = m.crank_deg;
    good_time_s_ = t;
    good_rpm_ = m.rpm;
    *crank_deg = m.crank_deg;
    return;
  }
  const double ran = CrankRateDegPerS(good_rpm_) * (t - good_time_s_);
  *crank_deg = WrapCrankAngleDeg(good_crank_deg_ + ran);
  if (!crank_lost_) {
    crank_lost_ = true;
    Log(t, *crank_deg, SupervisorEventKind::kCrankLoss, SupervisorAction::kVirtualAngle, d,
        expected);
  }
  if (ran > params_.crank_loss_max_deg) {
    Request(t, *crank_deg, SupervisorEventKind::kCrankVirtualLimit, params_.crank_loss_action, ran,
            params_.crank_loss_max_deg);
  }
}

void SafetySupervisor::CheckPosition(const Measurements& m, double crank,
                                     const ReferenceSample& ref) {
  const double t = m.time_s, y = m.position_m;
  const SupervisorAction a = params_.position_fault_action;
  if (!(y >= params_.position_min_m && y <= params_.position_max_m)) {
    Request(t, crank, SupervisorEventKind::kPositionOutOfRange, a, y,
            y < params_.position_min_m ? params_.position_min_m : params_.position_max_m);
  }
  if (steps_ == 0) return;
  const double dt = t - last_time_s_;
  const double dy = std::abs(y - last_position_m_);
  const double max_step = params_.max_speed_m_s * dt;
  if (dy > max_step) Request(t, crank, SupervisorEventKind::kPositionJump, a, dy, max_step);
  if (mode_ != SupervisorMode::kSafeState &&
      std::abs(ref.velocity_m_s) >= params_.frozen_min_speed_m_s && dy <= kFrozenStepM) {
    frozen_for_s_ += dt;
  } else {
    frozen_for_s_ = 0.0;
  }
  if (Reached(frozen_for_s_, params_.frozen_s)) {
    Request(t, crank, SupervisorEventKind::kPositionFrozen, a, frozen_for_s_, params_.frozen_s);
  }
}

void SafetySupervisor::SafeCommand(ValveCommand* out) const {
  out->spool_demand = -1.0;
  out->supply_code = 0;
  out->tank_code = context_.tank_valves > 0 ? (1u << context_.tank_valves) - 1u : 0u;
  out->mode = CommandMode::kVent;
}

void SafetySupervisor::Step(const Measurements& m_in, const ReferenceSample& ref_in,
                            ValveCommand* out) {
  Measurements m = m_in;
  ReferenceSample ref = ref_in;
  const double t = m.time_s;
  const double dt = steps_ == 0 ? context_.period_s : t - last_time_s_;
  double crank = m.crank_deg;
  if (steps_ == 0) {
    good_crank_deg_ = m.crank_deg;
    good_time_s_ = t;
    good_rpm_ = m.rpm;
    const double y = std::abs(m.position_m);
    const double p_min = params_.min_supply_fraction * context_.supply_pressure_pa;
    if (!(y <= params_.startup_offset_tolerance_m)) {
      Request(t, crank, SupervisorEventKind::kStartupCheck, SupervisorAction::kFastShutdown, y,
              params_.startup_offset_tolerance_m);
    } else if (!(m.p_supply_pa >= p_min)) {
      Request(t, crank, SupervisorEventKind::kStartupCheck, SupervisorAction::kFastShutdown,
              m.p_supply_pa, p_min);
    }
    if (params_.startup_strokes > 0) {
      Log(t, crank, SupervisorEventKind::kStartupStrokes, SupervisorAction::kReducedLift,
          params_.startup_strokes, params_.startup_lift_fraction);
    }
  } else {
    CheckCrank(m, &crank);
  }
  m.crank_deg = crank;
  if (crank_lost_) {
    if (context_.reference != nullptr) {
      context_.reference->Sample(crank, good_rpm_, &ref);
    } else {
      Request(t, crank, SupervisorEventKind::kCrankVirtualLimit, params_.crank_loss_action, 0.0,
              0.0);
    }
  }

  // Event boundaries: the lift scale and the hold change only while the reference is closed.
  const bool closed = ref.phase == ProfilePhase::kClosed;
  if (!closed && was_closed_) {
    ++strokes_started_;
    ramp_active_ = false;
    clipped_this_stroke_ = zone_this_stroke_ = warned_this_stroke_ = false;
  }
  was_closed_ = closed;
  if (closed) {
    double scale = strokes_started_ < params_.startup_strokes ? params_.startup_lift_fraction : 1.0;
    if (limp_requested_) scale = std::min(scale, params_.limp_lift_fraction);
    lift_scale_ = scale;
    if (shutdown_requested_) holding_closed_ = true;
  }
  if (holding_closed_ || lift_scale_ != 1.0 || crank_lost_ || mode_ == SupervisorMode::kSafeState) {
    reference_modified_ = true;
  }
  if (holding_closed_) {
    ref.target_m = ref.position_m = ref.velocity_m_s = ref.accel_m_s2 = 0.0;
    ref.phase = ProfilePhase::kClosed;
  } else if (lift_scale_ != 1.0) {
    ref.target_m *= lift_scale_;
    ref.position_m *= lift_scale_;
    ref.velocity_m_s *= lift_scale_;
    ref.accel_m_s2 *= lift_scale_;
    ref.max_lift_m *= lift_scale_;
  }

  // Piston: clip the reference, alert on a measured lift in the safety zone. No reference
  // below the piston curve's lowest point less the zone can be clipped.
  const double lowest =
      context_.geometry.valve_clearance_at_tdc_m - context_.geometry.safety_zone_m;
  if (ramp_active_) {
    // A closing that had to be clipped is finished on the closing ramp (no hovering under the
    // piston, where a trapped chamber A makes the valve rebound).
    double ramp = 0.0, ramp_v = 0.0;
    ClosingRamp(t - ramp_start_s_, &ramp, &ramp_v);
    if (ref.position_m > ramp) {
      ref.position_m = ramp;
      ref.velocity_m_s = ramp_v;
      ref.accel_m_s2 = 0.0;
      reference_modified_ = true;
    }
    ref.target_m = std::min(ref.target_m, ramp);
  }
  const double cap = ref.position_m > lowest || ref.target_m > lowest
                         ? PistonLimitM(crank, good_rpm_)
                         : std::numeric_limits<double>::infinity();
  if (ref.position_m > cap) {
    reference_modified_ = true;
    if (!clipped_this_stroke_) {
      clipped_this_stroke_ = true;
      Log(t, crank, SupervisorEventKind::kReferenceClipped, SupervisorAction::kClip,
          ref.position_m - cap, cap);
    }
    if (!ramp_active_ && (ref.phase == ProfilePhase::kClosing || ref.velocity_m_s < 0.0)) {
      ramp_active_ = true;
      ramp_start_s_ = t;
      ramp_start_m_ = cap;
    }
    const double h = 0.25;  // deg: slope of the limit (central difference)
    ref.velocity_m_s = (PistonLimitM(crank + h, good_rpm_) - PistonLimitM(crank - h, good_rpm_)) /
                       (2.0 * h) * CrankRateDegPerS(good_rpm_);
    ref.accel_m_s2 = 0.0;
    ref.position_m = cap;
  }
  ref.target_m = std::min(ref.target_m, cap);
  const double zone = PistonCurveAtM(crank) - context_.geometry.safety_zone_m;
  if (m.position_m > zone && !zone_this_stroke_) {
    zone_this_stroke_ = true;
    Request(t, crank, SupervisorEventKind::kPistonZone, params_.piston_zone_action, m.position_m,
            zone);
  }
  if (m.position_m > lowest) {
    const double risk = PistonLimitM(crank, good_rpm_, params_.collision_check_speed_m_s);
    if (m.position_m > risk) {
      Request(t, crank, SupervisorEventKind::kCollisionRisk, params_.collision_action, m.position_m,
              risk);
    }
  }

  CheckPosition(m, crank, ref);

  // Tracking error and supply pressure.
  const double e = std::abs(ref.target_m - m.position_m);
  auto level = [&](double limit, SupervisorAction action, double* timer) {
    *timer = e > limit ? *timer + dt : 0.0;
    if (Reached(*timer, params_.trigger_s)) {
      Request(t, crank, SupervisorEventKind::kTrackingError, action, e, limit);
    }
  };
  if (mode_ != SupervisorMode::kSafeState) {
    level(params_.fast_shutdown_error_m, SupervisorAction::kFastShutdown, &fast_for_s_);
    level(params_.shutdown_error_m, SupervisorAction::kControlledShutdown, &shutdown_for_s_);
    level(params_.limp_error_m, SupervisorAction::kLimp, &limp_for_s_);
    warn_for_s_ = e > params_.warn_error_m ? warn_for_s_ + dt : 0.0;
    if (Reached(warn_for_s_, params_.trigger_s) && !warned_this_stroke_) {
      warned_this_stroke_ = true;
      Log(t, crank, SupervisorEventKind::kTrackingError, SupervisorAction::kContinue, e,
          params_.warn_error_m);
    }
    const double ps = m.p_supply_pa, p_set = context_.supply_pressure_pa;
    supply_shutdown_for_s_ =
        ps < params_.supply_shutdown_fraction * p_set ? supply_shutdown_for_s_ + dt : 0.0;
    supply_limp_for_s_ = ps < params_.supply_limp_fraction * p_set ? supply_limp_for_s_ + dt : 0.0;
    if (Reached(supply_shutdown_for_s_, params_.trigger_s)) {
      Request(t, crank, SupervisorEventKind::kSupplyLow, SupervisorAction::kControlledShutdown, ps,
              params_.supply_shutdown_fraction * p_set);
    } else if (Reached(supply_limp_for_s_, params_.trigger_s)) {
      Request(t, crank, SupervisorEventKind::kSupplyLow, SupervisorAction::kLimp, ps,
              params_.supply_limp_fraction * p_set);
    }
  }

  // Controlled shutdown: to the safe state once the held valve has settled on its seat.
  if (holding_closed_ && mode_ == SupervisorMode::kControlledShutdown) {
    if (m.position_m < params_.seated_position_m) {
      if (seated_since_s_ < 0.0) seated_since_s_ = t;
      if (t - seated_since_s_ >= params_.settle_s - 1e-9) {
        mode_ = SupervisorMode::kSafeState;
        Log(t, crank, SupervisorEventKind::kShutdownComplete, SupervisorAction::kSafeState,
            m.position_m, t - seated_since_s_);
      }
    } else {
      seated_since_s_ = -1.0;
    }
  }

  if (mode_ == SupervisorMode::kSafeState) {
    SafeCommand(out);
    inner_->FollowCommand(m, ref, *out);
  } else {
    inner_->Step(m, ref, out);
  }
  last_crank_deg_ = m_in.crank_deg;
  last_time_s_ = t;
  last_position_m_ = m.position_m;
  ++steps_;
}

void SafetySupervisor::FollowCommand(const Measurements& m, const ReferenceSample& ref,
                                     const ValveCommand& applied) {
  inner_->FollowCommand(m, ref, applied);
}

}  // namespace digihyd
