#include "plant/plant_config.h"

#include <gtest/gtest.h>

#include <string>

#include "core/config.h"
#include "core/units.h"

namespace digihyd {
namespace {

// Every key of the three sections, with the default values (plant/plant_config.h).
constexpr const char* kAllKeys = R"(
plant:
  mode: two_body
  circuit: 3way
  return_spring: true
  actuator_mass_kg: 0.5
  valve_train_mass_kg: 2.2
  actuator_stiction_n: 500
  actuator_coulomb_n: 75
  actuator_viscous_n_s_per_m: 100
  actuator_stick_velocity_m_s: 0.005
  actuator_stribeck_velocity_m_s: 0.02
  valve_train_stiction_n: 60
  valve_train_coulomb_n: 0
  valve_train_viscous_n_s_per_m: 65
  valve_train_stick_velocity_m_s: 0.005
  valve_train_stribeck_velocity_m_s: 0.02
  stick_restoring_time_ms: 0.1
  contact_stiffness_n_per_m: 1.0e8
  seat_stiffness_n_per_m: 1.0e10
  seat_damping_n_s_per_m: 3.0e5
  contact_damping_n_s_per_m: 5.0e4
  contact_full_damping_penetration_mm: 0.01
  area_a_m2: 7.07e-4
  area_b_m2: 9.1e-5
  dead_volume_a_l: 0.047
  stroke_max_mm: 20
  max_valve_lift_mm: 17
  lash_mm: 0
  spring_stiffness_n_per_mm: 120
  spring_preload_n: 2000
  poppet_diameter_mm: 55.5
  valve_count: 2
  oil_density_kg_m3: 850
  oil_viscosity_cp: 40
  bulk_modulus_mpa: 1200
  vapour_pressure_kpa: 1
  orifice_transition_mpa: 0.05
  chamber_b: rail
  chamber_b_dead_volume_l: 0.02
  pipes:
    actuator_line:  {diameter_mm: 10, length_m: 0.2, relative_roughness: 1.0e-5}
    pump_line:      {diameter_mm: 19, length_m: 2.0, relative_roughness: 1.0e-5}
    tank_line:      {diameter_mm: 19, length_m: 2.0, relative_roughness: 1.0e-5}
    chamber_b_line: {diameter_mm: 6, length_m: 0.5, relative_roughness: 1.0e-5}
supply:
  supply_pressure_mpa: 25
  pump_max_flow_lpm: 40
  compensator_band_mpa: 0.5
  rail_volume_l: 0.1
  accumulator_volume_l: 0.35
  accumulator_precharge_ratio: 0.8
  accumulator_polytropic_exponent: 1.4
  relief_crack_offset_mpa: 2
  relief_rating_lpm: 80
  relief_rating_overpressure_mpa: 1
  reservoir_pressure_mpa: 0.101325
  tank_node_volume_l: 0.05
valves:
  proportional:
    rating_lpm: 100
    rating_dp_mpa: 3.5
    natural_frequency_hz: 200
    damping_ratio: 0.5
    zero_offset: 0
)";

void ExpectSameParams(const PlantParams& a, const PlantParams& b) {
  EXPECT_EQ(a.mode, b.mode);
  EXPECT_DOUBLE_EQ(a.bodies.actuator_mass_kg, b.bodies.actuator_mass_kg);
  EXPECT_DOUBLE_EQ(a.bodies.valve_train_friction.viscous_n_s_per_m,
                   b.bodies.valve_train_friction.viscous_n_s_per_m);
  EXPECT_DOUBLE_EQ(a.bodies.stick_restoring_time_s, b.bodies.stick_restoring_time_s);
  EXPECT_DOUBLE_EQ(a.contact.full_damping_penetration_m, b.contact.full_damping_penetration_m);
  EXPECT_DOUBLE_EQ(a.contact.seat_stiffness_n_per_m, b.contact.seat_stiffness_n_per_m);
  EXPECT_DOUBLE_EQ(a.contact.seat_damping_n_s_per_m, b.contact.seat_damping_n_s_per_m);
  EXPECT_DOUBLE_EQ(a.geometry.dead_volume_a_m3, b.geometry.dead_volume_a_m3);
  EXPECT_DOUBLE_EQ(a.geometry.stroke_max_m, b.geometry.stroke_max_m);
  EXPECT_DOUBLE_EQ(a.springs.stiffness_n_per_m, b.springs.stiffness_n_per_m);
  EXPECT_DOUBLE_EQ(a.gas.poppet_diameter_m, b.gas.poppet_diameter_m);
  EXPECT_DOUBLE_EQ(a.oil.viscosity_pa_s, b.oil.viscosity_pa_s);
  EXPECT_DOUBLE_EQ(a.oil.bulk_modulus_pa, b.oil.bulk_modulus_pa);
  EXPECT_DOUBLE_EQ(a.oil.vapour_pressure_pa, b.oil.vapour_pressure_pa);
  EXPECT_DOUBLE_EQ(a.pipes.actuator_line.diameter_m, b.pipes.actuator_line.diameter_m);
  EXPECT_DOUBLE_EQ(a.chamber_b.line.length_m, b.chamber_b.line.length_m);
  EXPECT_DOUBLE_EQ(a.supply.pump_max_flow_m3s, b.supply.pump_max_flow_m3s);
  EXPECT_DOUBLE_EQ(a.supply.accumulator_volume_m3, b.supply.accumulator_volume_m3);
  EXPECT_DOUBLE_EQ(a.supply.reservoir_pressure_pa, b.supply.reservoir_pressure_pa);
  EXPECT_DOUBLE_EQ(a.proportional_valve.rating_flow_m3s, b.proportional_valve.rating_flow_m3s);
  EXPECT_DOUBLE_EQ(a.proportional_valve.rating_dp_pa, b.proportional_valve.rating_dp_pa);
}

TEST(PlantConfigTest, EmptyConfigGivesTheDefaults) {
  const ConfigNode root = ConfigNode::FromString("{}\n");
  ExpectSameParams(LoadPlantParams(root), PlantParams{});
  EXPECT_NO_THROW(root.Finish());
}

TEST(PlantConfigTest, EveryKeyIsReadAndTheDefaultsRoundTrip) {
  const ConfigNode root = ConfigNode::FromString(kAllKeys, "all_keys.yaml");
  ExpectSameParams(LoadPlantParams(root), PlantParams{});
  EXPECT_NO_THROW(root.Finish());  // no key left unread
}

TEST(PlantConfigTest, OverridesAreConvertedToSi) {
  const ConfigNode root = ConfigNode::FromString(R"(
plant:
  mode: lumped
  actuator_mass_kg: 0.6
  lash_mm: 1
  spring_stiffness_n_per_mm: 200
  oil_viscosity_cp: 32
  chamber_b: dynamic
  pipes:
    tank_line: {diameter_mm: 25}
supply:
  supply_pressure_mpa: 28
  accumulator_volume_l: 0.5
valves:
  proportional:
    rating_lpm: 80
    natural_frequency_hz: 150
)");
  const PlantParams p = LoadPlantParams(root);
  root.Finish();
  EXPECT_EQ(p.mode, PlantMode::kLumped);
  EXPECT_EQ(p.chamber_b.mode, ChamberBMode::kDynamic);
  EXPECT_DOUBLE_EQ(p.bodies.actuator_mass_kg, 0.6);
  EXPECT_DOUBLE_EQ(p.geometry.lash_m, 1e-3);
  EXPECT_DOUBLE_EQ(p.springs.stiffness_n_per_m, 2e5);
  EXPECT_DOUBLE_EQ(p.oil.viscosity_pa_s, 0.032);
  EXPECT_DOUBLE_EQ(p.pipes.tank_line.diameter_m, 0.025);
  EXPECT_DOUBLE_EQ(p.pipes.tank_line.length_m, 2.0);  // unset keys keep their defaults
  EXPECT_DOUBLE_EQ(p.supply.set_pressure_pa, 28e6);
  EXPECT_DOUBLE_EQ(p.supply.PrechargePressurePa(), 0.8 * 28e6);
  EXPECT_DOUBLE_EQ(p.supply.accumulator_volume_m3, 0.5e-3);
  EXPECT_DOUBLE_EQ(p.proportional_valve.rating_flow_m3s, units::Lpm(80.0));
  EXPECT_DOUBLE_EQ(p.proportional_valve.natural_frequency_hz, 150.0);
}

TEST(PlantConfigTest, StringValuesWithUnits) {
  const ConfigNode root = ConfigNode::FromString("supply:\n  supply_pressure_mpa: \"250 bar\"\n");
  EXPECT_NEAR(LoadPlantParams(root).supply.set_pressure_pa, 25e6, 1e-6);
}

void ExpectConfigError(const std::string& yaml, const std::string& key,
                       const std::string& fragment) {
  try {
    const ConfigNode root = ConfigNode::FromString(yaml, "bad.yaml");
    LoadPlantParams(root);
    root.Finish();
    ADD_FAILURE() << "no error for:\n" << yaml;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "bad.yaml");
    EXPECT_GT(e.line(), 0) << e.what();
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(PlantConfigTest, BadValuesNameTheKey) {
  ExpectConfigError("plant:\n  actuator_mass_kg: 0\n", "actuator_mass_kg", "actuator_mass_kg");
  ExpectConfigError("plant:\n  actuator_mass_kg: heavy\n", "actuator_mass_kg", "actuator_mass_kg");
  ExpectConfigError("plant:\n  mode: three_body\n", "mode", "lumped");
  ExpectConfigError("plant:\n  chamber_b: tank\n", "chamber_b", "dynamic");
  ExpectConfigError("plant:\n  valve_count: 0\n", "valve_count", "valve_count");
  ExpectConfigError("supply:\n  accumulator_precharge_ratio: 1.5\n", "accumulator_precharge_ratio",
                    "accumulator_precharge_ratio");
  ExpectConfigError("supply:\n  supply_pressure_mpa: -3\n", "supply_pressure_mpa",
                    "supply_pressure_mpa");
  ExpectConfigError("valves:\n  proportional:\n    rating_lpm: 0\n", "rating_lpm", "rating_lpm");
  ExpectConfigError("plant:\n  pipes:\n    tank_line: {diameter_mm: -19}\n", "diameter_mm",
                    "diameter_mm");
}

TEST(PlantConfigTest, InconsistentSetIsRejected) {
  // Lash 4 mm + 17 mm lift does not fit in the 20 mm stroke.
  ExpectConfigError("plant:\n  lash_mm: 4\n", "plant", "stroke_max_m");
  // Coulomb friction above stiction.
  ExpectConfigError("plant:\n  actuator_coulomb_n: 800\n", "plant", "stiction");
}

TEST(PlantConfigTest, CircuitVariants) {
  const ConfigNode four = ConfigNode::FromString(
      "plant:\n  mode: lumped\n  circuit: 4way\n  return_spring: false\n", "4way.yaml");
  const PlantParams p = LoadPlantParams(four);
  EXPECT_EQ(p.circuit.kind, CircuitKind::k4Way);
  EXPECT_FALSE(p.circuit.return_spring);
  EXPECT_EQ(p.chamber_b.mode, ChamberBMode::kDynamic);  // the 4-way default
  EXPECT_EQ(p.springs.stiffness_n_per_m, 0.0);
  EXPECT_EQ(p.springs.preload_n, 0.0);
  const ConfigNode two = ConfigNode::FromString(
      "plant:\n  two_stage: {switch_lift_mm: 6, area_ratio: 0.7}\n", "two.yaml");
  const PlantParams q = LoadPlantParams(two);
  EXPECT_TRUE(q.circuit.two_stage.enabled);
  EXPECT_DOUBLE_EQ(q.circuit.two_stage.switch_lift_m, 6e-3);
  EXPECT_DOUBLE_EQ(q.circuit.two_stage.area_ratio, 0.7);
  EXPECT_FALSE(PlantParams{}.circuit.two_stage.enabled);
  ExpectConfigError("plant:\n  circuit: 5way\n", "circuit", "4way");
  ExpectConfigError("plant:\n  mode: lumped\n  return_spring: false\n  spring_preload_n: 100\n",
                    "spring_preload_n", "return_spring");
  ExpectConfigError("plant:\n  return_spring: false\n", "plant", "lumped");
  ExpectConfigError("plant:\n  circuit: 4way\n  chamber_b: rail\n", "plant", "chamber_b dynamic");
  ExpectConfigError("plant:\n  two_stage: {area_ratio: 0}\n", "area_ratio", "area_ratio");
}

TEST(PlantConfigTest, MisspeltKeyIsReportedByFinish) {
  ExpectConfigError("plant:\n  actuator_mas_kg: 0.5\n", "actuator_mas_kg", "actuator_mas_kg");
  ExpectConfigError("supply:\n  pump_flow_lpm: 40\n", "pump_flow_lpm", "pump_flow_lpm");
  ExpectConfigError("plant:\n  pipes:\n    tank_line: {lenght_m: 2}\n", "lenght_m", "lenght_m");
}

}  // namespace
}  // namespace digihyd
