#include "plant/plant_params.h"

#include <cmath>
#include <sstream>

#include "core/orifice.h"

namespace digihyd {

double ProportionalValveParams::FlowCoefficient() const {
  return FlowCoefficientFromRating(rating_flow_m3s, rating_dp_pa);
}

namespace {

// Collects the first violated condition.
class Checker {
 public:
  explicit Checker(std::string* why) : why_(why) {}
  void Positive(double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) Fail(name, "must be > 0", v);
  }
  void NonNegative(double v, const char* name) {
    if (!(v >= 0.0) || !std::isfinite(v)) Fail(name, "must be >= 0", v);
  }
  void InRange(double v, double lo, double hi, const char* name, const char* what) {
    if (!(v >= lo && v <= hi)) Fail(name, what, v);
  }
  void That(bool ok, const std::string& message) {
    if (!ok && ok_) {
      ok_ = false;
      if (why_ != nullptr) *why_ = message;
    }
  }
  void Friction(const FrictionParams& f, const char* body) {
    const std::string b(body);
    NonNegative(f.stiction_n, (b + " stiction_n").c_str());
    NonNegative(f.coulomb_n, (b + " coulomb_n").c_str());
    NonNegative(f.viscous_n_s_per_m, (b + " viscous_n_s_per_m").c_str());
    Positive(f.stick_velocity_m_s, (b + " stick_velocity_m_s").c_str());
    Positive(f.stribeck_velocity_m_s, (b + " stribeck_velocity_m_s").c_str());
    That(f.stiction_n >= f.coulomb_n || f.stiction_n == 0.0,
         b + ": stiction must be >= Coulomb friction (break-away force)");
  }
  void Pipe(const PipeParams& p, const char* name) {
    const std::string n(name);
    Positive(p.diameter_m, (n + " diameter_m").c_str());
    Positive(p.length_m, (n + " length_m").c_str());
    InRange(p.relative_roughness, 0.0, 0.05, (n + " relative_roughness").c_str(),
            "must be in [0, 0.05]");
  }
  bool ok() const { return ok_; }

 private:
  void Fail(const char* name, const char* what, double v) {
    std::ostringstream os;
    os << name << " " << what << " (got " << v << ")";
    That(false, os.str());
  }
  std::string* why_;
  bool ok_ = true;
};

}  // namespace

bool PlantParams::Validate(std::string* why) const {
  Checker c(why);
  c.Positive(bodies.actuator_mass_kg, "actuator_mass_kg");
  c.Positive(bodies.valve_train_mass_kg, "valve_train_mass_kg");
  c.Friction(bodies.actuator_friction, "actuator friction");
  c.Friction(bodies.valve_train_friction, "valve-train friction");
  c.Positive(bodies.stick_restoring_time_s, "stick_restoring_time_s");
  c.Positive(contact.stiffness_n_per_m, "contact stiffness_n_per_m");
  c.Positive(contact.seat_stiffness_n_per_m, "contact seat_stiffness_n_per_m");
  c.NonNegative(contact.seat_damping_n_s_per_m, "contact seat_damping_n_s_per_m");
  c.NonNegative(contact.damping_n_s_per_m, "contact damping_n_s_per_m");
  c.Positive(contact.full_damping_penetration_m, "contact full_damping_penetration_m");
  c.Positive(geometry.area_a_m2, "area_a_m2");
  c.Positive(geometry.area_b_m2, "area_b_m2");
  c.Positive(geometry.dead_volume_a_m3, "dead_volume_a_m3");
  c.Positive(geometry.stroke_max_m, "stroke_max_m");
  c.Positive(geometry.max_valve_lift_m, "max_valve_lift_m");
  c.NonNegative(geometry.lash_m, "lash_m");
  c.That(geometry.max_valve_lift_m + geometry.lash_m <= geometry.stroke_max_m,
         "max_valve_lift_m + lash_m must not exceed stroke_max_m");
  c.NonNegative(springs.stiffness_n_per_m, "spring stiffness_n_per_m");
  c.NonNegative(springs.preload_n, "spring preload_n");
  c.Positive(gas.poppet_diameter_m, "poppet_diameter_m");
  c.That(gas.valve_count >= 1 && gas.valve_count <= 8, "valve_count must be in [1, 8]");
  c.Positive(oil.density_kg_m3, "oil density_kg_m3");
  c.Positive(oil.viscosity_pa_s, "oil viscosity_pa_s");
  c.Positive(oil.bulk_modulus_pa, "oil bulk_modulus_pa");
  c.Positive(oil.vapour_pressure_pa, "vapour_pressure_pa");
  c.That(oil.vapour_pressure_pa < supply.reservoir_pressure_pa,
         "vapour_pressure_pa must be below the reservoir pressure");
  c.Positive(oil.orifice_transition_pa, "orifice_transition_pa");
  c.Pipe(pipes.actuator_line, "actuator_line");
  c.Pipe(pipes.pump_line, "pump_line");
  c.Pipe(pipes.tank_line, "tank_line");
  c.Positive(supply.set_pressure_pa, "supply set_pressure_pa");
  c.That(supply.set_pressure_pa > supply.reservoir_pressure_pa,
         "supply set pressure must exceed the reservoir pressure");
  c.NonNegative(supply.pump_max_flow_m3s, "pump_max_flow_m3s");
  c.Positive(supply.compensator_band_pa, "compensator_band_pa");
  c.That(supply.compensator_band_pa < supply.set_pressure_pa,
         "compensator_band_pa must be below the set pressure");
  c.Positive(supply.rail_volume_m3, "rail_volume_m3");
  c.NonNegative(supply.accumulator_volume_m3, "accumulator_volume_m3");
  c.InRange(supply.accumulator_precharge_ratio, 0.05, 0.99, "accumulator_precharge_ratio",
            "must be in [0.05, 0.99] (precharge below the set pressure)");
  c.InRange(supply.accumulator_polytropic_exponent, 1.0, 1.67, "accumulator_polytropic_exponent",
            "must be in [1, 1.67]");
  c.Positive(supply.relief_crack_offset_pa, "relief_crack_offset_pa");
  c.Positive(supply.relief_rating_flow_m3s, "relief_rating_flow_m3s");
  c.Positive(supply.relief_rating_overpressure_pa, "relief_rating_overpressure_pa");
  c.Positive(supply.reservoir_pressure_pa, "reservoir_pressure_pa");
  c.Positive(supply.tank_node_volume_m3, "tank_node_volume_m3");
  if (chamber_b.mode == ChamberBMode::kDynamic) {
    c.Positive(chamber_b.dead_volume_m3, "chamber_b dead_volume_m3");
    c.Pipe(chamber_b.line, "chamber_b line");
  }
  if (circuit.kind == CircuitKind::k4Way) {
    c.That(chamber_b.mode == ChamberBMode::kDynamic,
           "the 4-way circuit needs chamber B as a node of its own (chamber_b dynamic)");
    c.That(valve_kind == ValveKind::kProportional,
           "the 4-way circuit needs the proportional valve (a bank per edge is not implemented)");
  }
  if (!circuit.return_spring) {
    c.That(mode == PlantMode::kLumped,
           "without a return spring nothing holds the valve train on the actuator: plant mode "
           "must be lumped");
    c.That(springs.stiffness_n_per_m == 0.0 && springs.preload_n == 0.0,
           "without a return spring the spring stiffness and preload must be 0");
  }
  if (circuit.two_stage.enabled) {
    const TwoStageParams& t = circuit.two_stage;
    c.InRange(t.area_ratio, 1e-3, 1.0, "two_stage area_ratio", "must be in (0, 1]");
    c.Positive(t.blend_m, "two_stage blend_m");
    c.That(t.switch_lift_m > 0.0 && t.switch_lift_m + t.blend_m < geometry.stroke_max_m,
           "two_stage switch_lift_m must be > 0 and (with the blend) inside the stroke");
  }
  c.Positive(proportional_valve.rating_flow_m3s, "proportional rating_flow_m3s");
  c.Positive(proportional_valve.rating_dp_pa, "proportional rating_dp_pa");
  c.Positive(proportional_valve.natural_frequency_hz, "proportional natural_frequency_hz");
  c.Positive(proportional_valve.damping_ratio, "proportional damping_ratio");
  c.InRange(proportional_valve.zero_offset, -0.5, 0.5, "proportional zero_offset",
            "must be in [-0.5, 0.5]");
  return c.ok();
}

}  // namespace digihyd
