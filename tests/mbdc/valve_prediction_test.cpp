#include "mbdc/valve_prediction.h"

#include <random>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

// Reference: the midpoint rule over a fine grid of the valve's own Opening(t).
double NumericMean(const OnOffValve& v, const OnOffValveState& s, double a, double b) {
  const int n = 20000;
  double sum = 0.0;
  for (int i = 0; i < n; ++i) sum += v.Opening(a + (i + 0.5) * (b - a) / n, s);
  return sum / n;
}

void CheckRandomHistories(ValveRamp ramp, double tolerance) {
  OnOffValveParams p;
  p.ramp = ramp;
  p.delay_on_s = 0.5e-3;
  p.transition_on_s = 0.4e-3;
  p.delay_off_s = 0.3e-3;
  p.transition_off_s = 0.6e-3;
  const OnOffValve valve(p);
  std::mt19937 rng(ramp == ValveRamp::kLinear ? 1 : 2);
  std::uniform_real_distribution<double> gap(0.05e-3, 1.2e-3), win(0.05e-3, 1.5e-3),
      start(0.0, 1.0e-3);
  int moving = 0;
  for (int trial = 0; trial < 400; ++trial) {
    OnOffValveState s;
    double t = 0.0;
    const int edges = 1 + static_cast<int>(rng() % 5);
    for (int e = 0; e < edges; ++e) {
      t += gap(rng);
      valve.Command(!s.commanded_open, t, &s);  // reversals mid-delay and mid-stroke included
    }
    // Windows from the last command on (the controller predicts from now into the future).
    const double a = t + std::max(0.0, start(rng) - 0.3e-3);
    const double b = a + win(rng);
    const double mean = MeanOpening(valve, s, a, b);
    const double ref = NumericMean(valve, s, a, b);
    ASSERT_NEAR(mean, ref, tolerance) << "trial " << trial;
    moving += (ref > 0.01 && ref < 0.99);
  }
  EXPECT_GT(moving, 100);  // many windows see a valve in motion, not only rest states
}

TEST(ValvePredictionTest, LinearRampMeanIsExact) { CheckRandomHistories(ValveRamp::kLinear, 1e-6); }

TEST(ValvePredictionTest, SmoothRampMeanBySimpson) {
  CheckRandomHistories(ValveRamp::kSmooth, 1e-4);
}

TEST(ValvePredictionTest, KnownWindowsOfOneOpeningCommand) {
  const OnOffValve valve(OnOffValveParams{});  // 0.5 ms delay + 0.5 ms linear transition
  OnOffValveState s;
  valve.Command(true, 0.0, &s);
  EXPECT_DOUBLE_EQ(MeanOpening(valve, s, 0.0, 0.5e-3), 0.0);       // in the delay
  EXPECT_NEAR(MeanOpening(valve, s, 0.5e-3, 1.0e-3), 0.5, 1e-12);  // the ramp
  EXPECT_NEAR(MeanOpening(valve, s, 0.6e-3, 0.8e-3), 0.4, 1e-12);
  EXPECT_DOUBLE_EQ(MeanOpening(valve, s, 1.0e-3, 2.0e-3), 1.0);
  // A pulse shorter than the delay is cancelled: the valve never moves.
  valve.Command(false, 0.2e-3, &s);
  EXPECT_DOUBLE_EQ(MeanOpening(valve, s, 0.2e-3, 3e-3), 0.0);
}

TEST(ValvePredictionTest, FaultsOverrideTheOpening) {
  const OnOffValve valve(OnOffValveParams{});
  OnOffValveState s;
  valve.Command(true, 0.0, &s);
  valve.SetFault(ValveFault::kStuckClosed, 1.0, 0.0, &s);
  EXPECT_EQ(MeanOpening(valve, s, 1e-3, 2e-3), 0.0);
  valve.SetFault(ValveFault::kStuckOpen, 1.0, 0.0, &s);
  EXPECT_EQ(MeanOpening(valve, s, 0.0, 0.2e-3), 1.0);
  valve.SetFault(ValveFault::kDegraded, 0.5, 0.0, &s);
  EXPECT_DOUBLE_EQ(MeanOpening(valve, s, 1e-3, 2e-3), 1.0);
  EXPECT_DOUBLE_EQ(MeanConductance(valve, s, 1e-3, 2e-3), 0.5 * valve.NominalFlowCoefficient());
}

}  // namespace
}  // namespace digihyd
