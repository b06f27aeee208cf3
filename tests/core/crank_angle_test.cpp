#include "core/crank_angle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/config.h"

namespace digihyd {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(CrankAngleTest, RateAndCycleDuration) {
  EXPECT_DOUBLE_EQ(CrankRateDegPerS(900.0), 5400.0);
  EXPECT_NEAR(CycleDurationS(900.0), 0.133333333333, 1e-12);
  // ehva-model.md §9: 80 deg CA at 900 rpm is 14.8 ms.
  EXPECT_NEAR(80.0 / CrankRateDegPerS(900.0), 0.0148, 1e-4);
}

TEST(CrankAngleTest, Wrap) {
  EXPECT_DOUBLE_EQ(WrapCrankAngleDeg(0.0), 0.0);
  EXPECT_DOUBLE_EQ(WrapCrankAngleDeg(720.0), 0.0);
  EXPECT_DOUBLE_EQ(WrapCrankAngleDeg(730.0), 10.0);
  EXPECT_DOUBLE_EQ(WrapCrankAngleDeg(-10.0), 710.0);
  EXPECT_DOUBLE_EQ(WrapCrankAngleDeg(-1440.0 + 5.0), 5.0);
  const double tiny = WrapCrankAngleDeg(-1e-18);
  EXPECT_GE(tiny, 0.0);
  EXPECT_LT(tiny, 720.0);
}

// The floor-based wrap gives fmod's value bit for bit (fmod, plus 720 below zero), over
// angles of many cycles in both directions and near every multiple of 720.
TEST(CrankAngleTest, WrapEqualsFmodBitForBit) {
  auto by_fmod = [](double x) {
    double w = std::fmod(x, 720.0);
    if (w < 0.0) w += 720.0;
    if (w >= 720.0) w = 0.0;
    return w;
  };
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int i = 0; i < 200000; ++i) {
    const double scale = std::pow(10.0, (i % 13) - 2);  // 0.01 .. 1e10 deg
    const double x = unit(rng) * scale;
    ASSERT_EQ(WrapCrankAngleDeg(x), by_fmod(x)) << x;
    const double k = std::round(x / 720.0) * 720.0;  // next to a multiple of 720
    for (const double near : {std::nextafter(k, -1e300), k, std::nextafter(k, 1e300)}) {
      ASSERT_EQ(WrapCrankAngleDeg(near), by_fmod(near)) << near;
    }
  }
  EXPECT_TRUE(std::isnan(WrapCrankAngleDeg(NAN)));
}

TEST(CrankAngleTest, ClockRoundTrip) {
  const CrankClock clock{900.0, 100.0};
  EXPECT_DOUBLE_EQ(clock.AngleDeg(0.0), 100.0);
  EXPECT_NEAR(clock.AngleDeg(0.01), 154.0, 1e-12);
  EXPECT_NEAR(clock.WrappedAngleDeg(0.2), std::fmod(100.0 + 1080.0, 720.0), 1e-9);
  EXPECT_NEAR(clock.TimeAtAngleS(clock.AngleDeg(0.0371)), 0.0371, 1e-15);
}

TEST(CrankAngleTest, PistonAtTdcAndBdc) {
  const EngineGeometry g;
  EXPECT_NEAR(PistonDistanceFromTdcM(g, 0.0), 0.0, 1e-15);
  EXPECT_NEAR(PistonDistanceFromTdcM(g, 360.0), 0.0, 1e-15);
  EXPECT_NEAR(PistonDistanceFromTdcM(g, 180.0), g.stroke_m, 1e-15);  // BDC: full stroke
  EXPECT_NEAR(PistonDistanceFromTdcM(g, 540.0), g.stroke_m, 1e-15);
  EXPECT_NEAR(PistonCurveM(g, 360.0), 0.006, 1e-15);  // clearance at gas-exchange TDC
}

TEST(CrankAngleTest, PistonAtNinetyDegreesIncludesRodObliquity) {
  const EngineGeometry g;
  const double r = 0.14, l = 0.58;
  // At 90 deg the piston is past mid-stroke by l - sqrt(l^2 - r^2).
  EXPECT_NEAR(PistonDistanceFromTdcM(g, 90.0), r + l - std::sqrt(l * l - r * r), 1e-15);
  EXPECT_GT(PistonDistanceFromTdcM(g, 90.0), r);
  // Symmetric about TDC.
  EXPECT_NEAR(PistonDistanceFromTdcM(g, 330.0), PistonDistanceFromTdcM(g, 390.0), 1e-15);
}

TEST(CrankAngleTest, PistonVelocityMatchesKinematicFormula) {
  // dx/dtheta = r sin th + r^2 sin th cos th / sqrt(l^2 - r^2 sin^2 th) [m/rad].
  const EngineGeometry g;
  const double r = 0.14, l = 0.58;
  for (double deg : {20.0, 75.0, 130.0, 250.0}) {
    const double th = deg * kPi / 180.0;
    const double expected =
        r * std::sin(th) + r * r * std::sin(th) * std::cos(th) /
                               std::sqrt(l * l - r * r * std::sin(th) * std::sin(th));
    const double h = 1e-4;
    const double numeric =
        (PistonDistanceFromTdcM(g, deg + h) - PistonDistanceFromTdcM(g, deg - h)) /
        (2 * h * kPi / 180.0);
    EXPECT_NEAR(numeric, expected, 1e-8) << deg;
  }
}

TEST(CrankAngleTest, CylinderVolumeAndCompressionRatio) {
  const EngineGeometry g;
  const double cr = 15.0;
  const double v_tdc = CylinderVolumeM3(g, cr, 0.0);
  const double v_bdc = CylinderVolumeM3(g, cr, 180.0);
  EXPECT_NEAR(v_bdc / v_tdc, cr, 1e-12);
  // Swept volume of a 200 x 280 mm cylinder: 8.80 L.
  EXPECT_NEAR(v_bdc - v_tdc, 0.25 * kPi * 0.2 * 0.2 * 0.28, 1e-15);
  EXPECT_NEAR(v_bdc - v_tdc, 8.796e-3, 1e-6);
  EXPECT_THROW(CylinderVolumeM3(g, 1.0, 0.0), InputError);
}

TEST(CrankAngleTest, GeometryValidation) {
  EngineGeometry g;
  EXPECT_NO_THROW(ValidateEngineGeometry(g));
  g.rod_length_m = 0.1;  // shorter than the crank radius
  EXPECT_THROW(ValidateEngineGeometry(g), InputError);
  g = EngineGeometry{};
  g.bore_m = 0.0;
  EXPECT_THROW(ValidateEngineGeometry(g), InputError);
}

}  // namespace
}  // namespace digihyd
