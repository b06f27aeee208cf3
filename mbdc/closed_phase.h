#pragma once
// The closed phase as a control mode of its own (controllers.md §2, "Closed phase"): between
// events the task is to hold the valve on its seat, not to track zero. A wrapper around any
// tracking controller (P, MBC, MBDC) that takes over while the reference is in its closed
// period and hands back when the reference starts its rise. With phi = crank angle - open
// start (wrapped to [0, 720)):
//
//   track    phi < close_end + vent_after_close_deg, and whenever the reference rises or
//            dwells
//   vent     from there to 720 - prefill_before_open_deg (a negative vent_after_close_deg
//            takes over the end of the reference's fall): chamber A to tank, so the return
//            spring (and p_B A_B) hold the valve seated. Banks: supply closed, the tank valves
//            of `vent_tank_valves` open (smallest: only the smallest healthy one, the
//            seat approach is then flow-limited: v = K_T1 g(p_A - p_T) / A_A); proportional
//            valve: spool to -vent_spool_opening (A->T).
//   prefill  from there until the reference rises: chamber A towards
//              p_fill = prefill_fraction * p_crack
//            where p_crack is the chamber pressure at which the valve cracked on the previous
//            rises (measured: p_A when the position first passes crack_lift_m after the
//            closed phase; learned with gain crack_learning_gain). The cracking pressure is
//            the pressure that balances the closing forces (preload, gas force, p_B A_B) at
//            the opening, so the controller needs no load model. Before the first rise has
//            been measured it is initial_crack_pressure_pa (0: no pre-fill). If the valve
//            cracks during the pre-fill (the load fell), the pre-fill stops, chamber A is
//            vented for the rest of the closed phase and the lower pressure is learned.
//            Banks: the smallest healthy supply valve open until the pressure the chamber
//            reaches if it is commanded closed now (own valve model, delays included:
//            p_A + g(p_S - p_A) / C_A * integral of K x over the closing response) reaches
//            p_fill; then closed (re-opened if p_A falls below p_fill - 1 MPa).
//            Proportional valve: u = clamp(prefill_spool_opening * (p_fill - p_A) /
//            prefill_band_pa, -prefill_spool_opening, prefill_spool_opening).
//
// The tracking controller is told every command the wrapper gives (FollowCommand), so its
// valve model, previous code, minimum on/off timers and start boost are coherent when it
// takes over again. Step() allocates nothing (the bank copies and states are made here).

#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>

#include "core/units.h"
#include "mbdc/controller.h"
#include "valvebank/valve_bank.h"

namespace digihyd {

enum class VentTankValves { kSmallest, kAll };

struct ClosedPhaseParams {
  bool enabled = true;  // false: the tracking controller runs through the closed phase
  double vent_after_close_deg = 0.0;      // -90 .. 360
  double prefill_before_open_deg = 20.0;  // 0 .. 360
  double prefill_fraction = 0.8;          // of the learned cracking pressure, 0 .. 1
  double crack_lift_m = 0.3e-3;
  double crack_learning_gain = 0.5;  // (0, 1]
  double initial_crack_pressure_pa = 0.0;
  VentTankValves vent_tank_valves = VentTankValves::kSmallest;
  double vent_spool_opening = 0.1;     // proportional valve, (0, 1]
  double prefill_spool_opening = 0.1;  // proportional valve, (0, 1]
  double prefill_band_pa = units::MPa(2.0);
  // From the rest of the system (MakeController fills them).
  double open_start_deg = 110.0;  // the profile's event angles
  double close_end_deg = 370.0;
  double chamber_capacitance_m3_per_pa = 4.7e-5 / 1.2e9;  // C_A = V_A / B_eff (banks)
  double transition_dp_pa = units::MPa(0.05);             // dp_t of the orifice law
  double command_latency_s = 0.0;                         // computation delay
};

// Throws InputError for a parameter out of range (vent angle not before the pre-fill angle).
void ValidateClosedPhaseParams(const ClosedPhaseParams& p);

class ClosedPhaseController final : public Controller {
 public:
  // Proportional valve.
  ClosedPhaseController(const ClosedPhaseParams& params, std::unique_ptr<Controller> tracking);
  // Valve banks (copied: the wrapper's own valve model).
  ClosedPhaseController(const ClosedPhaseParams& params, std::unique_ptr<Controller> tracking,
                        const ValveBank& supply_bank, const ValveBank& tank_bank);

  std::string_view Name() const override { return inner_->Name(); }
  void Reset() override;
  void Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) override;
  void FollowCommand(const Measurements& m, const ReferenceSample& ref,
                     const ValveCommand& applied) override;

  // Records a fault in the wrapper's valve model (the tracking controller is told separately).
  void SetValveFault(bool supply_edge, int index, ValveFault fault, double factor);

  Controller& inner() { return *inner_; }
  const ClosedPhaseParams& params() const { return params_; }
  CommandMode mode() const { return mode_; }
  // Mode the wrapper would choose at this crank angle and reference phase (no state).
  CommandMode ModeAt(double crank_deg, ProfilePhase reference_phase) const;
  // Learned cracking pressure (0 until the first rise was measured and no initial value).
  double crack_pressure_pa() const { return crack_pressure_pa_; }
  double prefill_pressure_pa() const { return params_.prefill_fraction * crack_pressure_pa_; }

 private:
  void Learn(const Measurements& m, CommandMode mode);
  void Vent(ValveCommand* out) const;
  void Prefill(const Measurements& m, ValveCommand* out);
  // Pressure chamber A reaches if the supply valves are commanded closed at t_apply.
  double PressureIfClosedNow(const Measurements& m, double t_apply) const;
  void ApplyToModel(const ValveCommand& c, double t_apply);
  void ChooseValves();

  ClosedPhaseParams params_;
  std::unique_ptr<Controller> inner_;
  std::optional<ValveBank> supply_, tank_;
  ValveBankState supply_state_{}, tank_state_{};
  double phi_vent_deg_ = 0.0, phi_prefill_deg_ = 0.0;
  std::uint32_t prefill_code_ = 0, vent_code_ = 0;
  // State.
  CommandMode mode_ = CommandMode::kTrack;
  double last_time_s_ = 0.0;
  double crack_pressure_pa_ = 0.0;
  bool below_crack_lift_ = false;  // seen below crack_lift_m since the closed phase began
  bool prefill_aborted_ = false;   // the valve cracked during the pre-fill: vent instead
  bool prefill_done_ = false;      // the pre-fill pressure is reached (banks: hold closed)
};

}  // namespace digihyd
