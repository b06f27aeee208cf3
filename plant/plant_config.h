#pragma once
// Loader of the plant's configuration sections (ehva-model.md §10, notes/config-schema.md):
// `plant`, `supply` and `valves.proportional`. Every key is optional (defaults = w20-exhaust),
// every key of these sections is read and range-checked, and the assembled parameter set is
// validated (PlantParams::Validate); errors are ConfigError naming file, line and key.
// `valves.kind` (proportional|banks) is read by the composer, which sets valve_kind.
//
//   plant:
//     mode: two_body            # two_body | lumped
//     circuit: 3way             # 3way | 4way (plant_params.h CircuitParams; 4way: chamber_b
//                               #   dynamic by default, proportional valve only)
//     return_spring: true       # false: no spring keys, mode lumped
//     two_stage: {switch_lift_mm: 5, area_ratio: 0.5, blend_mm: 0.2}   # absent: single stage
//     actuator_mass_kg: 0.5
//     valve_train_mass_kg: 2.2
//     actuator_stiction_n: 500
//     actuator_coulomb_n: 75
//     actuator_viscous_n_s_per_m: 100
//     actuator_stick_velocity_m_s: 0.005
//     actuator_stribeck_velocity_m_s: 0.02
//     valve_train_stiction_n: 60
//     valve_train_coulomb_n: 0
//     valve_train_viscous_n_s_per_m: 65
//     valve_train_stick_velocity_m_s: 0.005
//     valve_train_stribeck_velocity_m_s: 0.02
//     stick_restoring_time_ms: 0.1
//     contact_stiffness_n_per_m: 1.0e8      # tappet and end stops
//     seat_stiffness_n_per_m: 1.0e10        # GEV seats (carry the firing load)
//     seat_damping_n_s_per_m: 3.0e5         # critical on the valve train
//     contact_damping_n_s_per_m: 5.0e4
//     contact_full_damping_penetration_mm: 0.01
//     area_a_m2: 7.07e-4
//     area_b_m2: 9.1e-5
//     dead_volume_a_l: 0.047
//     stroke_max_mm: 20
//     max_valve_lift_mm: 17
//     lash_mm: 0
//     spring_stiffness_n_per_mm: 120
//     spring_preload_n: 2000
//     poppet_diameter_mm: 55.5
//     valve_count: 2
//     oil_density_kg_m3: 850
//     oil_viscosity_cp: 40
//     bulk_modulus_mpa: 1200
//     vapour_pressure_kpa: 1
//     orifice_transition_mpa: 0.05
//     chamber_b: rail           # rail | dynamic
//     chamber_b_dead_volume_l: 0.02
//     pipes:
//       actuator_line:  {diameter_mm: 10, length_m: 0.2, relative_roughness: 1.0e-5}
//       pump_line:      {diameter_mm: 19, length_m: 2.0, relative_roughness: 1.0e-5}
//       tank_line:      {diameter_mm: 19, length_m: 2.0, relative_roughness: 1.0e-5}
//       chamber_b_line: {diameter_mm: 6, length_m: 0.5, relative_roughness: 1.0e-5}
//   supply:
//     supply_pressure_mpa: 25
//     pump_max_flow_lpm: 40
//     compensator_band_mpa: 0.5
//     rail_volume_l: 0.1
//     accumulator_volume_l: 0.35
//     accumulator_precharge_ratio: 0.8
//     accumulator_polytropic_exponent: 1.4
//     relief_crack_offset_mpa: 2
//     relief_rating_lpm: 80
//     relief_rating_overpressure_mpa: 1
//     reservoir_pressure_mpa: 0.101325
//     tank_node_volume_l: 0.05
//   valves:
//     proportional:
//       rating_lpm: 100
//       rating_dp_mpa: 3.5
//       natural_frequency_hz: 200
//       damping_ratio: 0.5
//       zero_offset: 0

#include "plant/plant_params.h"

namespace digihyd {

class ConfigNode;

PlantParams LoadPlantParams(const ConfigNode& root);

}  // namespace digihyd
