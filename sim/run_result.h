#pragma once
// What a closed-loop run produces: per-cycle reports, events and the decimated trace.

#include <cstdint>
#include <string>
#include <vector>

#include "plant/actuator_plant.h"
#include "sim/cycle_metrics.h"
#include "sim/event_energy.h"

namespace digihyd {

struct RunEvent {
  double time_s = 0.0;
  double crank_deg = 0.0;  // wrapped to 0..720
  std::string kind;        // snake_case: contact_loss, valve_fault, advance_update, ...
  std::string detail;
  std::string action;  // the safety supervisor's action (continue, limp, ...); empty: none
};

// Energy per cycle [J] (metrics.md "Energy"): the plant's balance between the cycle's first and
// last state (pump = stored change + losses + work + reservoir term, and its residual), plus the
// chamber-A and edge terms and the recoverable kinetic energy.
struct CycleEnergy {
  EnergyBalance balance;
  double into_chamber_a_j = 0.0;    // integral p_A * Q_in
  double out_of_chamber_a_j = 0.0;  // integral p_A * Q_out
  double loss_supply_edge_j = 0.0;
  double loss_tank_edge_j = 0.0;
  double recoverable_j = 0.0;  // kinetic energy of the moving mass removed while decelerating
};

struct CycleReport {
  CycleMetrics metrics;
  CycleEnergy energy;
  CycleEventEnergy events;  // the energy split into the opening and closing events
  std::vector<std::uint64_t> switches_supply;  // per valve, this cycle
  std::vector<std::uint64_t> switches_tank;
  double advance_open_s = 0.0;  // advances used during this cycle
  double advance_close_s = 0.0;
  bool flow_limited_any = false;
};

struct RunTrace {
  std::vector<std::string> columns;
  std::vector<double> values;  // row-major, columns.size() per row
  std::size_t rows() const { return columns.empty() ? 0 : values.size() / columns.size(); }
};

struct RunResult {
  std::string controller;  // name
  std::string valve_kind;  // proportional | banks
  int supply_valves = 0, tank_valves = 0;
  std::vector<CycleReport> cycles;
  std::vector<RunEvent> events;
  RunTrace trace;
  std::vector<std::uint64_t> total_switches_supply, total_switches_tank;
  double simulated_time_s = 0.0;
  double wall_time_s = 0.0;
  // Plant integrator (simulation.integrator) and its work.
  std::string integrator;
  std::uint64_t integrator_steps = 0;
  std::uint64_t integrator_rejected_steps = 0;
  std::uint64_t integrator_jacobians = 0;
  std::uint64_t integrator_factorizations = 0;
  std::uint64_t integrator_derivatives = 0;
  std::uint64_t integrator_quiet_steps = 0;  // of integrator_steps, by the low-order method
};

}  // namespace digihyd
