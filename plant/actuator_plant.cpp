#include "plant/actuator_plant.h"

#include <cmath>
#include <string>

#include "core/config.h"

namespace digihyd {

PipeConstants PipeConstants::From(const PipeParams& pipe, const OilParams& oil) {
  PipeConstants c;
  const double d = pipe.diameter_m;
  c.area_m2 = pipe.AreaM2();
  c.volume_m3 = pipe.VolumeM3();
  c.reynolds_per_flow = oil.density_kg_m3 * d / (oil.viscosity_pa_s * c.area_m2);
  c.laminar_coefficient = oil.viscosity_pa_s * pipe.length_m / (2.0 * c.area_m2 * d * d);
  c.haaland_roughness_term = std::pow(pipe.relative_roughness / 3.7, 1.11);
  c.turbulent_coefficient_min =
      0.015 * (pipe.length_m / d) * oil.density_kg_m3 / (2.0 * c.area_m2 * c.area_m2);
  return c;
}

ActuatorPlant::ActuatorPlant(const PlantParams& params, CylinderPressureTable cylinder_pressure)
    : params_(params), cylinder_pressure_(std::move(cylinder_pressure)) {
  std::string why;
  if (!params_.Validate(&why)) throw InputError("plant parameters: " + why);
  const OilParams& oil = params_.oil;
  actuator_line_ = PipeConstants::From(params_.pipes.actuator_line, oil);
  pump_line_ = PipeConstants::From(params_.pipes.pump_line, oil);
  tank_line_ = PipeConstants::From(params_.pipes.tank_line, oil);
  b_line_ = PipeConstants::From(params_.chamber_b.line, oil);
  k_edge_ = params_.proportional_valve.FlowCoefficient();
  omega_spool_ = 2.0 * units::kPi * params_.proportional_valve.natural_frequency_hz;
  // The pump line's volume belongs to the rail node, the tank line's to the tank node. The
  // actuator line's volume is part of V_A0 already (§6).
  rail_oil_capacitance_ =
      (params_.supply.rail_volume_m3 + pump_line_.volume_m3) / oil.bulk_modulus_pa;
  tank_capacitance_ =
      (params_.supply.tank_node_volume_m3 + tank_line_.volume_m3) / oil.bulk_modulus_pa;
  precharge_pa_ = params_.supply.PrechargePressurePa();
  BuildGasCapacitanceNodes();
  gas_area_m2_ = params_.gas.PoppetAreaM2() * params_.gas.valve_count;
  relief_gain_ =
      params_.supply.relief_rating_flow_m3s / params_.supply.relief_rating_overpressure_pa;
  seat_contact_ = params_.contact.Seat();
  const BodyParams& b = params_.bodies;
  lumped_mass_kg_ = b.actuator_mass_kg + b.valve_train_mass_kg;
  lumped_friction_.stiction_n = b.actuator_friction.stiction_n + b.valve_train_friction.stiction_n;
  lumped_friction_.coulomb_n = b.actuator_friction.coulomb_n + b.valve_train_friction.coulomb_n;
  lumped_friction_.viscous_n_s_per_m =
      b.actuator_friction.viscous_n_s_per_m + b.valve_train_friction.viscous_n_s_per_m;
  lumped_friction_.stick_velocity_m_s =
      std::min(b.actuator_friction.stick_velocity_m_s, b.valve_train_friction.stick_velocity_m_s);
  lumped_friction_.stribeck_velocity_m_s = std::min(b.actuator_friction.stribeck_velocity_m_s,
                                                    b.valve_train_friction.stribeck_velocity_m_s);
}

void ActuatorPlant::BuildGasCapacitanceNodes() {
  constexpr double kGasNodeSpacing = 0.005;  // h / p_0: e <= 0.005 between nodes
  constexpr std::size_t kMaxNodes = 4096;
  const double p0 = precharge_pa_;
  const double p_end = 2.0 * params_.supply.set_pressure_pa;
  gas_cap_nodes_.clear();
  gas_cap_p_end_ = 0.0;
  if (!(p0 > 0.0) || !(p_end > p0) || !(params_.supply.accumulator_volume_m3 > 0.0)) return;
  const double h = kGasNodeSpacing * p0;
  const auto intervals = static_cast<std::size_t>(std::ceil((p_end - p0) / h));
  if (intervals + 1 > kMaxNodes) return;
  const double n = params_.supply.accumulator_polytropic_exponent;
  gas_cap_nodes_.reserve(3 * (intervals + 1));
  for (std::size_t k = 0; k <= intervals; ++k) {
    const double p = p0 + static_cast<double>(k) * h;
    // As RailCapacitance: V_gas = V_0 (p_0/p)^(1/n) as exp((1/n) ln(p_0/p)).
    const double v_gas =
        params_.supply.accumulator_volume_m3 * std::exp(std::log(p0 / p) * (1.0 / n));
    gas_cap_nodes_.push_back(v_gas / (n * p));
    gas_cap_nodes_.push_back(p);
    gas_cap_nodes_.push_back(1.0 / p);
  }
  gas_cap_inv_h_ = 1.0 / h;
  gas_cap_p_end_ = p0 + static_cast<double>(intervals) * h;
  // (1 + e)^m, m = -(1 + 1/n): c_j = c_(j-1) (m - j + 1) / j.
  const double m = -(1.0 + 1.0 / n);
  gas_cap_series_[0] = 1.0;
  for (int j = 1; j < 7; ++j) gas_cap_series_[j] = gas_cap_series_[j - 1] * (m - j + 1) / j;
}

double ActuatorPlant::GasForceN(double theta_deg) const {
  return cylinder_pressure_.DifferentialPa(theta_deg) * gas_area_m2_;
}

double ActuatorPlant::BalancePressureAPa(double theta_deg) const {
  const PlantParams& p = params_;
  return (p.springs.preload_n + GasForceN(theta_deg) +
          p.supply.set_pressure_pa * p.geometry.area_b_m2) /
         p.geometry.area_a_m2;
}

double ActuatorPlant::MechanicalStoredEnergyJ(const StateVector& x) const {
  const PlantParams& p = params_;
  const bool lumped = p.mode == PlantMode::kLumped;
  const double lash = p.geometry.lash_m;
  const double y_a = x[kYa];
  const double y_v = lumped ? y_a - lash : x[kYv];
  double e = 0.0;
  if (lumped) {
    e += 0.5 * lumped_mass_kg_ * x[kVa] * x[kVa];
  } else {
    e += 0.5 * p.bodies.actuator_mass_kg * x[kVa] * x[kVa];
    e += 0.5 * p.bodies.valve_train_mass_kg * x[kVv] * x[kVv];
    e += EvaluateContact(p.contact, y_a - y_v - lash, 0.0).elastic_energy;
  }
  e += 0.5 * p.springs.stiffness_n_per_m * y_v * y_v + p.springs.preload_n * y_v;
  e += EvaluateContact(seat_contact_, -y_v, 0.0).elastic_energy;
  e += EvaluateContact(p.contact, -lash - y_a, 0.0).elastic_energy;
  e += EvaluateContact(p.contact, y_a - p.geometry.stroke_max_m, 0.0).elastic_energy;
  return e;
}

bool ActuatorPlant::ContactTransition(const StateVector& a, const StateVector& b) const {
  const PlantParams& p = params_;
  const double lash = p.geometry.lash_m;
  const double e_c = p.contact.full_damping_penetration_m;
  const bool lumped = p.mode == PlantMode::kLumped;
  auto penetrations = [&](const StateVector& x, double out[4]) {
    const double y_v = lumped ? x[kYa] - lash : x[kYv];
    out[0] = -y_v;                                 // seat
    out[1] = -lash - x[kYa];                       // inner stop
    out[2] = x[kYa] - p.geometry.stroke_max_m;     // outer stop
    out[3] = lumped ? -1.0 : x[kYa] - y_v - lash;  // actuator-yoke (rigid when lumped)
  };
  double pa[4], pb[4];
  penetrations(a, pa);
  penetrations(b, pb);
  for (int i = 0; i < 4; ++i) {
    if ((pa[i] > 0.0) != (pb[i] > 0.0)) return true;
    const bool in_ramp = (pa[i] > 0.0 && pa[i] < e_c) || (pb[i] > 0.0 && pb[i] < e_c);
    if (in_ramp && std::abs(pb[i] - pa[i]) > 0.1 * e_c) return true;
  }
  return false;
}

void ActuatorPlant::Outputs(double t, const StateVector& x, const PlantInput& u,
                            PlantOutputs* out) const {
  PlantEvaluation<double> e;
  Evaluate(t, x, u, &e);
  const bool lumped = params_.mode == PlantMode::kLumped;
  out->q_supply_edge_m3s = e.q_in;
  out->q_tank_edge_m3s = e.q_out;
  out->q_pump_m3s = e.q_pump;
  out->q_supply_edge_b_m3s = e.supply_b.q;
  out->q_tank_edge_b_m3s = e.tank_b.q;
  out->area_a_m2 = e.area_a;
  out->q_relief_m3s = e.q_relief;
  out->q_return_m3s = e.q_return;
  out->p_pump_pa = e.p_pump;
  out->p_cyl_pa = e.p_cyl_pa;
  out->f_gas_n = e.f_gas_n;
  out->f_seat_n = e.seat.force;
  const double lash = params_.geometry.lash_m;
  const double y_v = lumped ? x[kYa] - lash : x[kYv];
  out->valve_seated = -y_v > 0.0;
  if (lumped) {
    // Rigid contact: the force the actuator transmits is what the valve train needs.
    out->f_contact_n = params_.bodies.valve_train_mass_kg * e.accel_a +
                       params_.springs.stiffness_n_per_m * y_v + params_.springs.preload_n +
                       e.f_gas_n - e.seat.force;
    out->actuator_yoke_gap_m = 0.0;
    out->actuator_yoke_contact = true;
  } else {
    out->f_contact_n = e.yoke.force;
    const double gap = -(x[kYa] - x[kYv] - lash);
    out->actuator_yoke_gap_m = gap;
    // At rest both bodies lean on the frame (valve on its seat, actuator on its inner stop) and
    // a micrometre gap between them is no separation; otherwise no penetration = no contact.
    const bool on_inner_stop = -lash - x[kYa] > 0.0;
    out->actuator_yoke_contact = gap < 0.0 || (out->valve_seated && on_inner_stop);
  }
  out->chamber_a_cavitating = x[kPa] <= params_.oil.vapour_pressure_pa;
  out->f_friction_actuator_n = e.f_friction_a;
  out->f_friction_valve_train_n = e.f_friction_v;
  out->spool_x = e.spool_x;
  out->stored_energy_j = MechanicalStoredEnergyJ(x);
}

StateVector ActuatorPlant::EquilibriumState(const EquilibriumOptions& options) const {
  const PlantParams& p = params_;
  const double k = p.contact.stiffness_n_per_m;
  const double k_seat = p.contact.seat_stiffness_n_per_m;
  const double ks = p.springs.stiffness_n_per_m;
  const double lash = p.geometry.lash_m;
  const double s_max = p.geometry.stroke_max_m;
  const double p_set = p.supply.set_pressure_pa;
  const double p_a = std::isnan(options.p_a_pa) ? p.supply.reservoir_pressure_pa : options.p_a_pa;
  const double f_a = p_a * p.geometry.area_a_m2 - p_set * p.geometry.area_b_m2;
  const double f0 = p.springs.preload_n + GasForceN(options.theta_deg);

  double y_a = -lash;
  double y_v = 0.0;
  if (p.mode == PlantMode::kLumped) {
    // One body, y_v = y - lash: R(y) = f_a - k_s y_v - F0 + seat + inner - outer = 0.
    double y = lash - 1e-9;  // on the seat
    for (int it = 0; it < 60; ++it) {
      const double yv = y - lash;
      double r = f_a - ks * yv - f0;
      double dr = -ks;
      if (-yv > 0.0) r += k_seat * -yv, dr -= k_seat;
      if (-lash - y > 0.0) r += k * (-lash - y), dr -= k;
      if (y - s_max > 0.0) r -= k * (y - s_max), dr -= k;
      if (dr == 0.0) {
        // No spring and no contact (4-way without return spring): lean where the force pushes.
        y = r > 0.0 ? s_max + 1e-9 : lash - 1e-9;
        continue;
      }
      const double step = -r / dr;
      y += step;
      if (std::abs(step) < 1e-16) break;
    }
    y_a = y;
    y_v = y - lash;
  } else {
    // Newton on the piecewise-linear static forces of both bodies; a body without an active
    // contact leans on the one its net force pushes it towards.
    y_a = -lash - 1e-9;
    y_v = -1e-9;
    for (int it = 0; it < 100; ++it) {
      const double xc = y_a - y_v - lash;
      const bool yoke = xc > 0.0, inner = -lash - y_a > 0.0, outer = y_a - s_max > 0.0,
                 seat = -y_v > 0.0;
      const double ra = f_a - (yoke ? k * xc : 0.0) + (inner ? k * (-lash - y_a) : 0.0) -
                        (outer ? k * (y_a - s_max) : 0.0);
      const double rv = (yoke ? k * xc : 0.0) - ks * y_v - f0 + (seat ? k_seat * -y_v : 0.0);
      double ja_a = -(yoke ? k : 0.0) - (inner ? k : 0.0) - (outer ? k : 0.0);
      double ja_v = yoke ? k : 0.0;
      double jv_a = yoke ? k : 0.0;
      double jv_v = -(yoke ? k : 0.0) - ks - (seat ? k_seat : 0.0);
      if (ja_a == 0.0) {
        if (ra > 0.0) {
          ja_a = -k, ja_v = k, jv_a = k, jv_v -= k;  // lean on the yoke
        } else {
          ja_a = -k;  // lean on the inner stop
        }
      }
      const double det = ja_a * jv_v - ja_v * jv_a;
      const double da = -(ra * jv_v - ja_v * rv) / det;
      const double dv = -(ja_a * rv - jv_a * ra) / det;
      y_a += da;
      y_v += dv;
      if (std::abs(da) + std::abs(dv) < 1e-16) break;
    }
  }

  StateVector x = StateVector::Zero();
  x[kYa] = y_a;
  x[kYv] = y_v;
  x[kPa] = std::max(p_a, p.oil.vapour_pressure_pa);
  x[kPrail] = p_set;
  x[kPb] = p_set;
  x[kPtank] = p.supply.reservoir_pressure_pa;
  x[kSpoolX] = std::clamp(options.spool_x, -1.0, 1.0);
  return x;
}

EnergyBalance ComputeEnergyBalance(const ActuatorPlant& plant, const StateVector& start,
                                   const StateVector& end) {
  EnergyBalance b;
  auto delta = [&](int i) { return end[i] - start[i]; };
  b.pump_j = delta(kEPump);
  b.mechanical_stored_change_j =
      plant.MechanicalStoredEnergyJ(end) - plant.MechanicalStoredEnergyJ(start);
  b.compression_change_j = delta(kECompression);
  b.stored_change_j = b.mechanical_stored_change_j + b.compression_change_j;
  b.edge_losses_j = delta(kELossSupplyEdge) + delta(kELossTankEdge) + delta(kELossSupplyEdgeB) +
                    delta(kELossTankEdgeB);
  b.pipe_losses_j = delta(kELossPipes);
  b.relief_loss_j = delta(kELossRelief);
  b.friction_loss_j = delta(kEFriction);
  b.contact_damping_loss_j = delta(kEContactDamping);
  b.gas_work_j = delta(kEGasWork);
  b.reservoir_j = delta(kEReservoir);
  b.cavitation_j = delta(kECavitation);
  b.residual_j = b.pump_j - (b.stored_change_j + b.edge_losses_j + b.pipe_losses_j +
                             b.relief_loss_j + b.friction_loss_j + b.contact_damping_loss_j +
                             b.gas_work_j + b.reservoir_j + b.cavitation_j);
  b.relative_residual = b.pump_j != 0.0 ? b.residual_j / std::abs(b.pump_j) : 0.0;
  return b;
}

}  // namespace digihyd
