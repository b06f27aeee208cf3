#pragma once
// An independent lumped rig simulator for testing `digihyd fit` against a plant that is NOT the
// fit's model. It shares no code with plant/, valvebank/ or calibration/ (only the C++ standard
// library), and it differs from them on purpose:
//
//   orifice (per valve, piecewise laminar/turbulent, kink at dp_tr):
//     q = K x sign(dp) sqrt(|dp|)          |dp| >= dp_tr
//     q = K x dp / sqrt(dp_tr)             |dp| <  dp_tr
//     in series with a laminar line resistance R_line (solved exactly per branch);
//     closed valves leak laminar (G_leak dp per valve);
//   valve opening: after the delay of its direction, a first-order lag toward the command
//     (dx/dt = (c - x)/tau, tau = transition/3) or a linear ramp (|dx/dt| = 1/transition);
//   supply: a regulated source Q = clamp(G_reg (p_set - p_R), -Q_max, Q_max) into a rail node
//     with a gas accumulator (p V^n = const, isothermal-ish n = 1.2) plus the oil volume;
//   tank: a node of its own compliance, drained by a laminar + quadratic return line to the
//     reservoir;
//   mechanics: one lumped mass (actuator + valve train) on a seat (y = 0) and an outer stop,
//     preloaded spring, chamber B at the rail pressure, viscous + tanh-Coulomb friction;
//   chamber A: dp_A/dt = B/(V_A0 + A_A y) (Q_in - Q_out - A_A v), B constant;
//   integrator: classic RK4 at a fixed step (4 us by default), written here;
//   sensors: first-order lag (tau_sensor) on the pressures, white noise, 16-bit quantization,
//     position dropouts to 0 and single-sample pressure spikes.
//
// The excitation is a pulse program of its own (short single-valve pulses at rest, codes held
// until a lift or a time is reached, supply set pressure stepped per cycle), decided on the
// sample grid from the true position. Output: the rig-log CSV (rig-log-format.md), written here.

#include <cstdint>
#include <string>
#include <vector>

namespace independent_rig {

enum class OpeningCurve { kFirstOrderLag, kLinearRamp };

struct RigValve {
  double rating_lpm = 5.0;  // flow at rating_dp_pa, fully open, turbulent branch
  double rating_dp_pa = 0.5e6;
  double delay_on_s = 0.45e-3;
  double delay_off_s = 0.55e-3;
  double transition_on_s = 0.6e-3;
  double transition_off_s = 0.5e-3;
  // Stuck faults and wear, for diagnosis tests: the valve never opens / never closes; a rating
  // factor is folded into rating_lpm by the caller.
  bool stuck_closed = false;
  bool stuck_open = false;
};

struct RigParams {
  std::vector<RigValve> supply_valves;  // P->A
  std::vector<RigValve> tank_valves;    // A->T
  OpeningCurve curve = OpeningCurve::kFirstOrderLag;
  double orifice_transition_pa = 0.1e6;      // dp_tr
  double line_resistance_pa_s_per_m3 = 5e7;  // R_line, each edge
  double leak_per_valve_m3s_per_pa = 2e-14;  // closed-valve laminar leakage
  double area_a_m2 = 7.07e-4;
  double area_b_m2 = 9.1e-5;
  double dead_volume_a_m3 = 4.7e-5;
  double bulk_modulus_pa = 1.2e9;
  double mass_kg = 2.7;
  double spring_n_per_m = 1.2e5;
  double preload_n = 2000.0;
  double viscous_n_s_per_m = 250.0;
  double coulomb_n = 80.0;
  double stroke_m = 0.020;
  double stop_stiffness_n_per_m = 5e8;
  double stop_damping_n_s_per_m = 2e4;
  // Supply.
  std::vector<double> set_pressures_pa = {20e6, 24e6, 28e6};
  double regulator_gain_m3s_per_pa = 2.5e-9;
  double regulator_max_flow_m3s = 1.7e-3;  // 100 L/min
  double rail_oil_volume_m3 = 0.15e-3;
  double accumulator_gas_volume_m3 = 0.3e-3;  // at precharge
  double accumulator_precharge_pa = 14e6;
  double accumulator_exponent = 1.2;
  // Tank.
  double tank_volume_m3 = 0.1e-3;
  double reservoir_pa = 1.2e5;
  double return_laminar_pa_s_per_m3 = 6e8;
  double return_quadratic_pa_s2_per_m6 = 1.5e12;
};

struct RigSensors {
  double pressure_lag_s = 30e-6;
  double pressure_sigma_pa = 15e3;
  double position_sigma_m = 1.5e-6;
  double pressure_lsb_pa = 40e6 / 65536.0;
  double position_lsb_m = 25e-3 / 65536.0;
  double position_dropout_rate = 0.0;
  double pressure_spike_rate = 0.0;
  double pressure_spike_pa = 4e6;
  bool noise = true;
};

struct RigRun {
  double duration_s = 0.6;
  double sample_rate_hz = 10000.0;
  double step_s = 4e-6;
  std::uint64_t seed = 1;
  RigSensors sensors;
};

// A sampled log in memory (the columns of the rig-log format).
struct RigSamples {
  std::vector<double> t, y, p_s, p_a, p_t;
  std::vector<std::vector<std::uint8_t>> cmd_p, cmd_t;  // [valve][sample]
  std::vector<std::pair<std::string, std::string>> metadata;
  // Instants [s] at which a valve command changed, per valve (supply then tank).
  std::size_t dropouts = 0, spikes = 0;
};

// The nominal 3+3 (P 2.5/5/10, T 4.5/9/18 L/min) or 2+2 (P 5.8/11.7, T 10.5/21 L/min) rig with
// ratings perturbed uniformly within +-perturbation (seeded).
RigParams NominalRig(int valves_per_bank, double perturbation, std::uint64_t seed);

RigSamples Simulate(const RigParams& rig, const RigRun& run);

// The rig-log CSV text (metadata lines, header, one row per sample).
std::string ToCsv(const RigSamples& samples);
void WriteCsv(const std::string& path, const RigSamples& samples);

}  // namespace independent_rig
