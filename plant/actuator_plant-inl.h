#pragma once
// Template definitions of ActuatorPlant (included from plant/actuator_plant.h).

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "core/orifice.h"
#include "plant/chamber.h"
#include "plant/scalar.h"

namespace digihyd {

template <typename T>
T ActuatorPlant::RailCapacitance(const T& p) const {
  using std::exp;
  using std::log;
  if constexpr (std::is_arithmetic_v<T>) {
    // Doubles inside the node range: the node's value and the binomial series (see
    // gas_cap_nodes_), equal to the closed form below to rounding.
    if (p > precharge_pa_ && p < gas_cap_p_end_) {
      const std::size_t last = gas_cap_nodes_.size() / 3 - 1;
      const std::size_t k =
          std::min(static_cast<std::size_t>((p - precharge_pa_) * gas_cap_inv_h_), last);
      const double* node = &gas_cap_nodes_[3 * k];
      const double e = (p - node[1]) * node[2];
      const double* c = gas_cap_series_;
      const double series =
          c[0] + e * (c[1] + e * (c[2] + e * (c[3] + e * (c[4] + e * (c[5] + e * c[6])))));
      return rail_oil_capacitance_ + node[0] * series;
    }
  }
  T cap = T(rail_oil_capacitance_);
  // Gas accumulator above precharge: V_gas = V_0 (p_0/p)^(1/n), dV/dp = V_gas/(n p). The power
  // as exp((1/n) ln(p_0/p)): the same value to rounding, at about half the cost of pow.
  if (internal::Value(p) > precharge_pa_) {
    const double n = params_.supply.accumulator_polytropic_exponent;
    const T v_gas =
        params_.supply.accumulator_volume_m3 * exp(log(T(precharge_pa_) / p) * (1.0 / n));
    cap = cap + v_gas / (n * p);
  }
  return cap;
}

template <typename T>
void ActuatorPlant::FloorRate(const T& p_state, const T& cap, T* rate, T* q_vapour) const {
  // At the vapour floor the pressure cannot fall: the volume the node lacks is vapour.
  if (internal::Value(p_state) <= params_.oil.vapour_pressure_pa && internal::Value(*rate) < 0.0) {
    *q_vapour = -cap * (*rate);
    *rate = T(0.0);
  } else {
    *q_vapour = T(0.0);
  }
}

template <typename T>
void ActuatorPlant::ChamberAGeometry(const T& y_a, T* area, T* volume) const {
  const double a = params_.geometry.area_a_m2;
  const double v0 = params_.geometry.dead_volume_a_m3;
  const TwoStageParams& ts = params_.circuit.two_stage;
  if (!ts.enabled) {
    *area = T(a);
    *volume = ChamberVolume(T(v0), T(a), y_a);
    return;
  }
  // A(y) = A_A (1 - (1 - r) ramp(u)), u = (y - lash - s)/w; V = V_A0 + A_A y - A_A (1 - r) R,
  // R = integral of the ramp: w u^2/2 on the blend, w (u - 1/2) beyond.
  const double w = ts.blend_m;
  const T u = (y_a - params_.geometry.lash_m - ts.switch_lift_m) / w;
  const double uv = internal::Value(u);
  T ramp, integral;
  if (uv <= 0.0) {
    ramp = T(0.0);
    integral = T(0.0);
  } else if (uv < 1.0) {
    ramp = u;
    integral = 0.5 * w * u * u;
  } else {
    ramp = T(1.0);
    integral = w * (u - 0.5);
  }
  const double drop = a * (1.0 - ts.area_ratio);
  *area = a - drop * ramp;
  *volume = v0 + a * y_a - drop * integral;
}

template <typename T>
void ActuatorPlant::Evaluate(double t, const StateVectorT<T>& x, const PlantInput& u,
                             PlantEvaluation<T>* e) const {
  using internal::Value;
  const PlantParams& p = params_;
  const double p_min = p.oil.vapour_pressure_pa;
  const double bulk = p.oil.bulk_modulus_pa;
  const double dp_t = p.oil.orifice_transition_pa;
  const bool lumped = p.mode == PlantMode::kLumped;
  const bool dynamic_b = p.chamber_b.mode == ChamberBMode::kDynamic;
  const double lash = p.geometry.lash_m;
  const double area_b = p.geometry.area_b_m2;
  const bool four_way = p.circuit.kind == CircuitKind::k4Way;

  auto floored = [p_min](const T& v) { return Value(v) < p_min ? T(p_min) : v; };
  e->p_a = floored(x[kPa]);
  e->p_rail = floored(x[kPrail]);
  e->p_b = dynamic_b ? floored(x[kPb]) : e->p_rail;
  e->p_tank = floored(x[kPtank]);

  const T y_a = x[kYa];
  const T v_a = x[kVa];
  const T y_v = lumped ? T(y_a - lash) : x[kYv];
  const T v_v = lumped ? v_a : x[kVv];

  // --- Control edges -------------------------------------------------------------------
  if (p.valve_kind == ValveKind::kProportional) {
    e->spool_x = internal::Clamp(x[kSpoolX], -1.0, 1.0);
    // Zero-lap 3-way use of the 4/3 valve: x >= 0 opens P->A, x < 0 opens A->T. At x = 0 the
    // P->A branch is the active one, so derivatives there are those of the opening side (§7).
    const T x_eff = e->spool_x + p.proportional_valve.zero_offset;
    const double xe = Value(x_eff);
    e->k_supply = xe >= 0.0 ? T(k_edge_ * internal::Clamp(x_eff, 0.0, 1.0)) : T(0.0);
    e->k_tank = xe < 0.0 ? T(k_edge_ * internal::Clamp(T(-x_eff), 0.0, 1.0)) : T(0.0);
    // 4-way: the B edges open with the opposite A edge (x > 0: B->T, x < 0: P->B).
    e->k_tank_b = four_way ? e->k_supply : T(0.0);
    e->k_supply_b = four_way ? e->k_tank : T(0.0);
    e->q_supply_leak = T(0.0);
    e->q_tank_leak = T(0.0);
  } else {
    // Bank conductances, linear in time within the step (valve ramps).
    const double dt = t - u.t0_s;
    e->spool_x = T(0.0);
    e->k_supply = T(std::max(0.0, u.k_supply_edge + u.dk_supply_edge_dt * dt));
    e->k_tank = T(std::max(0.0, u.k_tank_edge + u.dk_tank_edge_dt * dt));
    e->k_supply_b = T(0.0);
    e->k_tank_b = T(0.0);
    e->q_supply_leak = u.leak_supply_edge * (e->p_rail - e->p_a);
    e->q_tank_leak = u.leak_tank_edge * (e->p_a - e->p_tank);
  }
  e->supply = SolveSeriesOrificePipe(e->k_supply, T(e->p_rail - e->p_a), dp_t, actuator_line_);
  e->tank = SolveSeriesOrificePipe(e->k_tank, T(e->p_a - e->p_tank), dp_t, actuator_line_);
  e->q_in = e->supply.q + e->q_supply_leak;
  e->q_out = e->tank.q + e->q_tank_leak;
  if (four_way) {
    e->supply_b = SolveSeriesOrificePipe(e->k_supply_b, T(e->p_rail - e->p_b), dp_t, b_line_);
    e->tank_b = SolveSeriesOrificePipe(e->k_tank_b, T(e->p_b - e->p_tank), dp_t, b_line_);
  } else {
    e->supply_b = SeriesFlow<T>{T(0.0), T(0.0), T(0.0)};
    e->tank_b = SeriesFlow<T>{T(0.0), T(0.0), T(0.0)};
  }

  // --- Supply: compensated pump, pump line, relief; tank return line --------------------
  const double band = p.supply.compensator_band_pa;
  const T fraction = internal::Clamp(
      T((p.supply.set_pressure_pa - u.supply_set_pressure_drop_pa - e->p_rail) / band), 0.0, 1.0);
  e->q_pump = p.supply.pump_max_flow_m3s * fraction;
  T pump_slope;
  e->dp_pump_line = PipePressureDrop(pump_line_, e->q_pump, &pump_slope);
  e->p_pump = e->p_rail + e->dp_pump_line;
  e->q_relief = relief_gain_ * internal::MaxZero(T(e->p_rail - p.supply.ReliefCrackPressurePa()));
  e->q_return = PipeFlowFromDrop(tank_line_, T(e->p_tank - p.supply.reservoir_pressure_pa));
  // 3-way dynamic: chamber B fed from the rail through its line; 4-way: through the B edges.
  e->q_b_line = dynamic_b && !four_way ? PipeFlowFromDrop(b_line_, T(e->p_rail - e->p_b)) : T(0.0);

  // --- Loads --------------------------------------------------------------------------
  e->theta_deg = CrankAngleDeg(t, u);
  e->p_cyl_pa = cylinder_pressure_.PressurePa(e->theta_deg);
  e->f_gas_n = (e->p_cyl_pa - cylinder_pressure_.PortPressurePa()) * gas_area_m2_;  // GasForceN
  const T f_spring = p.springs.stiffness_n_per_m * y_v + p.springs.preload_n;
  ChamberAGeometry(y_a, &e->area_a, &e->volume_a);
  const T f_hydraulic = e->p_a * e->area_a - e->p_b * area_b;

  // --- Contacts -----------------------------------------------------------------------
  const ContactParams& c = p.contact;
  e->seat = EvaluateContact(seat_contact_, T(-y_v), T(-v_v));
  e->inner_stop = EvaluateContact(c, T(-lash - y_a), T(-v_a));
  e->outer_stop = EvaluateContact(c, T(y_a - p.geometry.stroke_max_m), v_a);
  const double tau = p.bodies.stick_restoring_time_s;
  if (lumped) {
    e->yoke = ContactForce<T>{T(0.0), T(0.0), T(0.0)};
    const T f_applied = f_hydraulic - f_spring - e->f_gas_n + e->seat.force + e->inner_stop.force -
                        e->outer_stop.force;
    const T f_fric = KarnoppFriction(lumped_friction_, lumped_mass_kg_, tau, v_a, f_applied);
    e->f_friction_a = f_fric;
    e->f_friction_v = T(0.0);
    e->accel_a = (f_applied - f_fric) / lumped_mass_kg_;
    e->f_applied_a_n = Value(f_applied);
    e->f_applied_v_n = 0.0;
    e->accel_v = e->accel_a;
  } else {
    e->yoke = EvaluateContact(c, T(y_a - y_v - lash), T(v_a - v_v));
    const T f_applied_a = f_hydraulic - e->yoke.force + e->inner_stop.force - e->outer_stop.force;
    const T f_applied_v = e->yoke.force - f_spring - e->f_gas_n + e->seat.force;
    const double m_a = p.bodies.actuator_mass_kg;
    const double m_v = p.bodies.valve_train_mass_kg;
    e->f_friction_a = KarnoppFriction(p.bodies.actuator_friction, m_a, tau, v_a, f_applied_a);
    e->f_friction_v = KarnoppFriction(p.bodies.valve_train_friction, m_v, tau, v_v, f_applied_v);
    e->accel_a = (f_applied_a - e->f_friction_a) / m_a;
    e->accel_v = (f_applied_v - e->f_friction_v) / m_v;
    e->f_applied_a_n = Value(f_applied_a);
    e->f_applied_v_n = Value(f_applied_v);
  }

  // --- Node pressure rates --------------------------------------------------------------
  e->cap_a = e->volume_a / bulk;
  e->dp_a = (e->q_in - e->q_out - e->area_a * v_a) / e->cap_a;  // plant/chamber.h with A(y)
  FloorRate(x[kPa], e->cap_a, &e->dp_a, &e->q_vapour_a);

  e->cap_rail = RailCapacitance(e->p_rail);
  T q_rail = e->q_pump - e->q_relief - e->q_in;
  if (dynamic_b) {
    const T q_b_in = e->q_b_line + e->supply_b.q - e->tank_b.q;
    q_rail = q_rail - e->q_b_line - e->supply_b.q;
    const T volume_b = p.chamber_b.dead_volume_m3 + area_b * (p.geometry.stroke_max_m - y_a);
    e->cap_b = volume_b / bulk;
    e->dp_b = (q_b_in + area_b * v_a) / e->cap_b;
    FloorRate(x[kPb], e->cap_b, &e->dp_b, &e->q_vapour_b);
  } else {
    q_rail = q_rail + area_b * v_a;  // chamber B is part of the rail node
    e->cap_b = T(0.0);
    e->q_vapour_b = T(0.0);
  }
  e->dp_rail = q_rail / e->cap_rail;
  FloorRate(x[kPrail], e->cap_rail, &e->dp_rail, &e->q_vapour_rail);
  if (!dynamic_b) e->dp_b = e->dp_rail;

  e->cap_tank = T(tank_capacitance_);
  e->dp_tank = (e->q_out + e->tank_b.q + e->q_relief - e->q_return) / e->cap_tank;
  FloorRate(x[kPtank], e->cap_tank, &e->dp_tank, &e->q_vapour_tank);

  // --- Spool: x'' = w^2 (u - x) - 2 d w x', mechanical saturation at +-1 without windup ---
  if (p.valve_kind == ValveKind::kProportional) {
    const double w = omega_spool_;
    const double demand = u.spool_powered ? std::clamp(u.spool_demand, -1.0, 1.0) : -1.0;
    const T xs = x[kSpoolX];
    const T vs = x[kSpoolV];
    e->spool_rate = vs;
    e->spool_accel = w * w * (demand - xs) - 2.0 * p.proportional_valve.damping_ratio * w * vs;
    // At a stop the spool cannot move further out: position held, outward velocity removed at
    // the spool's own rate 2 d w (no windup: nothing accumulates while saturated).
    const double xv = Value(xs);
    const double vv = Value(vs);
    if ((xv >= 1.0 && vv >= 0.0) || (xv <= -1.0 && vv <= 0.0)) {
      e->spool_rate = T(0.0);
      const double outward = xv >= 1.0 ? 1.0 : -1.0;
      if (Value(e->spool_accel) * outward > 0.0) {
        e->spool_accel = -w * vs;  // decay of the residual outward velocity
      }
    }
  } else {
    e->spool_rate = T(0.0);
    e->spool_accel = T(0.0);
  }
}

template <typename T>
void ActuatorPlant::FillDynamicRows(const StateVectorT<T>& x, const PlantEvaluation<T>& e,
                                    StateVectorT<T>* xdot) const {
  StateVectorT<T>& d = *xdot;
  const bool lumped = params_.mode == PlantMode::kLumped;
  d[kYa] = x[kVa];
  d[kVa] = e.accel_a;
  d[kYv] = lumped ? x[kVa] : x[kVv];
  d[kVv] = e.accel_v;
  d[kPa] = e.dp_a;
  d[kPb] = e.dp_b;
  d[kPrail] = e.dp_rail;
  d[kPtank] = e.dp_tank;
  d[kSpoolX] = e.spool_rate;
  d[kSpoolV] = e.spool_accel;
}

template <typename T>
void ActuatorPlant::DynamicsDerivative(double t, const StateVectorT<T>& x, const PlantInput& u,
                                       StateVectorT<T>* xdot) const {
  PlantEvaluation<T> e;
  Evaluate(t, x, u, &e);
  FillDynamicRows(x, e, xdot);
}

template <typename T>
void ActuatorPlant::Derivative(double t, const StateVectorT<T>& x, const PlantInput& u,
                               StateVectorT<T>* xdot) const {
  PlantEvaluation<T> e;
  Derivative(t, x, u, xdot, &e);
}

template <typename T>
void ActuatorPlant::Derivative(double t, const StateVectorT<T>& x, const PlantInput& u,
                               StateVectorT<T>* xdot, PlantEvaluation<T>* evaluation) const {
  PlantEvaluation<T>& e = *evaluation;
  Evaluate(t, x, u, &e);
  StateVectorT<T>& d = *xdot;
  const bool lumped = params_.mode == PlantMode::kLumped;
  FillDynamicRows(x, e, &d);

  const T v_a = x[kVa];
  const T v_v = lumped ? x[kVa] : x[kVv];
  const double p_res = params_.supply.reservoir_pressure_pa;
  d[kEPump] = e.p_pump * e.q_pump;
  d[kEInA] = e.p_a * e.q_in;
  d[kEOutA] = e.p_a * e.q_out;
  d[kELossSupplyEdge] = e.supply.dp_orifice * e.supply.q + (e.p_rail - e.p_a) * e.q_supply_leak;
  d[kELossTankEdge] = e.tank.dp_orifice * e.tank.q + (e.p_a - e.p_tank) * e.q_tank_leak;
  d[kELossActuatorLine] = e.supply.dp_pipe * e.supply.q + e.tank.dp_pipe * e.tank.q;
  d[kELossPumpLine] = e.dp_pump_line * e.q_pump;
  d[kELossTankLine] = (e.p_tank - p_res) * e.q_return;
  d[kELossBLine] = (e.p_rail - e.p_b) * e.q_b_line + e.supply_b.dp_pipe * e.supply_b.q +
                   e.tank_b.dp_pipe * e.tank_b.q;
  d[kELossSupplyEdgeB] = e.supply_b.dp_orifice * e.supply_b.q;
  d[kELossTankEdgeB] = e.tank_b.dp_orifice * e.tank_b.q;
  d[kELossPipes] = d[kELossActuatorLine] + d[kELossPumpLine] + d[kELossTankLine] + d[kELossBLine];
  // Into chamber B: the line flow (dynamic), or the rail oil displaced by the annulus (rail).
  d[kEInB] = e.p_b * (params_.chamber_b.mode == ChamberBMode::kDynamic
                          ? T(e.q_b_line + e.supply_b.q - e.tank_b.q)
                          : T(-params_.geometry.area_b_m2 * v_a));
  d[kELossRelief] = (e.p_rail - e.p_tank) * e.q_relief;
  d[kEReservoir] = p_res * e.q_return;
  d[kEFriction] = e.f_friction_a * v_a + e.f_friction_v * (lumped ? T(0.0) : v_v);
  // Damping power of each contact: damping force times penetration rate.
  d[kEContactDamping] = e.seat.damping * (-v_v) + e.inner_stop.damping * (-v_a) +
                        e.outer_stop.damping * v_a +
                        (lumped ? T(0.0) : T(e.yoke.damping * (v_a - v_v)));
  d[kEGasWork] = e.f_gas_n * v_v;
  d[kECompression] =
      e.p_a * e.cap_a * e.dp_a + e.p_rail * e.cap_rail * e.dp_rail +
      e.p_tank * e.cap_tank * e.dp_tank +
      (params_.chamber_b.mode == ChamberBMode::kDynamic ? T(e.p_b * e.cap_b * e.dp_b) : T(0.0));
  d[kECavitation] = -(e.p_a * e.q_vapour_a + e.p_b * e.q_vapour_b + e.p_rail * e.q_vapour_rail +
                      e.p_tank * e.q_vapour_tank);
}

}  // namespace digihyd
