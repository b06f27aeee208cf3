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
//            of `vent_tank_valves` open (smallest: only the smallest switchable one, the
//            seat approach is then flow-limited: v = K_T1 g(p_A - p_T) / A_A); proportional
//            valve: spool to -vent_spool_opening (A->T).
//   prefill  from there until the reference rises: chamber A towards
//              p_fill = min(prefill_fraction * p_crack, p_crack - prefill_margin_pa)
//            where p_crack is the chamber pressure at which the valve cracked on the
//            previous rises (measured: once the lift passes crack_lift_m after the closed
//            phase, p_A of the last step at which it was below half of that; learned with
//            gain crack_learning_gain; lift = position less the tappet compression). The cracking
//            pressure is the pressure that balances the closing forces (preload, gas force, p_B
//            A_B) at the opening, plus what accelerates the valve, so the controller needs no load
//            model. Before the first rise has been measured it is initial_crack_pressure_pa
//            (0: no pre-fill). If the valve cracks during the pre-fill (the load fell), the
//            pre-fill stops, chamber A is vented for the rest of the closed phase and the
//            lower pressure is learned.
//            Banks: the smallest switchable supply valve open while the pressure the chamber
//            settles at when it is kept open one more control period (own valve model,
//            delays included: p_A + g(p_S - p_A) / C_A * integral of K x until it has closed)
//            stays at or below p_fill; then closed for the rest of the closed phase.
//            Proportional valve: a first-order pressure servo through the MBC flow model on
//            the pressure the chamber settles at if the spool is sent to 0 now,
//              p_set = p_A + K_vPA g(p_S - p_A) x_spool * spool_lag_s / C_A
//              Q_req = C_A (p_fill - p_set) / prefill_time_constant_s,
//              u = Q_req / (K_vPA g(p_S - p_A))  (Q_req < 0: / (K_vPA g(p_A - p_T))),
//            clamped to +-prefill_spool_opening; once p_set is within 0.5 MPa of p_fill it only
//            vents (never fills again).
//
// The tracking controller is told every command the wrapper gives (FollowCommand), so its
// valve model, previous code, minimum on/off timers and start boost are coherent when it
// takes over again. Step() allocates nothing (the bank copies and states are made here).

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>

#include "core/orifice.h"
#include "core/units.h"
#include "mbdc/controller.h"
#include "valvebank/valve_bank.h"

namespace digihyd {

enum class VentTankValves { kSmallest, kAll };

struct ClosedPhaseParams {
  bool enabled = true;  // false: the tracking controller runs through the closed phase
  // Defaults chosen in closed loop on the shipped W20 cases (900 rpm, dp_evo 2 and 0 MPa,
  // 30-40 cycles): venting from 10 deg before the close end (the tracking controller's landing
  // otherwise traps chamber A above the balance pressure and the valve rebounds 0.2-0.3 mm),
  // pre-filling from 30 deg before the opening to half the cracking pressure (the 3+3 MBDC with
  // its start boost: 0.38 mm settled max at 0.5, 0.46 at 0.45, 0.78 at 0.55, 0.74 at 0.8).
  double vent_after_close_deg = -10.0;    // -90 .. 360
  double prefill_before_open_deg = 30.0;  // 0 .. 360
  double prefill_fraction = 0.5;          // of the learned cracking pressure, 0 .. 1
  // The pre-fill stays this far below the learned cracking pressure (which includes what
  // accelerates the valve when it is measured, about 1.5 MPa on the W20 cases).
  double prefill_margin_pa = units::MPa(2.0);
  double crack_lift_m = 0.05e-3;
  double crack_learning_gain = 0.5;  // (0, 1]
  double initial_crack_pressure_pa = 0.0;
  VentTankValves vent_tank_valves = VentTankValves::kSmallest;
  double vent_spool_opening = 0.1;          // proportional valve, (0, 1]
  double prefill_spool_opening = 0.1;       // proportional valve, (0, 1]
  double prefill_time_constant_s = 1.5e-3;  // proportional valve
  // Area between a step of the spool demand and the spool's response, 2 zeta / omega_n
  // (0.8 ms for 200 Hz, zeta 0.5): the volume still passed after the demand goes to 0.
  double spool_lag_s = 0.8e-3;
  // From the rest of the system (MakeController fills them).
  double open_start_deg = 110.0;  // the profile's event angles
  double close_end_deg = 370.0;
  double chamber_capacitance_m3_per_pa = 4.7e-5 / 1.2e9;  // C_A = V_A / B_eff (banks)
  double transition_dp_pa = units::MPa(0.05);             // dp_t of the orifice law
  // K_vPA of the proportional valve's control edge (100 L/min at 3.5 MPa).
  double proportional_k = FlowCoefficientFromRating(units::Lpm(100.0), units::MPa(3.5));
  double command_latency_s = 0.0;  // computation delay
  double period_s = 0.2e-3;        // control period
  // Actuator areas and the compliance of the actuator-yoke contact (1 / its stiffness): the
  // seated actuator's position grows with the chamber force (7 um per MPa of p_A on the W20
  // plant), which is not lift. 0: no correction.
  double area_a_m2 = 7.07e-4;
  double area_b_m2 = 9.1e-5;
  double seated_compliance_m_per_n = 1e-8;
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
  // Records it in the own valve model (banks) and tells the tracking controller.
  void OnValveFault(ValveEdge edge, int index, ValveFault fault, double factor) override;

  Controller& inner() { return *inner_; }
  const ClosedPhaseParams& params() const { return params_; }
  CommandMode mode() const { return mode_; }
  // Mode the wrapper would choose at this crank angle and reference phase (no state).
  CommandMode ModeAt(double crank_deg, ProfilePhase reference_phase) const;
  // Learned cracking pressure (0 until the first rise was measured and no initial value).
  double crack_pressure_pa() const { return crack_pressure_pa_; }
  // min(prefill_fraction * p_crack, p_crack - prefill_margin_pa) (<= 0: no pre-fill).
  double prefill_pressure_pa() const {
    return std::min(params_.prefill_fraction * crack_pressure_pa_,
                    crack_pressure_pa_ - params_.prefill_margin_pa);
  }

 private:
  void Learn(const Measurements& m, CommandMode mode);
  // Measured position less the tappet compression of the seated actuator:
  //   y - c_s * max(0, p_A A_A - p_S A_B)
  double LiftEstimateM(const Measurements& m) const;
  void Vent(ValveCommand* out) const;
  void Prefill(const Measurements& m, ValveCommand* out);
  // Pressure chamber A reaches if the supply valves are commanded closed at t_apply.
  // Pressure chamber A settles at if the pre-fill valve is open from t_apply to t_close
  // (t_close <= t_apply: closed at t_apply).
  double PressureIfOpenUntil(const Measurements& m, double t_apply, double t_close) const;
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
  double rest_pressure_pa_ = 0.0;  // p_A of the last step with the valve at rest
  double last_spool_demand_ = 0.0;
  bool prefill_aborted_ = false;  // the valve cracked during the pre-fill: vent instead
  bool prefill_done_ = false;     // the pre-fill pressure is reached: no more filling
};

}  // namespace digihyd
