#pragma once
// Fixed-step classical Runge-Kutta (RK4) for the actuator plant (ehva-model.md §11).
//
// Why RK4 at 10 us is enough here:
//  - Contacts: 1e8 N/m on the 0.5 kg actuator gives omega = 1.4e4 rad/s, omega*h = 0.14 at
//    h = 10 us; RK4's imaginary-axis stability limit is 2.83. The progressive damping (5e4 N s/m
//    on 0.5 kg) adds a real eigenvalue of about -r/m = -1e5 1/s, lambda*h = 1.0 (two contacts on
//    the actuator at once: 2.0), inside the real-axis limit of -2.79.
//  - Seat (1e10 N/m, 3e5 N s/m critical on the 2.2 kg valve train, plant_params.h): modes at
//    -8.6e4 and -4.7e4 1/s; the stiffest rest mode of the two bodies (actuator between inner
//    stop and yoke, valve on its seat) is -2.24e5 1/s, lambda*h = -2.24 at 10 us (at 20 us it
//    would be -4.5, outside the limit: the step cannot be doubled).
//  - Chamber A closed: omega = sqrt(B A_A^2 / (V_A0 m_a)) = 5e3 rad/s, omega*h = 0.05.
//  - Chamber A through a wide-open edge near zero pressure drop (the orifice's laminar
//    transition): lambda = K g'(0) B / V_A0 = 1.0e5 1/s, lambda*h = 1.0. Tank node through its
//    return line (laminar): lambda*h ~ 0.8. Rail and accumulator are slow (~150 1/s).
//  - Stick-slip holding: 1/tau = 1e4 1/s; spool: 2*pi*200 rad/s.
//  - Between events the right-hand side is smooth. Contact onsets are C0, but the progressive
//    damping ramps in over e_c/3 = 3.3 um of penetration, which an impact at 3 m/s crosses in
//    ~1 us: a step in which a contact starts, ends or runs through that ramp is redone in 10
//    sub-steps (ActuatorPlant::ContactTransition). Without this, each impact leaves an O(h)
//    velocity error (step halving then moved the lift by ~30 um on an open/close sequence
//    with bounces; with it, ~2 um). It triggers a few steps per impact, so costs nothing.
//  - Friction is continuous where a body breaks away (Stribeck decay from stiction to Coulomb),
//    and the stick branch drives the residual velocity to zero at 1/tau = 1e4 1/s.
// This is the accuracy reference (`simulation.integrator: reference`); the default is the
// adaptive Rosenbrock-W step of plant/rosenbrock_integrator.h, which is not bound by that
// stability limit. The tests compare the default step with RK4 at 0.5 us as the tight reference.
//
// After each step the node pressures are clamped to the vapour floor and the spool to its
// stops; a non-finite state or a pressure above twice the supply pressure is reported as
// divergence. Step() and Advance() allocate nothing.

#include <string_view>

#include "plant/actuator_plant.h"
#include "plant/plant_integrator.h"
#include "plant/plant_state.h"

namespace digihyd {

inline constexpr double kDefaultPlantStepS = 10e-6;
inline constexpr int kDefaultContactSubsteps = 10;

class Rk4Integrator final : public PlantIntegrator {
 public:
  // contact_substeps: sub-steps per step in which a contact starts, ends or runs through its
  // damping ramp (ActuatorPlant::ContactTransition); 1 turns the refinement off.
  explicit Rk4Integrator(const ActuatorPlant& plant, double step_s = kDefaultPlantStepS,
                         int contact_substeps = kDefaultContactSubsteps);

  double step_s() const { return step_s_; }
  const ActuatorPlant& plant() const { return plant_; }

  // One RK4 step of size h from (t, *x). Inputs are held (bank conductances ramp linearly in
  // time as PlantInput describes). On divergence *x keeps its value from before the step.
  IntegrationReport Step(double t, double h, const PlantInput& u, StateVector* x) const;

  // Integrates from t to t_end in equal steps of at most step_s().
  IntegrationReport Advance(double t, double t_end, const PlantInput& u, StateVector* x) const;

  // PlantIntegrator: the same equal steps, each reported to the observer.
  std::string_view Name() const override { return "reference"; }
  IntegrationReport Advance(double t, double t_end, const PlantInput& u, StateVector* x,
                            StepObserver* observer) override;
  void Reset() override { stats_ = {}; }
  const IntegratorStats& stats() const override { return stats_; }

 private:
  void Rk4(double t, double h, const PlantInput& u, const StateVector& x0, StateVector* next) const;

  const ActuatorPlant& plant_;
  double step_s_;
  int contact_substeps_;
  double max_pressure_pa_;
  IntegratorStats stats_;
};

}  // namespace digihyd
