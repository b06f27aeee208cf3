#include "core/cylinder_pressure.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/config.h"
#include "core/crank_angle.h"

namespace digihyd {
namespace {

TEST(CylinderPressureTest, GeneratedHitsPortPlusDpEvoAtEvo) {
  const GeneratedCylinderPressureParams p;  // W20 exhaust defaults
  const CylinderPressureTable t = CylinderPressureTable::Generate(p, EngineGeometry{});
  EXPECT_DOUBLE_EQ(t.PortPressurePa(), 0.3e6);
  EXPECT_NEAR(t.PressurePa(110.0), 0.3e6 + 2.0e6, 1e-6);
  EXPECT_NEAR(t.DifferentialPa(110.0), 2.0e6, 1e-6);
  EXPECT_NEAR(t.DifferentialPa(110.0 + 720.0), 2.0e6, 1e-6);  // periodic
}

TEST(CylinderPressureTest, DecaysAfterEvoWithTheTwentyDegreeConstant) {
  const GeneratedCylinderPressureParams p;
  const CylinderPressureTable t = CylinderPressureTable::Generate(p, EngineGeometry{});
  EXPECT_NEAR(t.DifferentialPa(130.0) / 2.0e6, std::exp(-1.0), 1e-4);
  EXPECT_NEAR(t.DifferentialPa(150.0) / 2.0e6, std::exp(-2.0), 1e-4);
  // Log-linear: the local decay constant is 20 deg everywhere in the decay.
  for (double th = 112.0; th < 200.0; th += 7.3) {
    const double tau =
        -1.0 / (std::log(t.DifferentialPa(th + 1.0)) - std::log(t.DifferentialPa(th - 1.0))) * 2.0;
    EXPECT_NEAR(tau, 20.0, 0.02) << th;
  }
  // Practically at port pressure by gas-exchange TDC: 2 MPa * exp(-14.5) = 1 Pa.
  EXPECT_NEAR(t.DifferentialPa(400.0), 2.0e6 * std::exp(-290.0 / 20.0), 1e-3);
}

TEST(CylinderPressureTest, ExpansionIsPolytropicBeforeEvo) {
  const GeneratedCylinderPressureParams p;
  const EngineGeometry g;
  const CylinderPressureTable t = CylinderPressureTable::Generate(p, g);
  // p V^n is constant from the peak to EVO (grid points: exact up to rounding).
  const double pv_evo = t.PressurePa(110.0) * std::pow(CylinderVolumeM3(g, 15.0, 110.0), 1.35);
  for (double th : {10.0, 30.0, 60.0, 100.0}) {
    EXPECT_NEAR(t.PressurePa(th) * std::pow(CylinderVolumeM3(g, 15.0, th), 1.35) / pv_evo, 1.0,
                1e-9)
        << th;
  }
}

TEST(CylinderPressureTest, FiringPeakIsTheMaximumAndTheCurveIsContinuous) {
  const GeneratedCylinderPressureParams p;
  const EngineGeometry g;
  const CylinderPressureTable t = CylinderPressureTable::Generate(p, g);
  double max_p = 0.0, max_at = -1.0, max_jump = 0.0;
  double prev = t.PressurePa(0.0);
  for (double th = 0.05; th <= 720.0; th += 0.05) {
    const double v = t.PressurePa(th);
    EXPECT_GT(v, 0.0);
    if (v > max_p) {
      max_p = v;
      max_at = th;
    }
    max_jump = std::max(max_jump, std::abs(v - prev));
    prev = v;
  }
  EXPECT_NEAR(max_at, 10.0, 0.06);
  const double expected_peak =
      2.3e6 * std::pow(CylinderVolumeM3(g, 15.0, 110.0) / CylinderVolumeM3(g, 15.0, 10.0), 1.35);
  EXPECT_NEAR(max_p, expected_peak, 1.0);
  // No step anywhere: the largest change over 0.05 deg stays a small fraction of the peak.
  EXPECT_LT(max_jump, 0.01 * max_p);
  // Compression: the pressure rises from BDC (540) towards TDC (720).
  EXPECT_LT(t.PressurePa(560.0), t.PressurePa(620.0));
  EXPECT_LT(t.PressurePa(620.0), t.PressurePa(680.0));
}

TEST(CylinderPressureTest, IntakeChargeAirGivesNegativeDifferential) {
  GeneratedCylinderPressureParams p;
  p.evo_deg = 340.0;           // intake opening
  p.port_pressure_pa = 0.9e6;  // charge air
  p.dp_evo_pa = -0.75e6;       // cylinder below the port: the gas force opens the valve
  const CylinderPressureTable t = CylinderPressureTable::Generate(p, EngineGeometry{});
  EXPECT_NEAR(t.DifferentialPa(340.0), -0.75e6, 1e-6);
  EXPECT_NEAR(t.DifferentialPa(360.0) / -0.75e6, std::exp(-1.0), 1e-4);
  // Force on 2 intake poppets of 57.7 mm: about -3.9 kN, the "about 4 kN" of the spec.
  const double area = 2.0 * 0.25 * 3.14159265358979 * 0.0577 * 0.0577;
  EXPECT_NEAR(t.DifferentialPa(340.0) * area, -3.92e3, 10.0);
  for (double th = 0.0; th < 720.0; th += 0.5) EXPECT_GT(t.PressurePa(th), 0.0) << th;
}

TEST(CylinderPressureTest, RigRunWithZeroDpHasNoForceAfterEvo) {
  GeneratedCylinderPressureParams p;
  p.dp_evo_pa = 0.0;
  p.port_pressure_pa = 101325.0;
  const CylinderPressureTable t = CylinderPressureTable::Generate(p, EngineGeometry{});
  for (double th = 110.0; th < 540.0; th += 1.0) EXPECT_NEAR(t.DifferentialPa(th), 0.0, 1e-6);
}

TEST(CylinderPressureTest, GenerateValidation) {
  const EngineGeometry g;
  GeneratedCylinderPressureParams p;
  p.dp_evo_pa = -0.5e6;  // 0.3 MPa port: the cylinder would be below vacuum
  EXPECT_THROW(CylinderPressureTable::Generate(p, g), InputError);
  p = {};
  p.evo_deg = 600.0;  // after the compression start
  EXPECT_THROW(CylinderPressureTable::Generate(p, g), InputError);
  p = {};
  p.decay_constant_deg = 0.0;
  EXPECT_THROW(CylinderPressureTable::Generate(p, g), InputError);
  p = {};
  p.compression_ratio = 1.0;
  EXPECT_THROW(CylinderPressureTable::Generate(p, g), InputError);
  p = {};
  p.polytropic_exponent = 0.5;
  EXPECT_THROW(CylinderPressureTable::Generate(p, g), InputError);
}

TEST(CylinderPressureTest, TableInterpolatesLinearlyAndPeriodically) {
  const CylinderPressureTable t({0.0, 100.0, 200.0, 600.0}, {1e6, 3e6, 1e6, 2e6}, 0.5e6);
  EXPECT_DOUBLE_EQ(t.PressurePa(50.0), 2e6);
  EXPECT_DOUBLE_EQ(t.PressurePa(150.0), 2e6);
  EXPECT_DOUBLE_EQ(t.PressurePa(660.0), 1.5e6);  // wrap: 600 -> 720 (= 0)
  EXPECT_DOUBLE_EQ(t.PressurePa(-60.0), 1.5e6);
  EXPECT_DOUBLE_EQ(t.DifferentialPa(100.0), 2.5e6);
}

TEST(CylinderPressureTest, TableValidation) {
  EXPECT_THROW(CylinderPressureTable({0.0, 10.0}, {1e5}, 1e5), InputError);
  EXPECT_THROW(CylinderPressureTable({0.0, 0.0}, {1e5, 1e5}, 1e5), InputError);
  EXPECT_THROW(CylinderPressureTable({0.0, 800.0}, {1e5, 1e5}, 1e5), InputError);
  EXPECT_THROW(CylinderPressureTable({0.0, 10.0}, {1e5, -1.0}, 1e5), InputError);
  EXPECT_THROW(CylinderPressureTable({0.0, 10.0}, {1e5, 1e5}, -1.0), InputError);
  EXPECT_THROW(CylinderPressureTable({}, {}, 1e5), InputError);
}

TEST(CylinderPressureTest, NoLoadAndConstantDifferential) {
  const CylinderPressureTable none = CylinderPressureTable::NoLoad(101325.0);
  for (double th : {0.0, 110.0, 719.9}) EXPECT_DOUBLE_EQ(none.DifferentialPa(th), 0.0);
  const CylinderPressureTable c = CylinderPressureTable::ConstantDifferential(-0.75e6, 0.9e6);
  EXPECT_NEAR(c.DifferentialPa(123.0), -0.75e6, 1e-9);
  EXPECT_THROW(CylinderPressureTable::ConstantDifferential(-1e6, 0.9e6), InputError);
}

// Reference: monotone cubic Hermite (Fritsch-Butland slopes, periodic) after a binary search
// over the periodic table as stored, written here independently of the implementation.
double InterpolateByBinarySearch(const CylinderPressureTable& table, double theta_deg) {
  const std::vector<double>& th = table.ThetaDeg();
  const std::vector<double>& p = table.PressuresPa();
  const std::size_t n = th.size();
  const double x = th.front() + WrapCrankAngleDeg(theta_deg - th.front());
  std::size_t k = static_cast<std::size_t>(std::upper_bound(th.begin(), th.end(), x) - th.begin());
  k = (k == 0) ? 0 : std::min(k - 1, n - 2);
  auto slope = [&](std::size_t i) {  // at node i, periodic (node n-1 repeats node 0)
    const std::size_t left = (i == 0 || i == n - 1) ? n - 2 : i - 1;
    const std::size_t right = (i == n - 1) ? 0 : i;
    const double h0 = th[left + 1] - th[left], h1 = th[right + 1] - th[right];
    const double d0 = (p[left + 1] - p[left]) / h0, d1 = (p[right + 1] - p[right]) / h1;
    if (d0 * d1 <= 0.0) return 0.0;
    return 3.0 * (h0 + h1) / ((2.0 * h1 + h0) / d0 + (h1 + 2.0 * h0) / d1);
  };
  const double w = th[k + 1] - th[k];
  const double f = (x - th[k]) / w;
  const double f2 = f * f, f3 = f2 * f;
  return (2.0 * f3 - 3.0 * f2 + 1.0) * p[k] + (f3 - 2.0 * f2 + f) * slope(k) * w +
         (3.0 * f2 - 2.0 * f3) * p[k + 1] + (f3 - f2) * slope(k + 1) * w;
}

// The O(1) bucket lookup returns exactly what interpolation after a binary search returns, on
// the generated table (uniform grid plus corner angles), on an irregular measured-style table
// that does not start at 0 deg, at the table points themselves and for angles outside one period.
TEST(CylinderPressureTableTest, BucketLookupEqualsBinarySearchInterpolation) {
  const CylinderPressureTable generated = CylinderPressureTable::Generate({}, EngineGeometry{});
  const CylinderPressureTable irregular({3.0, 3.5, 90.0, 91.0, 91.2, 400.0, 719.0},
                                        {1e6, 2e6, 5e6, 4e6, 3.9e6, 0.4e6, 0.9e6}, 0.3e6);
  for (const CylinderPressureTable* table : {&generated, &irregular}) {
    for (double theta = -800.0; theta < 1500.0; theta += 0.0731) {
      ASSERT_NEAR(table->PressurePa(theta), InterpolateByBinarySearch(*table, theta), 1e-6)
          << theta;
    }
    for (double theta : table->ThetaDeg()) {
      ASSERT_NEAR(table->PressurePa(theta), InterpolateByBinarySearch(*table, theta), 1e-6)
          << theta;
      const double below = std::nextafter(theta, -1e9);
      ASSERT_NEAR(table->PressurePa(below), InterpolateByBinarySearch(*table, below), 1e-6)
          << below;
    }
  }
}

// The interpolant passes through every table point, stays within the range of its two
// neighbours (no overshoot), and is C1: its slope has no jump at a table point (the linear
// table put a kink there into the gas force the integrators see).
TEST(CylinderPressureTableTest, InterpolationIsMonotoneAndSmooth) {
  const CylinderPressureTable irregular({3.0, 3.5, 90.0, 91.0, 91.2, 400.0, 719.0},
                                        {1e6, 2e6, 5e6, 4e6, 3.9e6, 0.4e6, 0.9e6}, 0.3e6);
  const std::vector<double>& th = irregular.ThetaDeg();
  const std::vector<double>& p = irregular.PressuresPa();
  for (std::size_t k = 0; k + 1 < th.size(); ++k) {
    EXPECT_DOUBLE_EQ(irregular.PressurePa(th[k]), p[k]);
    const double lo = std::min(p[k], p[k + 1]), hi = std::max(p[k], p[k + 1]);
    for (double f = 0.05; f < 1.0; f += 0.05) {
      const double v = irregular.PressurePa(th[k] + f * (th[k + 1] - th[k]));
      EXPECT_GE(v, lo - 1e-6);
      EXPECT_LE(v, hi + 1e-6);
    }
  }
  const CylinderPressureTable generated = CylinderPressureTable::Generate({}, EngineGeometry{});
  const double d = 1e-5;
  for (double theta : {100.0, 150.5, 300.0, 600.0}) {  // table points of the 0.5 deg grid
    const double left = (generated.PressurePa(theta) - generated.PressurePa(theta - d)) / d;
    const double right = (generated.PressurePa(theta + d) - generated.PressurePa(theta)) / d;
    EXPECT_NEAR(left, right, 1e-3 * std::abs(right) + 1.0) << theta;
  }
}

}  // namespace
}  // namespace digihyd
