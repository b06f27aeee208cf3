#pragma once
// The actuator plant on SUNDIALS CVODES (variable-order BDF, Newton with a dense direct
// solver), behind the same PlantIntegrator interface as the RK4 reference and the Rosenbrock-W
// default. It exists for bench/plant/cvode_comparison_bench.cpp, the evidence issue 8 asks for
// ("prefer a maintained library ... and show why if you do not"); the simulator does not use it.
//
// BDF of order q (Nordsieck form, Hindmarsh et al. 2005):
//   y_n = sum_{j=1..q} alpha_j y_{n-j} + h beta_0 f(t_n, y_n),
// solved by Newton on (I - gamma J) dy = -G(y), gamma = h beta_0, J reused over steps.
// The variants this class offers are the choices the comparison measures:
//  - Jacobian: ceres::Jet through the templated ActuatorPlant::Derivative (10 columns: the
//    energy accumulators do not enter the right-hand side), or CVODE's dense difference
//    quotients (one derivative per column).
//  - States: all 23 in the ODE (the accumulators weighted zero in the error test, as the
//    Rosenbrock does not control them), or the 10 dynamic states with the 13 accumulators as
//    CVODES quadratures (integrated by the same BDF, not part of the Newton system).
//  - Restart per Advance() (the inputs change at every call): CVodeReInit, which restarts at
//    order 1 and a fresh initial step, optionally seeded with the last step size; or carrying
//    the BDF history on across the input change with CVodeSetStopTime (valid only while the
//    state handed in is the one handed out; otherwise it re-initializes).
//  - Kinks: stepped over (the error test finds them), or contacts and the spool's zero crossing
//    located by CVODE's root finding, with a restart at each root.
// Error test: weighted RMS of the local error estimate below 1, weights 1/(rtol |y| + atol)
// with the Rosenbrock's absolute tolerances times tolerance_scale. In the 23-state form the
// weights of the dynamic states are multiplied by sqrt(23/10), so that both forms apply the
// same test to the same ten states.
//
// Setup allocates (CVodeCreate, vectors, matrix); Advance() does not.

#include <cstdint>
#include <string>
#include <string_view>

#include "plant/actuator_plant.h"
#include "plant/plant_integrator.h"

namespace digihyd {

enum class CvodeJacobian { kJet, kDifferenceQuotient };
enum class CvodeRestart { kReInit, kStopTime };

struct CvodeOptions {
  CvodeJacobian jacobian = CvodeJacobian::kJet;
  CvodeRestart restart = CvodeRestart::kReInit;
  bool energy_as_quadratures = false;
  bool seed_step_on_reinit = false;  // CVodeSetInitStep(last h) before each re-initialization
  bool locate_kinks = false;         // root finding on contacts and the spool zero crossing
  int max_order = 5;
  // Newton: iterations per attempt (CVODE's default 3), the convergence coefficient (0.1), and
  // how often the iteration matrix is set up (every 20 steps) and the Jacobian refreshed (51).
  int max_newton_iterations = 3;
  double newton_convergence_coefficient = 0.1;
  int setup_every_steps = 20;
  int jacobian_every_steps = 51;
  double max_step_s = 200e-6;
  double tolerance_scale = 1.0;  // multiplies every tolerance below
  double relative_tolerance = 1e-4;
  double position_tolerance_m = 0.1e-6;
  double velocity_tolerance_m_s = 1e-4;
  double pressure_tolerance_pa = 200.0;
  double spool_tolerance = 1e-7;
  double spool_velocity_tolerance_1_s = 1e-3;
};

// CVODE's own counters, summed over re-initializations (CVodeReInit resets them).
struct CvodeCounters {
  std::uint64_t steps = 0;
  std::uint64_t rhs_evals = 0;           // by the integrator (Newton, start-up)
  std::uint64_t jacobian_rhs_evals = 0;  // by the difference-quotient Jacobian
  std::uint64_t quadrature_rhs_evals = 0;
  std::uint64_t jacobian_evals = 0;
  std::uint64_t linear_setups = 0;  // factorizations of I - gamma J
  std::uint64_t error_test_fails = 0;
  std::uint64_t newton_iterations = 0;
  std::uint64_t newton_fails = 0;
  std::uint64_t root_evals = 0;
  std::uint64_t roots = 0;
  std::uint64_t reinits = 0;
  std::uint64_t order_sum = 0;        // sum of the order of each step (observer runs only)
  std::uint64_t order_one_steps = 0;  // steps taken at order 1 (observer runs only)
};

class CvodeIntegrator final : public PlantIntegrator {
 public:
  // Throws std::runtime_error if CVODES refuses the setup.
  CvodeIntegrator(const ActuatorPlant& plant, const CvodeOptions& options);
  ~CvodeIntegrator() override;
  CvodeIntegrator(const CvodeIntegrator&) = delete;
  CvodeIntegrator& operator=(const CvodeIntegrator&) = delete;

  std::string_view Name() const override { return "cvode"; }
  // With an observer CVODE runs step by step (CV_ONE_STEP) and every internal step is
  // reported; without one it runs to t_end in one call (CV_NORMAL with the stop time).
  IntegrationReport Advance(double t, double t_end, const PlantInput& u, StateVector* x,
                            StepObserver* observer) override;
  void Reset() override;
  const IntegratorStats& stats() const override;
  const CvodeCounters& counters() const;
  const CvodeOptions& options() const { return options_; }

  // Callbacks (public for the C trampolines in the .cpp).
  int Rhs(double t, const double* y, double* ydot);
  int QuadratureRhs(double t, const double* y, double* yq_dot);
  void JetJacobian(double t, const double* y, double* column_major, long rows);
  int Weights(const double* y, double* w) const;
  void RootFunctions(const double* y, double* g) const;

 private:
  void Initialize(double t, const StateVector& x);
  void AccumulateCounters();
  void ReadState(StateVector* x) const;

  const ActuatorPlant& plant_;
  CvodeOptions options_;
  int size_ = 0;  // ODE states: 23, or 10 with quadratures
  double max_pressure_pa_ = 0.0;
  double atol_[kSpoolV + 1] = {};
  double weight_factor_ = 1.0;
  PlantInput input_;
  void* sun_context_ = nullptr;  // SUNContext
  void* cvode_ = nullptr;
  void* y_ = nullptr;       // N_Vector
  void* yq_ = nullptr;      // N_Vector (quadratures)
  void* matrix_ = nullptr;  // SUNMatrix
  void* solver_ = nullptr;  // SUNLinearSolver
  bool initialized_ = false;
  StateVector last_out_ = StateVector::Zero();  // what the last Advance handed out
  double last_t_ = 0.0;
  double last_h_ = 0.0;
  mutable CvodeCounters counters_, base_;  // base_: totals of the runs before the last ReInit
  mutable IntegratorStats stats_;
};

}  // namespace digihyd
