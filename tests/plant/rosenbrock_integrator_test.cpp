#include "plant/rosenbrock_integrator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "core/allocation_counter.h"
#include "core/config.h"
#include "core/cylinder_pressure.h"
#include "core/units.h"
#include "plant/integrator.h"

namespace digihyd {
namespace {

constexpr double kControlPeriodS = 0.2e-3;
constexpr double kCrankRate = 5400.0;  // 900 rpm
constexpr double kCycleS = 720.0 / kCrankRate;

// Samples at every control instant (the ends of the segments both integrators land on).
struct Recorder final : StepObserver {
  std::vector<double> t;
  std::vector<StateVector> x;
  // Seating: valve-train velocity where the first seat contact after a lift begins (the fast
  // integrator ends a step there; the reference is interpolated between its 10 us steps).
  double seating_velocity_m_s = std::nan("");
  bool lifted = false;
  double t_prev = 0.0;
  StateVector x_prev = StateVector::Zero();
  bool has_prev = false;
  void OnStep(double tt, const StateVector& xx) override {
    if (has_prev) {
      if (xx[kYv] > 1e-4) lifted = true;
      if (lifted && std::isnan(seating_velocity_m_s) && x_prev[kYv] > 0.0 && xx[kYv] <= 0.0) {
        const double f = x_prev[kYv] / (x_prev[kYv] - xx[kYv]);
        seating_velocity_m_s = std::abs(x_prev[kVv] + f * (xx[kVv] - x_prev[kVv]));
      }
    }
    t_prev = tt;
    x_prev = xx;
    has_prev = true;
  }
};

// Open loop over segments of one control period, the demand held over each (as the runner does).
template <typename DemandFn>
void RunOpenLoop(const ActuatorPlant& plant, PlantIntegrator* integrator, double t_end,
                 DemandFn demand, Recorder* rec) {
  StateVector x = plant.EquilibriumState();
  PlantInput u;
  u.crank_rate_deg_s = kCrankRate;
  const int periods = static_cast<int>(std::lround(t_end / kControlPeriodS));
  for (int k = 0; k < periods; ++k) {
    const double t = k * kControlPeriodS;
    u.t0_s = t;
    u.theta0_deg = kCrankRate * t;
    u.spool_demand = demand(t, x);
    const IntegrationReport r = integrator->Advance(t, t + kControlPeriodS, u, &x, rec);
    ASSERT_TRUE(r.ok()) << DescribeDivergence(r, kCrankRate * r.t_s,
                                              2.0 * plant.HighestSupplyPressurePa());
    rec->t.push_back(t + kControlPeriodS);
    rec->x.push_back(x);
  }
}

struct Comparison {
  double max_lift_error_m = 0.0;
  double pump_relative_error = 0.0;
};

Comparison Compare(const Recorder& fast, const Recorder& ref) {
  Comparison c;
  EXPECT_EQ(fast.x.size(), ref.x.size());
  for (std::size_t i = 0; i < std::min(fast.x.size(), ref.x.size()); ++i) {
    c.max_lift_error_m = std::max(c.max_lift_error_m, std::abs(fast.x[i][kYa] - ref.x[i][kYa]));
  }
  c.pump_relative_error = fast.x.back()[kEPump] / ref.x.back()[kEPump] - 1.0;
  return c;
}

ActuatorPlant LoadedPlant() {
  return ActuatorPlant(PlantParams{}, CylinderPressureTable::Generate({}, EngineGeometry{}));
}

// Step response of the spool, x'' = w^2 (u - x) - 2 d w x', x(0) = x'(0) = 0 (underdamped).
double SpoolStepResponse(double u, double w, double d, double t) {
  const double wd = w * std::sqrt(1.0 - d * d);
  return u * (1.0 - std::exp(-d * w * t) * (std::cos(wd * t) + d * w / wd * std::sin(wd * t)));
}

// At fixed steps (tolerances so loose that the step is always max_step) each method shows its
// order on the spool dynamics, which it integrates explicitly: 3 for ROS34PW2, 2 for ROS2.
TEST(RosenbrockIntegratorTest, OrderOfBothMethodsOnTheSpoolDynamics) {
  const ActuatorPlant plant(PlantParams{}, CylinderPressureTable::NoLoad(0.3e6));
  const double w = 2.0 * units::kPi * 200.0, d = 0.5;
  PlantInput u;
  u.spool_demand = 0.4;
  for (const auto& [method, order] :
       {std::pair{RosenbrockMethod::kRos34Pw2, 3.0}, std::pair{RosenbrockMethod::kRos2, 2.0}}) {
    auto error_at = [&](double h) {
      RosenbrockOptions o;
      o.method = method;
      o.max_step_s = h;
      o.initial_step_s = h;
      o.relative_tolerance = 0.1;
      o.position_tolerance_m = o.velocity_tolerance_m_s = o.pressure_tolerance_pa = 1e9;
      o.spool_tolerance = 1e9;
      RosenbrockIntegrator ros(plant, o);
      StateVector x = plant.EquilibriumState();
      EXPECT_TRUE(ros.Advance(0.0, 2e-3, u, &x, nullptr).ok());
      return std::abs(x[kSpoolX] - SpoolStepResponse(0.4, w, d, 2e-3));
    };
    const double e1 = error_at(20e-6), e2 = error_at(10e-6);
    std::printf("[ measured ] spool step, %s: error %.3g at 20 us, %.3g at 10 us\n",
                order == 3.0 ? "ROS34PW2" : "ROS2", e1, e2);
    EXPECT_NEAR(std::log2(e1 / e2), order, 0.3);
  }
}

// The valve at rest with chamber A vented: both bodies are held (friction stick, -1e4 1/s) and
// the tank node relaxes through its laminar return line at -7.8e4 1/s (Jacobian eigenvalues at
// this state). RK4 at 40 us (lambda h = -3.1) leaves its stability region there; the L-stable
// method holds the rest state with steps of the control period.
TEST(RosenbrockIntegratorTest, HoldsTheStiffRestStateWithLargeSteps) {
  const ActuatorPlant plant(PlantParams{}, CylinderPressureTable::NoLoad(0.3e6));
  PlantInput u;
  u.spool_demand = -0.1;  // A vented, as between events
  StateVector x0 = plant.EquilibriumState();
  x0[kYa] += 0.5e-6;  // a small disturbance of the rest state ...
  x0[kPtank] += 1e3;  // ... and of the tank node
  RosenbrockIntegrator ros(plant);
  StateVector x = x0;
  ASSERT_TRUE(ros.Advance(0.0, 20e-3, u, &x, nullptr).ok());
  EXPECT_LT(ros.stats().steps, 200u);  // 100 us steps on average or longer
  EXPECT_NEAR(x[kYa], plant.EquilibriumState()[kYa], 0.5e-6);
  EXPECT_NEAR(x[kVa], 0.0, 1e-6);
  EXPECT_NEAR(x[kPtank], plant.EquilibriumState()[kPtank], 1.0);

  // Negative control: RK4 at 40 us does not settle (the tank pressure rings between the vapour
  // floor and above the reservoir pressure instead of relaxing to it).
  Rk4Integrator rk(plant, 40e-6);
  StateVector y = x0;
  ASSERT_TRUE(rk.Advance(0.0, 20e-3, u, &y).ok());
  EXPECT_GT(std::abs(y[kPtank] - plant.EquilibriumState()[kPtank]), 1e3);
}

// One engine cycle open loop under the firing load: a fast opening, a flight with contact loss
// and cavitation, a hard closing and the seated phase. Reference: RK4 at 10 us; RK4 at 1 us
// as the converged solution.
TEST(RosenbrockIntegratorTest, MatchesTheReferenceOnAnOpenLoopCycle) {
  const ActuatorPlant plant = LoadedPlant();
  auto demand = [](double t, const StateVector&) {
    return t < 20e-3 ? -0.1 : t < 24e-3 ? 0.8 : t < 50e-3 ? 0.0 : t < 55e-3 ? -0.7 : -0.1;
  };
  Recorder fast, ref, exact;
  RosenbrockIntegrator ros(plant);
  Rk4Integrator rk(plant, 10e-6), rk_fine(plant, 1e-6);
  RunOpenLoop(plant, &ros, kCycleS, demand, &fast);
  RunOpenLoop(plant, &rk, kCycleS, demand, &ref);
  RunOpenLoop(plant, &rk_fine, kCycleS, demand, &exact);
  const Comparison c = Compare(fast, ref);
  const Comparison e = Compare(fast, exact);
  std::printf(
      "[ measured ] open-loop cycle: fast vs RK4 10 us: lift %.2f um, pump %+.4f %%; vs RK4 1 us: "
      "lift %.2f um; seating %.3f / %.3f / %.3f m/s (fast / RK4 10 us / 1 us); %llu steps (RK4 "
      "13334), %llu Jacobians\n",
      c.max_lift_error_m * 1e6, c.pump_relative_error * 100, e.max_lift_error_m * 1e6,
      fast.seating_velocity_m_s, ref.seating_velocity_m_s, exact.seating_velocity_m_s,
      static_cast<unsigned long long>(ros.stats().steps),
      static_cast<unsigned long long>(ros.stats().jacobians));
  EXPECT_LT(c.max_lift_error_m, 10e-6);
  EXPECT_LT(std::abs(c.pump_relative_error), 0.005);
  // Seating against the converged solution: at 1.6 m/s the seat contact (critically damped, 20 us)
  // takes a third of the impact speed away within one 10 us step, so interpolating the 10 us
  // reference's samples across the onset understates it (1.31 m/s); the fast method ends a step
  // at the onset.
  ASSERT_FALSE(std::isnan(exact.seating_velocity_m_s));
  EXPECT_NEAR(fast.seating_velocity_m_s, exact.seating_velocity_m_s, 0.02);
  const EnergyBalance b = ComputeEnergyBalance(plant, plant.EquilibriumState(), fast.x.back());
  EXPECT_LT(std::abs(b.relative_residual), 0.01);
  EXPECT_LT(ros.stats().steps, 13334u / 3);  // the point of the method
}

// The circuit variants through the same stiff Jacobian (4-way: p_B is a stiff state fed by the
// B edges; two-stage: the area blend at 5 mm): the fast method against the 10 us reference.
TEST(RosenbrockIntegratorTest, MatchesTheReferenceForTheFourWayAndTwoStageVariants) {
  PlantParams four;
  four.mode = PlantMode::kLumped;
  four.circuit.kind = CircuitKind::k4Way;
  four.circuit.return_spring = false;
  four.springs = SpringParams{0.0, 0.0};
  four.chamber_b.mode = ChamberBMode::kDynamic;
  four.geometry.area_b_m2 = 2.5e-4;
  four.chamber_b.line = PipeParams{0.010, 0.2, 1e-5};
  PlantParams two;
  two.circuit.two_stage.enabled = true;
  for (const PlantParams& params : {four, two}) {
    const ActuatorPlant plant(params, CylinderPressureTable::Generate({}, EngineGeometry{}));
    auto demand = [](double t, const StateVector&) {
      return t < 20e-3 ? -0.1 : t < 24e-3 ? 0.8 : t < 50e-3 ? 0.0 : t < 55e-3 ? -0.7 : -0.1;
    };
    Recorder fast, ref;
    RosenbrockIntegrator ros(plant);
    Rk4Integrator rk(plant, 10e-6);
    RunOpenLoop(plant, &ros, 80e-3, demand, &fast);
    RunOpenLoop(plant, &rk, 80e-3, demand, &ref);
    const Comparison c = Compare(fast, ref);
    double peak = 0.0;
    for (const StateVector& x : ref.x) peak = std::max(peak, x[kYa]);
    std::printf(
        "[ measured ] %s: fast vs RK4 10 us: lift %.2f um (peak %.2f mm), pump %+.4f %%, "
        "%llu steps\n",
        params.circuit.kind == CircuitKind::k4Way ? "4-way" : "two-stage", c.max_lift_error_m * 1e6,
        peak * 1e3, c.pump_relative_error * 100,
        static_cast<unsigned long long>(ros.stats().steps));
    EXPECT_GT(peak, 0.006);
    EXPECT_LT(c.max_lift_error_m, 10e-6);
    EXPECT_LT(std::abs(c.pump_relative_error), 0.005);
    const EnergyBalance b = ComputeEnergyBalance(plant, plant.EquilibriumState(), fast.x.back());
    EXPECT_LT(std::abs(b.relative_residual), 0.01);
  }
}

// A hard stop at full speed: the yoke lifts off the actuator and lands again.
TEST(RosenbrockIntegratorTest, MatchesTheReferenceThroughAHardStopContactLoss) {
  const ActuatorPlant plant(PlantParams{}, CylinderPressureTable::NoLoad(0.3e6));
  bool stopping = false;
  auto demand = [&stopping](double, const StateVector& x) {
    if (x[kYa] > 0.008) stopping = true;
    return stopping ? -1.0 : 1.0;
  };
  Recorder fast, ref;
  RosenbrockIntegrator ros(plant);
  Rk4Integrator rk(plant, 10e-6);
  RunOpenLoop(plant, &ros, 30e-3, demand, &fast);
  stopping = false;
  RunOpenLoop(plant, &rk, 30e-3, demand, &ref);
  double gap_fast = 0.0, gap_ref = 0.0;
  for (std::size_t i = 0; i < fast.x.size(); ++i) {
    gap_fast = std::max(gap_fast, fast.x[i][kYv] - fast.x[i][kYa]);
    gap_ref = std::max(gap_ref, ref.x[i][kYv] - ref.x[i][kYa]);
  }
  const Comparison c = Compare(fast, ref);
  std::printf(
      "[ measured ] hard stop: lift %.2f um from the reference; separation %.3f / %.3f mm\n",
      c.max_lift_error_m * 1e6, gap_fast * 1e3, gap_ref * 1e3);
  EXPECT_GT(gap_ref, 1e-3);  // the contact is really lost
  EXPECT_LT(c.max_lift_error_m, 10e-6);
  EXPECT_NEAR(gap_fast, gap_ref, 10e-6);
  EXPECT_LT(std::abs(c.pump_relative_error), 0.005);
}

TEST(RosenbrockIntegratorTest, LandsOnTheSegmentEndAndAllocatesNothing) {
  const ActuatorPlant plant = LoadedPlant();
  RosenbrockIntegrator ros(plant);
  PlantInput u;
  u.spool_demand = 0.5;
  StateVector x = plant.EquilibriumState();
  Recorder rec;
  ASSERT_TRUE(ros.Advance(0.0, 1e-3, u, &x, &rec).ok());  // warm up (first Jacobian)
  allocation_count::Window window;
  const IntegrationReport r = ros.Advance(1e-3, 1.137e-3, u, &x, nullptr);
  EXPECT_EQ(window.Stop(), 0);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r.t_s, 1.137e-3);
  EXPECT_DOUBLE_EQ(rec.t_prev, 1e-3);  // the observer saw the last step end on the segment end
}

TEST(RosenbrockIntegratorTest, RejectsBadOptions) {
  const ActuatorPlant plant = LoadedPlant();
  std::string why;
  RosenbrockOptions o;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.max_step_s = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THROW(RosenbrockIntegrator(plant, o), InputError);
  o = {};
  o.relative_tolerance = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.pressure_tolerance_pa = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("tolerance"), std::string::npos);
}

}  // namespace
}  // namespace digihyd
