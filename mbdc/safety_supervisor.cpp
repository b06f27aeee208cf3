#include "mbdc/safety_supervisor.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <fmt/format.h>

#include "core/orifice.h"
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
    case SupervisorEventKind::kValveFlowFault:
      return "valve_flow_fault";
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
    case SupervisorEventKind::kValveFlowFault:
      return fmt::format(
          "flow into A {:.2f} L/min above the commanded code's: a valve does not follow its "
          "command (closing authority now {:.2f})",
          units::ToLpm(v), l);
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
  p.closing_pressure_pa = units::MPa(s.Number(
      "closing_pressure_mpa", p.closing_pressure_pa / units::kPaPerMPa, Range::Positive()));
  p.min_authority = s.Number("min_authority", p.min_authority, {0.01, 1.0});
  p.flow_check = s.Boolean("flow_check", p.flow_check);
  p.flow_excess_fraction =
      s.Number("flow_excess_fraction", p.flow_excess_fraction, Range::Positive());
  p.flow_min_share = s.Number("flow_min_share", p.flow_min_share, {0.0, 1.0});
  p.flow_check_s =
      units::Ms(s.Number("flow_check_ms", units::ToMs(p.flow_check_s), Range::Positive()));
  p.tell_detected_faults = s.Boolean("tell_detected_faults", p.tell_detected_faults);
  p.valve_fault_action = ReadAction(s, "valve_fault_action", p.valve_fault_action);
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
  authority_ = step_authority_ = 1.0;
  if (context_.supply_bank != nullptr) valves_p_ = context_.supply_bank->InitialState();
  if (context_.tank_bank != nullptr) valves_t_ = context_.tank_bank->InitialState();
  last_p_a_pa_ = 0.0;
  last_p_tank_pa_ = units::kAtmosphericPa;
  last_p_supply_pa_ = context_.supply_pressure_pa;
  excess_for_s_ = 0.0;
  excess_candidate_ = -1;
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
  // Far enough ahead to cover a closing from the outer limit at this speed.
  const double closing_deg = params_.position_max_m / closing_speed_m_s * CrankRateDegPerS(rpm);
  const double end = theta_deg + std::max(params_.clip_horizon_deg,
                                          std::min(720.0, params_.clip_lead_deg + closing_deg));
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

void SafetySupervisor::OnValveFault(ValveEdge edge, int index, ValveFault fault, double factor) {
  const ValveBank* bank = edge == ValveEdge::kSupply ? context_.supply_bank : context_.tank_bank;
  if (bank != nullptr && index >= 0 && index < bank->valve_count()) {
    bank->SetFault(index, fault, factor, last_time_s_,
                   edge == ValveEdge::kSupply ? &valves_p_ : &valves_t_);
  }
  UpdateAuthority(last_p_tank_pa_);
  inner_->OnValveFault(edge, index, fault, factor);
}

std::uint32_t SafetySupervisor::FaultMask(ValveEdge edge, ValveFault fault) const {
  // The own valve copy holds every known fault (told through OnValveFault or found by the flow
  // check): the masks are read off it, not kept beside it.
  const bool supply = edge == ValveEdge::kSupply;
  const ValveBank* bank = supply ? context_.supply_bank : context_.tank_bank;
  if (bank == nullptr) return 0u;
  const ValveBankState& state = supply ? valves_p_ : valves_t_;
  std::uint32_t mask = 0;
  for (int i = 0; i < bank->valve_count(); ++i) {
    if (state.valves[i].fault == fault) mask |= 1u << i;
  }
  return mask;
}

double SafetySupervisor::CodeK(ValveEdge edge, std::uint32_t code) const {
  const bool supply = edge == ValveEdge::kSupply;
  const ValveBank* bank = supply ? context_.supply_bank : context_.tank_bank;
  if (bank == nullptr) return 0.0;
  const std::uint32_t passing =
      (code & ~FaultMask(edge, ValveFault::kStuckClosed)) | FaultMask(edge, ValveFault::kStuckOpen);
  double sum = 0.0;
  for (int i = 0; i < bank->valve_count(); ++i) {
    if ((passing >> i) & 1u) sum += bank->valve(i).NominalFlowCoefficient();
  }
  return sum;
}

void SafetySupervisor::UpdateAuthority(double p_tank_pa) {
  if (context_.tank_bank == nullptr || context_.supply_bank == nullptr) return;
  // a = (K_T,avail g(p_c - p_T) - K_P,stuck g(p_S - p_c)) / (K_T,all g(p_c - p_T)): the safe
  // state's quasi-steady closing flow against the healthy one's.
  const double dpt = context_.orifice_transition_pa, pc = params_.closing_pressure_pa;
  const std::uint32_t all_t = (1u << context_.tank_valves) - 1u;
  const double g_t = OrificeG(pc - p_tank_pa, dpt);
  const double g_p = OrificeG(context_.supply_pressure_pa - pc, dpt);
  const double healthy = context_.tank_bank->FullFlowCoefficient() * g_t;
  const double now = CodeK(ValveEdge::kTank, all_t) * g_t - CodeK(ValveEdge::kSupply, 0) * g_p;
  authority_ = healthy > 0.0 ? std::clamp(now / healthy, params_.min_authority, 1.0) : 1.0;
}

void SafetySupervisor::CheckFlow(const Measurements& m, double crank, double dt) {
  step_authority_ = authority_;
  if (context_.tank_bank == nullptr || context_.supply_bank == nullptr || !params_.flow_check ||
      steps_ == 0 || !(dt > 0.0) || mode_ == SupervisorMode::kSafeState) {
    excess_for_s_ = 0.0;
    return;
  }
  // A reading the position check rejects (out of range, impossible jump) is no flow evidence.
  if (!(m.position_m >= params_.position_min_m && m.position_m <= params_.position_max_m) ||
      std::abs(m.position_m - last_position_m_) > params_.max_speed_m_s * dt) {
    excess_for_s_ = 0.0;
    return;
  }
  const double t = m.time_s, t_mid = t - 0.5 * dt;
  // Q_meas = A_A dy/dt + C_A(y) dp_A/dt (continuity of chamber A) over the last step.
  const double y = m.position_m, pa = m.p_a_pa;
  const double c_a = (context_.dead_volume_a_m3 + context_.area_a_m2 * std::max(0.0, y)) /
                     context_.bulk_modulus_pa;
  const double q_meas =
      context_.area_a_m2 * (y - last_position_m_) / dt + c_a * (pa - last_p_a_pa_) / dt;
  const double dpt = context_.orifice_transition_pa;
  // Near tank pressure chamber A may cavitate: its volume then grows at the vapour pressure and
  // the continuity above says nothing (a stuck-open supply valve keeps p_A high anyway).
  constexpr double kMinJudgedDpPa = 1e6;  // below it the orifice flows say too little
  if (std::min(pa, last_p_a_pa_) - m.p_tank_pa < kMinJudgedDpPa) {
    excess_for_s_ = 0.0;
    return;
  }
  // The flows over the step at its mid-step pressures (p_A can move MPa in a step).
  const double pa_mid = 0.5 * (pa + last_p_a_pa_);
  const double dp_p = 0.5 * (m.p_supply_pa + last_p_supply_pa_) - pa_mid;
  const double dp_t = pa_mid - 0.5 * (m.p_tank_pa + last_p_tank_pa_);
  const double g_p = OrificeG(dp_p, dpt), g_t = OrificeG(dp_t, dpt);
  const ValveBank& sb = *context_.supply_bank;
  const ValveBank& tb = *context_.tank_bank;
  double k_p = 0.0, k_t = 0.0;
  for (int i = 0; i < sb.valve_count(); ++i)
    k_p += sb.valve(i).Conductance(t_mid, valves_p_.valves[i]);
  for (int i = 0; i < tb.valve_count(); ++i)
    k_t += tb.valve(i).Conductance(t_mid, valves_t_.valves[i]);
  const double excess = q_meas - (k_p * g_p - k_t * g_t);
  // The candidate whose missing (tank) or extra (supply) flow best matches the excess.
  double best_err = std::numeric_limits<double>::infinity(), best_q = 0.0;
  ValveEdge edge = ValveEdge::kTank;
  int index = -1;
  auto offer = [&](ValveEdge e, int i, double q) {
    if (std::abs(excess - q) < best_err) {
      best_err = std::abs(excess - q);
      best_q = q;
      edge = e;
      index = i;
    }
  };
  const std::uint32_t known_t = stuck_closed(ValveEdge::kTank) | stuck_open(ValveEdge::kTank);
  const std::uint32_t known_p = stuck_closed(ValveEdge::kSupply) | stuck_open(ValveEdge::kSupply);
  for (int i = 0; i < tb.valve_count() && dp_t >= kMinJudgedDpPa; ++i) {
    const OnOffValve& v = tb.valve(i);
    if ((known_t >> i) & 1u || v.Opening(t_mid, valves_t_.valves[i]) < 0.5) continue;
    offer(ValveEdge::kTank, i, v.Conductance(t_mid, valves_t_.valves[i]) * g_t);
  }
  for (int i = 0; i < sb.valve_count() && dp_p >= kMinJudgedDpPa; ++i) {
    const OnOffValve& v = sb.valve(i);
    if ((known_p >> i) & 1u || v.Opening(t_mid, valves_p_.valves[i]) > 0.1) continue;
    offer(ValveEdge::kSupply, i, v.NominalFlowCoefficient() * g_p);
  }
  // Only an excess that costs the safe state a share of its closing flow (smaller ones are
  // within the collision check's margin, and within the measurement noise).
  const double full_t = tb.FullFlowCoefficient() * g_t;
  if (index < 0 || !(excess > params_.flow_excess_fraction * best_q) ||
      !(excess > params_.flow_min_share * full_t)) {
    excess_for_s_ = 0.0;
    return;
  }
  // Evidence before identification: the excess is closing flow the safe state would not have
  // now, so the piston checks of this step already use the authority it leaves.
  if (full_t > 0.0) {
    step_authority_ = std::clamp(1.0 - excess / full_t, params_.min_authority, step_authority_);
  }
  // The same valve must explain the excess throughout (a stuck-closed tank valve and a stuck-open
  // supply valve both show as excess inflow; their flows change differently with p_A and time).
  const int candidate = (edge == ValveEdge::kTank ? 16 : 0) + index;
  if (candidate != excess_candidate_) excess_for_s_ = 0.0;
  excess_candidate_ = candidate;
  excess_for_s_ += dt;
  if (!Reached(excess_for_s_, params_.flow_check_s)) return;
  excess_for_s_ = 0.0;
  const ValveFault fault =
      edge == ValveEdge::kTank ? ValveFault::kStuckClosed : ValveFault::kStuckOpen;
  (edge == ValveEdge::kTank ? tb : sb)
      .SetFault(index, fault, 1.0, t, edge == ValveEdge::kTank ? &valves_t_ : &valves_p_);
  UpdateAuthority(m.p_tank_pa);
  if (params_.tell_detected_faults) inner_->OnValveFault(edge, index, fault, 1.0);
  // Logged for every detected valve (the kind bit would keep a second one silent).
  logged_kinds_ &= ~(1u << static_cast<int>(SupervisorEventKind::kValveFlowFault));
  Request(t, crank, SupervisorEventKind::kValveFlowFault, params_.valve_fault_action, excess,
          authority_);
  step_authority_ = std::min(step_authority_, authority_);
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

  // First the flow check: a valve found stuck lowers the authority the piston checks use now.
  CheckFlow(m, crank, dt);

  // Piston: clip the reference, alert on a measured lift in the safety zone. No reference
  // below the piston curve's lowest point less the zone can be clipped.
  const double lowest =
      context_.geometry.valve_clearance_at_tdc_m - context_.geometry.safety_zone_m;
  const double clip_speed = authority_ * params_.clip_closing_speed_m_s;
  const double check_speed = step_authority_ * params_.collision_check_speed_m_s;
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
                         ? PistonLimitM(crank, good_rpm_, clip_speed)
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
    ref.velocity_m_s = (PistonLimitM(crank + h, good_rpm_, clip_speed) -
                        PistonLimitM(crank - h, good_rpm_, clip_speed)) /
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
    const double risk = PistonLimitM(crank, good_rpm_, check_speed);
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
  if (context_.supply_bank != nullptr && context_.tank_bank != nullptr) {
    context_.supply_bank->ApplyCode(out->supply_code, t, &valves_p_);
    context_.tank_bank->ApplyCode(out->tank_code, t, &valves_t_);
  }
  last_p_a_pa_ = m.p_a_pa;
  last_p_tank_pa_ = m.p_tank_pa;
  last_p_supply_pa_ = m.p_supply_pa;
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
