#include "valvebank/valve_switching.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

namespace digihyd {
namespace {

SwitchingLaw<double> Law(bool smooth) { return {{0.4e-3, 0.6e-3, 0.5e-3, 0.5e-3}, smooth}; }

TEST(ValveSwitchingTest, EdgeTakesEffectAfterItsDelayAndRampsAFullStrokePerTransition) {
  SwitchingState<double> s;
  const SwitchingLaw<double> law = Law(false);
  EXPECT_TRUE(SwitchingCommand(true, 1e-3, law, &s));
  EXPECT_FALSE(SwitchingCommand(true, 1.1e-3, law, &s));    // no edge
  EXPECT_DOUBLE_EQ(SwitchingOpening(s, 1.3e-3, law), 0.0);  // within the delay
  double rate = 0.0;
  EXPECT_NEAR(SwitchingOpening(s, 1.7e-3, law, &rate), 0.5, 1e-12);
  EXPECT_NEAR(rate, 1.0 / 0.6e-3, 1e-6);
  EXPECT_DOUBLE_EQ(SwitchingOpening(s, 2.1e-3, law), 1.0);
  // Reversed mid-stroke: the opening keeps rising for the closing delay, then falls from there.
  SwitchingState<double> r;
  SwitchingCommand(true, 0.0, law, &r);
  SwitchingCommand(false, 0.45e-3, law, &r);  // x = 1/12 now; force reverses at 0.95 ms
  EXPECT_NEAR(SwitchingOpening(r, 0.95e-3, law), 0.55 / 0.6, 1e-9);
  EXPECT_NEAR(SwitchingOpening(r, 1.15e-3, law), 0.55 / 0.6 - 0.2 / 0.5, 1e-9);
  // A pulse shorter than the delay is cancelled.
  SwitchingState<double> c;
  SwitchingCommand(true, 0.0, law, &c);
  SwitchingCommand(false, 0.2e-3, law, &c);
  EXPECT_DOUBLE_EQ(SwitchingOpening(c, 1.0e-3, law), 0.0);
}

TEST(ValveSwitchingTest, SmoothRampIsThe345PolynomialWithZeroRateAtBothEnds) {
  double rate = 1.0;
  EXPECT_NEAR(SwitchingMotion(true, 0.0, 0.0, 0.3e-3, 0.6e-3, true, &rate), 0.5, 1e-12);
  EXPECT_NEAR(rate, 1.875 / 0.6e-3, 1e-6);  // s'(1/2) = 30/16
  SwitchingMotion(true, 0.0, 0.0, 1e-9, 0.6e-3, true, &rate);
  EXPECT_NEAR(rate, 0.0, 1e-6);
}

// Jets of the times: d x / d(delay_on) is minus the ramp rate, d x / d(transition_on) is
// -(t - t0)/transition^2 on a linear full stroke.
TEST(ValveSwitchingTest, JetsOfTheTimesGiveTheDerivativesOfTheOpening) {
  using J = ceres::Jet<double, 2>;
  const SwitchingLaw<J> law{{J(0.4e-3, 0), J(0.6e-3, 1), J(0.5e-3), J(0.5e-3)}, false};
  SwitchingState<J> s;
  SwitchingRest<J>(false, &s);
  SwitchingCommand(true, 1e-3, law, &s);
  const J x = SwitchingOpening(s, J(1.7e-3), law);
  EXPECT_NEAR(x.a, 0.5, 1e-12);
  EXPECT_NEAR(x.v[0], -1.0 / 0.6e-3, 1e-6);
  EXPECT_NEAR(x.v[1], -0.3e-3 / (0.6e-3 * 0.6e-3), 1e-6);
}

}  // namespace
}  // namespace digihyd
