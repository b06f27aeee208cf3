// SUNDIALS CVODES (BDF) against the simulator's integrators on one open-loop engine cycle
// (issue 8: "prefer a maintained library ... and show why if you do not").
//
// Scenario: BM_OpenLoopCycle's spool demand sequence (open after EVO, hold, close, rest),
// advanced in 0.2 ms segments as the runner does (one Advance per control period, 665 per
// 133 ms cycle):
//   cycle    the default plant;
//   dither   the same with a small held step in the demand at every control instant (what a
//            closed loop does), so that carrying the BDF history across segments is tested;
//   stiff    the tappet and end-stop contacts 10x stiffer (1e9 N/m) at the same damping ratio
//            (damping x sqrt(10)): stiffer rest and impacts.
// Reference: RK4 at 1 us. Counters per cycle: max |y_a - y_ref| and |y_v - y_ref| at the
// segment ends [um], pump energy error [%], the energy balance residual [%], steps, derivative
// evaluations (integrator, difference-quotient Jacobian, quadratures), Jacobians, factorizations,
// error-test and Newton failures, and for CVODE the mean order and the share of order-1 steps.
// Steps are also split into the resting segments (valve on its seat and the actuator still in
// the reference) and the moving ones. rk4_0.5us against the reference shows how converged the
// reference is. BM_DerivativeAlongCycle and BM_JetJacobianAlongCycle give the unit costs that
// split a cycle's CPU time into right-hand side, Jacobian and the integrator's own overhead.
//
// Run (about 2-4 min on 2 loaded cores; the comparison table came from this):
//   nice build/bench/plant/bench_plant_cvode --benchmark_repetitions=5
//     --benchmark_min_time=0.2 --benchmark_report_aggregates_only=true   (one line)

#include <benchmark/benchmark.h>

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "bench/plant/cvode_integrator.h"
#include "core/cylinder_pressure.h"
#include "plant/actuator_plant.h"
#include "plant/integrator.h"
#include "plant/plant_integrator.h"
#include "plant/rosenbrock_integrator.h"

namespace digihyd {
namespace {

constexpr double kPeriodS = 0.2e-3;
constexpr int kPeriods = 665;  // 133 ms at 900 rpm
constexpr double kReferenceStepS = 1e-6;

const ActuatorPlant& Plant(bool stiff) {
  static const ActuatorPlant normal(PlantParams{},
                                    CylinderPressureTable::Generate({}, EngineGeometry{}));
  static const ActuatorPlant stiffer = [] {
    PlantParams p;
    p.contact.stiffness_n_per_m *= 10.0;
    p.contact.damping_n_s_per_m *= std::sqrt(10.0);
    return ActuatorPlant(p, CylinderPressureTable::Generate({}, EngineGeometry{}));
  }();
  return stiff ? stiffer : normal;
}

struct Scenario {
  const char* name;
  bool stiff;
  bool dither;
};
constexpr Scenario kScenarios[] = {
    {"cycle", false, false}, {"dither", false, true}, {"stiff", true, false}};

double Demand(const Scenario& s, int k) {
  const double t = k * kPeriodS;
  double d = t < 20e-3 ? -0.1 : t < 24e-3 ? 0.8 : t < 50e-3 ? 0.0 : t < 55e-3 ? -0.7 : -0.1;
  // A held step at every instant, +-0.01 alternating plus a slow wave (a controller's output).
  if (s.dither)
    d += (k % 2 == 0 ? 0.01 : -0.01) + 0.02 * std::sin(2.0 * std::numbers::pi * t / 7e-3);
  return d;
}

// The inputs of control period k: the demand held from its start.
PlantInput SegmentInput(const Scenario& s, int k) {
  PlantInput u;
  u.t0_s = k * kPeriodS;
  u.theta0_deg = 5400.0 * u.t0_s;
  u.spool_demand = Demand(s, k);
  return u;
}

class CountingObserver final : public StepObserver {
 public:
  void OnStep(double, const StateVector&) override { ++steps; }
  long steps = 0;
};

// One cycle; states at the segment ends (size kPeriods + 1) if ends != nullptr; steps per
// segment if observer != nullptr.
bool RunCycle(const Scenario& s, PlantIntegrator* integrator, std::vector<StateVector>* ends,
              std::vector<long>* steps_per_segment) {
  const ActuatorPlant& plant = Plant(s.stiff);
  StateVector x = plant.EquilibriumState();
  if (ends != nullptr) ends->assign(1, x);
  CountingObserver observer;
  for (int k = 0; k < kPeriods; ++k) {
    const double t = k * kPeriodS;
    const PlantInput u = SegmentInput(s, k);
    const long before = observer.steps;
    if (!integrator
             ->Advance(t, t + kPeriodS, u, &x, steps_per_segment != nullptr ? &observer : nullptr)
             .ok()) {
      return false;
    }
    if (ends != nullptr) ends->push_back(x);
    if (steps_per_segment != nullptr) steps_per_segment->push_back(observer.steps - before);
  }
  benchmark::DoNotOptimize(x.data());
  return true;
}

const std::vector<StateVector>& Reference(const Scenario& s) {
  static std::map<std::string, std::vector<StateVector>> cache;
  auto it = cache.find(s.name);
  if (it != cache.end()) return it->second;
  Rk4Integrator rk(Plant(s.stiff), kReferenceStepS);
  std::vector<StateVector> ends;
  RunCycle(s, &rk, &ends, nullptr);
  return cache.emplace(s.name, std::move(ends)).first->second;
}

// Segments in which the reference valve is on its seat and the actuator still at both ends.
std::vector<bool> RestingSegments(const std::vector<StateVector>& ref) {
  std::vector<bool> rest(kPeriods);
  for (int k = 0; k < kPeriods; ++k) {
    auto still = [](const StateVector& x) {
      return x[kYv] <= 0.0 && std::abs(x[kVa]) < 1e-3 && std::abs(x[kVv]) < 1e-3;
    };
    rest[k] = still(ref[k]) && still(ref[k + 1]);
  }
  return rest;
}

using Factory = std::function<std::unique_ptr<PlantIntegrator>(const ActuatorPlant&)>;

struct Variant {
  std::string name;
  Factory make;
  bool every_scenario;  // false: the cycle scenario only
};

std::vector<Variant> Variants() {
  std::vector<Variant> v;
  v.push_back({"rk4_10us",
               [](const ActuatorPlant& p) -> std::unique_ptr<PlantIntegrator> {
                 return std::make_unique<Rk4Integrator>(p, 10e-6);
               },
               true});
  v.push_back({"rk4_0.5us",
               [](const ActuatorPlant& p) -> std::unique_ptr<PlantIntegrator> {
                 return std::make_unique<Rk4Integrator>(p, 0.5e-6);
               },
               true});
  v.push_back({"fast",
               [](const ActuatorPlant& p) { return MakePlantIntegrator(p, IntegratorSettings{}); },
               true});
  auto cvode = [&v](const std::string& name, const CvodeOptions& o, bool every_scenario) {
    v.push_back({"cvode_" + name,
                 [o](const ActuatorPlant& p) -> std::unique_ptr<PlantIntegrator> {
                   return std::make_unique<CvodeIntegrator>(p, o);
                 },
                 every_scenario});
  };
  // States (23, or 10 + quadratures) x Jacobian (Jet, difference quotients) x restart.
  for (const bool quad : {false, true}) {
    for (const CvodeJacobian jac : {CvodeJacobian::kJet, CvodeJacobian::kDifferenceQuotient}) {
      for (const CvodeRestart restart : {CvodeRestart::kReInit, CvodeRestart::kStopTime}) {
        CvodeOptions o;
        o.energy_as_quadratures = quad;
        o.jacobian = jac;
        o.restart = restart;
        cvode(std::string(quad ? "n10q" : "n23") + (jac == CvodeJacobian::kJet ? "_jet" : "_dq") +
                  (restart == CvodeRestart::kReInit ? "_reinit" : "_stoptime"),
              o, quad && jac == CvodeJacobian::kJet);
      }
    }
  }
  // Variations of the 10-state Jet form.
  CvodeOptions base;
  base.energy_as_quadratures = true;
  CvodeOptions o = base;
  o.seed_step_on_reinit = true;
  cvode("n10q_jet_reinit_seeded", o, false);
  base.restart = CvodeRestart::kStopTime;
  o = base;
  o.locate_kinks = true;
  cvode("n10q_jet_stoptime_roots", o, true);
  o = base;
  o.max_newton_iterations = 10;
  cvode("n10q_jet_stoptime_newton10", o, true);
  o = base;
  o.setup_every_steps = 1;
  o.jacobian_every_steps = 1;
  cvode("n10q_jet_stoptime_freshjac", o, false);
  o = base;
  o.max_order = 2;
  cvode("n10q_jet_stoptime_maxord2", o, false);
  for (const char* scale : {"0.3", "0.1"}) {
    o = base;
    o.tolerance_scale = std::stod(scale);
    cvode(std::string("n10q_jet_stoptime_tol") + scale, o, false);
  }
  return v;
}

void BM_Cycle(benchmark::State& state, const Scenario& s, const Variant& variant) {
  const ActuatorPlant& plant = Plant(s.stiff);
  const std::vector<StateVector>& ref = Reference(s);
  std::unique_ptr<PlantIntegrator> integrator = variant.make(plant);

  // Accuracy and work of one cycle.
  std::vector<StateVector> ends;
  if (!RunCycle(s, integrator.get(), &ends, nullptr)) {
    state.SkipWithError("diverged");
    return;
  }
  double dya = 0.0, dyv = 0.0;
  for (int k = 0; k <= kPeriods; ++k) {
    dya = std::max(dya, std::abs(ends[k][kYa] - ref[k][kYa]));
    dyv = std::max(dyv, std::abs(ends[k][kYv] - ref[k][kYv]));
  }
  const double pump_ref = ref.back()[kEPump] - ref.front()[kEPump];
  const double pump = ends.back()[kEPump] - ends.front()[kEPump];
  const IntegratorStats work = integrator->stats();
  CvodeCounters cv;
  auto* cvode = dynamic_cast<CvodeIntegrator*>(integrator.get());
  if (cvode != nullptr) cv = cvode->counters();

  // Steps in the resting and the moving segments, and CVODE's orders (a run step by step).
  integrator->Reset();
  std::vector<long> steps_per_segment;
  RunCycle(s, integrator.get(), nullptr, &steps_per_segment);
  const std::vector<bool> rest = RestingSegments(ref);
  double rest_steps = 0.0, moving_steps = 0.0, rest_segments = 0.0;
  for (int k = 0; k < kPeriods; ++k) {
    (rest[k] ? rest_steps : moving_steps) += static_cast<double>(steps_per_segment[k]);
    rest_segments += rest[k] ? 1.0 : 0.0;
  }
  CvodeCounters cv_step;
  if (cvode != nullptr) cv_step = cvode->counters();

  for (auto _ : state) {
    integrator->Reset();
    if (!RunCycle(s, integrator.get(), nullptr, nullptr)) state.SkipWithError("diverged");
  }

  state.counters["dya_um"] = dya * 1e6;
  state.counters["dyv_um"] = dyv * 1e6;
  state.counters["pump_err_pct"] = 100.0 * (pump - pump_ref) / pump_ref;
  state.counters["balance_pct"] =
      100.0 * ComputeEnergyBalance(plant, ends.front(), ends.back()).relative_residual;
  state.counters["steps"] = static_cast<double>(work.steps);
  state.counters["rejected"] = static_cast<double>(work.rejected_steps);
  state.counters["f_evals"] = static_cast<double>(work.derivative_calls);
  state.counters["jacobians"] = static_cast<double>(work.jacobians);
  state.counters["lu"] = static_cast<double>(work.factorizations);
  state.counters["rest_segs"] = rest_segments;
  state.counters["steps_rest"] = rest_steps;
  state.counters["steps_moving"] = moving_steps;
  if (cvode != nullptr) {
    state.counters["f_dq"] = static_cast<double>(cv.jacobian_rhs_evals);
    state.counters["f_quad"] = static_cast<double>(cv.quadrature_rhs_evals);
    state.counters["err_fails"] = static_cast<double>(cv.error_test_fails);
    state.counters["newton_fails"] = static_cast<double>(cv.newton_fails);
    state.counters["newton_iters"] = static_cast<double>(cv.newton_iterations);
    state.counters["reinits"] = static_cast<double>(cv.reinits);
    state.counters["roots"] = static_cast<double>(cv.roots);
    state.counters["mean_order"] = cv_step.steps > 0 ? static_cast<double>(cv_step.order_sum) /
                                                           static_cast<double>(cv_step.steps)
                                                     : 0.0;
    state.counters["order1_pct"] = cv_step.steps > 0
                                       ? 100.0 * static_cast<double>(cv_step.order_one_steps) /
                                             static_cast<double>(cv_step.steps)
                                       : 0.0;
  }
}

// Unit costs along the cycle: the derivative and the Jet Jacobian at the reference's
// segment-end states with the cycle's inputs, in turn (mean over the cycle's states).
void BM_DerivativeAlongCycle(benchmark::State& state) {
  const Scenario& s = kScenarios[0];
  const ActuatorPlant& plant = Plant(s.stiff);
  const std::vector<StateVector>& ref = Reference(s);
  StateVector d;
  int k = 0;
  for (auto _ : state) {
    const PlantInput u = SegmentInput(s, k);
    plant.Derivative(u.t0_s, ref[k], u, &d);
    benchmark::DoNotOptimize(d.data());
    k = k + 1 == kPeriods ? 0 : k + 1;
  }
}
BENCHMARK(BM_DerivativeAlongCycle);

// The Jacobian by ceres::Jet with N derivative directions: 10 (CvodeIntegrator, columns
// y_a .. spool_v) or 7 (the Rosenbrock's stiff states).
template <int N>
void BM_JetJacobianAlongCycle(benchmark::State& state) {
  const Scenario& s = kScenarios[0];
  const ActuatorPlant& plant = Plant(s.stiff);
  const std::vector<StateVector>& ref = Reference(s);
  using Jet = ceres::Jet<double, N>;
  StateVectorT<Jet> xj, dj;
  int k = 0;
  for (auto _ : state) {
    const PlantInput u = SegmentInput(s, k);
    for (int i = 0; i < kStateSize; ++i) xj[i] = Jet(ref[k][i]);
    for (int i = 0; i < N; ++i) {
      xj[N == 10 ? i : RosenbrockIntegrator::kImplicitStates[i]].v[i] = 1.0;
    }
    plant.Derivative(u.t0_s, xj, u, &dj);
    benchmark::DoNotOptimize(dj.data());
    k = k + 1 == kPeriods ? 0 : k + 1;
  }
}
BENCHMARK(BM_JetJacobianAlongCycle<10>);
BENCHMARK(BM_JetJacobianAlongCycle<7>);

const bool kRegistered = [] {
  static const std::vector<Variant> variants = Variants();
  for (const Scenario& s : kScenarios) {
    for (const Variant& v : variants) {
      if (!v.every_scenario && std::string(s.name) != "cycle") continue;
      benchmark::RegisterBenchmark(("BM_Cycle/" + std::string(s.name) + "/" + v.name).c_str(),
                                   [&s, &v](benchmark::State& st) { BM_Cycle(st, s, v); })
          ->Unit(benchmark::kMillisecond);
    }
  }
  return true;
}();

}  // namespace
}  // namespace digihyd

BENCHMARK_MAIN();
