#pragma once
// Seeded variability of a run (metrics.md "Repeatability"): sensor noise, cycle-to-cycle
// cylinder-pressure variation and supply variation/ripple.
//
//   noise:
//     level: none | default        the preset below fills every key not given
//     position_um: 0               LVDT noise, 1 sigma, every control step
//     pressure_kpa: 0              pressure transducers (p_S, p_A, p_T), 1 sigma
//     cylinder_pressure_variation: 0   1 sigma of the cycle's scale s_i of the gas load:
//                                  p_cyl,i(theta) = p_port + s_i (p_cyl(theta) - p_port),
//                                  s_i = max(0, 1 + sigma n_i)
//     supply_variation_mpa: 0      1 sigma of the supply setting, drawn per cycle
//     supply_ripple_mpa: 0         amplitude of a sinusoidal ripple of the supply setting
//     supply_ripple_hz: 225        (9-piston pump at 1500 rpm), random phase per run
//     seed: (simulation.seed)
//
//   p_set(t) = p_set + sigma_s n_i + A sin(2 pi f t + phi)
//
// The plant has no input for a varying load, so the run rebuilds it (an immutable model) once
// per cycle with the cycle's table and supply setting (precharge pressure and relief crack
// pressure kept at their nominal values). The ripple is a plant input instead: it moves the
// pump compensator's setting at every control instant (PlantInput::supply_set_pressure_drop_pa,
// the input a supply-pressure fault uses) instead of a rebuilt model at every control instant.
// The sensor noise of the `simulation` keys position_noise_um / pressure_noise_kpa is the default
// of position_um / pressure_kpa. The `default` preset: 5 um, 20 kPa, 3 % cylinder pressure, 0.1 MPa
// supply per cycle, 0.2 MPa ripple at 225 Hz.
//
// Two independent streams (std::mt19937_64): one for the sensors, one for the per-cycle draws
// and the ripple phase, both from the seed, so the same seed gives the same run.

#include <cstdint>
#include <random>

#include "core/config.h"
#include "core/cylinder_pressure.h"
#include "plant/actuator_plant.h"

namespace digihyd {

struct VariabilityParams {
  double position_noise_m = 0.0;
  double pressure_noise_pa = 0.0;
  double cylinder_pressure_variation = 0.0;
  double supply_variation_pa = 0.0;
  double supply_ripple_pa = 0.0;
  double supply_ripple_hz = 225.0;
  std::uint64_t seed = 1;
  bool VariesPlant() const {
    return cylinder_pressure_variation > 0.0 || supply_variation_pa > 0.0 || supply_ripple_pa > 0.0;
  }
};

// The `noise.level: default` preset (seed and sensor defaults as given).
VariabilityParams DefaultNoise(std::uint64_t seed);

// The `noise` section; sensor noise and seed default to the simulation section's values.
VariabilityParams LoadNoiseSection(const ConfigNode& noise, double position_noise_m,
                                   double pressure_noise_pa, std::uint64_t seed);

class RunVariability {
 public:
  RunVariability(const VariabilityParams& params, const PlantParams& plant,
                 const CylinderPressureTable& cylinder_pressure);

  const VariabilityParams& params() const { return params_; }
  // Start of a cycle: draws its load scale and supply setting; rebuilds *plant when they vary.
  void BeginCycle(ActuatorPlant* plant);
  // The ripple A sin(2 pi f t + phi) of the supply setting at t [Pa] (0 without ripple): the
  // run subtracts it from PlantInput::supply_set_pressure_drop_pa at each control instant.
  double SupplyRipplePa(double t) const;
  double PositionNoiseM() { return Draw(params_.position_noise_m); }
  double PressureNoisePa() { return Draw(params_.pressure_noise_pa); }
  double cycle_load_scale() const { return load_scale_; }
  double cycle_supply_pa() const { return supply_pa_; }

 private:
  double Draw(double sigma) { return sigma > 0.0 ? sigma * normal_(sensor_rng_) : 0.0; }
  void Rebuild(double set_pressure_pa, ActuatorPlant* plant) const;

  VariabilityParams params_;
  PlantParams plant_params_;
  CylinderPressureTable nominal_table_, cycle_table_;
  std::mt19937_64 sensor_rng_, cycle_rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  double ripple_phase_ = 0.0;
  double load_scale_ = 1.0;
  double supply_pa_ = 0.0;
};

}  // namespace digihyd
