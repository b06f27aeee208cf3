#include "mbdc/delay_compensation.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

// One cycle at 900 rpm sampled every 0.1 ms: target = exhaust profile, measured = the target
// delayed by `open_lag` on the rise and `close_lag` on the fall (blended in the dwell).
struct Cycle {
  std::vector<double> t, target, measured;
};

Cycle MakeCycle(double open_lag_s, double close_lag_s) {
  const LiftProfile profile = LiftProfile::Polynomial(PolynomialProfileParams{});
  const double rate = 5400.0;
  Cycle c;
  for (double t = 0.0; t < 720.0 / rate; t += 1e-4) {
    const double theta = t * rate;
    c.t.push_back(t);
    c.target.push_back(profile.LiftM(theta));
    const double lag = theta < 240.0 ? open_lag_s : close_lag_s;
    c.measured.push_back(profile.LiftM(theta - lag * rate));
  }
  return c;
}

TEST(MeasureFlankLagsTest, RecoversAKnownDelayOnEachFlank) {
  const Cycle c = MakeCycle(1.3e-3, -0.4e-3);
  const FlankLags lags = MeasureFlankLags(c.t, c.target, c.measured, 0.5);
  ASSERT_TRUE(lags.opening_valid);
  ASSERT_TRUE(lags.closing_valid);
  // Linear interpolation on a 0.1 ms grid near the flank's inflection point: ~1e-7 s.
  EXPECT_NEAR(lags.opening_lag_s, 1.3e-3, 2e-6);
  EXPECT_NEAR(lags.closing_lag_s, -0.4e-3, 2e-6);
}

TEST(MeasureFlankLagsTest, NoEventMeansNoValidFlank) {
  Cycle c = MakeCycle(0.0, 0.0);
  std::fill(c.measured.begin(), c.measured.end(), 0.0);  // the actuator never moved
  const FlankLags lags = MeasureFlankLags(c.t, c.target, c.measured, 0.5);
  EXPECT_FALSE(lags.opening_valid);
  EXPECT_FALSE(lags.closing_valid);
}

TEST(MeasureFlankLagsTest, StreamingMeterAgreesWithTheArrayHelper) {
  const Cycle c = MakeCycle(0.7e-3, 1.1e-3);
  FlankLagMeter meter(0.017, 0.3);
  for (std::size_t i = 0; i < c.t.size(); ++i) meter.Add(c.t[i], c.target[i], c.measured[i]);
  const FlankLags a = meter.Lags();
  const FlankLags b = MeasureFlankLags(c.t, c.target, c.measured, 0.3);
  EXPECT_DOUBLE_EQ(a.opening_lag_s, b.opening_lag_s);
  EXPECT_DOUBLE_EQ(a.closing_lag_s, b.closing_lag_s);
  EXPECT_NEAR(a.closing_lag_s, 1.1e-3, 2e-6);
}

TEST(MeasureFlankLagsTest, RejectsBadInput) {
  const std::vector<double> t{0, 1, 2}, y{0, 1, 0}, m{0, 1};
  EXPECT_THROW(MeasureFlankLags(t, y, m, 0.5), InputError);
  EXPECT_THROW(MeasureFlankLags(t, y, y, 1.0), InputError);
}

// Synthetic loop: the actuator lags the reference by a fixed delay, so the measured lag of a
// cycle is delay - advance. The outer loop must converge to the delay within the deadband.
TEST(DelayCompensationTest, ConvergesOnASyntheticLag) {
  const double open_delay = 1.6e-3, close_delay = 0.9e-3;
  DelayCompensationParams p;
  p.gain = 0.6;
  p.deadband_s = 0.02e-3;
  DelayCompensation dc(p);
  bool moved_first = false;
  for (int cycle = 0; cycle < 40; ++cycle) {
    const Cycle c = MakeCycle(open_delay - dc.OpenAdvanceS(), close_delay - dc.CloseAdvanceS());
    const bool moved = dc.Update(MeasureFlankLags(c.t, c.target, c.measured, 0.5));
    if (cycle == 0) moved_first = moved;
  }
  EXPECT_TRUE(moved_first);
  EXPECT_FALSE(dc.AdvanceMoved());
  EXPECT_NEAR(dc.OpenAdvanceS(), open_delay, p.deadband_s + 2e-6);
  EXPECT_NEAR(dc.CloseAdvanceS(), close_delay, p.deadband_s + 2e-6);
}

TEST(DelayCompensationTest, DeadbandClampAndAdaptSwitch) {
  DelayCompensationParams p;
  p.open_s = 1e-3;
  p.close_s = 1e-3;
  p.gain = 1.0;
  p.deadband_s = 0.1e-3;
  p.max_s = 2e-3;
  DelayCompensation dc(p);
  FlankLags lags{true, true, 0.05e-3, -0.05e-3};  // inside the deadband
  EXPECT_FALSE(dc.Update(lags));
  EXPECT_DOUBLE_EQ(dc.OpenAdvanceS(), 1e-3);
  lags = {true, true, 5e-3, -5e-3};  // way out: clamp to [0, max]
  EXPECT_TRUE(dc.Update(lags));
  EXPECT_DOUBLE_EQ(dc.OpenAdvanceS(), 2e-3);
  EXPECT_DOUBLE_EQ(dc.CloseAdvanceS(), 0.0);
  lags = {false, true, 0.0, 0.5e-3};  // invalid opening flank: unchanged
  dc.Update(lags);
  EXPECT_DOUBLE_EQ(dc.OpenAdvanceS(), 2e-3);
  EXPECT_DOUBLE_EQ(dc.CloseAdvanceS(), 0.5e-3);
  dc.Reset();
  EXPECT_DOUBLE_EQ(dc.CloseAdvanceS(), 1e-3);

  p.adapt = false;
  DelayCompensation fixed(p);
  EXPECT_FALSE(fixed.Update({true, true, 1e-3, 1e-3}));
  EXPECT_DOUBLE_EQ(fixed.OpenAdvanceS(), 1e-3);
}

TEST(DelayCompensationTest, MovedFlagUsesTheTolerance) {
  DelayCompensationParams p;
  p.gain = 1.0;
  p.deadband_s = 0.0;
  p.tolerance_s = 0.1e-3;
  DelayCompensation dc(p);
  EXPECT_FALSE(dc.Update({true, true, 0.05e-3, 0.0}));  // moved, but less than the tolerance
  EXPECT_DOUBLE_EQ(dc.OpenAdvanceS(), 0.05e-3);
  EXPECT_TRUE(dc.Update({true, true, 0.2e-3, 0.0}));
}

TEST(DelayCompensationTest, RejectsBadParams) {
  auto with = [](auto f) {
    DelayCompensationParams p;
    f(p);
    return p;
  };
  EXPECT_THROW(DelayCompensation(with([](auto& p) { p.gain = 0.0; })), InputError);
  EXPECT_THROW(DelayCompensation(with([](auto& p) { p.gain = 2.0; })), InputError);
  EXPECT_THROW(DelayCompensation(with([](auto& p) { p.deadband_s = -1e-3; })), InputError);
  EXPECT_THROW(DelayCompensation(with([](auto& p) { p.lift_fraction = 1.0; })), InputError);
  EXPECT_THROW(DelayCompensation(with([](auto& p) { p.open_s = 6e-3; })), InputError);
  EXPECT_THROW(DelayCompensation(with([](auto& p) { p.close_s = -1e-3; })), InputError);
}

}  // namespace
}  // namespace digihyd
