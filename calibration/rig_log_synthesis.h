#pragma once
// Synthetic rig tests: the plant (plant/actuator_plant.h, RK4 at its own step) with the valve
// banks on it (valvebank/valve_bank.h), driven in open loop by a pulse program and/or in closed
// loop to track a lift profile, sampled like a data-acquisition system (rig-log-format.md):
//
//   measured = quantize(true + N(0, sigma)),  quantize(v) = lsb * round(v / lsb)
//   glitches: position dropouts (the sample reads 0) and single-sample pressure spikes
//             (+-spike_pa * U(0.5, 1)) on p_supply, p_a, p_tank, each at a rate per sample.
//
// The "true" valve ratings (and optionally bulk modulus and switching times) can be perturbed
// from the configuration, seeded, and are returned and written as metadata lines
// (true_rating_p1_lpm = ..., true_bulk_modulus_mpa = ...), so tests and users can compare a fit.
//
// Pulse program, one cycle c at a time (all edges on sample instants; a cycle is ~25-70 ms):
//   1. a short pulse (0.6, 0.9 or 1.2 ms: partial strokes) of one P->A valve, the actuator at
//      rest on its stop: the pressure rise sees B/V_A0, K_i and the valve's delay and ramp;
//   2. the P->A code 1 + (c mod (2^N-1)) for the time the nominal bank needs to lift ~8 mm:
//      every valve alone and in combination, flow balanced against A_A*v;
//   3. a short pulse of one A->T valve (partial pressure drop at rest, lifted);
//   4. an A->T code (a permutation of 1..2^M-1) until the actuator is back, then rest;
//   and the supply set pressure steps through supply_pressures_pa, one level per cycle. The log
//   starts with 5 ms at rest, every valve closed (the fit assumes every valve at rest at its
//   first logged command).

#include <cstdint>
#include <string>
#include <vector>

#include "calibration/rig_log.h"
#include "plant/plant_params.h"
#include "valvebank/bank_config.h"

namespace digihyd {

enum class RigExcitation { kPulses, kTracking, kBoth };
const char* RigExcitationName(RigExcitation e);  // "pulses", "tracking", "both"

struct RigSensorNoise {
  double position_sigma_m = 1e-6;
  double pressure_sigma_pa = 20e3;
  double position_lsb_m = 25e-3 / 65536.0;  // 16 bit over 25 mm
  double pressure_lsb_pa = 40e6 / 65536.0;  // 16 bit over 40 MPa
};

struct RigGlitches {
  double position_dropout_rate = 0.0;  // probability per sample
  double pressure_spike_rate = 0.0;    // probability per sample and pressure channel
  double pressure_spike_pa = 5e6;
};

struct RigLogSynthesisOptions {
  double duration_s = 2.0;
  double sample_rate_hz = 10000.0;
  double plant_step_s = 10e-6;  // RK4 step (also split at valve-ramp kinks)
  RigExcitation excitation = RigExcitation::kPulses;
  std::vector<double> supply_pressures_pa = {22e6, 25e6, 28e6};
  // Relative perturbation of the true values from the configuration: each drawn uniformly in
  // [-r, +r] (seeded). 0 = the configuration is the truth.
  double rating_perturbation = 0.0;
  double bulk_modulus_perturbation = 0.0;
  double timing_perturbation = 0.0;
  bool add_noise = true;
  RigSensorNoise noise;
  RigGlitches glitches;
  std::uint64_t seed = 1;
  std::string rig_name = "digihyd synthetic rig";
  bool IsValid(std::string* why) const;
};

struct SynthesizedRigLog {
  RigLog log;
  ValveBanksConfig true_banks;  // what was simulated
  double true_bulk_modulus_pa = 0.0;
  std::size_t position_dropouts = 0;
  std::size_t pressure_spikes = 0;
  std::size_t plant_steps = 0;
};

// Throws InputError for invalid options, an invalid plant, or a plant that diverges.
SynthesizedRigLog SynthesizeRigLog(const PlantParams& plant, const ValveBanksConfig& banks,
                                   const RigLogSynthesisOptions& options);

}  // namespace digihyd
