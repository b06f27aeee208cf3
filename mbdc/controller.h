#pragma once
// One interface for every controller (controllers.md): P, MBC, MBDC, ...
//
// A controller is configured once at construction (all memory allocated there); Step()
// allocates nothing and takes bounded time. It sees measurements and the reference only,
// never the plant state: that seam lets the same code run in the simulator, the benchmarks
// and on a rig.

#include <cstdint>
#include <string_view>

#include "core/lift_profile.h"
#include "valvebank/on_off_valve.h"

namespace digihyd {

struct Measurements {
  double time_s = 0.0;
  double crank_deg = 0.0;
  double rpm = 900.0;
  double position_m = 0.0;  // actuator position (LVDT)
  double p_supply_pa = 0.0;
  double p_a_pa = 0.0;
  double p_tank_pa = 0.0;
  double spool_position = 0.0;  // optional; valid when has_spool_position
  bool has_spool_position = false;
};

// What the controller is asked to track at this step (already advanced for delay
// compensation and, with ILC, learned). Velocity and acceleration are analytic.
struct ReferenceSample {
  double target_m = 0.0;    // the profile itself (for metrics, start boost)
  double position_m = 0.0;  // reference fed to the controller
  double velocity_m_s = 0.0;
  double accel_m_s2 = 0.0;
  ProfilePhase phase = ProfilePhase::kClosed;  // phase of the (advanced) reference
  double max_lift_m = 0.017;                   // event lift (adaptive tables are keyed by it)
};

// Which logic gave a command (diagnostics, traces): the tracking controller, or the closed
// phase's vent or pre-fill (mbdc/closed_phase.h).
enum class CommandMode : std::uint8_t { kTrack = 0, kVent = 1, kPrefill = 2 };

// Output of one step. Proportional valve: spool demand in [-1, 1]. Banks: one on/off code
// per edge, bit i = valve i (bank order) commanded open.
struct ValveCommand {
  double spool_demand = 0.0;
  std::uint32_t supply_code = 0;  // P->A
  std::uint32_t tank_code = 0;    // A->T
  CommandMode mode = CommandMode::kTrack;
};

// What one control step hands a controller: replaying a recorded sequence of these through
// Step() reproduces a run's controller workload (`digihyd bench`).
struct ControllerInput {
  Measurements measurements;
  ReferenceSample reference;
};

// What a learning layer reports at the end of a cycle (Controller::EndCycle): an empty kind,
// or an event for the run log.
struct CycleEndNote {
  std::string_view kind;  // "" or e.g. "ilc_stopped", "ilc_resumed", "ilc_reset"
  double value = 0.0;     // the quantity behind it (ILC: the cycle's error sum, m)
  int segment = -1;
};
enum class ValveEdge { kSupply, kTank };  // P->A, A->T

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string_view Name() const = 0;
  // Back to the state right after construction (no allocation).
  virtual void Reset() = 0;
  virtual void Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) = 0;
  // Another part of the controller (the closed-phase logic) gave `applied` at this step
  // instead of Step(): bring the internal state (own valve model, previous code, minimum
  // on/off timers, start boost) in line as if this controller had output it. No allocation.
  virtual void FollowCommand(const Measurements& m, const ReferenceSample& ref,
                             const ValveCommand& applied) = 0;
  // Between two engine cycles (the runner calls it after a cycle's last step, never inside
  // Step()): learning layers (ILC) update here. advance_moved: the delay compensation moved the
  // reference advance at this cycle's end (no learning from it). No allocation.
  virtual CycleEndNote EndCycle(bool /*advance_moved*/) { return {}; }
  // Fault hook: valve `index` (0-based, bank order) of `edge` now has `fault` (kHealthy clears
  // it; factor for kDegraded). A fault-tolerant controller stops using a stuck valve; wrappers
  // record it in their own valve model and pass it on. Default: ignored (P, MBC). No allocation.
  virtual void OnValveFault(ValveEdge edge, int index, ValveFault fault, double factor) {
    static_cast<void>(edge), static_cast<void>(index), static_cast<void>(fault),
        static_cast<void>(factor);
  }
};

}  // namespace digihyd
