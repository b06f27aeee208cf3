#pragma once
// Adaptive linearly implicit Rosenbrock-W integrator for the actuator plant: the default
// (`simulation.integrator: fast`). The fixed-step RK4 (plant/integrator.h) is the reference.
//
// Why implicit: the plant is stiff wherever a contact carries load. The valve at rest (actuator
// between inner stop and yoke, GEVs on their seats) has a real eigenvalue of -2.2e5 1/s, the
// loaded tappet during a lift -1.2e5 1/s (contact damping on the reduced mass), chamber A vented
// through a wide-open edge near zero pressure drop -1e5 1/s (laminar orifice transition), the
// tank node through its laminar return line -8e4 1/s. These modes are fast and strongly damped:
// they carry nothing the metrics need, but they hold an explicit step to about 10 us. An
// L-stable implicit method damps them at any step, so the step follows the accuracy of the slow
// motion (lift, the ~350 Hz hydraulic resonance) instead.
//
// Method (transformed Rosenbrock form, Hairer & Wanner IV.7):
//   (I/(gamma h) - J) u_i = f(t + c_i h, y + sum_j a_ij u_j) + sum_j (C_ij / h) u_j
//   y+ = y + sum_i m_i u_i,   error estimate  sum_i e_i u_i.
// Two W-methods, which keep their order for ANY matrix J (so a Jacobian may be reused over
// many steps, and the f_t term is not needed): ROS34PW2 (Rang & Angermann 2005; 4 stages,
// order 3, embedded order 2, L-stable, stiffly accurate), the default, and ROS2 (Verwer et al.
// 1999; 2 stages, order 2, embedded order 1, L-stable).
//
// J is the Jacobian of the stiff states only (y_a, v_a, y_v, v_v, p_A, p_T, p_B), evaluated
// with ceres::Jet through the same templated derivative the simulator integrates; the other
// states (rail, spool) and the energy accumulators are treated explicitly by the same stages
// (their rows of J are zero: for the accumulators this is the scheme's own quadrature rule, so
// the energy balance closes to the step's accuracy). J is re-evaluated when the active set of
// contacts, friction branches and open edges changes, after a rejected step, or when it is
// older than `jacobian_max_age_steps`; the iteration matrix is refactorized when h moves by more
// than 20 % from the step it was factorized for (a W-method allows the approximation).
//
// Kinks of the right-hand side are located, not stepped over: a contact closing or opening,
// a body entering or leaving its friction stick band, the spool crossing zero (the edge that
// conducts changes) or reaching a stop. A step across such a switch is redone shorter so that
// it ends just past it; metrics then see a seat impact at its instant.
//
// Step control: the error, scaled per state by abs + rel * |y|, is kept below 1 in the max
// norm (velocities of bodies held on the seat or stuck inside their friction band excepted);
// h_new = h * clamp(0.9 err^(-1/(q+1)), 0.2, 2) with q the embedded order, and Gustafsson's
// predictive factor between error-limited steps, at most max_step_s. Advance() lands exactly
// on t_end in equal steps; the runner puts t_end at every control instant and every kink of the
// valve ramps, so each call integrates a smooth input. A step that the segment end limits while
// the valve is held on its seat (two thirds of the cycle) tries ROS2 first: 2 stages instead of
// 4, kept when its own error test passes.
//
// Allocation-free: fixed-size arrays only.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include <ceres/jet.h>

#include "plant/actuator_plant.h"
#include "plant/plant_integrator.h"

namespace digihyd {

enum class RosenbrockMethod { kRos34Pw2, kRos2 };

struct RosenbrockOptions {
  RosenbrockMethod method = RosenbrockMethod::kRos34Pw2;
  double max_step_s = 200e-6;
  double min_step_s = 1e-9;
  double initial_step_s = 10e-6;
  // Tolerances (abs + rel * |y| per step, max norm). Chosen on the comparison with the reference
  // (tests/plant, tests/sim): tighter than the metrics need, because the closed P loop's dwell
  // (stick, then breakaway under a slowly rising p_A) turns a 1 kPa error into a 0.1 ms shift.
  double relative_tolerance = 1e-4;
  double position_tolerance_m = 0.1e-6;  // y_a, y_v
  double velocity_tolerance_m_s = 1e-4;  // v_a, v_v
  double pressure_tolerance_pa = 200.0;
  double spool_tolerance = 1e-7;  // spool position (its velocity is not controlled)
  int jacobian_max_age_steps = 50;
  // Segment-limited steps with the valve held on its seat try ROS2 first (half the stages).
  bool quiet_steps = true;
  // Switch location tolerances: how far past a switch a step may end.
  double event_penetration_m = 0.5e-6;    // contacts
  double event_velocity_m_s = 1e-4;       // friction stick band
  double event_spool = 1e-5;              // spool zero crossing and stops
  double event_force_n = 1.0;             // stick / breakaway inside the stick band
  double event_pressure_pa = 1e3;         // chamber A reaching the vapour floor
  double event_contact_speed_m_s = 1e-3;  // contacts closing slower than this are not located
  // Friction switches are located (and the stick approach resolved) only while the valve is not
  // held on its seat: pressed in by less than this (0.02 um: 200 N at the seat's stiffness).
  double seat_hold_penetration_m = 2e-8;
  double min_event_step_s = 0.1e-6;
  // While a body's speed is between its stick band and this many times it, the step is at most
  // stick_approach_step_s.
  double stick_approach_band_factor = 10.0;
  double stick_approach_step_s = 10e-6;
  // Returns false and says why for a non-positive or inconsistent setting.
  bool IsValid(std::string* why) const;
};

class RosenbrockIntegrator final : public PlantIntegrator {
 public:
  // The stiff states, solved implicitly.
  static constexpr int kImplicitSize = 7;
  static constexpr std::array<int, kImplicitSize> kImplicitStates = {kYa, kVa,    kYv, kVv,
                                                                     kPa, kPtank, kPb};
  static constexpr int kDynamicSize = kSpoolV + 1;  // y_a .. spool_v: error-controlled
  static constexpr int kAccumulatorSize = kStateSize - kDynamicSize;  // the energy integrals
  static constexpr int kMaxStages = 4;
  static constexpr int kSwitchCount = 9;

  // Throws InputError if !options.IsValid().
  RosenbrockIntegrator(const ActuatorPlant& plant, const RosenbrockOptions& options = {});

  std::string_view Name() const override { return "fast"; }
  IntegrationReport Advance(double t, double t_end, const PlantInput& u, StateVector* x,
                            StepObserver* observer) override;
  void Reset() override;
  const IntegratorStats& stats() const override { return stats_; }
  const RosenbrockOptions& options() const { return options_; }

 private:
  struct Tableau {
    int stages = 0;
    int embedded_order = 0;
    double gamma = 0.0;
    double a[kMaxStages][kMaxStages] = {};
    double c_coupling[kMaxStages][kMaxStages] = {};  // C_ij
    double c[kMaxStages] = {};
    double m[kMaxStages] = {};
    double e[kMaxStages] = {};
    // Weights of the untransformed form (y+ = y + h sum b_i k_i), derived from the above: the
    // quadrature of the states with zero rows in J (the energy accumulators).
    double b[kMaxStages] = {};
  };
  static Tableau MakeTableau(RosenbrockMethod method);
  static void SetQuadratureWeights(Tableau* t);
  using DynamicVector = Eigen::Matrix<double, kDynamicSize, 1>;
  using AccumulatorVector = Eigen::Matrix<double, kAccumulatorSize, 1>;

  // The position rows of J are unit rows (y' = v): those two unknowns are eliminated and only
  // the 5x5 Schur complement on velocities and pressures is inverted (reduced_ set), else the
  // full 7x7 matrix.
  static constexpr int kReducedSize = kImplicitSize - 2;
  static constexpr int kReducedPad = 6;
  bool reduced_ = false;
  int position_velocity_[2] = {};  // implicit index of the velocity each position row holds
  int reduced_velocity_[2] = {};   // the same velocity's index in the complement
  // The factorized iteration matrix I - gamma h J of one method.
  struct WMatrix {
    double h = -1.0;  // the step it was factorized for; <= 0: none
    double gh = 0.0;
    double coupling[kReducedSize][2] = {};              // W[q][position p], q the reduced rows
    double inverse[kImplicitSize][kImplicitSize] = {};  // W^-1 (full 7x7 form)
    // The complement's inverse, transposed ([column][row]) with the rows padded to kReducedPad.
    double reduced_inverse_t[kReducedSize][kReducedPad] = {};
  };

  // Bit set of the branches the derivative takes at x: contacts engaged, friction stick / slip,
  // edges open, floors active. A change invalidates the Jacobian.
  std::uint32_t ActiveSet(double t, const StateVector& x, const PlantInput& u,
                          const PlantEvaluation<double>& e) const;
  void EvaluateJacobian(double t, const StateVector& x, const PlantInput& u,
                        std::uint32_t active_set);
  void Factorize(const Tableau& tb, double h, WMatrix* w);
  void Solve(const WMatrix& w, double* b) const;  // b <- W^-1 b in place
  void SwitchingFunctions(const StateVector& x, double* g) const;
  // Fraction of the step (straight line from a to b) at which the first switching function
  // that changes sign in it is half its tolerance past zero; 1 if none switches.
  double SwitchFraction(const StateVector& a, const StateVector& b, double h) const;
  bool ValveOffSeat(const StateVector& x) const;
  // CheckState's test without building its report.
  bool StateWithinLimits(const StateVector& x) const;
  // A free body slowing into its friction stick band within about two steps of h (f = x').
  bool StickApproach(const StateVector& x, const StateVector& f, double h) const;
  // The same for the stick / breakaway switch of the friction law (applied force against the
  // stiction), from the evaluations at the step start and at the last stage.
  double StickSwitchFraction(const StateVector& a, const PlantEvaluation<double>& ea,
                             const StateVector& b, const PlantEvaluation<double>& eb) const;
  double ErrorNorm(const StateVector& y0, const StateVector& y1, const StateVector& err) const;
  // One attempted step of size h from (t, x, f0): the new state and the error estimate.
  void TryStep(const Tableau& tb, const WMatrix& w, double t, double h, const PlantInput& u,
               const StateVector& x, const StateVector& f0, StateVector* next, StateVector* err);
  // Factorize, step and the filtered error norm of one attempt.
  double Attempt(const Tableau& tb, WMatrix* w, double t, double h, const PlantInput& u,
                 const StateVector& x, const StateVector& f0, StateVector* next);

  const ActuatorPlant& plant_;
  RosenbrockOptions options_;
  Tableau tableau_;
  Tableau quiet_tableau_;  // ROS2, for quiet_steps
  double max_pressure_pa_;
  double scale_abs_[kDynamicSize];  // absolute tolerance per error-controlled state
  double switch_tolerance_[kSwitchCount];

  // Step history, Jacobian and factorization: the integrator's own state between calls.
  double h_next_ = 0.0;
  // The last accepted error-limited step and its error norm (predictive step control); 0: none.
  double last_error_limited_h_ = 0.0;
  double last_error_limited_norm_ = 1.0;
  double jacobian_[kImplicitSize][kImplicitSize] = {};
  bool jacobian_valid_ = false;
  int jacobian_age_ = 0;
  std::uint32_t jacobian_active_set_ = 0;
  WMatrix w_;                          // of tableau_
  WMatrix w_quiet_;                    // of quiet_tableau_ (ROS2)
  DynamicVector stage_u_[kMaxStages];  // u_i (dynamic states)
  using JacobianJet = ceres::Jet<double, kImplicitSize>;
  using JetStateVector = StateVectorT<JacobianJet>;
  JetStateVector jet_x_, jet_dx_;  // EvaluateJacobian's argument and derivative
  PlantEvaluation<double> last_stage_eval_;
  IntegratorStats stats_;
};

}  // namespace digihyd
