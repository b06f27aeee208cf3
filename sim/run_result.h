#pragma once
// What a closed-loop run produces: per-cycle reports, events and the decimated trace.

#include <cstdint>
#include <string>
#include <vector>

#include "sim/cycle_metrics.h"

namespace digihyd {

struct RunEvent {
  double time_s = 0.0;
  double crank_deg = 0.0;  // wrapped to 0..720
  std::string kind;        // snake_case: contact_loss, valve_fault, advance_update, ...
  std::string detail;
};

// Energy per cycle [J] (metrics.md "Energy"). The balance: pump = stored change + losses +
// work + reservoir term; residual = pump - (everything else).
struct CycleEnergy {
  double pump_j = 0.0;
  double into_chamber_a_j = 0.0;    // integral p_A * Q_in
  double out_of_chamber_a_j = 0.0;  // integral p_A * Q_out
  double loss_supply_edge_j = 0.0;
  double loss_tank_edge_j = 0.0;
  double loss_pipes_j = 0.0;
  double loss_relief_j = 0.0;
  double reservoir_j = 0.0;
  double friction_j = 0.0;
  double contact_damping_j = 0.0;
  double gas_work_j = 0.0;  // mechanical work on the gas load
  double cavitation_j = 0.0;
  double stored_change_j = 0.0;  // mechanical + hydraulic stored energy change
  double recoverable_j = 0.0;    // kinetic energy of the moving mass removed while decelerating
  double balance_residual_j = 0.0;
  double balance_relative = 0.0;  // residual / pump energy
};

struct CycleReport {
  CycleMetrics metrics;
  CycleEnergy energy;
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
};

}  // namespace digihyd
