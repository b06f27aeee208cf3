#include "core/lift_profile.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/config.h"
#include "core/crank_angle.h"

namespace digihyd {
namespace {

constexpr double kH = 0.017;  // default max lift [m]

LiftProfile Exhaust() { return LiftProfile::Polynomial(PolynomialProfileParams{}); }

// The polynomial sampled as an engine lift table: 360 points at 2 deg CA.
LiftProfile TableOf(const LiftProfile& p, TableInterpolation interp, double step = 2.0) {
  std::vector<double> theta, lift;
  for (double t = 0.0; t < 720.0 - 1e-9; t += step) {
    theta.push_back(t);
    lift.push_back(p.LiftM(t));
  }
  return LiftProfile::Table(theta, lift, interp);
}

TEST(LiftProfileTest, PolynomialKeyPointsAndPhases) {
  const LiftProfile p = Exhaust();
  EXPECT_DOUBLE_EQ(p.MaxLiftM(), kH);
  EXPECT_DOUBLE_EQ(p.LiftM(0.0), 0.0);
  EXPECT_DOUBLE_EQ(p.LiftM(110.0), 0.0);
  EXPECT_NEAR(p.LiftM(150.0), 0.5 * kH, 1e-15);  // s(1/2) = 1/2
  EXPECT_NEAR(p.LiftM(190.0), kH, 1e-15);
  EXPECT_DOUBLE_EQ(p.LiftM(240.0), kH);
  EXPECT_NEAR(p.LiftM(330.0), 0.5 * kH, 1e-15);
  EXPECT_NEAR(p.LiftM(370.0), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(p.LiftM(500.0), 0.0);
  EXPECT_NEAR(p.LiftM(150.0 + 720.0), p.LiftM(150.0), 1e-15);  // periodic
  EXPECT_NEAR(p.LiftM(150.0 - 720.0), p.LiftM(150.0), 1e-15);
  EXPECT_EQ(p.Sample(50.0).phase, ProfilePhase::kClosed);
  EXPECT_EQ(p.Sample(120.0).phase, ProfilePhase::kOpening);
  EXPECT_EQ(p.Sample(250.0).phase, ProfilePhase::kDwell);
  EXPECT_EQ(p.Sample(300.0).phase, ProfilePhase::kClosing);
  EXPECT_EQ(p.Sample(371.0).phase, ProfilePhase::kClosed);
  // 3-4-5 at tau = 1/4: 10/64 - 15/256 + 6/1024 = 0.103515625.
  EXPECT_NEAR(p.LiftM(130.0), kH * 0.103515625, 1e-15);
}

TEST(LiftProfileTest, RateAndAccelerationEqualNumericalDerivatives) {
  const LiftProfile p = Exhaust();
  const double h = 1e-4;
  for (double t = 100.0; t <= 380.0; t += 1.7) {
    const ProfileSample s = p.Sample(t);
    const double num_rate = (p.LiftM(t + h) - p.LiftM(t - h)) / (2 * h);
    const double num_acc =
        (p.Sample(t + h).rate_m_per_deg - p.Sample(t - h).rate_m_per_deg) / (2 * h);
    EXPECT_NEAR(s.rate_m_per_deg, num_rate, 1e-10) << t;
    EXPECT_NEAR(s.accel_m_per_deg2, num_acc, 1e-10) << t;
  }
}

TEST(LiftProfileTest, DerivativesVanishAtRampEnds) {
  const LiftProfile p = Exhaust();
  for (double t : {110.0, 190.0, 290.0, 370.0}) {
    EXPECT_NEAR(p.Sample(t).rate_m_per_deg, 0.0, 1e-15) << t;
    EXPECT_NEAR(p.Sample(t).accel_m_per_deg2, 0.0, 1e-12) << t;
  }
}

TEST(LiftProfileTest, MaxVelocityAndAccelerationOfThe80DegRamp) {
  const LiftProfile p = Exhaust();
  double max_rate = 0.0, max_acc = 0.0, min_rate = 0.0;
  for (double t = 100.0; t <= 380.0; t += 0.01) {
    const ProfileSample s = p.Sample(t);
    max_rate = std::max(max_rate, s.rate_m_per_deg);
    min_rate = std::min(min_rate, s.rate_m_per_deg);
    max_acc = std::max(max_acc, std::abs(s.accel_m_per_deg2));
  }
  // s'(1/2) = 30/16 = 1.875: v_max = 1.875 * 17 mm / 80 deg; at 900 rpm (5400 deg/s) 2.15 m/s.
  EXPECT_NEAR(max_rate, 1.875 * kH / 80.0, 1e-12);
  EXPECT_NEAR(-min_rate, 1.875 * kH / 80.0, 1e-12);
  EXPECT_NEAR(max_rate * CrankRateDegPerS(900.0), 2.1515625, 1e-9);
  // |s''| max = 10 / sqrt(3) at tau = (3 - sqrt 3) / 6: 447 m/s^2 at 900 rpm.
  EXPECT_NEAR(max_acc / (10.0 / std::sqrt(3.0) * kH / 6400.0), 1.0, 1e-6);
  EXPECT_NEAR(max_acc * 5400.0 * 5400.0, 447.19, 0.01);
}

TEST(LiftProfileTest, IntakeEventAndWrapThroughZero) {
  const LiftProfile intake = LiftProfile::Polynomial({340.0, 420.0, 520.0, 600.0, kH});
  EXPECT_NEAR(intake.LiftM(380.0), 0.5 * kH, 1e-15);
  EXPECT_DOUBLE_EQ(intake.LiftM(450.0), kH);
  // An event that crosses 720: open 650..730, dwell to 830, close 830..910.
  const LiftProfile wrap = LiftProfile::Polynomial({650.0, 730.0, 830.0, 910.0, kH});
  EXPECT_NEAR(wrap.LiftM(690.0), 0.5 * kH, 1e-15);
  EXPECT_NEAR(wrap.LiftM(50.0), kH, 1e-15);         // 770 = dwell
  EXPECT_NEAR(wrap.LiftM(150.0), 0.5 * kH, 1e-15);  // 870 = mid-closing
  EXPECT_DOUBLE_EQ(wrap.LiftM(300.0), 0.0);
  EXPECT_EQ(wrap.Sample(150.0).phase, ProfilePhase::kClosing);
}

TEST(LiftProfileTest, PolynomialValidation) {
  EXPECT_THROW(LiftProfile::Polynomial({110.0, 100.0, 290.0, 370.0, kH}), InputError);
  EXPECT_THROW(LiftProfile::Polynomial({110.0, 190.0, 180.0, 370.0, kH}), InputError);
  EXPECT_THROW(LiftProfile::Polynomial({110.0, 190.0, 290.0, 370.0, 0.0}), InputError);
  EXPECT_THROW(LiftProfile::Polynomial({0.0, 190.0, 290.0, 720.0, kH}), InputError);
  EXPECT_THROW(LiftProfile::Polynomial({NAN, 190.0, 290.0, 370.0, kH}), InputError);
  // No dwell (open_end == close_start) is allowed.
  EXPECT_NO_THROW(LiftProfile::Polynomial({110.0, 190.0, 190.0, 270.0, kH}));
}

TEST(LiftProfileTest, LinearTableInterpolatesAndFindsTheEvent) {
  const LiftProfile poly = Exhaust();
  const LiftProfile t = TableOf(poly, TableInterpolation::kLinear);
  EXPECT_DOUBLE_EQ(t.MaxLiftM(), kH);
  EXPECT_DOUBLE_EQ(t.OpenStartDeg(), 110.0);
  EXPECT_DOUBLE_EQ(t.CloseEndDeg(), 370.0);
  // 98 % lift: s(tau) = 0.98 at tau = 0.8655: 110 + 80 tau = 179.24 deg (chord error < 0.05).
  EXPECT_NEAR(t.OpenEndDeg(), 179.24, 0.05);
  EXPECT_NEAR(t.CloseStartDeg(), 300.76, 0.05);
  EXPECT_NEAR(t.LiftM(151.0), 0.5 * (poly.LiftM(150.0) + poly.LiftM(152.0)), 1e-15);
  for (double th = 100.0; th < 380.0; th += 0.37) {
    EXPECT_NEAR(t.LiftM(th), poly.LiftM(th), 3e-5) << th;  // 2-deg chords: < 0.03 mm
  }
  EXPECT_EQ(t.Sample(250.0).phase, ProfilePhase::kDwell);
  EXPECT_EQ(t.Sample(500.0).phase, ProfilePhase::kClosed);
}

TEST(LiftProfileTest, MonotoneCubicTableTracksThePolynomialAndItsRate) {
  const LiftProfile poly = Exhaust();
  const LiftProfile t = TableOf(poly, TableInterpolation::kMonotoneCubic);
  double max_lift_err = 0.0, max_rate_err = 0.0;
  for (double th = 100.0; th < 380.0; th += 0.13) {
    max_lift_err = std::max(max_lift_err, std::abs(t.LiftM(th) - poly.LiftM(th)));
    max_rate_err = std::max(max_rate_err,
                            std::abs(t.Sample(th).rate_m_per_deg - poly.Sample(th).rate_m_per_deg));
  }
  EXPECT_LT(max_lift_err, 1e-5);                      // < 0.01 mm
  EXPECT_LT(max_rate_err, 0.03 * 1.875 * kH / 80.0);  // < 3 % of the peak rate
  // The table rate is the derivative of the table lift.
  const double h = 1e-5;
  for (double th = 111.0; th < 369.0; th += 3.1) {
    const double num = (t.LiftM(th + h) - t.LiftM(th - h)) / (2 * h);
    EXPECT_NEAR(t.Sample(th).rate_m_per_deg, num, 1e-9) << th;
  }
}

TEST(LiftProfileTest, MonotoneCubicDoesNotOvershootASharpStep) {
  // A square-ish event: a natural cubic spline would ring above 17 mm and below 0.
  const std::vector<double> theta = {0, 100, 110, 120, 200, 210, 220, 400, 600};
  const std::vector<double> lift = {0, 0, 0.016, 0.017, 0.017, 0.001, 0, 0, 0};
  const LiftProfile t = LiftProfile::Table(theta, lift, TableInterpolation::kMonotoneCubic);
  for (std::size_t k = 0; k + 1 < theta.size(); ++k) {
    const double lo = std::min(lift[k], lift[k + 1]), hi = std::max(lift[k], lift[k + 1]);
    double prev = t.LiftM(theta[k]);
    for (double th = theta[k]; th <= theta[k + 1]; th += 0.05) {
      const double y = t.LiftM(th);
      EXPECT_GE(y, lo - 1e-15) << th;
      EXPECT_LE(y, hi + 1e-15) << th;
      // Monotone within each interval, in the direction of the data.
      if (lift[k + 1] >= lift[k]) {
        EXPECT_GE(y, prev - 1e-15) << th;
      }
      if (lift[k + 1] <= lift[k]) {
        EXPECT_LE(y, prev + 1e-15) << th;
      }
      prev = y;
    }
  }
  EXPECT_DOUBLE_EQ(t.LiftM(300.0), 0.0);  // flat zero stays zero
}

TEST(LiftProfileTest, TableIsPeriodicAcrossTheWrapSegment) {
  // Event through 0 deg: sampled at 0..718 from a polynomial open at 650.
  const LiftProfile poly = LiftProfile::Polynomial({650.0, 730.0, 830.0, 910.0, kH});
  const LiftProfile t = TableOf(poly, TableInterpolation::kLinear);
  EXPECT_DOUBLE_EQ(t.OpenStartDeg(), 650.0);
  EXPECT_DOUBLE_EQ(t.CloseEndDeg(), 910.0);
  // 719 lies between the last point (718) and 720 = the first point.
  EXPECT_NEAR(t.LiftM(719.0), 0.5 * (poly.LiftM(718.0) + poly.LiftM(0.0)), 1e-15);
  EXPECT_NEAR(t.LiftM(-1.0), t.LiftM(719.0), 1e-15);
  EXPECT_NEAR(t.LiftM(1439.0), t.LiftM(719.0), 1e-15);
  EXPECT_EQ(t.Sample(50.0).phase, ProfilePhase::kDwell);
}

TEST(LiftProfileTest, ClosedTableWithDuplicateEndpointIsAccepted) {
  std::vector<double> theta, lift;
  const LiftProfile poly = Exhaust();
  for (double th = 0.0; th <= 720.0; th += 2.0) {
    theta.push_back(th);
    lift.push_back(poly.LiftM(th));
  }
  EXPECT_NO_THROW(LiftProfile::Table(theta, lift, TableInterpolation::kMonotoneCubic));
}

TEST(LiftProfileTest, TableValidation) {
  const auto lin = TableInterpolation::kLinear;
  EXPECT_THROW(LiftProfile::Table({0, 10, 20}, {0, 0.01}, lin), InputError);  // sizes
  EXPECT_THROW(LiftProfile::Table({0, 10, 10, 30}, {0, 0.01, 0.01, 0}, lin), InputError);
  EXPECT_THROW(LiftProfile::Table({0, 10, 20}, {0, -0.01, 0}, lin), InputError);       // negative
  EXPECT_THROW(LiftProfile::Table({0, 400, 730}, {0, 0.01, 0}, lin), InputError);      // span
  EXPECT_THROW(LiftProfile::Table({0, 10, 20}, {0.01, 0.02, 0.01}, lin), InputError);  // never 0
  EXPECT_THROW(LiftProfile::Table({0, 10, 20}, {0, 0, 0}, lin), InputError);           // all 0
  EXPECT_THROW(LiftProfile::Table({0, 10}, {0, 0.01}, lin), InputError);               // too few
  EXPECT_THROW(LiftProfile::Table({0, NAN, 20}, {0, 0.01, 0}, lin), InputError);
}

}  // namespace
}  // namespace digihyd
