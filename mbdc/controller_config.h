#pragma once
// Loader for the `controller` section (config-schema.md) and the controller factory.
//
//   controller:
//     kind: p | mbc | mbdc                     (default p)
//     period_ms: 0.2                           control period
//     computation_delay: false                 true: every command acts one period late
//     advance: {open_ms: 0, close_ms: 0, adapt: true, gain: 0.5, deadband_ms: 0.05,
//               lift_fraction: 0.5, max_ms: 5, tolerance_ms: 0.02}
//     p:   {kp_open_per_m: 50, close_factor: 1.0}
//     mbc: {states: 101, start_boost_lift_mm: 0 (off),
//           table: [[lift_m, rpm, kp_open, kp_close, kff_open, kff_close, start_velocity_m_s],
//                   ...]}                      (default: controllers.md §5)
//     mbdc: {search: exhaustive|crossfree|sorted|neighbourhood, hamming_distance: 2,
//            weights: {velocity: 1, cross_flow: 1000, switching: 0.02, pressure: 0},
//            velocity_scale_m_s: 0.1, pressure_scale_mpa: 1, pressure_ref_mpa: 8,
//            chamber_volume_l: 0.047, bulk_modulus_mpa: 1200, min_on_ms: 0, min_off_ms: 0,
//            seat_drain_lift_mm: 0 (off; see MbdcParams::seat_drain_lift_m),
//            prediction_lead_ms: (absent: the banks' longest full response),
//            request_lead_ms: (absent: latency + the valves' delay + half transition; 0: off)}
//
// The mbc table and start_boost_lift_mm also serve MBDC (same velocity request). Every key is
// read whatever the kind, so a valid key is never reported as unknown; the composer calls
// root.Finish(). Bad input: ConfigError naming file, line and key.
//
// Note: p.kp_open_per_m = 50 is a placeholder; the product's P gain is the 6 dB-gain-margin
// gain of the thesis-linear model (plant/linear_analysis), which the composer may pass in.

#include <memory>

#include "core/config.h"
#include "mbdc/controller.h"
#include "mbdc/delay_compensation.h"
#include "mbdc/mbc_controller.h"
#include "mbdc/mbdc_controller.h"
#include "mbdc/p_controller.h"

namespace digihyd {

enum class ControllerKind { kP, kMbc, kMbdc };
std::string_view ControllerKindName(ControllerKind kind);  // "p", "mbc", "mbdc"

struct ControllerConfig {
  ControllerKind kind = ControllerKind::kP;
  double period_s = 0.2e-3;
  bool computation_delay = false;
  DelayCompensationParams advance;  // reference advance and its slow outer loop
  PControllerParams p;
  // Plant-side fields (area, K_vPA, dp_t) are filled by MakeController from the context.
  MbcParams mbc;
  MbdcParams mbdc;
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
};

// Builds the configured controller (wrapped in a one-period delay when computation_delay is
// set; MBDC then also predicts with that latency). Throws InputError when the context lacks
// what the kind needs (MBDC without banks) or a parameter is invalid.
std::unique_ptr<Controller> MakeController(const ControllerConfig& config,
                                           const ControllerContext& context);

}  // namespace digihyd
