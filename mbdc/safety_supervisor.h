#pragma once
// The safety supervisor (controllers.md §7): separate from the tracking controller, it wraps any
// controller and runs every step.
//
//   start-up    first step: |y| <= startup_offset_tolerance and p_S >= min_supply_fraction p_set,
//               else the valves stay in the safe state. The first startup_strokes events run at
//               startup_lift_fraction of the lift (reference, velocity, acceleration scaled).
//   piston      y_ref <= c(theta) = min over phi in [theta, theta + clip_horizon_deg] of
//                 P(phi) - safety_zone + v_close * max(0, phi - theta - clip_lead_deg) / (6 rpm)
//               P the piston curve: the valve, lagging its reference by up to clip_lead_deg and
//               closing at clip_closing_speed_m_s at least, stays out of the safety zone (clipped
//               reference, velocity dc/dt). A clipped closing is then finished on a ramp from
//               the clip at -clip_closing_speed_m_s, turning exponential (1 ms) onto the seat
//               (no hovering under the piston). An alert when the measured lift is in the zone;
//               a measured lift above the same limit computed with collision_check_speed_m_s
//               (the valve can no longer close in front of the piston) is a collision risk:
//               collision_action.
//               Closing authority: the closing speeds above are those of a healthy bank. With a
//               tank valve stuck closed or a supply valve stuck open (told through
//               OnValveFault, or found by the flow check below) the safe state closes slower:
//               with A_A v = Q_T - Q_P quasi-steady at the pressure p_c that drives a spring
//               closing (closing_pressure),
//                 a = (K_T,avail g(p_c - p_T) - K_P,stuck g(p_S - p_c)) / (K_T,all g(p_c - p_T))
//               and both speeds (clip and collision check) are scaled by a (at least
//               min_authority); the horizon grows to cover the slower closing.
//   flow        with banks: the flow into A from the measurements over the last step,
//               Q_meas = A_A dy/dt + (V_A0 + A_A y)/B dp_A/dt, is compared with the one the
//               commands give, Q = K_P(t) g(p_S - p_A) - K_T(t) g(p_A - p_T) (mid-step K and
//               pressures), K(t) from the
//               supervisor's own copy of the valves driven by the commands (delays, ramps and
//               known faults in). Candidates: a tank valve that should be open (x > 0.5) but
//               passes nothing (its K_i x_i g_T missing) and a supply valve that should be
//               closed (x < 0.1) but passes K_j g_P, each judged only across >= 1 MPa, and
//               nothing while p_A is within 1 MPa of tank pressure (A may cavitate). An
//               excess above flow_excess_fraction of the best-matching candidate's flow (and
//               above flow_min_share of the full tank flow K_T,all g_T: what the check guards is
//               the closing authority, and the smallest valves are within the measurement noise)
//               for flow_check_ms, the same candidate throughout (not in the safe state), is a
//               valve that does not follow its command: that candidate is taken as stuck (closed /
//               open), the authority drops, the inner controller is told (OnValveFault, when
//               tell_detected_faults) and valve_fault_action is requested. (Less inflow than
//               commanded, i.e. a supply valve stuck closed or a tank valve stuck open, does not
//               slow a closing and is left to the tracking monitor.) Before that, from the first
//               step with such an excess Q_x, the collision check of that step already uses
//               min(a, 1 - Q_x / (K_T,all g(p_A - p_T))): the closing flow the safe state lacks.
//   crank       the measured angle must advance by 6 rpm dt (+-crank_tolerance of it) per step.
//               On loss a virtual angle theta_last + 6 rpm (t - t_last) takes over (the
//               reference is re-sampled there from the runner's reference generator) for at most
//               crank_loss_max_deg, then crank_loss_action.
//   position    out of [position_min, position_max], a step faster than max_speed, or a reading
//               that does not change (|dy| <= 0.1 um) for frozen_ms while |v_ref| >=
//               frozen_min_speed: position_fault_action.
//   tracking    |e| = |min(s y_target, c) - y| above a level for trigger_ms: warn (continue),
//               limp, controlled shutdown, fast shutdown. Supply pressure below
//               supply_limp_fraction p_set for trigger_ms: limp; below supply_shutdown_fraction:
//               controlled shutdown.
//   actions     limp: lift scaled by limp_lift_fraction from the next closed period (reduced
//               engine load is requested in the event); controlled shutdown: the reference is
//               held closed from the next closed period, and once the valve has been below
//               seated_position for settle_ms, the safe state; fast shutdown: the safe state at
//               once. Safe state: supply valves closed, every tank valve open (spool -1, A->T),
//               so chamber A is vented and the spring closes the valve. Actions only escalate.
//
// Every trigger and action is an event (time, crank angle, kind, action, value, limit), kept in
// a fixed buffer the caller drains (events(), ClearEvents()). Step() allocates nothing.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "core/config.h"
#include "core/crank_angle.h"
#include "mbdc/controller.h"
#include "mbdc/reference_generator.h"
#include "valvebank/valve_bank.h"

namespace digihyd {

enum class SupervisorAction : std::uint8_t {
  kContinue,
  kReducedLift,
  kClip,
  kVirtualAngle,
  kResume,
  kLimp,
  kControlledShutdown,
  kFastShutdown,
  kSafeState,
};
std::string_view SupervisorActionName(SupervisorAction a);  // "continue", "limp", ...

enum class SupervisorEventKind : std::uint8_t {
  kStartupCheck,
  kStartupStrokes,
  kReferenceClipped,
  kPistonZone,
  kCollisionRisk,
  kCrankLoss,
  kCrankVirtualLimit,
  kCrankRestored,
  kPositionOutOfRange,
  kPositionJump,
  kPositionFrozen,
  kTrackingError,
  kSupplyLow,
  kShutdownComplete,
  kValveFlowFault,
};
std::string_view SupervisorEventKindName(SupervisorEventKind k);  // "position_jump", ...

struct SupervisorEvent {
  double time_s = 0.0;
  double crank_deg = 0.0;  // the angle the supervisor used (virtual during a crank loss)
  SupervisorEventKind kind = SupervisorEventKind::kStartupCheck;
  SupervisorAction action = SupervisorAction::kContinue;
  double value = 0.0;  // what was measured (SI units)
  double limit = 0.0;  // the level it crossed
};
// One line of text for an event ("jump 3.000 mm in one step (limit 2.000 mm)").
std::string DescribeSupervisorEvent(const SupervisorEvent& e);

enum class SupervisorMode : std::uint8_t { kNormal, kLimp, kControlledShutdown, kSafeState };

struct SupervisorParams {
  bool enabled = false;
  // Start-up.
  int startup_strokes = 1;
  double startup_lift_fraction = 0.5;
  double startup_offset_tolerance_m = 0.5e-3;
  double min_supply_fraction = 0.8;
  // Piston.
  double clip_lead_deg = 10.0;
  double clip_horizon_deg = 60.0;
  double clip_closing_speed_m_s = 2.0;
  SupervisorAction piston_zone_action = SupervisorAction::kContinue;
  double collision_check_speed_m_s = 1.7;
  SupervisorAction collision_action = SupervisorAction::kFastShutdown;
  // Closing authority and the flow check (banks only).
  double closing_pressure_pa = 8e6;  // p_A of a spring-driven closing, (F_spring + p_B A_B)/A_A
  double min_authority = 0.1;
  bool flow_check = true;
  double flow_excess_fraction = 0.8;  // faults measured 1.0-1.1, model error 0.61-0.65
  double flow_min_share = 0.15;       // of the full tank flow K_T,all g(p_A - p_T)
  double flow_check_s = 0.4e-3;
  bool tell_detected_faults = true;
  SupervisorAction valve_fault_action = SupervisorAction::kLimp;
  // Crank-angle sensor.
  double crank_tolerance = 0.5;  // of the expected advance per step
  double crank_loss_max_deg = 360.0;
  SupervisorAction crank_loss_action = SupervisorAction::kControlledShutdown;
  // Position sensor.
  double position_min_m = -1e-3;
  double position_max_m = 21e-3;
  double max_speed_m_s = 10.0;
  double frozen_s = 2e-3;
  double frozen_min_speed_m_s = 0.1;
  SupervisorAction position_fault_action = SupervisorAction::kFastShutdown;
  // Tracking error and supply pressure.
  double warn_error_m = 1.5e-3;
  double limp_error_m = 3e-3;
  double shutdown_error_m = 5e-3;
  double fast_shutdown_error_m = 8e-3;
  double trigger_s = 1e-3;
  double supply_limp_fraction = 0.7;
  double supply_shutdown_fraction = 0.4;
  // Actions.
  double limp_lift_fraction = 0.6;
  double seated_position_m = 0.3e-3;
  double settle_s = 5e-3;
};

// controller.supervisor (config-schema: the keys of SupervisorParams with units in their names:
// enabled, startup_strokes, startup_lift_fraction, startup_offset_tolerance_mm,
// min_supply_fraction, clip_lead_deg, piston_zone_action, crank_tolerance, crank_loss_max_deg,
// crank_loss_action, position_min_mm, position_max_mm, max_speed_m_s, frozen_ms,
// frozen_min_speed_m_s, position_fault_action, warn_error_mm, limp_error_mm, shutdown_error_mm,
// fast_shutdown_error_mm, trigger_ms, supply_limp_fraction, supply_shutdown_fraction,
// limp_lift_fraction, seated_position_mm, settle_ms, closing_pressure_mpa, min_authority,
// flow_check, flow_excess_fraction, flow_min_share, flow_check_ms, tell_detected_faults,
// valve_fault_action). Actions: continue | limp | controlled_shutdown | fast_shutdown. Bad input:
// ConfigError naming file, line and key.
SupervisorParams LoadSupervisorSection(const ConfigNode& supervisor);

// What the supervisor needs from the rest of the system.
struct SupervisorContext {
  double period_s = 0.2e-3;
  double supply_pressure_pa = 25e6;        // the pump's set pressure
  EngineGeometry geometry;                 // piston curve and its safety zone
  int supply_valves = 0, tank_valves = 0;  // 0: proportional valve (must match the banks)
  // Where the reference is re-sampled during a crank-angle loss (not owned; may be null: the
  // loss then leads straight to crank_loss_action).
  const ReferenceGenerator* reference = nullptr;
  // Banks (not owned; null: proportional valve, no flow check and authority 1) and chamber A.
  const ValveBank* supply_bank = nullptr;
  const ValveBank* tank_bank = nullptr;
  double area_a_m2 = 7.07e-4;
  double dead_volume_a_m3 = 4.7e-5;
  double bulk_modulus_pa = 1.2e9;
  double orifice_transition_pa = 0.05e6;
};

class SafetySupervisor final : public Controller {
 public:
  // Throws InputError for parameters out of range.
  SafetySupervisor(const SupervisorParams& params, const SupervisorContext& context,
                   std::unique_ptr<Controller> inner);

  std::string_view Name() const override { return inner_->Name(); }
  void Reset() override;
  void Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) override;
  void FollowCommand(const Measurements& m, const ReferenceSample& ref,
                     const ValveCommand& applied) override;
  // Records the fault for the closing authority, then tells the inner controller.
  void OnValveFault(ValveEdge edge, int index, ValveFault fault, double factor) override;
  CycleEndNote EndCycle(bool advance_moved) override { return inner_->EndCycle(advance_moved); }

  SupervisorMode mode() const { return mode_; }
  // The closing authority a (1: healthy banks, see the header comment).
  double closing_authority() const { return authority_; }
  // Valves known (told or detected) stuck: bit i of the edge's bank.
  std::uint32_t stuck_closed(ValveEdge edge) const {
    return FaultMask(edge, ValveFault::kStuckClosed);
  }
  std::uint32_t stuck_open(ValveEdge edge) const { return FaultMask(edge, ValveFault::kStuckOpen); }
  bool crank_virtual() const { return crank_lost_; }
  // The piston limit c(theta) on the reference at engine speed rpm (see the header comment).
  double PistonLimitM(double theta_deg, double rpm) const {
    return PistonLimitM(theta_deg, rpm, params_.clip_closing_speed_m_s);
  }
  double PistonLimitM(double theta_deg, double rpm, double closing_speed_m_s) const;
  // True if the reference was changed (reduced, held, clipped, re-sampled) or the safe state
  // commanded since the last call: the delay compensation should not learn from that cycle.
  bool TakeReferenceModified() {
    const bool m = reference_modified_;
    reference_modified_ = false;
    return m;
  }

  static constexpr int kEventCapacity = 64;
  int event_count() const { return event_count_; }
  const SupervisorEvent& event(int i) const { return events_[i]; }
  int dropped_events() const { return dropped_events_; }
  void ClearEvents() { event_count_ = 0; }

  Controller& inner() { return *inner_; }

 private:
  void Log(double t, double crank, SupervisorEventKind kind, SupervisorAction action, double value,
           double limit);
  // Requests an action (only escalates); logs it.
  void Request(double t, double crank, SupervisorEventKind kind, SupervisorAction action,
               double value, double limit);
  void CheckCrank(const Measurements& m, double* crank_deg);
  void CheckPosition(const Measurements& m, double crank, const ReferenceSample& ref);
  void SafeCommand(ValveCommand* out) const;
  // Bits of the valves of an edge whose fault in the own valve copy is `fault`.
  std::uint32_t FaultMask(ValveEdge edge, ValveFault fault) const;
  void UpdateAuthority(double p_tank_pa);
  // Conductance of a code once settled, with the known faults [m^3/s/sqrt(Pa)].
  double CodeK(ValveEdge edge, std::uint32_t code) const;
  void CheckFlow(const Measurements& m, double crank, double dt);
  // The closing ramp `since_s` after it started at ramp_start_m_: position and velocity.
  void ClosingRamp(double since_s, double* y_m, double* v_m_s) const;

  // Piston curve P [m] at whole degrees 0..720 (interpolated linearly).
  double PistonCurveAtM(double theta_deg) const;

  SupervisorParams params_;
  SupervisorContext context_;
  std::array<double, 721> piston_table_m_{};
  std::unique_ptr<Controller> inner_;
  std::array<SupervisorEvent, kEventCapacity> events_{};
  int event_count_ = 0, dropped_events_ = 0;
  // State.
  long steps_ = 0;
  SupervisorMode mode_ = SupervisorMode::kNormal;
  bool limp_requested_ = false, shutdown_requested_ = false;
  double lift_scale_ = 1.0;
  bool holding_closed_ = false;  // controlled shutdown: reference held at 0
  double seated_since_s_ = -1.0;
  int strokes_started_ = 0;
  std::uint32_t logged_kinds_ = 0;  // bit per SupervisorEventKind already logged
  bool was_closed_ = true;
  bool reference_modified_ = false;
  bool ramp_active_ = false;  // a clipped closing: finished on the closing ramp
  double ramp_start_s_ = 0.0, ramp_start_m_ = 0.0;
  bool clipped_this_stroke_ = false, zone_this_stroke_ = false, warned_this_stroke_ = false;
  // Crank.
  bool crank_lost_ = false;
  double last_crank_deg_ = 0.0, last_time_s_ = 0.0;
  double good_crank_deg_ = 0.0, good_time_s_ = 0.0, good_rpm_ = 0.0;
  // Position.
  double last_position_m_ = 0.0;
  double frozen_for_s_ = 0.0;
  // Trigger timers [s].
  double warn_for_s_ = 0.0, limp_for_s_ = 0.0, shutdown_for_s_ = 0.0, fast_for_s_ = 0.0;
  double supply_limp_for_s_ = 0.0, supply_shutdown_for_s_ = 0.0;
  // Closing authority and the flow check.
  double authority_ = 1.0;
  double step_authority_ = 1.0;         // this step's, with the excess seen before identification
  ValveBankState valves_p_, valves_t_;  // own copy of the valves, driven by the commands
  double last_p_a_pa_ = 0.0, last_p_tank_pa_ = 0.0, last_p_supply_pa_ = 0.0;
  double excess_for_s_ = 0.0;
  int excess_candidate_ = -1;  // 16 * (tank edge) + valve of the excess being timed
};

}  // namespace digihyd
