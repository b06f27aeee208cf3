#include "bench/plant/cvode_integrator.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <ceres/jet.h>
#include <cvodes/cvodes.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

namespace digihyd {

namespace {

constexpr int kDynamic = kSpoolV + 1;  // y_a .. spool_v
constexpr int kEnergies = kStateSize - kDynamic;
constexpr int kRootCount = 5;  // four contacts, the spool's zero crossing

CvodeIntegrator* Self(void* user_data) { return static_cast<CvodeIntegrator*>(user_data); }

int RhsTrampoline(double t, N_Vector y, N_Vector ydot, void* user_data) {
  return Self(user_data)->Rhs(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
}

int QuadratureTrampoline(double t, N_Vector y, N_Vector yq_dot, void* user_data) {
  return Self(user_data)->QuadratureRhs(t, N_VGetArrayPointer(y), N_VGetArrayPointer(yq_dot));
}

int JacobianTrampoline(double t, N_Vector y, N_Vector /*fy*/, SUNMatrix jac, void* user_data,
                       N_Vector /*tmp1*/, N_Vector /*tmp2*/, N_Vector /*tmp3*/) {
  Self(user_data)->JetJacobian(t, N_VGetArrayPointer(y), SUNDenseMatrix_Data(jac),
                               SUNDenseMatrix_Rows(jac));
  return 0;
}

int WeightTrampoline(N_Vector y, N_Vector ewt, void* user_data) {
  return Self(user_data)->Weights(N_VGetArrayPointer(y), N_VGetArrayPointer(ewt));
}

int RootTrampoline(double /*t*/, N_Vector y, double* g, void* user_data) {
  Self(user_data)->RootFunctions(N_VGetArrayPointer(y), g);
  return 0;
}

void Check(int flag, const char* what) {
  if (flag < 0) throw std::runtime_error(std::string("CVODES: ") + what + " failed");
}

}  // namespace

CvodeIntegrator::CvodeIntegrator(const ActuatorPlant& plant, const CvodeOptions& options)
    : plant_(plant),
      options_(options),
      size_(options.energy_as_quadratures ? kDynamic : kStateSize),
      max_pressure_pa_(2.0 * plant.HighestSupplyPressurePa()) {
  const double s = options.tolerance_scale;
  atol_[kYa] = atol_[kYv] = s * options.position_tolerance_m;
  atol_[kVa] = atol_[kVv] = s * options.velocity_tolerance_m_s;
  atol_[kPa] = atol_[kPb] = atol_[kPrail] = atol_[kPtank] = s * options.pressure_tolerance_pa;
  atol_[kSpoolX] = s * options.spool_tolerance;
  atol_[kSpoolV] = s * options.spool_velocity_tolerance_1_s;
  weight_factor_ = std::sqrt(static_cast<double>(size_) / kDynamic);

  SUNContext ctx = nullptr;
  Check(SUNContext_Create(nullptr, &ctx), "SUNContext_Create");
  sun_context_ = ctx;
  N_Vector y = N_VNew_Serial(size_, ctx);
  if (y == nullptr) throw std::runtime_error("CVODES: N_VNew_Serial failed");
  y_ = y;
  N_VConst(0.0, y);
  void* mem = CVodeCreate(CV_BDF, ctx);
  if (mem == nullptr) throw std::runtime_error("CVODES: CVodeCreate failed");
  cvode_ = mem;
  Check(CVodeInit(mem, RhsTrampoline, 0.0, y), "CVodeInit");
  Check(CVodeSetUserData(mem, this), "CVodeSetUserData");
  Check(CVodeWFtolerances(mem, WeightTrampoline), "CVodeWFtolerances");
  SUNMatrix a = SUNDenseMatrix(size_, size_, ctx);
  if (a == nullptr) throw std::runtime_error("CVODES: SUNDenseMatrix failed");
  matrix_ = a;
  SUNLinearSolver ls = SUNLinSol_Dense(y, a, ctx);
  if (ls == nullptr) throw std::runtime_error("CVODES: SUNLinSol_Dense failed");
  solver_ = ls;
  Check(CVodeSetLinearSolver(mem, ls, a), "CVodeSetLinearSolver");
  if (options.jacobian == CvodeJacobian::kJet) {
    Check(CVodeSetJacFn(mem, JacobianTrampoline), "CVodeSetJacFn");
  }
  Check(CVodeSetMaxStep(mem, options.max_step_s), "CVodeSetMaxStep");
  Check(CVodeSetMaxOrd(mem, options.max_order), "CVodeSetMaxOrd");
  Check(CVodeSetMaxNumSteps(mem, 1000000), "CVodeSetMaxNumSteps");
  Check(CVodeSetMaxNonlinIters(mem, options.max_newton_iterations), "CVodeSetMaxNonlinIters");
  Check(CVodeSetNonlinConvCoef(mem, options.newton_convergence_coefficient),
        "CVodeSetNonlinConvCoef");
  Check(CVodeSetLSetupFrequency(mem, options.setup_every_steps), "CVodeSetLSetupFrequency");
  Check(CVodeSetJacEvalFrequency(mem, options.jacobian_every_steps), "CVodeSetJacEvalFrequency");
  if (options.energy_as_quadratures) {
    N_Vector yq = N_VNew_Serial(kEnergies, ctx);
    if (yq == nullptr) throw std::runtime_error("CVODES: N_VNew_Serial failed");
    yq_ = yq;
    N_VConst(0.0, yq);
    Check(CVodeQuadInit(mem, QuadratureTrampoline, yq), "CVodeQuadInit");
    Check(CVodeSetQuadErrCon(mem, SUNFALSE), "CVodeSetQuadErrCon");
  }
  if (options.locate_kinks) Check(CVodeRootInit(mem, kRootCount, RootTrampoline), "CVodeRootInit");
}

CvodeIntegrator::~CvodeIntegrator() {
  void* mem = cvode_;
  CVodeFree(&mem);
  SUNLinSolFree(static_cast<SUNLinearSolver>(solver_));
  SUNMatDestroy(static_cast<SUNMatrix>(matrix_));
  if (yq_ != nullptr) N_VDestroy(static_cast<N_Vector>(yq_));
  N_VDestroy(static_cast<N_Vector>(y_));
  SUNContext ctx = static_cast<SUNContext>(sun_context_);
  SUNContext_Free(&ctx);
}

int CvodeIntegrator::Rhs(double t, const double* y, double* ydot) {
  StateVector x = StateVector::Zero(), d;
  std::copy(y, y + size_, x.data());
  plant_.Derivative(t, x, input_, &d);
  std::copy(d.data(), d.data() + size_, ydot);
  return d.allFinite() ? 0 : 1;  // > 0: recoverable, CVODE retries with a smaller step
}

int CvodeIntegrator::QuadratureRhs(double t, const double* y, double* yq_dot) {
  StateVector x = StateVector::Zero(), d;
  std::copy(y, y + kDynamic, x.data());
  plant_.Derivative(t, x, input_, &d);
  std::copy(d.data() + kDynamic, d.data() + kStateSize, yq_dot);
  return 0;
}

void CvodeIntegrator::JetJacobian(double t, const double* y, double* column_major, long rows) {
  // Columns of the ten dynamic states by forward-mode AD; the accumulators do not enter f.
  using Jet = ceres::Jet<double, kDynamic>;
  StateVectorT<Jet> xj, dj;
  for (int i = 0; i < kStateSize; ++i) xj[i] = Jet(i < size_ ? y[i] : 0.0);
  for (int k = 0; k < kDynamic; ++k) xj[k].v[k] = 1.0;
  plant_.Derivative(t, xj, input_, &dj);
  std::fill(column_major, column_major + rows * rows, 0.0);
  for (int c = 0; c < kDynamic; ++c) {
    for (int r = 0; r < rows; ++r) column_major[c * rows + r] = dj[r].v[c];
  }
}

int CvodeIntegrator::Weights(const double* y, double* w) const {
  const double rel = options_.tolerance_scale * options_.relative_tolerance;
  for (int i = 0; i < kDynamic; ++i) w[i] = weight_factor_ / (atol_[i] + rel * std::abs(y[i]));
  for (int i = kDynamic; i < size_; ++i) w[i] = 0.0;  // accumulators: not error-controlled
  return 0;
}

void CvodeIntegrator::RootFunctions(const double* y, double* g) const {
  // The same switching functions as the Rosenbrock's contacts and spool zero crossing.
  const PlantParams& p = plant_.params();
  const bool lumped = p.mode == PlantMode::kLumped;
  const double lash = p.geometry.lash_m;
  const double y_v = lumped ? y[kYa] - lash : y[kYv];
  g[0] = -y_v;
  g[1] = -lash - y[kYa];
  g[2] = y[kYa] - p.geometry.stroke_max_m;
  g[3] = lumped ? -1.0 : y[kYa] - y[kYv] - lash;
  g[4] = p.valve_kind == ValveKind::kProportional
             ? std::clamp(y[kSpoolX], -1.0, 1.0) + p.proportional_valve.zero_offset
             : -1.0;
}

void CvodeIntegrator::AccumulateCounters() {
  // Adds CVODE's counters since the last (re)initialization into base_ (before a ReInit).
  base_ = counters();
}

const CvodeCounters& CvodeIntegrator::counters() const {
  void* mem = cvode_;
  long steps = 0, nf = 0, nfdq = 0, nfq = 0, nje = 0, nsetups = 0, netf = 0, nni = 0, nncf = 0,
       nge = 0;
  if (initialized_) {
    CVodeGetNumSteps(mem, &steps);
    CVodeGetNumRhsEvals(mem, &nf);
    CVodeGetNumLinRhsEvals(mem, &nfdq);
    CVodeGetNumJacEvals(mem, &nje);
    CVodeGetNumLinSolvSetups(mem, &nsetups);
    CVodeGetNumErrTestFails(mem, &netf);
    CVodeGetNumNonlinSolvIters(mem, &nni);
    CVodeGetNumNonlinSolvConvFails(mem, &nncf);
    if (options_.energy_as_quadratures) CVodeGetQuadNumRhsEvals(mem, &nfq);
    if (options_.locate_kinks) CVodeGetNumGEvals(mem, &nge);
  }
  counters_ = base_;
  counters_.steps += steps;
  counters_.rhs_evals += nf;
  counters_.jacobian_rhs_evals += nfdq;
  counters_.quadrature_rhs_evals += nfq;
  counters_.jacobian_evals += nje;
  counters_.linear_setups += nsetups;
  counters_.error_test_fails += netf;
  counters_.newton_iterations += nni;
  counters_.newton_fails += nncf;
  counters_.root_evals += nge;
  return counters_;
}

const IntegratorStats& CvodeIntegrator::stats() const {
  const CvodeCounters& c = counters();
  stats_.steps = c.steps;
  stats_.rejected_steps = c.error_test_fails + c.newton_fails;
  stats_.derivative_calls = c.rhs_evals + c.jacobian_rhs_evals + c.quadrature_rhs_evals;
  stats_.jacobians = c.jacobian_evals;
  stats_.factorizations = c.linear_setups;
  stats_.event_steps = c.roots;
  return stats_;
}

void CvodeIntegrator::Reset() {
  initialized_ = false;
  base_ = {};
  counters_ = {};
  last_h_ = 0.0;
}

void CvodeIntegrator::Initialize(double t, const StateVector& x) {
  // Everything but the counters is set again; CVodeReInit keeps the options and the solver.
  if (initialized_) AccumulateCounters();
  N_Vector y = static_cast<N_Vector>(y_);
  std::copy(x.data(), x.data() + size_, N_VGetArrayPointer(y));
  void* mem = cvode_;
  if (options_.seed_step_on_reinit && last_h_ > 0.0) CVodeSetInitStep(mem, last_h_);
  Check(CVodeReInit(mem, t, y), "CVodeReInit");
  if (options_.energy_as_quadratures) {
    N_Vector yq = static_cast<N_Vector>(yq_);
    std::copy(x.data() + kDynamic, x.data() + kStateSize, N_VGetArrayPointer(yq));
    Check(CVodeQuadReInit(mem, yq), "CVodeQuadReInit");
  }
  initialized_ = true;
  ++base_.reinits;
}

void CvodeIntegrator::ReadState(StateVector* x) const {
  const double* y = N_VGetArrayPointer(static_cast<N_Vector>(y_));
  std::copy(y, y + size_, x->data());
  if (options_.energy_as_quadratures) {
    double t = 0.0;
    N_Vector yq = static_cast<N_Vector>(yq_);
    CVodeGetQuad(cvode_, &t, yq);
    const double* q = N_VGetArrayPointer(yq);
    std::copy(q, q + kEnergies, x->data() + kDynamic);
  }
}

IntegrationReport CvodeIntegrator::Advance(double t, double t_end, const PlantInput& u,
                                           StateVector* x, StepObserver* observer) {
  IntegrationReport report;
  report.t_s = t;
  if (!(t_end > t)) return report;
  input_ = u;
  const bool continues = options_.restart == CvodeRestart::kStopTime && initialized_ &&
                         std::abs(t - last_t_) <= 1e-12 * std::max(1.0, std::abs(t)) &&
                         *x == last_out_;
  if (!continues) Initialize(t, *x);
  void* mem = cvode_;
  N_Vector y = static_cast<N_Vector>(y_);
  Check(CVodeSetStopTime(mem, t_end), "CVodeSetStopTime");
  StateVector out;
  double tc = t;
  while (tc < t_end) {
    double t_ret = tc;
    const int flag = CVode(mem, t_end, y, &t_ret, observer != nullptr ? CV_ONE_STEP : CV_NORMAL);
    if (flag < 0) {
      ReadState(&out);
      report.status = IntegrationStatus::kStepTooSmall;
      report.t_s = t_ret;
      report.state_index = kYa;
      report.value = t_ret;
      report.state = out;
      initialized_ = false;
      return report;
    }
    tc = flag == CV_TSTOP_RETURN ? t_end : t_ret;
    ReadState(&out);
    if (observer != nullptr) {
      int order = 0;
      CVodeGetLastOrder(mem, &order);
      base_.order_sum += order;
      if (order == 1) ++base_.order_one_steps;
      observer->OnStep(tc, out);
    }
    if (flag == CV_ROOT_RETURN && tc < t_end) {
      // A kink of f: restart the BDF history there (order 1) instead of carrying it across.
      ++base_.roots;
      CVodeGetLastStep(mem, &last_h_);
      Initialize(tc, out);
      Check(CVodeSetStopTime(mem, t_end), "CVodeSetStopTime");
    }
  }
  CVodeGetLastStep(mem, &last_h_);
  ClampToPhysicalLimits(plant_, &out);
  report = CheckState(t_end, out, max_pressure_pa_);
  if (!report.ok()) {
    initialized_ = false;
    return report;
  }
  *x = out;
  last_out_ = out;
  last_t_ = t_end;
  report.t_s = t_end;
  return report;
}

}  // namespace digihyd
