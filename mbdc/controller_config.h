#pragma once
// Loader for the `controller` section (config-schema.md) and the controller factory.
//
//   controller:
//     kind: p | state | mbc | mbdc             (default p)
//     period_ms: 0.2                           control period
//     computation_delay: false                 true: every command acts one period late
//     advance: {open_ms: 0, close_ms: 0, adapt: true, gain: 0.5, deadband_ms: 0.05,
//               lift_fraction: 0.5, max_ms: 5, tolerance_ms: 0.02}
//     p:   {kp_open_per_m: 50, close_factor: 1.0}
//     state: {kp_open_per_m: 76.3, kp_close_per_m: 122, kv_open_s_per_m: 0, kv_close_s_per_m: 0,
//            ka_open_s2_per_m: 0, ka_close_s2_per_m: 0, sections_mm: [4, 15],
//            ref_kv_s_per_m: [0.2, 0.2, 0.2], ref_ka_s2_per_m: [0, 0, 0],
//            estimator_bandwidth_hz: 200}      mbdc/state_feedback_controller.h
//     mbc: {states: 101, start_boost_lift_mm: 0 (off),
//           table: [[lift_m, rpm, kp_open, kp_close, kff_open, kff_close, start_velocity_m_s],
//                   ...]}                      (default: controllers.md §5)
//     schedule: [[lift_mm, rpm, dp_evo_mpa, kp_open, kp_close, kff_open, kff_close,
//                 start_velocity_m_s], ...]    the table with a load key (instead of mbc.table;
//                                              mbdc/gain_schedule.h)
//     mbdc: {search: exhaustive|crossfree|sorted|neighbourhood, hamming_distance: 2,
//            weights: {velocity: 1, cross_flow: 1000, switching: 0.02, pressure: 0},
//            velocity_scale_m_s: 0.1, pressure_scale_mpa: 1, pressure_ref_mpa: 8,
//            chamber_volume_l: 0.047, bulk_modulus_mpa: 1200, min_on_ms: 0, min_off_ms: 0,
//            seat_drain_lift_mm: 0 (off; see MbdcParams::seat_drain_lift_m),
//            landing_lift_mm: 0 (off; see MbdcParams::landing_lift_m), landing_full_rpm: 0,
//            landing_off_rpm: 0 (no taper),
//            prediction_lead_ms: (absent: the banks' longest full response),
//            request_lead_ms: (absent: latency + the valves' delay + half transition; 0: off)}
//     closed_phase: {enabled: true, vent_after_close_deg: -10, prefill_before_open_deg: 30,
//            prefill_fraction: 0.5, prefill_margin_mpa: 2, crack_lift_mm: 0.05,
//            crack_learning_gain: 0.5, initial_crack_pressure_mpa: 0, vent_tank_valves:
//            smallest|all, vent_spool_opening: 0.1, prefill_spool_opening: 0.1,
//            prefill_time_constant_ms: 1.5}
//                                              mbdc/closed_phase.h; every kind
//     ilc: {enabled: (true when the section is given), gain: 0.1, lead_points: 2, grid_deg: 2,
//           q_filter_cutoff_harmonic: 10 (0: off), segments: false, supervision: true,
//           tolerance_mm: 0.05, monitor_margin: 0.2, grow_cycles: 3, reset_gain_factor: 0.5,
//           max_correction_mm: 3, event_threshold_mm: 0.1, correct_derivatives: true,
//           repeatable_only: false (learn only what the last two cycles agree on),
//           store_file: "" (relative to the configuration file)}
//                                              mbdc/ilc.h; over every kind (outermost layer)
//     supervisor: {enabled: false, ...}        mbdc/safety_supervisor.h; every kind
//
// The mbc table and start_boost_lift_mm also serve MBDC (same velocity request). Every key is
// read whatever the kind, so a valid key is never reported as unknown; the composer calls
// root.Finish(). Bad input: ConfigError naming file, line and key.
//
// Note: p.kp_open_per_m = 50 is a placeholder; the product's P gain is the 6 dB-gain-margin
// gain of the thesis-linear model (plant/linear_analysis), which the composer may pass in.

#include <memory>

#include "core/config.h"
#include "mbdc/closed_phase.h"
#include "mbdc/controller.h"
#include "mbdc/delay_compensation.h"
#include "mbdc/ilc.h"
#include "mbdc/mbc_controller.h"
#include "mbdc/mbdc_controller.h"
#include "mbdc/p_controller.h"
#include "mbdc/safety_supervisor.h"
#include "mbdc/state_feedback_controller.h"

namespace digihyd {

enum class ControllerKind { kP, kMbc, kMbdc, kState };
// "p", "mbc", "mbdc", "state"
std::string_view ControllerKindName(ControllerKind kind);

struct ControllerConfig {
  ControllerKind kind = ControllerKind::kP;
  double period_s = 0.2e-3;
  bool computation_delay = false;
  DelayCompensationParams advance;  // reference advance and its slow outer loop
  PControllerParams p;
  StateFeedbackParams state;  // period_s is filled by MakeController
  // Plant-side fields (area, K_vPA, dp_t) are filled by MakeController from the context.
  MbcParams mbc;
  MbdcParams mbdc;
  // Event angles, chamber capacitance, dp_t and latency are filled by MakeController.
  ClosedPhaseParams closed_phase;
  bool ilc_enabled = false;
  IlcParams ilc;  // learning layer over the whole controller (mbdc/ilc.h)
  // The safety supervisor (mbdc/safety_supervisor.h); the runner wraps the controller in it.
  SupervisorParams supervisor;
  bool kp_open_given = false;  // p.kp_open_per_m was set in the file (else: placeholder)
};

// The `controller` section itself (e.g. root.Section("controller")).
ControllerConfig LoadControllerSection(const ConfigNode& controller);
// root.Section("controller").
ControllerConfig LoadControllerConfig(const ConfigNode& root);

// What the controllers need from the rest of the system.
struct ControllerContext {
  double area_a_m2 = 7.07e-4;                  // A_A (MBC, MBDC)
  double transition_dp_pa = units::MPa(0.05);  // dp_t of the orifice law (MBC, MBDC)
  // Proportional valve, one control edge: K_vPA = Q_N / sqrt(dp_N) (MBC).
  double proportional_k = FlowCoefficientFromRating(units::Lpm(100.0), units::MPa(3.5));
  const ValveBank* supply_bank = nullptr;  // MBDC (copied)
  const ValveBank* tank_bank = nullptr;    // MBDC (copied)
  // The profile's event angles (closed-phase switch-over instants are relative to them).
  double open_start_deg = 110.0;
  double close_end_deg = 370.0;
  double open_end_deg = 190.0;  // ILC segments
  double close_start_deg = 290.0;
  // Operating point (ILC: learned references are kept per point).
  double max_lift_m = 0.017;
  double rpm = 900.0;
  // A_B and the compliance of the actuator-yoke contact (closed phase: lift from position).
  double area_b_m2 = 9.1e-5;
  double seated_compliance_m_per_n = 1e-8;
  // Proportional valve: 2 zeta / omega_n of the spool (closed phase's pre-fill).
  double spool_lag_s = 0.8e-3;
  // The load the gain table is read at: p_cyl - p_port at the opening start (MBC, MBDC).
  double dp_evo_pa = 0.0;
};

// Builds the configured controller: the tracking controller inside the closed-phase logic
// (unless closed_phase.enabled is false), wrapped in a one-period delay when computation_delay
// is set (MBDC and the closed-phase logic then also predict with that latency), under the ILC
// layer when ilc is enabled (starting from ilc.store_file's entry for the context's point or its
// nearest neighbour, when the file exists). Throws InputError
// when the context lacks what the kind needs (MBDC without banks) or a parameter is invalid.
std::unique_ptr<Controller> MakeController(const ControllerConfig& config,
                                           const ControllerContext& context);

}  // namespace digihyd
