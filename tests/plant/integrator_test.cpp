#include "plant/integrator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "core/config.h"

namespace digihyd {
namespace {

CylinderPressureTable NoLoad() { return CylinderPressureTable::NoLoad(0.3e6); }

// Step response of the spool, x'' = w^2 (u - x) - 2 d w x', x(0) = x'(0) = 0 (underdamped).
double SpoolStepResponse(double u, double w, double d, double t) {
  const double wd = w * std::sqrt(1.0 - d * d);
  return u * (1.0 - std::exp(-d * w * t) * (std::cos(wd * t) + d * w / wd * std::sin(wd * t)));
}

TEST(Rk4IntegratorTest, FourthOrderOnTheSpoolDynamics) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  const double w = 2.0 * units::kPi * 200.0, d = 0.5;
  PlantInput u;
  u.spool_demand = 0.4;  // unsaturated (overshoot 16 %)
  auto error_at = [&](double h) {
    Rk4Integrator rk(plant, h);
    StateVector x = plant.EquilibriumState();
    EXPECT_TRUE(rk.Advance(0.0, 2e-3, u, &x).ok());
    return std::abs(x[kSpoolX] - SpoolStepResponse(0.4, w, d, 2e-3));
  };
  const double e1 = error_at(40e-6), e2 = error_at(20e-6);
  EXPECT_LT(e1, 1e-5);
  EXPECT_NEAR(std::log2(e1 / e2), 4.0, 0.3);
}

TEST(Rk4IntegratorTest, AdvanceTakesEqualStepsToTheEnd) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  Rk4Integrator rk(plant, 10e-6);
  PlantInput u;
  u.spool_demand = 0.7;
  StateVector a = plant.EquilibriumState(), b = a;
  const IntegrationReport r = rk.Advance(0.0, 0.2e-3, u, &a);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r.t_s, 0.2e-3);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(rk.Step(i * 10e-6, 10e-6, u, &b).ok());
  EXPECT_LT((a - b).norm(), 1e-9 * b.norm());
  // A span that is not a multiple of the step: equal shorter steps, same end time.
  StateVector c = plant.EquilibriumState();
  EXPECT_DOUBLE_EQ(rk.Advance(0.0, 0.105e-3, u, &c).t_s, 0.105e-3);
}

TEST(Rk4IntegratorTest, PressuresAreClampedToTheFloor) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  Rk4Integrator rk(plant, 10e-6);
  StateVector x = plant.EquilibriumState();
  x[kPa] = 0.0;  // below the vapour floor
  x[kPtank] = -5e3;
  PlantInput u;
  u.spool_demand = -1.0;
  ASSERT_TRUE(rk.Step(0.0, 10e-6, u, &x).ok());
  EXPECT_GE(x[kPa], plant.FloorPressurePa());
  EXPECT_GE(x[kPtank], plant.FloorPressurePa());
}

TEST(Rk4IntegratorTest, ReportsNonFiniteState) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  Rk4Integrator rk(plant, 10e-6);
  StateVector x = plant.EquilibriumState();
  x[kVv] = std::numeric_limits<double>::quiet_NaN();
  const StateVector before = x;
  const IntegrationReport r = rk.Step(1e-3, 10e-6, PlantInput{}, &x);
  EXPECT_EQ(r.status, IntegrationStatus::kNonFinite);
  EXPECT_NEAR(r.t_s, 1e-3 + 10e-6, 1e-15);
  EXPECT_GE(r.state_index, 0);
  EXPECT_TRUE(std::isnan(x[kVv]));  // x keeps the state from before the step
  EXPECT_EQ(x[kYa], before[kYa]);
  const std::string msg = DescribeDivergence(r, 5.454, 50e6);
  EXPECT_NE(msg.find("not finite"), std::string::npos) << msg;
  EXPECT_NE(msg.find("crank angle 5.454 deg"), std::string::npos) << msg;
}

TEST(Rk4IntegratorTest, ReportsOverPressure) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  Rk4Integrator rk(plant, 10e-6);
  StateVector x = plant.EquilibriumState();
  x[kPa] = 60e6;  // above 2 x 25 MPa
  const StateVector before = x;
  const IntegrationReport r = rk.Advance(0.0, 1e-3, PlantInput{}, &x);
  EXPECT_EQ(r.status, IntegrationStatus::kOverPressure);
  EXPECT_EQ(r.state_index, kPa);
  EXPECT_GT(r.value, 50e6);
  EXPECT_NEAR(r.t_s, 10e-6, 1e-15);
  EXPECT_EQ(x, before);
  const std::string msg = DescribeDivergence(r, 0.054, 2.0 * plant.HighestSupplyPressurePa());
  EXPECT_NE(msg.find("p_a_pa"), std::string::npos) << msg;
  EXPECT_NE(msg.find("twice the supply pressure"), std::string::npos) << msg;
}

TEST(Rk4IntegratorTest, ContactSubstepsResolveTheImpact) {
  // The valve train slams onto its seat at several m/s. The progressive-damping ramp (3.3 um)
  // passes in ~1 us; refining the steps in which a contact starts keeps the 10 us result close to a
  // 0.5 us reference, much closer than plain RK4 at 10 us.
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  // Both positions every 0.1 ms through the landing, the rebound and the rest on the seat.
  auto landing = [&](double h, int substeps, StateVector* end) {
    Rk4Integrator rk(plant, h, substeps);
    StateVector x = plant.EquilibriumState();
    PlantInput u;
    u.spool_demand = 1.0;
    EXPECT_TRUE(rk.Advance(0.0, 3e-3, u, &x).ok());
    u.spool_demand = -1.0;
    std::vector<double> samples;
    // It lands at ~6 m/s near 11 ms; the stiff, critically damped seat throws it back once by
    // ~0.3 mm (restitution ~0.1) and it rests again from ~14 ms.
    for (int k = 0; k < 130; ++k) {
      const double t = 3e-3 + k * 0.1e-3;
      EXPECT_TRUE(rk.Advance(t, t + 0.1e-3, u, &x).ok());
      samples.push_back(x[kYa]);
      samples.push_back(x[kYv]);
    }
    *end = x;
    return samples;
  };
  StateVector ref_end, end;
  const std::vector<double> ref = landing(0.5e-6, 1, &ref_end);
  ASSERT_LT(ref_end[kYv], 1e-4);  // it has landed
  auto max_error = [&](const std::vector<double>& s) {
    double e = 0.0;
    for (std::size_t i = 0; i < s.size(); ++i) e = std::max(e, std::abs(s[i] - ref[i]));
    return e;
  };
  const double err_fine = max_error(landing(10e-6, kDefaultContactSubsteps, &end));
  // At rest again the refined run sits where the reference does.
  EXPECT_LT(std::abs(end[kYa] - ref_end[kYa]) + std::abs(end[kYv] - ref_end[kYv]), 1e-6);
  const double err_plain = max_error(landing(10e-6, 1, &end));
  std::printf(
      "[ measured ] landing vs 0.5 us: max position error %.3f um with contact sub-steps, "
      "%.3f um without\n",
      err_fine * 1e6, err_plain * 1e6);
  // Through the landing and the rebound: within the plant's 10 um lift accuracy, and several
  // times closer than plain RK4 at 10 us.
  EXPECT_LT(err_fine, 10e-6);
  EXPECT_LT(5.0 * err_fine, err_plain);
  // The detector: a step across first contact is a transition, resting on the seat is not.
  StateVector a = plant.EquilibriumState(), b = a;
  EXPECT_FALSE(plant.ContactTransition(a, b));
  a[kYv] = 1e-6;
  b[kYv] = -5e-6;
  EXPECT_TRUE(plant.ContactTransition(a, b));
}

TEST(Rk4IntegratorTest, RejectsBadStep) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  EXPECT_THROW(Rk4Integrator(plant, 0.0), InputError);
  EXPECT_THROW(Rk4Integrator(plant, std::numeric_limits<double>::quiet_NaN()), InputError);
  EXPECT_THROW(Rk4Integrator(plant, 10e-6, 0), InputError);
}

}  // namespace
}  // namespace digihyd
