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

// Re-opening the pre-fill valve once p_A has fallen this far below the target (leakage).
constexpr double kRefillBandPa = 1.0e6;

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
  CheckRange(p.crack_learning_gain, 1e-6, 1.0, "crack_learning_gain");
  CheckRange(p.initial_crack_pressure_pa, 0.0, 1e9, "initial cracking pressure");
  CheckRange(p.vent_spool_opening, 1e-6, 1.0, "vent_spool_opening");
  CheckRange(p.prefill_spool_opening, 1e-6, 1.0, "prefill_spool_opening");
  CheckRange(p.prefill_band_pa, 1.0, 1e9, "pre-fill band");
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

void ClosedPhaseController::Learn(const Measurements& m, CommandMode mode) {
  if (mode != CommandMode::kTrack && m.position_m < params_.crack_lift_m) {
    below_crack_lift_ = true;
  }
  if (!below_crack_lift_ || m.position_m <= params_.crack_lift_m) return;
  // The valve cracked: p_A now balances the closing forces (plus what accelerates it).
  below_crack_lift_ = false;
  crack_pressure_pa_ =
      crack_pressure_pa_ > 0.0
          ? crack_pressure_pa_ + params_.crack_learning_gain * (m.p_a_pa - crack_pressure_pa_)
          : m.p_a_pa;
  if (mode == CommandMode::kPrefill) prefill_aborted_ = true;
}

void ClosedPhaseController::Vent(ValveCommand* out) const {
  out->supply_code = 0;
  out->tank_code = supply_ ? vent_code_ : 0;
  out->spool_demand = supply_ ? 0.0 : -params_.vent_spool_opening;
}

double ClosedPhaseController::PressureIfClosedNow(const Measurements& m, double t_apply) const {
  // Volume the supply valves still pass when commanded closed at t_apply, at today's dp.
  double volume_per_g = 0.0;
  for (int i = 0; i < supply_->valve_count(); ++i) {
    const OnOffValve& v = supply_->valve(i);
    OnOffValveState off = supply_state_.valves[i];
    v.Command(false, t_apply, &off);
    const double t_end = t_apply + v.ResponseTimeOffS();
    if (t_end > m.time_s)
      volume_per_g += MeanConductance(v, off, m.time_s, t_end) * (t_end - m.time_s);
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
    const double u = params_.prefill_spool_opening * (target - m.p_a_pa) / params_.prefill_band_pa;
    out->spool_demand =
        std::clamp(u, -params_.prefill_spool_opening, params_.prefill_spool_opening);
    return;
  }
  // Open while the pressure the chamber settles at, if the valve is closed now, is short of
  // the target (after reaching it, short by more than the refill band: leakage).
  const double settles_at = PressureIfClosedNow(m, m.time_s + params_.command_latency_s);
  prefill_done_ = settles_at >= target - (prefill_done_ ? kRefillBandPa : 0.0);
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
  last_time_s_ = m.time_s;
  mode_ = mode;
}

void ClosedPhaseController::FollowCommand(const Measurements& m, const ReferenceSample& ref,
                                          const ValveCommand& applied) {
  inner_->FollowCommand(m, ref, applied);
  ApplyToModel(applied, m.time_s + params_.command_latency_s);
}

}  // namespace digihyd
