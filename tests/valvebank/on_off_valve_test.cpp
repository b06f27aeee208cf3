#include "valvebank/on_off_valve.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "core/config.h"
#include "core/units.h"

namespace digihyd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Asymmetric times so that on/off mix-ups show.
OnOffValveParams AsymmetricParams() {
  OnOffValveParams p;
  p.rating_m3s = units::Lpm(5.0);
  p.rating_dp_pa = units::MPa(0.5);
  p.delay_on_s = 0.3e-3;
  p.transition_on_s = 1.0e-3;
  p.delay_off_s = 0.2e-3;
  p.transition_off_s = 0.8e-3;
  return p;
}

TEST(OnOffValveTest, FlowCoefficientFromRating) {
  OnOffValveParams p;
  p.rating_m3s = units::Lpm(3.1);
  p.rating_dp_pa = units::MPa(0.5);
  const OnOffValve v(p);
  EXPECT_NEAR(v.NominalFlowCoefficient(), 3.1e-3 / 60.0 / std::sqrt(0.5e6), 1e-15);
  // At the rated pressure drop the (turbulent) flow is the rating.
  EXPECT_NEAR(v.NominalFlowCoefficient() * std::sqrt(p.rating_dp_pa), p.rating_m3s, 1e-15);
}

TEST(OnOffValveTest, OpeningHoldsForTheDelayThenRampsOverTheTransition) {
  const OnOffValve v(AsymmetricParams());
  OnOffValveState s;
  const double t0 = 0.01;
  ASSERT_TRUE(v.Command(true, t0, &s));
  EXPECT_DOUBLE_EQ(v.Opening(t0, s), 0.0);
  EXPECT_DOUBLE_EQ(v.Opening(t0 + 0.299e-3, s), 0.0);  // still in the delay
  EXPECT_DOUBLE_EQ(v.OpeningRate(t0 + 0.1e-3, s), 0.0);
  EXPECT_NEAR(v.Opening(t0 + 0.3e-3 + 0.25e-3, s), 0.25, 1e-9);
  EXPECT_NEAR(v.Opening(t0 + 0.3e-3 + 0.5e-3, s), 0.5, 1e-9);
  EXPECT_NEAR(v.OpeningRate(t0 + 0.5e-3, s), 1.0 / 1.0e-3, 1e-6);
  EXPECT_DOUBLE_EQ(v.Opening(t0 + 1.3e-3, s), 1.0);  // delay + full transition
  EXPECT_DOUBLE_EQ(v.Opening(t0 + 5e-3, s), 1.0);
  EXPECT_DOUBLE_EQ(v.OpeningRate(t0 + 2e-3, s), 0.0);

  const double t1 = 0.02;
  ASSERT_TRUE(v.Command(false, t1, &s));
  EXPECT_DOUBLE_EQ(v.Opening(t1 + 0.19e-3, s), 1.0);
  EXPECT_NEAR(v.Opening(t1 + 0.2e-3 + 0.2e-3, s), 0.75, 1e-9);  // 0.2 ms of 0.8 ms stroke
  EXPECT_NEAR(v.OpeningRate(t1 + 0.5e-3, s), -1.0 / 0.8e-3, 1e-6);
  EXPECT_DOUBLE_EQ(v.Opening(t1 + 1.0e-3, s), 0.0);
}

TEST(OnOffValveTest, ReversalMidRampContinuesUntilTheNewDelayThenTurnsAroundContinuously) {
  const OnOffValve v(AsymmetricParams());
  OnOffValveState s;
  v.Command(true, 0.0, &s);
  const double t_rev = 0.3e-3 + 0.4e-3;  // x = 0.4, opening
  ASSERT_NEAR(v.Opening(t_rev, s), 0.4, 1e-12);
  const OnOffValveState before = s;
  v.Command(false, t_rev, &s);
  // Up to the reversal nothing changes.
  EXPECT_NEAR(v.Opening(t_rev, s), v.Opening(t_rev, before), 1e-15);
  // During the closing delay the opening motion goes on: x = 0.4 + 0.2/1.0 = 0.6 at the peak.
  EXPECT_NEAR(v.Opening(t_rev + 0.1e-3, s), 0.5, 1e-9);
  const double t_peak = t_rev + 0.2e-3;
  EXPECT_NEAR(v.Opening(t_peak, s), 0.6, 1e-9);
  EXPECT_NEAR(v.OpeningRate(t_peak, s), -1.0 / 0.8e-3, 1e-6);  // right derivative: closing
  // Then it closes from 0.6 at the closing rate: 0.6 * 0.8 ms = 0.48 ms partial stroke.
  const double t_closed = t_peak + 0.6 * 0.8e-3;
  EXPECT_NEAR(v.Opening(t_peak + 0.24e-3, s), 0.3, 1e-9);
  EXPECT_DOUBLE_EQ(v.Opening(t_closed + 1e-9, s), 0.0);
  EXPECT_DOUBLE_EQ(v.Opening(t_closed + 1e-3, s), 0.0);

  // Continuity: on a fine grid no step exceeds the fastest ramp rate times the grid step.
  const double dt = 1e-7;
  double x_prev = v.Opening(0.0, s), x_max = x_prev;
  for (double t = dt; t < 3e-3; t += dt) {
    const double x = v.Opening(t, s);
    EXPECT_LE(std::abs(x - x_prev), dt / 0.8e-3 * (1.0 + 1e-6) + 1e-12) << "jump at t = " << t;
    EXPECT_GE(x, 0.0);
    EXPECT_LE(x, 1.0);
    x_max = std::max(x_max, x);
    x_prev = x;
  }
  EXPECT_NEAR(x_max, 0.6, 1e-6);
}

TEST(OnOffValveTest, ReversalDuringClosingThenReopeningEndsFullyOpen) {
  const OnOffValve v(AsymmetricParams());
  OnOffValveState s;
  v.Command(true, 0.0, &s);
  v.Command(false, 2e-3, &s);                   // from fully open
  const double t_rev = 2e-3 + 0.2e-3 + 0.4e-3;  // x = 0.5 while closing
  ASSERT_NEAR(v.Opening(t_rev, s), 0.5, 1e-9);
  v.Command(true, t_rev, &s);
  // Closing goes on for the opening delay (0.3 ms): x = 0.5 - 0.3/0.8 = 0.125.
  const double t_turn = t_rev + 0.3e-3;
  EXPECT_NEAR(v.Opening(t_turn, s), 0.125, 1e-9);
  // Then opening from 0.125: 0.875 of a 1 ms stroke.
  EXPECT_NEAR(v.Opening(t_turn + 0.4375e-3, s), 0.5625, 1e-9);
  EXPECT_DOUBLE_EQ(v.Opening(t_turn + 0.875e-3 + 1e-9, s), 1.0);
  EXPECT_EQ(s.switch_count, 3u);
}

TEST(OnOffValveTest, PulseShorterThanTheDelayNeverMovesTheValve) {
  const OnOffValve v(AsymmetricParams());
  OnOffValveState s;
  v.Command(true, 0.0, &s);
  v.Command(false, 0.1e-3, &s);  // withdrawn before the 0.3 ms opening delay elapsed
  for (double t = 0.0; t < 3e-3; t += 1e-5) ASSERT_DOUBLE_EQ(v.Opening(t, s), 0.0) << t;
  EXPECT_EQ(s.switch_count, 2u);
  EXPECT_EQ(v.NextKinkTime(0.2e-3, s), kInf);
  // The valve still responds normally afterwards.
  v.Command(true, 5e-3, &s);
  EXPECT_NEAR(v.Opening(5e-3 + 0.3e-3 + 0.5e-3, s), 0.5, 1e-9);
}

TEST(OnOffValveTest, CommandsAfterTheDelayElapsedAreNotCancelled) {
  const OnOffValve v(AsymmetricParams());
  OnOffValveState s;
  v.Command(true, 0.0, &s);
  v.Command(false, 0.5e-3, &s);  // opening started at 0.3 ms: x = 0.2 at 0.5 ms
  // Opening continues for the 0.2 ms closing delay: peak 0.4 at 0.7 ms.
  EXPECT_NEAR(v.Opening(0.7e-3, s), 0.4, 1e-9);
  EXPECT_NEAR(v.Opening(0.7e-3 + 0.4 * 0.8e-3, s), 0.0, 1e-9);
}

TEST(OnOffValveTest, SwitchCountCountsEdgesOnly) {
  const OnOffValve v(AsymmetricParams());
  OnOffValveState s;
  EXPECT_FALSE(v.Command(false, 0.0, &s));  // already closed
  EXPECT_TRUE(v.Command(true, 1e-3, &s));
  EXPECT_FALSE(v.Command(true, 2e-3, &s));
  EXPECT_FALSE(v.Command(true, 3e-3, &s));
  EXPECT_TRUE(v.Command(false, 4e-3, &s));
  EXPECT_TRUE(v.Command(true, 5e-3, &s));
  EXPECT_EQ(s.switch_count, 3u);
  EXPECT_DOUBLE_EQ(s.last_edge_s, 5e-3);
  // A repeated command does not restart the delay.
  OnOffValveState a, b;
  v.Command(true, 0.0, &a);
  v.Command(true, 0.0, &b);
  v.Command(true, 0.2e-3, &b);
  EXPECT_DOUBLE_EQ(v.Opening(0.8e-3, a), v.Opening(0.8e-3, b));
}

TEST(OnOffValveTest, SmoothRampHasZeroRateAtTheEndsAndRateMatchesFiniteDifference) {
  OnOffValveParams p = AsymmetricParams();
  p.ramp = ValveRamp::kSmooth;
  const OnOffValve v(p);
  OnOffValveState s;
  v.Command(true, 0.0, &s);
  EXPECT_DOUBLE_EQ(v.OpeningRate(0.3e-3, s), 0.0);
  EXPECT_NEAR(v.Opening(0.3e-3 + 0.5e-3, s), 0.5, 1e-12);                // symmetric polynomial
  EXPECT_NEAR(v.OpeningRate(0.3e-3 + 0.5e-3, s), 1.875 / 1.0e-3, 1e-6);  // peak 15/8 per stroke
  EXPECT_NEAR(v.OpeningRate(1.3e-3 - 1e-9, s), 0.0, 1e-3);
  EXPECT_DOUBLE_EQ(v.Opening(1.3e-3, s), 1.0);
  v.Command(false, 0.9e-3, &s);  // reverse mid-ramp
  const double h = 1e-9;
  for (double t = 0.05e-3; t < 2.5e-3; t += 0.0173e-3) {
    const double fd = (v.Opening(t + h, s) - v.Opening(t - h, s)) / (2 * h);
    EXPECT_NEAR(v.OpeningRate(t, s), fd, 2e-3 * 1875.0) << t;
  }
  // Continuous through the reversal; ends closed.
  double x_prev = v.Opening(0.0, s);
  for (double t = 1e-7; t < 3e-3; t += 1e-7) {
    const double x = v.Opening(t, s);
    EXPECT_LE(std::abs(x - x_prev), 1.875 * 1e-7 / 0.8e-3 + 1e-12);
    x_prev = x;
  }
  EXPECT_DOUBLE_EQ(v.Opening(3e-3, s), 0.0);
}

TEST(OnOffValveTest, LinearRateMatchesFiniteDifferenceAwayFromKinks) {
  const OnOffValve v(AsymmetricParams());
  OnOffValveState s;
  v.Command(true, 0.0, &s);
  v.Command(false, 0.7e-3, &s);
  const double h = 1e-9;
  for (double t = 0.0101e-3; t < 2e-3; t += 0.0131e-3) {
    const double kink = v.NextKinkTime(t - 2 * h, s);
    if (std::abs(kink - t) < 4 * h) continue;
    const double fd = (v.Opening(t + h, s) - v.Opening(t - h, s)) / (2 * h);
    EXPECT_NEAR(v.OpeningRate(t, s), fd, 1e-3) << t;
  }
}

TEST(OnOffValveTest, NextKinkTimeListsMotionStartsAndEnds) {
  const OnOffValve v(AsymmetricParams());
  OnOffValveState s;
  EXPECT_EQ(v.NextKinkTime(0.0, s), kInf);
  v.Command(true, 1e-3, &s);
  EXPECT_NEAR(v.NextKinkTime(1e-3, s), 1.3e-3, 1e-15);
  EXPECT_NEAR(v.NextKinkTime(1.3e-3, s), 2.3e-3, 1e-15);
  EXPECT_EQ(v.NextKinkTime(2.3e-3, s), kInf);
  // Reversal mid-ramp: peak at the end of the new delay, then end of the partial stroke.
  OnOffValveState r;
  v.Command(true, 0.0, &r);
  v.Command(false, 0.7e-3, &r);
  EXPECT_NEAR(v.NextKinkTime(0.7e-3, r), 0.9e-3, 1e-15);
  EXPECT_NEAR(v.NextKinkTime(0.9e-3, r), 0.9e-3 + 0.48e-3, 1e-15);
  // Between kinks a linear ramp is exactly linear.
  const double a = 0.95e-3, b = 1.3e-3;
  EXPECT_NEAR(v.Opening(0.5 * (a + b), r), 0.5 * (v.Opening(a, r) + v.Opening(b, r)), 1e-12);
}

// Walking the kinks of a random command sequence: between kinks a linear ramp is exactly
// linear, the right derivative at a kink predicts the next one, and after the last kink the
// valve rests at the commanded end. Awkward times make rounding at the kinks matter.
TEST(OnOffValveTest, KinksSplitRandomCommandSequencesIntoLinearPieces) {
  const OnOffValve v(AsymmetricParams());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> gap(0.013e-3, 1.7e-3);
  for (int trial = 0; trial < 50; ++trial) {
    OnOffValveState s;
    double t = 0.0137 * trial;
    for (int k = 0; k < 6; ++k) {
      v.Command(rng() % 2 == 0, t, &s);
      const double t_next_command = t + gap(rng);
      double a = t;
      while (true) {
        const double b = std::min(v.NextKinkTime(a, s), t_next_command);
        ASSERT_GT(b, a);
        double xa = 0.0, ra = 0.0;
        v.OpeningAndRate(a, s, &xa, &ra);
        EXPECT_NEAR(xa + ra * (b - a), v.Opening(b, s), 1e-9) << "trial " << trial;
        if (b >= t_next_command) break;
        a = b;
      }
      t = t_next_command;
    }
    // Let it settle: after the last kink it rests at the commanded end with zero rate.
    double a = t;
    for (double next = v.NextKinkTime(a, s); next < std::numeric_limits<double>::infinity();
         next = v.NextKinkTime(a, s)) {
      a = next;
    }
    EXPECT_DOUBLE_EQ(v.OpeningRate(a, s), 0.0);
    EXPECT_DOUBLE_EQ(v.Opening(a, s), s.commanded_open ? 1.0 : 0.0);
  }
}

TEST(OnOffValveTest, StuckClosedStuckOpenAndDegradedChangeTheConductance) {
  const OnOffValve v(AsymmetricParams());
  const double k = v.NominalFlowCoefficient();
  OnOffValveState s;
  v.Command(true, 0.0, &s);
  EXPECT_NEAR(v.Conductance(5e-3, s), k, 1e-18);

  OnOffValveState closed = s;
  v.SetFault(ValveFault::kStuckClosed, 1.0, 1e-3, &closed);
  EXPECT_DOUBLE_EQ(v.FlowCoefficient(closed), 0.0);
  EXPECT_DOUBLE_EQ(v.Opening(5e-3, closed), 0.0);
  EXPECT_DOUBLE_EQ(v.Conductance(5e-3, closed), 0.0);
  EXPECT_EQ(v.NextKinkTime(1e-3, closed), kInf);

  OnOffValveState open;  // commanded closed all along
  v.SetFault(ValveFault::kStuckOpen, 1.0, 0.0, &open);
  EXPECT_DOUBLE_EQ(v.Opening(1e-3, open), 1.0);
  EXPECT_NEAR(v.Conductance(1e-3, open), k, 1e-18);
  v.Command(false, 1e-3, &open);
  v.Command(true, 2e-3, &open);
  v.Command(false, 3e-3, &open);
  EXPECT_DOUBLE_EQ(v.Opening(10e-3, open), 1.0);
  EXPECT_DOUBLE_EQ(v.OpeningRate(3.5e-3, open), 0.0);

  OnOffValveState degraded = s;
  v.SetFault(ValveFault::kDegraded, 0.4, 0.0, &degraded);
  EXPECT_NEAR(v.FlowCoefficient(degraded), 0.4 * k, 1e-18);
  EXPECT_NEAR(v.Conductance(5e-3, degraded), 0.4 * k, 1e-18);
  EXPECT_NEAR(v.Conductance(0.8e-3, degraded), 0.4 * k * 0.5, 1e-15);
  EXPECT_THROW(v.SetFault(ValveFault::kDegraded, -0.1, 0.0, &degraded), std::invalid_argument);

  // Clearing a fault resumes what the commands did underneath.
  v.SetFault(ValveFault::kHealthy, 1.0, 6e-3, &closed);
  EXPECT_DOUBLE_EQ(v.Opening(6e-3, closed), 1.0);
}

TEST(OnOffValveTest, LaminarLeakageOnlyWhenClosed) {
  OnOffValveParams p = AsymmetricParams();
  p.leakage_m3s_per_pa = 2e-14;
  const OnOffValve v(p);
  OnOffValveState s;
  EXPECT_DOUBLE_EQ(v.LeakageConductance(0.0, s), 2e-14);
  v.Command(true, 0.0, &s);
  EXPECT_NEAR(v.LeakageConductance(0.8e-3, s), 1e-14, 1e-20);
  EXPECT_DOUBLE_EQ(v.LeakageConductance(5e-3, s), 0.0);
}

TEST(OnOffValveTest, ZeroDelayAndTransitionSwitchInstantly) {
  OnOffValveParams p;
  p.delay_on_s = p.transition_on_s = p.delay_off_s = p.transition_off_s = 0.0;
  const OnOffValve v(p);
  OnOffValveState s;
  v.Command(true, 1e-3, &s);
  EXPECT_DOUBLE_EQ(v.Opening(1e-3, s), 1.0);
  EXPECT_DOUBLE_EQ(v.Opening(0.999e-3, s), 0.0);
  EXPECT_EQ(v.MaxSwitchingFrequencyHz(), kInf);
}

TEST(OnOffValveTest, MaximumSwitchingFrequencyAndLifetime) {
  const OnOffValve v{OnOffValveParams{}};
  EXPECT_NEAR(v.MaxSwitchingFrequencyHz(), 500.0, 1e-9);  // 1 ms + 1 ms
  EXPECT_NEAR(OnOffValve(AsymmetricParams()).MaxSwitchingFrequencyHz(), 1.0 / 2.3e-3, 1e-9);
  EXPECT_NEAR(EngineCyclesPerHour(900.0), 27000.0, 1e-9);
  // 4 switches (2 switching cycles) per engine cycle at 900 rpm: 54000 cycles/h.
  EXPECT_NEAR(ValveLifetimeHours(4.0, EngineCyclesPerHour(900.0), 1e9), 1e9 / 54000.0, 1e-6);
  EXPECT_EQ(ValveLifetimeHours(0.0, 27000.0, 1e9), kInf);
}

TEST(OnOffValveTest, InvalidParametersAreRejected) {
  auto bad = [](auto mutate) {
    OnOffValveParams p;
    mutate(p);
    return p;
  };
  EXPECT_THROW(OnOffValve(bad([](OnOffValveParams& p) { p.rating_m3s = 0.0; })), InputError);
  EXPECT_THROW(OnOffValve(bad([](OnOffValveParams& p) { p.rating_dp_pa = -1.0; })), InputError);
  EXPECT_THROW(OnOffValve(bad([](OnOffValveParams& p) { p.delay_on_s = -1e-3; })), InputError);
  EXPECT_THROW(OnOffValve(bad([](OnOffValveParams& p) { p.transition_off_s = NAN; })), InputError);
  EXPECT_THROW(OnOffValve(bad([](OnOffValveParams& p) { p.leakage_m3s_per_pa = -1.0; })),
               InputError);
  EXPECT_EQ(ValveFaultName(ValveFault::kStuckOpen), "stuck_open");
}

}  // namespace
}  // namespace digihyd
