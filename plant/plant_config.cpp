#include "plant/plant_config.h"

#include <optional>
#include <string>

#include "core/config.h"
#include "core/units.h"

namespace digihyd {

namespace {

constexpr double kM3PerL = 1e-3;

Range Between(double lo, double hi) { return Range{lo, hi, false}; }
Range Above(double lo, double hi) { return Range{lo, hi, true}; }

void LoadFriction(const ConfigNode& s, const std::string& prefix, FrictionParams* f) {
  f->stiction_n = s.Number(prefix + "_stiction_n", f->stiction_n, Between(0.0, 1e5));
  f->coulomb_n = s.Number(prefix + "_coulomb_n", f->coulomb_n, Between(0.0, 1e5));
  f->viscous_n_s_per_m =
      s.Number(prefix + "_viscous_n_s_per_m", f->viscous_n_s_per_m, Between(0.0, 1e6));
  f->stick_velocity_m_s =
      s.Number(prefix + "_stick_velocity_m_s", f->stick_velocity_m_s, Above(0.0, 1.0));
  f->stribeck_velocity_m_s =
      s.Number(prefix + "_stribeck_velocity_m_s", f->stribeck_velocity_m_s, Above(0.0, 10.0));
}

void LoadPipe(const ConfigNode& pipes, const char* name, PipeParams* pipe) {
  const ConfigNode s = pipes.Section(name);
  pipe->diameter_m =
      units::Mm(s.Number("diameter_mm", units::ToMm(pipe->diameter_m), Above(0.0, 500.0)));
  pipe->length_m = s.Number("length_m", pipe->length_m, Above(0.0, 100.0));
  pipe->relative_roughness =
      s.Number("relative_roughness", pipe->relative_roughness, Between(0.0, 0.05));
}

}  // namespace

PlantParams LoadPlantParams(const ConfigNode& root) {
  PlantParams p;

  // --- plant ---------------------------------------------------------------------------
  const ConfigNode s = root.Section("plant");
  p.mode = s.Choice("mode", "two_body", {"two_body", "lumped"}) == "lumped" ? PlantMode::kLumped
                                                                            : PlantMode::kTwoBody;
  BodyParams& b = p.bodies;
  b.actuator_mass_kg = s.Number("actuator_mass_kg", b.actuator_mass_kg, Above(0.0, 100.0));
  b.valve_train_mass_kg = s.Number("valve_train_mass_kg", b.valve_train_mass_kg, Above(0.0, 100.0));
  LoadFriction(s, "actuator", &b.actuator_friction);
  LoadFriction(s, "valve_train", &b.valve_train_friction);
  b.stick_restoring_time_s = units::Ms(
      s.Number("stick_restoring_time_ms", units::ToMs(b.stick_restoring_time_s), Above(0.0, 10.0)));

  ContactParams& c = p.contact;
  c.stiffness_n_per_m =
      s.Number("contact_stiffness_n_per_m", c.stiffness_n_per_m, Above(0.0, 1e11));
  c.seat_stiffness_n_per_m =
      s.Number("seat_stiffness_n_per_m", c.seat_stiffness_n_per_m, Above(0.0, 1e12));
  c.seat_damping_n_s_per_m =
      s.Number("seat_damping_n_s_per_m", c.seat_damping_n_s_per_m, Between(0.0, 1e8));
  c.damping_n_s_per_m =
      s.Number("contact_damping_n_s_per_m", c.damping_n_s_per_m, Between(0.0, 1e8));
  c.full_damping_penetration_m =
      units::Mm(s.Number("contact_full_damping_penetration_mm",
                         units::ToMm(c.full_damping_penetration_m), Above(0.0, 10.0)));

  GeometryParams& g = p.geometry;
  g.area_a_m2 = s.Number("area_a_m2", g.area_a_m2, Above(0.0, 0.1));
  g.area_b_m2 = s.Number("area_b_m2", g.area_b_m2, Above(0.0, 0.1));
  g.dead_volume_a_m3 =
      kM3PerL * s.Number("dead_volume_a_l", g.dead_volume_a_m3 / kM3PerL, Above(0.0, 100.0));
  g.stroke_max_m =
      units::Mm(s.Number("stroke_max_mm", units::ToMm(g.stroke_max_m), Above(0.0, 200.0)));
  g.max_valve_lift_m =
      units::Mm(s.Number("max_valve_lift_mm", units::ToMm(g.max_valve_lift_m), Above(0.0, 200.0)));
  g.lash_m = units::Mm(s.Number("lash_mm", units::ToMm(g.lash_m), Between(0.0, 10.0)));

  p.springs.stiffness_n_per_m =
      1e3 *
      s.Number("spring_stiffness_n_per_mm", 1e-3 * p.springs.stiffness_n_per_m, Between(0.0, 1e5));
  p.springs.preload_n = s.Number("spring_preload_n", p.springs.preload_n, Between(0.0, 1e6));

  // Circuit variants (plant_params.h CircuitParams).
  CircuitParams& cp = p.circuit;
  cp.kind = s.Choice("circuit", "3way", {"3way", "4way"}) == "4way" ? CircuitKind::k4Way
                                                                    : CircuitKind::k3Way;
  cp.return_spring = s.Boolean("return_spring", true);
  if (!cp.return_spring) {
    for (const char* key : {"spring_stiffness_n_per_mm", "spring_preload_n"}) {
      if (s.Has(key)) s.Fail(key, "no value: plant.return_spring is false (no spring)");
    }
    p.springs.stiffness_n_per_m = 0.0;
    p.springs.preload_n = 0.0;
  }
  if (const std::optional<ConfigNode> ts = s.OptionalSection("two_stage")) {
    TwoStageParams& t = cp.two_stage;
    t.enabled = true;
    t.switch_lift_m =
        units::Mm(ts->Number("switch_lift_mm", units::ToMm(t.switch_lift_m), Above(0.0, 200.0)));
    t.area_ratio = ts->Number("area_ratio", t.area_ratio, Range{0.0, 1.0, true});
    t.blend_m = units::Mm(ts->Number("blend_mm", units::ToMm(t.blend_m), Above(0.0, 10.0)));
  }
  p.gas.poppet_diameter_m = units::Mm(
      s.Number("poppet_diameter_mm", units::ToMm(p.gas.poppet_diameter_m), Above(0.0, 1000.0)));
  p.gas.valve_count = s.Integer("valve_count", p.gas.valve_count, 1, 8);

  OilParams& o = p.oil;
  o.density_kg_m3 = s.Number("oil_density_kg_m3", o.density_kg_m3, Between(500.0, 1500.0));
  o.viscosity_pa_s =
      1e-3 * s.Number("oil_viscosity_cp", 1e3 * o.viscosity_pa_s, Above(0.0, 10000.0));
  o.bulk_modulus_pa = units::MPa(
      s.Number("bulk_modulus_mpa", units::ToMPa(o.bulk_modulus_pa), Above(0.0, 10000.0)));
  o.vapour_pressure_pa =
      1e3 * s.Number("vapour_pressure_kpa", 1e-3 * o.vapour_pressure_pa, Above(0.0, 100.0));
  o.orifice_transition_pa = units::MPa(
      s.Number("orifice_transition_mpa", units::ToMPa(o.orifice_transition_pa), Above(0.0, 10.0)));

  // The 4-way circuit feeds chamber B through its own edges: a node of its own by default.
  const bool four_way = cp.kind == CircuitKind::k4Way;
  p.chamber_b.mode =
      s.Choice("chamber_b", four_way ? "dynamic" : "rail", {"rail", "dynamic"}) == "dynamic"
          ? ChamberBMode::kDynamic
          : ChamberBMode::kRail;
  p.chamber_b.dead_volume_m3 =
      kM3PerL *
      s.Number("chamber_b_dead_volume_l", p.chamber_b.dead_volume_m3 / kM3PerL, Above(0.0, 100.0));
  const ConfigNode pipes = s.Section("pipes");
  LoadPipe(pipes, "actuator_line", &p.pipes.actuator_line);
  LoadPipe(pipes, "pump_line", &p.pipes.pump_line);
  LoadPipe(pipes, "tank_line", &p.pipes.tank_line);
  LoadPipe(pipes, "chamber_b_line", &p.chamber_b.line);

  // --- supply --------------------------------------------------------------------------
  const ConfigNode sup = root.Section("supply");
  SupplyParams& q = p.supply;
  q.set_pressure_pa = units::MPa(
      sup.Number("supply_pressure_mpa", units::ToMPa(q.set_pressure_pa), Above(0.5, 100.0)));
  q.pump_max_flow_m3s = units::Lpm(
      sup.Number("pump_max_flow_lpm", units::ToLpm(q.pump_max_flow_m3s), Between(0.0, 10000.0)));
  q.compensator_band_pa = units::MPa(
      sup.Number("compensator_band_mpa", units::ToMPa(q.compensator_band_pa), Above(0.0, 10.0)));
  q.rail_volume_m3 =
      kM3PerL * sup.Number("rail_volume_l", q.rail_volume_m3 / kM3PerL, Above(0.0, 1000.0));
  q.accumulator_volume_m3 =
      kM3PerL *
      sup.Number("accumulator_volume_l", q.accumulator_volume_m3 / kM3PerL, Between(0.0, 1000.0));
  q.accumulator_precharge_ratio =
      sup.Number("accumulator_precharge_ratio", q.accumulator_precharge_ratio, Between(0.05, 0.99));
  q.accumulator_polytropic_exponent = sup.Number(
      "accumulator_polytropic_exponent", q.accumulator_polytropic_exponent, Between(1.0, 1.67));
  q.relief_crack_offset_pa = units::MPa(sup.Number(
      "relief_crack_offset_mpa", units::ToMPa(q.relief_crack_offset_pa), Above(0.0, 50.0)));
  q.relief_rating_flow_m3s = units::Lpm(
      sup.Number("relief_rating_lpm", units::ToLpm(q.relief_rating_flow_m3s), Above(0.0, 10000.0)));
  q.relief_rating_overpressure_pa =
      units::MPa(sup.Number("relief_rating_overpressure_mpa",
                            units::ToMPa(q.relief_rating_overpressure_pa), Above(0.0, 50.0)));
  q.reservoir_pressure_pa = units::MPa(
      sup.Number("reservoir_pressure_mpa", units::ToMPa(q.reservoir_pressure_pa), Above(0.0, 1.0)));
  q.tank_node_volume_m3 = kM3PerL * sup.Number("tank_node_volume_l",
                                               q.tank_node_volume_m3 / kM3PerL, Above(0.0, 1000.0));

  // --- valves.proportional ---------------------------------------------------------------
  const ConfigNode v = root.Section("valves").Section("proportional");
  ProportionalValveParams& pv = p.proportional_valve;
  pv.rating_flow_m3s =
      units::Lpm(v.Number("rating_lpm", units::ToLpm(pv.rating_flow_m3s), Above(0.0, 10000.0)));
  pv.rating_dp_pa =
      units::MPa(v.Number("rating_dp_mpa", units::ToMPa(pv.rating_dp_pa), Above(0.0, 100.0)));
  pv.natural_frequency_hz =
      v.Number("natural_frequency_hz", pv.natural_frequency_hz, Above(0.0, 1e4));
  pv.damping_ratio = v.Number("damping_ratio", pv.damping_ratio, Above(0.0, 10.0));
  pv.zero_offset = v.Number("zero_offset", pv.zero_offset, Between(-0.5, 0.5));

  // Cross-checks of the assembled set (e.g. lash + lift within the stroke).
  std::string why;
  if (!p.Validate(&why)) s.Fail("", "a consistent plant parameter set: " + why);
  return p;
}

}  // namespace digihyd
