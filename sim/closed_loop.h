#pragma once
// The closed-loop runner shared by `simulate` (and later `compare`, `size`, `rig-log`):
// profile -> reference (advance) -> controller.step(measurements) -> valve commands (held
// over the control period) -> valve dynamics -> plant integration -> measurements, with
// per-cycle metrics, energy bookkeeping, the delay-compensation outer loop and events.
//
// The plant never sees the controller and the controller never sees the plant state, only
// measurements (spec README, "The loop").

#include <atomic>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "mbdc/controller.h"
#include "sim/run_config.h"
#include "sim/run_result.h"

namespace digihyd {

// A run whose plant diverged (NaN/inf, pressure above twice the supply pressure). The message
// names time, crank angle and state.
class SimulationDiverged : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A run stopped through RunOptions::cancel (a study abandoning its running jobs).
class RunCancelled : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RunOptions {
  int cycles = 0;  // 0: the configuration's simulation.cycles
  bool record_trace = true;
  // > 0: the trace keeps only the last this many cycles (long runs: 1000 cycles of trace are
  // about 0.4 GB).
  int trace_last_cycles = 0;
  // Checked at the start of every cycle; when set, the run throws RunCancelled.
  const std::atomic<bool>* cancel = nullptr;
  // Optional: every control step's controller inputs are appended here (reserved up front).
  std::vector<ControllerInput>* controller_inputs = nullptr;
};

// What the configuration's controller is built with (mbdc/controller_config.h): plant areas,
// valve coefficients, event angles, operating point; the banks when the valves are banks.
ControllerContext RunControllerContext(const RunConfig& config, const ValveBank* supply_bank,
                                       const ValveBank* tank_bank);

// Builds plant, valves and controller from the configuration (throws InputError on invalid
// parameters) and runs cycles. Throws SimulationDiverged.
RunResult RunClosedLoop(const RunConfig& config, const RunOptions& options = {});

}  // namespace digihyd
