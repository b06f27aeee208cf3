#pragma once
// Energy per event (metrics.md "Energy"; the source study's Eq. 14-17), opening and closing
// separately. The cycle is split at the middle of the target's plateau: the opening event runs
// from the cycle start to the split, the closing event from the split to the cycle end, so the
// two events sum to the cycle (the refill of the rail after a flank belongs to its event) and
// each event's energy balance closes on its own.
//
//   E_hyd,open  = integral p_A Q_A,in dt over the opening                 (Eq. 14)
//   E_hyd,close = integral p_B Q_B,in dt over the closing                 (Eq. 15)
//   E_pump      = integral p_pump Q_pump dt over the event, eta = E_hyd / E_pump  (Eq. 16)
//   Edge and relief losses are given as shares of the cycle's pump energy: the accumulator
//   moves pump energy between the events (the opening draws on it, the pump refills it later),
//   and a 3-way closing's A->T loss is paid from the spring energy stored while opening, so a
//   share of the event's own pump energy could exceed 1.
//   E_acc = integral F_act v_a dt where |v_a| rises                        (Eq. 17)
//   E_rec = -integral (F_act - F_spring) v_a dt where |v_a| falls: the energy that braking
//           takes out of the moving mass and that a recovering circuit could return (>= 0)
//   F_act = p_A A_A - p_B A_B (hydraulic force on the actuator), F_spring = k y_v + F_pre.
// Pump, edge, relief and line terms are differences of the plant's energy accumulators (exact
// integrals of the integrator's quadrature); E_acc and E_rec are trapezoids over the accepted
// steps (the sign of d|v|/dt is known only between steps).

#include <limits>

#include "plant/actuator_plant.h"

namespace digihyd {

struct EventEnergy {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double start_time_s = 0.0, end_time_s = 0.0;
  // Pump, stored change, losses, relief, residual over the event; relative_residual is of the
  // cycle's pump energy (the events' residuals add up to the cycle's).
  EnergyBalance balance;
  double hydraulic_j = 0.0;         // E_hyd: into chamber A (opening) or chamber B (closing)
  double efficiency = kNaN;         // hydraulic_j / pump_j (NaN without pump energy)
  double loss_supply_edge_j = 0.0;  // P->A
  double loss_tank_edge_j = 0.0;    // A->T
  double share_supply_edge = kNaN;  // of the cycle's pump energy
  double share_tank_edge = kNaN;
  double share_relief = kNaN;
  double loss_supply_edge_b_j = 0.0;  // P->B (4-way)
  double loss_tank_edge_b_j = 0.0;    // B->T (4-way)
  double share_supply_edge_b = kNaN;
  double share_tank_edge_b = kNaN;
  double line_loss_actuator_j = 0.0;  // per pipe
  double line_loss_pump_j = 0.0;
  double line_loss_tank_j = 0.0;
  double line_loss_b_j = 0.0;
  double mechanical_accel_j = 0.0;   // E_acc
  double recoverable_decel_j = 0.0;  // E_rec
};

struct CycleEventEnergy {
  double split_time_s = 0.0;
  EventEnergy opening, closing;
  // (E_hyd,open + E_hyd,close) / E_pump over the cycle.
  double efficiency = EventEnergy::kNaN;
};

// The accumulator terms of one event between two states (mechanical terms left at zero);
// shares of `share_base_j` (the cycle's pump energy).
EventEnergy EventEnergyBetween(const ActuatorPlant& plant, double start_time_s,
                               const StateVector& start, double end_time_s, const StateVector& end,
                               bool opening, double share_base_j);

// Per-cycle meter fed at every accepted plant step. Allocation-free.
class EventEnergyMeter {
 public:
  explicit EventEnergyMeter(const ActuatorPlant& plant) : plant_(&plant) {}

  // Hydraulic force on the actuator p_A A_A - p_B A_B and the spring force k y_v + F_pre.
  double ActuatorForceN(const StateVector& x) const;
  double SpringForceN(const StateVector& x) const;

  void Start(double t_start, double t_split, const StateVector& x_start);
  void Add(double t, const StateVector& x);
  void Finish(double t_end, const StateVector& x_end, CycleEventEnergy* out) const;

 private:
  // F_act v_a and (F_act - F_spring) v_a at x.
  void Powers(const StateVector& x, double* p_act, double* p_net) const;
  const ActuatorPlant* plant_;
  double t_start_ = 0.0, t_split_ = 0.0, t_prev_ = 0.0;
  bool split_seen_ = false;
  StateVector x_start_ = StateVector::Zero(), x_split_ = StateVector::Zero();
  double t_split_seen_ = 0.0;
  double v_prev_ = 0.0, p_act_prev_ = 0.0, p_net_prev_ = 0.0;  // v_a, F_act v_a, (F_act-F_s) v_a
  double accel_j_[2] = {0.0, 0.0}, decel_j_[2] = {0.0, 0.0};   // [opening, closing]
};

// Crank angle (0..720) at which the cycle is split: the middle of the target's plateau.
double EventSplitAngleDeg(double open_end_deg, double close_start_deg);

}  // namespace digihyd
