#include "mbdc/reference_generator.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/crank_angle.h"

namespace digihyd {
namespace {

LiftProfile Exhaust() { return LiftProfile::Polynomial(PolynomialProfileParams{}); }

TEST(ReferenceGeneratorTest, ZeroAdvanceIsTheProfileWithAnalyticDerivatives) {
  const LiftProfile profile = Exhaust();
  ReferenceGenerator gen(profile);
  const double rpm = 900.0, rate = 6.0 * rpm;
  for (double theta = 0.0; theta < 720.0; theta += 3.7) {
    ReferenceSample r;
    gen.Sample(theta, rpm, &r);
    const ProfileSample p = profile.Sample(theta);
    EXPECT_DOUBLE_EQ(r.position_m, p.lift_m);
    EXPECT_DOUBLE_EQ(r.target_m, p.lift_m);
    EXPECT_DOUBLE_EQ(r.velocity_m_s, p.rate_m_per_deg * rate);
    EXPECT_DOUBLE_EQ(r.accel_m_s2, p.accel_m_per_deg2 * rate * rate);
    EXPECT_EQ(r.phase, p.phase);
    EXPECT_DOUBLE_EQ(r.max_lift_m, 0.017);
  }
  // Peak velocity of a 3-4-5 ramp: 1.875 * lift / duration (17 mm over 80 deg at 900 rpm).
  ReferenceSample mid;
  gen.Sample(150.0, rpm, &mid);
  EXPECT_NEAR(mid.velocity_m_s, 1.875 * 0.017 / (80.0 / rate), 1e-9);
}

TEST(ReferenceGeneratorTest, EachFlankUsesItsOwnAdvance) {
  const LiftProfile profile = Exhaust();
  const double rpm = 900.0, rate = 6.0 * rpm;
  const ReferenceAdvance adv{1.0e-3, 2.5e-3};
  ReferenceGenerator gen(profile, adv);
  // Rising flank: theta + a_open in the opening ramp (110..190 deg).
  for (double theta = 100.0; theta <= 180.0; theta += 1.3) {
    ReferenceSample r;
    gen.Sample(theta, rpm, &r);
    EXPECT_NEAR(r.position_m, profile.LiftM(theta + adv.open_s * rate), 1e-15) << theta;
    EXPECT_NEAR(r.target_m, profile.LiftM(theta), 1e-15);
  }
  // Falling flank: theta + a_close in the closing ramp (290..370 deg).
  for (double theta = 277.0; theta <= 355.0; theta += 1.3) {
    ReferenceSample r;
    gen.Sample(theta, rpm, &r);
    EXPECT_NEAR(r.position_m, profile.LiftM(theta + adv.close_s * rate), 1e-15) << theta;
    EXPECT_EQ(r.phase, profile.Sample(theta + adv.close_s * rate).phase);
  }
  // The reference leads the target on both flanks.
  ReferenceSample r;
  gen.Sample(150.0, rpm, &r);
  EXPECT_GT(r.position_m, r.target_m);
  gen.Sample(330.0, rpm, &r);
  EXPECT_LT(r.position_m, r.target_m);
}

// Continuity and analytic derivatives: the velocity must be the derivative of the position
// and the acceleration that of the velocity, also inside the blend windows.
void CheckContinuousAndConsistent(const ReferenceGenerator& gen, double rpm) {
  const double rate = 6.0 * rpm;
  const double h = 1e-4;  // deg
  double max_jump = 0.0;
  ReferenceSample prev;
  gen.Sample(0.0, rpm, &prev);
  // Grid offset from the round angles where the blend windows start (the jerk jumps there).
  for (double theta = 0.0137; theta < 720.0; theta += 0.05) {
    ReferenceSample r, a, b;
    gen.Sample(theta, rpm, &r);
    max_jump = std::max(max_jump, std::abs(r.position_m - prev.position_m));
    prev = r;
    gen.Sample(theta - h, rpm, &a);
    gen.Sample(theta + h, rpm, &b);
    const double v_fd = (b.position_m - a.position_m) / (2.0 * h) * rate;
    const double a_fd = (b.velocity_m_s - a.velocity_m_s) / (2.0 * h) * rate;
    ASSERT_NEAR(r.velocity_m_s, v_fd, 1e-6 + 1e-6 * std::abs(v_fd)) << "theta " << theta;
    ASSERT_NEAR(r.accel_m_s2, a_fd, 1e-2 + 1e-5 * std::abs(a_fd)) << "theta " << theta;
  }
  // Steepest profile slope: 1.875 * 17 mm / 80 deg = 0.4 mm/deg, times 0.05 deg.
  EXPECT_LT(max_jump, 0.4e-3 * 0.05 * 1.05);
}

TEST(ReferenceGeneratorTest, ContinuousWithDifferentAdvances) {
  const LiftProfile profile = Exhaust();
  for (const ReferenceAdvance adv :
       {ReferenceAdvance{1e-3, 3e-3}, ReferenceAdvance{4e-3, 0.5e-3}, ReferenceAdvance{0, 2e-3}}) {
    ReferenceGenerator gen(profile, adv);
    CheckContinuousAndConsistent(gen, 900.0);
    CheckContinuousAndConsistent(gen, 400.0);
  }
}

TEST(ReferenceGeneratorTest, ContinuousWhenTheDwellIsShorterThanTheAdvanceSpread) {
  PolynomialProfileParams p;
  p.open_end_deg = 190.0;
  p.close_start_deg = 195.0;  // 5 deg dwell
  p.close_end_deg = 275.0;
  const LiftProfile profile = LiftProfile::Polynomial(p);
  ReferenceGenerator gen(profile, {0.5e-3, 3e-3});  // spread 13.5 deg at 900 rpm
  CheckContinuousAndConsistent(gen, 900.0);
}

TEST(ReferenceGeneratorTest, BlendWeightIsZeroOnTheRiseAndOneOnTheFall) {
  ReferenceGenerator gen(Exhaust(), {1e-3, 2e-3});
  double w, dw, d2w;
  gen.BlendWeight(150.0, 900.0, &w, &dw, &d2w);
  EXPECT_EQ(w, 0.0);
  gen.BlendWeight(320.0, 900.0, &w, &dw, &d2w);
  EXPECT_EQ(w, 1.0);
  gen.BlendWeight(240.0, 900.0, &w, &dw, &d2w);  // mid dwell
  EXPECT_GT(w, 0.0);
  EXPECT_LT(w, 1.0);
  EXPECT_GT(dw, 0.0);
  gen.BlendWeight(600.0, 900.0, &w, &dw, &d2w);  // mid closed period
  EXPECT_GT(w, 0.0);
  EXPECT_LT(w, 1.0);
  EXPECT_LT(dw, 0.0);
}

TEST(ReferenceGeneratorTest, SampleAtTimeFollowsTheCrankClock) {
  ReferenceGenerator gen(Exhaust(), {1e-3, 1e-3});
  CrankClock clock{900.0, 100.0};
  ReferenceSample a, b;
  gen.SampleAtTime(5e-3, clock, &a);
  gen.Sample(100.0 + 5400.0 * 5e-3, 900.0, &b);
  EXPECT_DOUBLE_EQ(a.position_m, b.position_m);
  EXPECT_DOUBLE_EQ(a.velocity_m_s, b.velocity_m_s);
}

TEST(ReferenceGeneratorTest, TableProfileWrapsAroundTheCycle) {
  // An event crossing 720 deg: the reference must still blend and stay continuous.
  std::vector<double> theta, lift;
  for (int i = 0; i < 360; ++i) {
    const double th = 2.0 * i;
    // Event centred on 0 deg: rises 640..700, dwell to 20, falls 20..80 (mapped into [0, 720)).
    const double d = std::fmod(th - 640.0 + 720.0, 720.0);
    double y = 0.0;
    if (d < 60.0) {
      y = 0.012 * d / 60.0;
    } else if (d < 100.0) {
      y = 0.012;
    } else if (d < 160.0) {
      y = 0.012 * (160.0 - d) / 60.0;
    }
    theta.push_back(th);
    lift.push_back(y);
  }
  const LiftProfile profile = LiftProfile::Table(theta, lift, TableInterpolation::kMonotoneCubic);
  ReferenceGenerator gen(profile, {1e-3, 2e-3});
  double max_jump = 0.0;
  ReferenceSample prev;
  gen.Sample(0.0, 900.0, &prev);
  for (double th = 0.1; th <= 720.0; th += 0.1) {
    ReferenceSample r;
    gen.Sample(th, 900.0, &r);
    max_jump = std::max(max_jump, std::abs(r.position_m - prev.position_m));
    prev = r;
  }
  EXPECT_LT(max_jump, 0.012 / 60.0 * 0.1 * 1.6);  // below 1.6x the steepest ramp step
}

TEST(ReferenceGeneratorTest, RejectsNonFiniteAdvance) {
  EXPECT_THROW(ReferenceGenerator(Exhaust(), {std::nan(""), 0.0}), InputError);
  ReferenceGenerator gen(Exhaust());
  EXPECT_THROW(gen.SetAdvance({0.0, INFINITY}), InputError);
}

}  // namespace
}  // namespace digihyd
