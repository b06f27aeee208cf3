#pragma once
// State and input values of the actuator plant. The plant model (ActuatorPlant) is immutable;
// everything that changes lives here.

#include <Eigen/Core>

namespace digihyd {

// Layout of the state vector. Mechanical and hydraulic states first, then the energy
// accumulators integrated alongside (metrics.md, "Energy"), all in SI units.
enum StateIndex : int {
  kYa = 0,  // actuator position [m] (LVDT)
  kVa,      // actuator velocity [m/s]
  kYv,      // valve-train (yoke + GEVs) position [m]
  kVv,      // valve-train velocity [m/s]
  kPa,      // chamber A pressure [Pa]
  kPb,      // chamber B pressure [Pa] (== p_rail unless the dynamic option is on)
  kPrail,   // supply rail pressure [Pa]
  kPtank,   // tank node pressure [Pa]
  kSpoolX,  // proportional valve spool position [-1, 1]
  kSpoolV,  // spool velocity [1/s]
  // Energy accumulators [J], each the time integral of a power.
  kEPump,            // p_pump * Q_pump
  kEInA,             // p_A * Q_in (hydraulic energy into chamber A)
  kEOutA,            // p_A * Q_out
  kELossSupplyEdge,  // dp * Q across the P->A edge
  kELossTankEdge,    // dp * Q across the A->T edge
  kELossPipes,       // Darcy-Weisbach losses
  kELossRelief,      // relief valve
  kEReservoir,       // p_atm * Q_return: energy carried into the reservoir
  kEFriction,        // friction dissipation of both bodies
  kEContactDamping,  // damping losses in all contacts
  kEGasWork,         // work done against the gas force
  kECompression,     // integral of p * C * dp/dt over all hydraulic nodes (stored)
  kECavitation,      // work on vapour at the cavitation floor
  // Per-event accounting (metrics.md Eq. 15, line losses per pipe, 4-way edges). kELossPipes
  // is the sum of the four line terms; the B edges count in the balance's edge losses.
  kEInB,               // p_B * Q_B,in (hydraulic energy into chamber B)
  kELossActuatorLine,  // control valve <-> chamber A line (both edges' flows)
  kELossPumpLine,      // pump -> rail
  kELossTankLine,      // tank node -> reservoir
  kELossBLine,         // chamber-B line (dynamic chamber B, 4-way edges P->B and B->T)
  kELossSupplyEdgeB,   // dp * Q across the P->B edge (4-way)
  kELossTankEdgeB,     // dp * Q across the B->T edge (4-way)
  kStateSize
};

template <typename T>
using StateVectorT = Eigen::Matrix<T, kStateSize, 1>;
using StateVector = StateVectorT<double>;

// Inputs held over one integration step. Bank edge conductances are linear in time within
// the step (valve ramps are piecewise linear), evaluated at stage times.
struct PlantInput {
  double t0_s = 0.0;          // time at which the values below hold
  double spool_demand = 0.0;  // proportional valve demand in [-1, 1]
  bool spool_powered = true;  // unpowered: the spool goes to A->T
  // On/off banks: sum of K_i * x_i on each edge [m^3/s/sqrt(Pa)] and its rate of change.
  double k_supply_edge = 0.0;
  double dk_supply_edge_dt = 0.0;
  double k_tank_edge = 0.0;
  double dk_tank_edge_dt = 0.0;
  // Laminar leakage conductance of closed valves [m^3/s/Pa].
  double leak_supply_edge = 0.0;
  double leak_tank_edge = 0.0;
  // Engine: crank angle at t0 and its rate.
  double theta0_deg = 0.0;
  double crank_rate_deg_s = 5400.0;
  // Fault injection: the pump compensator regulates to set_pressure_pa minus this [Pa].
  double supply_set_pressure_drop_pa = 0.0;
};

// Derived quantities at one state, for traces, metrics and events.
struct PlantOutputs {
  double q_supply_edge_m3s = 0.0;    // P->A flow, positive into A
  double q_tank_edge_m3s = 0.0;      // A->T flow, positive out of A
  double q_supply_edge_b_m3s = 0.0;  // 4-way P->B flow, positive into B
  double q_tank_edge_b_m3s = 0.0;    // 4-way B->T flow, positive out of B
  double area_a_m2 = 0.0;            // effective chamber-A area (two-stage: after the switch)
  double q_pump_m3s = 0.0;
  double q_relief_m3s = 0.0;
  double q_return_m3s = 0.0;  // tank node -> reservoir
  double p_pump_pa = 0.0;
  double p_cyl_pa = 0.0;
  double f_gas_n = 0.0;      // closing direction positive
  double f_contact_n = 0.0;  // actuator -> yoke
  double f_seat_n = 0.0;
  bool actuator_yoke_contact = true;
  bool valve_seated = true;
  double stored_energy_j = 0.0;  // kinetic + spring + contact elastic (mechanical)
  // Added by the plant implementation:
  double actuator_yoke_gap_m = 0.0;    // y_v + lash - y_a (> 0: separated)
  bool chamber_a_cavitating = false;   // p_A at the vapour floor
  double f_friction_actuator_n = 0.0;  // lumped mode: the whole body's friction
  double f_friction_valve_train_n = 0.0;
  double spool_x = 0.0;  // proportional spool position used, in [-1, 1]
};

}  // namespace digihyd
