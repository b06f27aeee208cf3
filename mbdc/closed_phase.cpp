#include "mbdc/closed_phase.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/config.h"
#include "core/crank_angle.h"
#include "core/orifice.h"
#include "mbdc/valve_prediction.h"

namespace digihyd {
namespace {

[[noreturn]] void Bad(const std::string& what) { throw InputError("closed phase: " + what); }

void CheckRange(double v, double lo, double hi, const std::string& name) {
  if (!std::isfinite(v) || v < lo || v > hi) {
    Bad(name + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
        std::to_string(v));
  }
}

// The proportional pre-fill counts as reached this far below its target.
constexpr double kPrefillReachedBandPa = 0.5e6;

// A valve the closed phase can switch (a stuck one passes nothing or cannot be closed).
bool Switchable(const OnOffValveState& s) {
  return s.fault != ValveFault::kStuckClosed && s.fault != ValveFault::kStuckOpen;
}

}  // namespace

void ValidateClosedPhaseParams(const ClosedPhaseParams& p) {
  CheckRange(p.vent_after_close_deg, -90.0, 360.0, "vent_after_close_deg");
  CheckRange(p.prefill_before_open_deg, 0.0, 360.0, "prefill_before_open_deg");
  CheckRange(p.prefill_fraction, 0.0, 1.0, "prefill_fraction");
  CheckRange(p.crack_lift_m, 1e-6, 5e-3, "crack lift");
  CheckRange(p.seated_compliance_m_per_n, 0.0, 1e-3, "seated compliance");
  CheckRange(p.area_a_m2, 1e-9, 1.0, "A_A");
  CheckRange(p.area_b_m2, 0.0, 1.0, "A_B");
  CheckRange(p.crack_learning_gain, 1e-6, 1.0, "crack_learning_gain");
  CheckRange(p.initial_crack_pressure_pa, 0.0, 1e9, "initial cracking pressure");
  CheckRange(p.vent_spool_opening, 1e-6, 1.0, "vent_spool_opening");
  CheckRange(p.prefill_spool_opening, 1e-6, 1.0, "prefill_spool_opening");
  CheckRange(p.prefill_time_constant_s, 1e-5, 1.0, "pre-fill time constant");
  CheckRange(p.spool_lag_s, 0.0, 1.0, "spool lag");
  CheckRange(p.proportional_k, 1e-15, 1.0, "K_vPA");
  CheckRange(p.prefill_margin_pa, 0.0, 1e9, "pre-fill margin");
  CheckRange(p.period_s, 1e-6, 1.0, "control period");
  CheckRange(p.chamber_capacitance_m3_per_pa, 1e-30, 1.0, "chamber capacitance");
  CheckRange(p.transition_dp_pa, 1e-9, 1e9, "transition dp");
  CheckRange(p.command_latency_s, 0.0, 1.0, "command latency");
  if (!std::isfinite(p.open_start_deg) || !std::isfinite(p.close_end_deg)) {
    Bad("event angles must be finite");
  }
  const double event = WrapCrankAngleDeg(p.close_end_deg - p.open_start_deg);
  const double vent = event + p.vent_after_close_deg;
  const double prefill = 720.0 - p.prefill_before_open_deg;
  if (!(vent > 0.0 && vent < prefill)) {
    Bad("the vent (close end " + std::to_string(p.close_end_deg) + " + " +
        std::to_string(p.vent_after_close_deg) +
        " deg) must come after the opening start and before the pre-fill (open start " +
        std::to_string(p.open_start_deg) + " - " + std::to_string(p.prefill_before_open_deg) +
        " deg)");
  }
}

ClosedPhaseController::ClosedPhaseController(const ClosedPhaseParams& params,
                                             std::unique_ptr<Controller> tracking)
    : params_(params), inner_(std::move(tracking)) {
  if (!inner_) Bad("needs a tracking controller");
  ValidateClosedPhaseParams(params_);
  phi_vent_deg_ = WrapCrankAngleDeg(params_.close_end_deg - params_.open_start_deg) +
                  params_.vent_after_close_deg;
  phi_prefill_deg_ = 720.0 - params_.prefill_before_open_deg;
  Reset();
}

ClosedPhaseController::ClosedPhaseController(const ClosedPhaseParams& params,
                                             std::unique_ptr<Controller> tracking,
                                             const ValveBank& supply_bank,
                                             const ValveBank& tank_bank)
    : ClosedPhaseController(params, std::move(tracking)) {
  supply_.emplace(supply_bank);
  tank_.emplace(tank_bank);
  Reset();
}

void ClosedPhaseController::Reset() {
  inner_->Reset();
  if (supply_) {
    supply_state_ = supply_->InitialState();
    tank_state_ = tank_->InitialState();
    ChooseValves();
  }
  mode_ = CommandMode::kTrack;
  last_time_s_ = 0.0;
  crack_pressure_pa_ = params_.initial_crack_pressure_pa;
  below_crack_lift_ = false;
  rest_pressure_pa_ = 0.0;
  last_spool_demand_ = 0.0;
  prefill_aborted_ = false;
  prefill_done_ = false;
}

void ClosedPhaseController::ChooseValves() {
  // The smallest valve that can be switched and passes flow.
  auto smallest = [](const ValveBank& bank, const ValveBankState& st) {
    int best = -1;
    double best_k = std::numeric_limits<double>::infinity();
    for (int i = 0; i < bank.valve_count(); ++i) {
      const double k = bank.valve(i).FlowCoefficient(st.valves[i]);
      if (Switchable(st.valves[i]) && k > 0.0 && k < best_k) {
        best_k = k;
        best = i;
      }
    }
    return best < 0 ? 0u : 1u << best;
  };
  prefill_code_ = smallest(*supply_, supply_state_);
  vent_code_ = params_.vent_tank_valves == VentTankValves::kAll ? tank_->code_count() - 1
                                                                : smallest(*tank_, tank_state_);
}

void ClosedPhaseController::SetValveFault(bool supply_edge, int index, ValveFault fault,
                                          double factor) {
  if (!supply_) return;
  if (supply_edge) {
    supply_->SetFault(index, fault, factor, last_time_s_, &supply_state_);
  } else {
    tank_->SetFault(index, fault, factor, last_time_s_, &tank_state_);
  }
  ChooseValves();
}

void ClosedPhaseController::OnValveFault(ValveEdge edge, int index, ValveFault fault,
                                         double factor) {
  SetValveFault(edge == ValveEdge::kSupply, index, fault, factor);
  inner_->OnValveFault(edge, index, fault, factor);
}

CommandMode ClosedPhaseController::ModeAt(double crank_deg, ProfilePhase reference_phase) const {
  // The rise and the dwell always belong to the tracking controller; the vent may begin in the
  // reference's closing tail (a negative vent_after_close_deg), the pre-fill ends when the
  // reference starts to rise.
  const bool closed = reference_phase == ProfilePhase::kClosed;
  if (!params_.enabled || !(closed || reference_phase == ProfilePhase::kClosing)) {
    return CommandMode::kTrack;
  }
  const double phi = WrapCrankAngleDeg(crank_deg - params_.open_start_deg);
  if (phi < phi_vent_deg_) return CommandMode::kTrack;
  if (phi < phi_prefill_deg_) return CommandMode::kVent;
  return closed ? CommandMode::kPrefill : CommandMode::kTrack;
}

double ClosedPhaseController::LiftEstimateM(const Measurements& m) const {
  // The seated actuator presses the yoke with p_A A_A - p_B A_B (p_B: the rail, measured as
  // p_S); the tappet contact's compression under that force is not lift.
  const double force = m.p_a_pa * params_.area_a_m2 - m.p_supply_pa * params_.area_b_m2;
  return m.position_m - params_.seated_compliance_m_per_n * std::max(0.0, force);
}

void ClosedPhaseController::Learn(const Measurements& m, CommandMode mode) {
  const double lift = LiftEstimateM(m);
  if (mode != CommandMode::kTrack && lift < params_.crack_lift_m) below_crack_lift_ = true;
  // The valve still at rest (half the detection lift): the pressure it started to move from
  // is the last one seen here, not the one at detection (the chamber keeps filling while the
  // valve accelerates: 3 MPa more on the W20 MBC case at dp_evo 0).
  if (lift <= 0.5 * params_.crack_lift_m) rest_pressure_pa_ = m.p_a_pa;
  if (!below_crack_lift_ || lift <= params_.crack_lift_m) return;
  below_crack_lift_ = false;
  const double p = rest_pressure_pa_;
  crack_pressure_pa_ = crack_pressure_pa_ > 0.0 ? crack_pressure_pa_ + params_.crack_learning_gain *
                                                                           (p - crack_pressure_pa_)
                                                : p;
  if (mode == CommandMode::kPrefill) prefill_aborted_ = true;
}

void ClosedPhaseController::Vent(ValveCommand* out) const {
  out->supply_code = 0;
  out->tank_code = supply_ ? vent_code_ : 0;
  out->spool_demand = supply_ ? 0.0 : -params_.vent_spool_opening;
}

double ClosedPhaseController::PressureIfOpenUntil(const Measurements& m, double t_apply,
                                                  double t_close) const {
  // Volume the pre-fill valve passes from now on when it is commanded open at t_apply (if
  // t_close > t_apply) and closed at t_close, at today's pressure drop.
  double volume_per_g = 0.0;
  for (int i = 0; i < supply_->valve_count(); ++i) {
    const OnOffValve& v = supply_->valve(i);
    OnOffValveState s = supply_state_.valves[i];
    const bool pulse = ((prefill_code_ >> i) & 1u) != 0 && t_close > t_apply;
    if (pulse) v.Command(true, t_apply, &s);
    v.Command(false, pulse ? t_close : t_apply, &s);
    const double t_end = (pulse ? t_close : t_apply) + v.ResponseTimeOffS();
    if (t_end > m.time_s) {
      volume_per_g += MeanConductance(v, s, m.time_s, t_end) * (t_end - m.time_s);
    }
  }
  const double g = OrificeG(m.p_supply_pa - m.p_a_pa, params_.transition_dp_pa);
  return m.p_a_pa + g * volume_per_g / params_.chamber_capacitance_m3_per_pa;
}

void ClosedPhaseController::Prefill(const Measurements& m, ValveCommand* out) {
  const double target = prefill_pressure_pa();
  if (prefill_aborted_ || target <= 0.0) {
    Vent(out);
    out->mode = CommandMode::kVent;
    return;
  }
  out->tank_code = 0;
  out->supply_code = 0;
  out->spool_demand = 0.0;
  if (!supply_) {
    // Where p_A settles if the spool is sent to 0 now: the open spool still passes its flow
    // for about the spool's lag.
    const double g_p = OrificeG(m.p_supply_pa - m.p_a_pa, params_.transition_dp_pa);
    const double x = std::max(0.0, m.has_spool_position ? m.spool_position : last_spool_demand_);
    const double settles_at = m.p_a_pa + params_.proportional_k * g_p * x * params_.spool_lag_s /
                                             params_.chamber_capacitance_m3_per_pa;
    const double q_req = params_.chamber_capacitance_m3_per_pa * (target - settles_at) /
                         params_.prefill_time_constant_s;
    const double dp = q_req >= 0.0 ? m.p_supply_pa - m.p_a_pa : m.p_a_pa - m.p_tank_pa;
    const double q_full = params_.proportional_k * OrificeG(dp, params_.transition_dp_pa);
    const double u_max = params_.prefill_spool_opening;
    double u =
        q_full > 0.0 ? std::clamp(q_req / q_full, -u_max, u_max) : (q_req > 0.0 ? u_max : -u_max);
    // Once there, never fill again (a valve lifting off its seat would draw more oil).
    if (settles_at >= target - kPrefillReachedBandPa) prefill_done_ = true;
    if (prefill_done_) u = std::min(u, 0.0);
    out->spool_demand = u;
    return;
  }
  // Keep the valve open only while one more control period open still settles at or below
  // the target (own valve model, delays included); once closed, it stays closed.
  const double t_apply = m.time_s + params_.command_latency_s;
  if (!prefill_done_ && PressureIfOpenUntil(m, t_apply, t_apply + params_.period_s) > target) {
    prefill_done_ = true;
  }
  if (!prefill_done_) out->supply_code = prefill_code_;
}

void ClosedPhaseController::ApplyToModel(const ValveCommand& c, double t_apply) {
  if (!supply_) return;
  supply_->ApplyCode(c.supply_code, t_apply, &supply_state_);
  tank_->ApplyCode(c.tank_code, t_apply, &tank_state_);
}

void ClosedPhaseController::Step(const Measurements& m, const ReferenceSample& ref,
                                 ValveCommand* out) {
  const CommandMode mode = ModeAt(m.crank_deg, ref.phase);
  if (mode != CommandMode::kTrack && mode_ == CommandMode::kTrack) {
    // A closed phase begins.
    below_crack_lift_ = false;
    prefill_aborted_ = false;
    prefill_done_ = false;
  }
  Learn(m, mode);
  if (mode == CommandMode::kTrack) {
    inner_->Step(m, ref, out);
    out->mode = CommandMode::kTrack;
  } else {
    out->mode = mode;
    if (mode == CommandMode::kVent) {
      Vent(out);
    } else {
      Prefill(m, out);
    }
    inner_->FollowCommand(m, ref, *out);
  }
  ApplyToModel(*out, m.time_s + params_.command_latency_s);
  last_spool_demand_ = out->spool_demand;
  last_time_s_ = m.time_s;
  mode_ = mode;
}

void ClosedPhaseController::FollowCommand(const Measurements& m, const ReferenceSample& ref,
                                          const ValveCommand& applied) {
  inner_->FollowCommand(m, ref, applied);
  ApplyToModel(applied, m.time_s + params_.command_latency_s);
}

}  // namespace digihyd
