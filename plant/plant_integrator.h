#pragma once
// One interface for the plant integrators the runner can choose (`simulation.integrator`):
//
//   reference  fixed-step classical RK4 (plant/integrator.h), the accuracy reference;
//   fast       adaptive linearly implicit Rosenbrock-W step (plant/rosenbrock_integrator.h).
//
// Advance() integrates from t to t_end with the inputs held (bank conductances ramp linearly in
// time, PlantInput) and reports every accepted step to an observer, which is where the runner
// samples metrics, traces and events. An integrator instance belongs to one run: it may keep a
// step-size history and a Jacobian between calls (the model, ActuatorPlant, stays immutable).

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "plant/actuator_plant.h"
#include "plant/plant_state.h"

namespace digihyd {

enum class IntegrationStatus { kOk, kNonFinite, kOverPressure, kStepTooSmall };

struct IntegrationReport {
  IntegrationStatus status = IntegrationStatus::kOk;
  double t_s = 0.0;                         // time of the offending state (end of the failing step)
  int state_index = -1;                     // first offending entry of the state (StateIndex)
  double value = 0.0;                       // its value
  StateVector state = StateVector::Zero();  // the offending state (x keeps the last good one)
  bool ok() const { return status == IntegrationStatus::kOk; }
};

// Called after every accepted step with the state at its end.
class StepObserver {
 public:
  virtual ~StepObserver() = default;
  virtual void OnStep(double t, const StateVector& x) = 0;
};

// Work counters of one integrator since construction or Reset().
struct IntegratorStats {
  std::uint64_t steps = 0;             // accepted
  std::uint64_t rejected_steps = 0;    // error test failed, redone smaller
  std::uint64_t derivative_calls = 0;  // plant derivative evaluations (doubles)
  std::uint64_t jacobians = 0;         // Jacobian evaluations (Jets)
  std::uint64_t factorizations = 0;    // LU factorizations of the iteration matrix
  std::uint64_t event_steps = 0;       // steps shortened to end at a contact onset
  std::uint64_t quiet_steps = 0;       // accepted with the low-order method (fast integrator)
};

class PlantIntegrator {
 public:
  virtual ~PlantIntegrator() = default;
  virtual std::string_view Name() const = 0;
  // Integrates from t to t_end (> t) with u held. On divergence *x keeps the last good state.
  // observer may be null. Allocation-free.
  virtual IntegrationReport Advance(double t, double t_end, const PlantInput& u, StateVector* x,
                                    StepObserver* observer) = 0;
  // Forgets the step-size history and the Jacobian (a new run from a new state).
  virtual void Reset() = 0;
  virtual const IntegratorStats& stats() const = 0;
};

enum class IntegratorKind { kReference, kFast };

struct RosenbrockOptions;  // plant/rosenbrock_integrator.h

// What `simulation.integrator` selects. reference_step_s is RK4's step (simulation.step_us);
// the fast method's tolerances are its defaults unless set.
struct IntegratorSettings {
  IntegratorKind kind = IntegratorKind::kFast;
  double reference_step_s = 10e-6;
  bool fast_second_order = false;  // ROS2 instead of ROS34PW2
  double fast_max_step_s = 200e-6;
  double fast_relative_tolerance = 1e-4;
  double fast_position_tolerance_m = 0.1e-6;
  double fast_pressure_tolerance_pa = 200.0;
  double fast_velocity_tolerance_m_s = 1e-4;
};

// Throws InputError for invalid settings.
std::unique_ptr<PlantIntegrator> MakePlantIntegrator(const ActuatorPlant& plant,
                                                     const IntegratorSettings& settings);

// Applies the algebraic limits every integrator enforces after a step: node pressures at or
// above the vapour floor, chamber B equal to the rail in rail mode, spool within its stops.
void ClampToPhysicalLimits(const ActuatorPlant& plant, StateVector* x);

// kOk, or the first non-finite entry, or the first pressure above max_pressure_pa.
IntegrationReport CheckState(double t, const StateVector& x, double max_pressure_pa);

// Name of a state entry ("y_a_m", "p_a_pa", ...).
const char* StateName(int index);

// "plant diverged at t = ... s (crank angle ... deg): p_A = ... is above ...; state: ..."
std::string DescribeDivergence(const IntegrationReport& report, double crank_angle_deg,
                               double max_pressure_pa);

}  // namespace digihyd
