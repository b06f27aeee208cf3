#pragma once
// One fast on/off valve (valve-banks.md §1).
//
//   Q = K_eff * x(t) * g(dp) + L * (1 - x(t)) * dp,   K = Q_N / sqrt(dp_N)   (ehva-model.md §3)
//
// x in [0, 1] is the opening fraction, L the laminar leakage conductance of the closed valve.
//
// Switching dynamics. A command edge at t_e takes effect after the delay of its direction
// (t_e + delay_on_s or t_e + delay_off_s): that is when the solenoid force has built up or
// decayed enough to reverse. From then on x moves from its current value toward the
// commanded end at the rate of a full stroke per transition_*_s, so a partial stroke takes
// proportionally less time. Until the force reverses, the opening keeps doing what it did
// before the edge: at rest it holds its value; in the middle of a transition it continues that
// transition (and may finish it). Hence a command reversed mid-transition gives a continuous
// x(t) that turns around one delay after the reversing edge.
// A command withdrawn before its delay has elapsed (a pulse shorter than the delay) is
// cancelled: the force never reached the switching level, and the valve never moves.
//
// Ramp shapes: linear (constant rate, what the plant's piecewise-linear edge input expects)
// or smooth (3-4-5 polynomial over the remaining stroke: zero rate at both ends).
//
// Faults act on the armature and the flow path from the time they are set: stuck closed
// (x = 0, K_eff = 0, leaks as a closed valve), stuck open (x = 1 whatever the command),
// degraded (K_eff = factor * K). The command dynamics keep running underneath a fault, so a
// cleared fault resumes from where the commands have taken the valve.
//
// The model (OnOffValve) is immutable; everything that changes lives in OnOffValveState.

#include <cstdint>
#include <limits>
#include <string_view>

#include "core/units.h"

namespace digihyd {

enum class ValveRamp { kLinear, kSmooth };

enum class ValveFault { kHealthy, kStuckClosed, kStuckOpen, kDegraded };

std::string_view ValveFaultName(ValveFault fault);  // "healthy", "stuck_closed", ...

// Stuck closed or stuck open: a valve no command moves.
inline bool IsStuck(ValveFault fault) {
  return fault == ValveFault::kStuckClosed || fault == ValveFault::kStuckOpen;
}

struct OnOffValveParams {
  double rating_m3s = units::Lpm(2.5);    // Q_N
  double rating_dp_pa = units::MPa(0.5);  // dp_N
  double delay_on_s = 0.5e-3;
  double transition_on_s = 0.5e-3;  // full stroke 0 -> 1
  double delay_off_s = 0.5e-3;
  double transition_off_s = 0.5e-3;  // full stroke 1 -> 0
  double leakage_m3s_per_pa = 0.0;   // laminar conductance when closed
  ValveRamp ramp = ValveRamp::kLinear;
  // Rated number of switching cycles (one cycle = one opening + one closing); assumed value.
  double rated_switching_cycles = 1.0e9;
};

// Dynamic state of one valve. Default value: closed, at rest, healthy, never switched.
struct OnOffValveState {
  bool commanded_open = false;                                    // last command
  double last_edge_s = -std::numeric_limits<double>::infinity();  // time of the last edge
  // The motion in force now: from (motion_start_s, motion_start_x) toward the end
  // motion_toward_open ? 1 : 0.
  bool motion_toward_open = false;
  double motion_start_s = 0.0;
  double motion_start_x = 0.0;
  // An edge whose delay has not yet elapsed: it takes over at pending_effective_s.
  bool pending = false;
  double pending_effective_s = 0.0;
  // Faults.
  ValveFault fault = ValveFault::kHealthy;
  double degrade_factor = 1.0;  // used with kDegraded
  double fault_since_s = 0.0;
  std::uint64_t switch_count = 0;  // command edges (on or off)
};

class OnOffValve {
 public:
  // Throws InputError for a non-positive rating or rating dp, negative times, negative leakage
  // or a non-positive rated cycle count.
  explicit OnOffValve(const OnOffValveParams& params);

  const OnOffValveParams& params() const { return params_; }
  // K = Q_N / sqrt(dp_N) [m^3/s/sqrt(Pa)] of the healthy valve.
  double NominalFlowCoefficient() const { return k_nominal_; }

  // Commands the valve at time t (t not before the previous command). Returns true and counts
  // a switch when the command differs from the previous one (an edge); false otherwise.
  bool Command(bool open, double t, OnOffValveState* state) const;

  // Opening fraction x(t) in [0, 1], faults included.
  double Opening(double t, const OnOffValveState& state) const;
  // dx/dt [1/s] valid just after t (right derivative: at a kink it is the new rate).
  double OpeningRate(double t, const OnOffValveState& state) const;
  void OpeningAndRate(double t, const OnOffValveState& state, double* x, double* x_rate) const;

  // Effective flow coefficient of the open valve: K healthy, 0 stuck closed, K stuck open,
  // factor * K degraded.
  double FlowCoefficient(const OnOffValveState& state) const;
  // K_eff * x(t) and laminar leakage L * (1 - x(t)).
  double Conductance(double t, const OnOffValveState& state) const;
  double LeakageConductance(double t, const OnOffValveState& state) const;

  // First time after t at which x(t) has a kink (motion starts or ends, force reverses);
  // +infinity if the valve rests from t on. Lets an integrator place steps on the kinks.
  double NextKinkTime(double t, const OnOffValveState& state) const;

  // Sets (or with kHealthy clears) a fault from time t. factor is used with kDegraded and
  // must be >= 0; throws std::invalid_argument otherwise.
  void SetFault(ValveFault fault, double factor, double t, OnOffValveState* state) const;

  // Time from an edge to the end of a full stroke.
  double ResponseTimeOnS() const { return params_.delay_on_s + params_.transition_on_s; }
  double ResponseTimeOffS() const { return params_.delay_off_s + params_.transition_off_s; }
  // Highest command frequency with full strokes both ways:
  // f_max = 1 / (t_don + t_ron + t_doff + t_roff)  (500 Hz for the default 1 ms + 1 ms).
  double MaxSwitchingFrequencyHz() const;

 private:
  void ActiveMotion(double t, const OnOffValveState& s, double* x, double* rate) const;
  void MotionAt(bool toward_open, double t0, double x0, double t, double* x, double* rate) const;
  double MotionEnd(bool toward_open, double t0, double x0) const;
  double TransitionS(bool toward_open) const {
    return toward_open ? params_.transition_on_s : params_.transition_off_s;
  }
  OnOffValveParams params_;
  double k_nominal_;
};

// Engine cycles per hour of a four-stroke engine at `rpm` (one cycle = 2 revolutions).
double EngineCyclesPerHour(double rpm);

// Lifetime estimate [h]: rated switching cycles (one opening + one closing = 2 switches)
// against the switching rate,
//   hours = rated_switching_cycles / (switches_per_engine_cycle / 2 * engine_cycles_per_hour).
// +infinity when the valve never switches.
double ValveLifetimeHours(double switches_per_engine_cycle, double engine_cycles_per_hour,
                          double rated_switching_cycles);

}  // namespace digihyd
