#pragma once
// The nonlinear EHVA actuator plant (ehva-model.md §1-6): two bodies with elastic contacts and
// stick-slip friction, chamber A continuity with a cavitation floor, chamber B at the rail (or
// dynamic), control edges in series with the actuator line, pump with pressure compensator,
// rail with accumulator and relief valve, tank node with a return line, gas and spring loads,
// proportional-valve spool dynamics, and energy accumulators.
//
// Circuit variants (plant_params.h CircuitParams): 3-way or 4-way (chamber B fed by the edges
// P->B and B->T of the same spool, through the chamber-B line), with or without return spring,
// single- or two-stage piston (A_A(y)); all evaluated here, not in copies of the plant.
//
// Two-body equations of motion (§2):
//   m_a a_a = p_A A_A - p_B A_B - F_fric_a - F_contact + F_inner_stop - F_outer_stop
//   m_v a_v = F_contact - (k_s y_v + F_pre) - F_gas(theta) - F_fric_v + F_seat
// Contacts: yoke x = y_a - y_v - lash (pushes only), seat x = -y_v, inner stop x = -lash - y_a,
// outer stop x = y_a - stroke_max. Lumped mode: one body m_a + m_v, y_v = y_a - lash (rigid).
//
// Nodes (C = V/B_eff, plus the accumulator on the rail):
//   chamber A  dp_A/dt = B/(V_A0 + A_A y_a) (Q_in - Q_out - A_A v_a)          (plant/chamber.h)
//   chamber B  rail mode: p_B = p_rail, A_B v_a flows into the rail;
//              dynamic:   dp_B/dt = B/(V_B0 + A_B (s_max - y_a)) (Q_Bline + A_B v_a)
//   rail       C_rail dp/dt = Q_pump - Q_relief - Q_in (+ A_B v_a | - Q_Bline)
//              C_rail = (V_rail + V_pumpline)/B + [p > p_0] V_gas/(1.4 p),  V_gas = V_0
//              (p_0/p)^(1/1.4)
//   tank       C_T dp/dt = Q_out + Q_relief - Q_return,  C_T = (V_T + V_tankline)/B
// A pressure at the floor p_min never falls further: its rate is clamped at 0 and the missing
// volume is vapour (cavitation). Forces and flows use max(p, p_min).
//
// Energy (metrics.md): with absolute pressures, summing p*Q over every node and edge gives
//   P_pump = dE_kin/dt + dE_spring/dt + dE_contact/dt + dE_compression/dt
//            + losses (edges, pipes, relief, friction, contact damping) + P_gas + P_reservoir
//            + P_cavitation
// where P_pump = p_pump Q_pump, p_pump = p_rail + pipe drop, P_reservoir = p_res Q_return,
// P_compression = sum p C dp/dt, P_cavitation = -p_min Q_vapour. The accumulators in the state
// integrate these powers; ComputeEnergyBalance checks the identity between two states.

#include <limits>
#include <vector>

#include "core/cylinder_pressure.h"
#include "plant/hydraulic_elements.h"
#include "plant/mechanical_elements.h"
#include "plant/plant_params.h"
#include "plant/plant_state.h"

namespace digihyd {

// Intermediate quantities of one derivative evaluation (shared by Derivative and Outputs).
template <typename T>
struct PlantEvaluation {
  T p_a, p_b, p_rail, p_tank;      // pressures used for flows and forces (>= p_min)
  T spool_x;                       // clamped to [-1, 1]
  T k_supply, k_tank;              // orifice conductances K*x of the two edges
  SeriesFlow<T> supply, tank;      // edge + actuator line, in series
  T q_supply_leak, q_tank_leak;    // laminar leakage (banks)
  T q_in, q_out;                   // into / out of chamber A (totals)
  T k_supply_b, k_tank_b;          // 4-way: P->B and B->T conductances (0 for 3-way)
  SeriesFlow<T> supply_b, tank_b;  // 4-way edges + chamber-B line, in series
  T area_a;                        // effective chamber-A area (two-stage piston)
  T volume_a;                      // chamber-A volume V_A0 + integral of A(y) dy
  T q_pump, p_pump, dp_pump_line;
  T q_relief, q_return, q_b_line;
  ContactForce<T> yoke, seat, inner_stop, outer_stop;
  T f_friction_a, f_friction_v;
  T accel_a, accel_v;
  T dp_a, dp_b, dp_rail, dp_tank;                          // pressure rates after the floor clamp
  T q_vapour_a, q_vapour_b, q_vapour_rail, q_vapour_tank;  // cavitation volume rates >= 0
  T cap_a, cap_b, cap_rail, cap_tank;                      // capacitances dV/dp [m^3/Pa]
  T spool_accel, spool_rate;
  double theta_deg = 0.0, p_cyl_pa = 0.0, f_gas_n = 0.0;
  // All forces on each body but its friction (the friction law's branch depends on it).
  double f_applied_a_n = 0.0, f_applied_v_n = 0.0;
};

struct EquilibriumOptions {
  double theta_deg = 0.0;  // crank angle for the gas force
  // Chamber A pressure. NaN: drained to the reservoir (what the unpowered valve gives), so the
  // actuator rests on its inner stop under p_B A_B and the valve on its seat under F_pre.
  double p_a_pa = std::numeric_limits<double>::quiet_NaN();
  double spool_x = 0.0;  // spool position (0: centred, both edges closed)
};

class ActuatorPlant {
 public:
  // Throws InputError if params.Validate() fails.
  ActuatorPlant(const PlantParams& params, CylinderPressureTable cylinder_pressure);

  const PlantParams& params() const { return params_; }
  const CylinderPressureTable& cylinder_pressure() const { return cylinder_pressure_; }

  // dx/dt at time t (state layout: plant/plant_state.h). Allocation-free, templated for Jets.
  template <typename T>
  void Derivative(double t, const StateVectorT<T>& x, const PlantInput& u,
                  StateVectorT<T>* xdot) const;
  // The same, also returning the intermediate quantities it was computed from.
  template <typename T>
  void Derivative(double t, const StateVectorT<T>& x, const PlantInput& u, StateVectorT<T>* xdot,
                  PlantEvaluation<T>* evaluation) const;

  // Only the rows of the dynamic states (y_a .. spool_v); the energy-accumulator rows of *xdot
  // are left as they are. For the Jacobian, whose Jets need no energy rates.
  template <typename T>
  void DynamicsDerivative(double t, const StateVectorT<T>& x, const PlantInput& u,
                          StateVectorT<T>* xdot) const;

  // All intermediate quantities at (t, x, u).
  template <typename T>
  void Evaluate(double t, const StateVectorT<T>& x, const PlantInput& u,
                PlantEvaluation<T>* e) const;

  void Outputs(double t, const StateVector& x, const PlantInput& u, PlantOutputs* out) const;

  // Static equilibrium at rest (two contacts solved with their elastic parts), rail at the set
  // pressure, tank node at the reservoir pressure, energy accumulators zero.
  StateVector EquilibriumState(const EquilibriumOptions& options = {}) const;
  // Chamber A pressure at which the actuator force balances preload, gas force and p_B A_B with
  // the valve on its seat (the forces on the closed valve sum to zero: §7's p_Ae at y = 0).
  double BalancePressureAPa(double theta_deg = 0.0) const;

  double CrankAngleDeg(double t, const PlantInput& u) const {
    return u.theta0_deg + u.crank_rate_deg_s * (t - u.t0_s);
  }
  double GasForceN(double theta_deg) const;  // closing direction positive
  // Effective chamber-A area at actuator position y_a (A_A, or the two-stage A(y)).
  double ChamberAAreaM2(double y_a) const {
    double area = 0.0, volume = 0.0;
    ChamberAGeometry(y_a, &area, &volume);
    return area;
  }
  // Kinetic + spring (k y^2/2 + F_pre y) + contact elastic energy.
  double MechanicalStoredEnergyJ(const StateVector& x) const;
  // The highest supply pressure of the circuit (the set pressure); the integrator reports
  // divergence above twice this value.
  double HighestSupplyPressurePa() const { return params_.supply.set_pressure_pa; }
  double FloorPressurePa() const { return params_.oil.vapour_pressure_pa; }

  // True if a contact starts or ends between the states a and b (one integration step apart),
  // or moves fast through its progressive-damping ramp 0 < x < e_c. The ramp is 3.3 um deep
  // (e_c/3): at 3 m/s it passes in ~1 us, a tenth of the default step, so the integrator takes
  // fine sub-steps there (the fixed step resolves everything else).
  bool ContactTransition(const StateVector& a, const StateVector& b) const;

  const PipeConstants& actuator_line() const { return actuator_line_; }
  const PipeConstants& pump_line() const { return pump_line_; }
  const PipeConstants& tank_line() const { return tank_line_; }
  const PipeConstants& chamber_b_line() const { return b_line_; }
  double EdgeFlowCoefficient() const { return k_edge_; }

 private:
  template <typename T>
  void FillDynamicRows(const StateVectorT<T>& x, const PlantEvaluation<T>& e,
                       StateVectorT<T>* xdot) const;
  template <typename T>
  T RailCapacitance(const T& p) const;
  template <typename T>
  void FloorRate(const T& p_state, const T& cap, T* rate, T* q_vapour) const;
  // Effective chamber-A area at actuator position y_a and the chamber volume (TwoStageParams).
  template <typename T>
  void ChamberAGeometry(const T& y_a, T* area, T* volume) const;
  void BuildGasCapacitanceNodes();  // gas_cap_nodes_ from params_.supply

  PlantParams params_;
  CylinderPressureTable cylinder_pressure_;
  PipeConstants actuator_line_, pump_line_, tank_line_, b_line_;
  double k_edge_ = 0.0;       // proportional valve K per edge
  double omega_spool_ = 0.0;  // rad/s
  double rail_oil_capacitance_ = 0.0, tank_capacitance_ = 0.0;
  double precharge_pa_ = 0.0;
  // The gas accumulator's capacitance C_g(p) = V_gas/(n p) for doubles: nodes p_k = p_0 + k h
  // (h = kGasNodeSpacing p_0) up to twice the supply pressure, triples (C_g(p_k), p_k, 1/p_k);
  // between nodes C_g(p_k) (1 + e)^-(1 + 1/n), e = (p - p_k)/p_k <= 0.005, by its binomial
  // series to e^6 (the first term left out is below 4e-16 relative). Empty: exp/log throughout.
  std::vector<double> gas_cap_nodes_;
  double gas_cap_inv_h_ = 0.0;
  double gas_cap_p_end_ = 0.0;
  double gas_cap_series_[7] = {};
  double gas_area_m2_ = 0.0;  // A_poppet * n
  double relief_gain_ = 0.0;  // m^3/s per Pa above the crack pressure
  double lumped_mass_kg_ = 0.0;
  FrictionParams lumped_friction_;
  ContactParams seat_contact_;  // params_.contact with the seat stiffness
};

// Energy balance between two states of one run (metrics.md "Energy"), all in J.
struct EnergyBalance {
  double pump_j = 0.0;
  double stored_change_j = 0.0;  // mechanical + compression (incl. accumulator)
  double mechanical_stored_change_j = 0.0;
  double compression_change_j = 0.0;
  double edge_losses_j = 0.0;  // both control edges
  double pipe_losses_j = 0.0;
  double relief_loss_j = 0.0;
  double friction_loss_j = 0.0;
  double contact_damping_loss_j = 0.0;
  double gas_work_j = 0.0;
  double reservoir_j = 0.0;
  double cavitation_j = 0.0;
  double residual_j = 0.0;         // pump - (stored change + losses + gas + reservoir + cav)
  double relative_residual = 0.0;  // residual / |pump| (0 if no pump energy)
};
EnergyBalance ComputeEnergyBalance(const ActuatorPlant& plant, const StateVector& start,
                                   const StateVector& end);

}  // namespace digihyd

#include "plant/actuator_plant-inl.h"
