#pragma once
// Fault injection (controllers.md §7): the `faults:` section of a run configuration and the
// injector the closed-loop runner applies to measurements, valve banks and plant inputs.
//
//   faults:
//     - kind: valve_stuck_closed | valve_stuck_open   edge: supply|tank, valve: 1-based index,
//             told: true (the controller's fault hook is called: fault-tolerant control)
//     - kind: position_frozen                         the LVDT reading holds its last value
//     - kind: position_offset    offset_mm: 2         the reading is shifted
//     - kind: position_dropout   value_mm: -10        the reading sits at a wire-break value
//     - kind: crank_loss                              the crank angle stops updating
//     - kind: supply_drop        drop_mpa: 10         the pump's set pressure falls
//     - kind: late_piston        delay_deg: 30        the lift demand runs late against the
//                                                     piston (collision risk at the closing)
//     each with cycle: 0 (index as in cycles.csv), crank_deg: 0 (0..720) and duration_deg
//     (absent: to the end of the run).
//
// A fault starts at the first control step at or after t_on = (720 cycle + crank_deg) / (6 rpm)
// and ends at the first control step at or after t_on + duration_deg / (6 rpm): faults act on
// the control grid. The crank-angle sensor loss freezes the measured angle (and the runner then
// builds the reference from the frozen angle, as a target would); the late piston delays the
// reference by delay_deg; the supply drop lowers the pump compensator's set pressure
// (PlantInput::supply_set_pressure_drop_pa), so the rail falls as the accumulator is drawn down.
//
// Bad input: ConfigError naming file, line and key.

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "core/config.h"
#include "mbdc/controller.h"

namespace digihyd {

enum class InjectedFaultKind : std::uint8_t {
  kValveStuckClosed,
  kValveStuckOpen,
  kPositionFrozen,
  kPositionOffset,
  kPositionDropout,
  kCrankLoss,
  kSupplyDrop,
  kLatePiston,
};
std::string_view InjectedFaultKindName(InjectedFaultKind kind);  // "valve_stuck_closed", ...

struct InjectedFault {
  InjectedFaultKind kind = InjectedFaultKind::kValveStuckClosed;
  int cycle = 0;
  double crank_deg = 0.0;
  double duration_deg = std::numeric_limits<double>::infinity();
  // Valve faults.
  ValveEdge edge = ValveEdge::kSupply;
  int valve = 0;                   // 0-based (the file is 1-based)
  bool told = true;                // the controller's OnValveFault is called
  double offset_m = 0.0;           // position_offset
  double dropout_value_m = -0.01;  // position_dropout
  double supply_drop_pa = 0.0;     // supply_drop
  double delay_deg = 0.0;          // late_piston
};

struct FaultsConfig {
  std::vector<InjectedFault> faults;
};

// root.faults (a list; absent: none). `supply_valves` / `tank_valves` bound the valve index
// (0: no banks, valve faults are then an error).
FaultsConfig LoadFaultsSection(const ConfigNode& root, int supply_valves, int tank_valves);

// One fault starting or ending (the runner logs it and, for valve faults, applies it).
struct FaultTransition {
  const InjectedFault* fault = nullptr;
  bool starts = true;  // false: it ends
};

// The injector's state over one run. Update() allocates nothing after construction.
class FaultInjector {
 public:
  FaultInjector(const FaultsConfig& config, double rpm);

  bool empty() const { return faults_.empty(); }
  // Advances to control time t; the faults that start or end at this step are listed in
  // transitions() until the next call.
  void Update(double t_s);
  const std::vector<FaultTransition>& transitions() const { return transitions_; }

  // Sensor faults on the controller's measurements (position, crank angle).
  void ApplyToMeasurements(Measurements* m);
  bool crank_lost() const { return crank_lost_; }
  double reference_delay_deg() const { return delay_deg_; }
  double supply_drop_pa() const { return supply_drop_pa_; }

 private:
  std::vector<InjectedFault> faults_;
  std::vector<double> on_s_, off_s_;
  std::vector<std::uint8_t> active_;
  std::vector<FaultTransition> transitions_;  // capacity 2 * faults
  // Derived from the active set.
  bool frozen_ = false, crank_lost_ = false, dropout_ = false;
  double offset_m_ = 0.0, dropout_value_m_ = 0.0, delay_deg_ = 0.0, supply_drop_pa_ = 0.0;
  // Last healthy readings (held by frozen signals).
  bool have_position_ = false, have_crank_ = false;
  double held_position_m_ = 0.0, held_crank_deg_ = 0.0;
};

}  // namespace digihyd
