#include "plant/hydraulic_elements.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/units.h"

namespace digihyd {
namespace {

// Colebrook-White solved by fixed-point iteration: the implicit law Haaland approximates.
double Colebrook(double re, double rr) {
  double inv_sqrt = 8.0;
  for (int i = 0; i < 100; ++i) {
    inv_sqrt = -2.0 * std::log10(rr / 3.7 + 2.51 * inv_sqrt / re);
  }
  return 1.0 / (inv_sqrt * inv_sqrt);
}

TEST(FrictionFactorTest, LaminarBelow2300AndColebrookAbove4000) {
  for (double re : {10.0, 500.0, 2000.0, 2300.0}) {
    EXPECT_NEAR(DarcyFrictionFactor(re, 1e-5), 64.0 / re, 1e-12);
  }
  for (double re : {4000.0, 1e4, 1e5, 1e6}) {
    for (double rr : {1e-5, 1e-3}) {
      EXPECT_NEAR(DarcyFrictionFactor(re, rr), Colebrook(re, rr), 0.03 * Colebrook(re, rr))
          << "Re " << re << " rr " << rr;
    }
  }
}

TEST(FrictionFactorTest, ContinuousAndSmoothAcrossTheTransition) {
  // Value and slope of phi = lambda*Re are continuous at both ends of 2300..4000 and phi rises
  // monotonically, so the pipe drop is monotone in the flow.
  const double rough = std::pow(1e-5 / 3.7, 1.11);
  double last_phi = 0.0;
  for (double re = 2200.0; re <= 4100.0; re += 1.0) {
    double dphi;
    const double phi = FrictionPhi(re, rough, &dphi);
    EXPECT_GE(phi, last_phi);
    last_phi = phi;
    // Derivative against a central difference.
    double d1, d2;
    const double fd =
        (FrictionPhi(re + 1e-3, rough, &d1) - FrictionPhi(re - 1e-3, rough, &d2)) / 2e-3;
    if (std::abs(re - 2300.0) > 1e-2 && std::abs(re - 4000.0) > 1e-2) {
      EXPECT_NEAR(dphi, fd, 1e-5 + 1e-5 * std::abs(fd)) << re;
    }
  }
  for (double edge : {2300.0, 4000.0}) {
    double dl, dr;
    const double left = FrictionPhi(edge - 1e-7, rough, &dl);
    const double right = FrictionPhi(edge + 1e-7, rough, &dr);
    EXPECT_NEAR(left, right, 1e-6) << edge;
    EXPECT_NEAR(dl, dr, 1e-5) << edge;
    EXPECT_NEAR(DarcyFrictionFactor(edge - 1e-7, 1e-5), DarcyFrictionFactor(edge + 1e-7, 1e-5),
                1e-9);
  }
}

TEST(PipeTest, HagenPoiseuilleAtLowFlowAndDarcyWeisbachAtHighFlow) {
  const OilParams oil;
  const PipeParams pipe{0.010, 0.2, 1e-5};
  const PipeConstants c = PipeConstants::From(pipe, oil);
  const double a = pipe.AreaM2();
  // Laminar: dp = 32 mu L v / D^2.
  const double q_lam = 1e-6;
  double slope;
  const double dp_lam = PipePressureDrop(c, q_lam, &slope);
  EXPECT_NEAR(dp_lam, 32.0 * oil.viscosity_pa_s * 0.2 * (q_lam / a) / 1e-4, 1e-9 * dp_lam);
  EXPECT_NEAR(PipePressureDrop(c, -q_lam, &slope), -dp_lam, 1e-12);  // odd in q
  // 100 L/min in the 10 mm line: Re ~ 4500, turbulent; dp = lambda L/D rho v^2/2.
  const double q = units::Lpm(100.0);
  const double v = q / a;
  const double re = oil.density_kg_m3 * v * 0.010 / oil.viscosity_pa_s;
  ASSERT_GT(re, 4000.0);
  const double expected = DarcyFrictionFactor(re, 1e-5) * (0.2 / 0.010) * 0.5 * 850.0 * v * v;
  EXPECT_NEAR(PipePressureDrop(c, q, &slope), expected, 1e-9 * expected);
  // Slope against a central difference.
  double s1, s2;
  const double fd =
      (PipePressureDrop(c, q * 1.000001, &s1) - PipePressureDrop(c, q * 0.999999, &s2)) /
      (2e-6 * q);
  EXPECT_NEAR(slope, fd, 1e-5 * fd);
}

TEST(PipeTest, InverseRecoversTheFlow) {
  const OilParams oil;
  for (const PipeParams& pipe :
       {PipeParams{0.019, 2.0, 1e-5}, PipeParams{0.010, 0.2, 1e-5}, PipeParams{0.006, 0.5, 1e-5}}) {
    const PipeConstants c = PipeConstants::From(pipe, oil);
    for (double lpm : {0.01, 1.0, 20.0, 60.0, 150.0, 400.0}) {
      for (double sign : {1.0, -1.0}) {
        const double q = sign * units::Lpm(lpm);
        double slope;
        const double dp = PipePressureDrop(c, q, &slope);
        EXPECT_NEAR(PipeFlowFromDrop(c, dp), q, 1e-6 * std::abs(q)) << lpm << " L/min";
      }
    }
    EXPECT_EQ(PipeFlowFromDrop(c, 0.0), 0.0);
  }
}

TEST(SeriesOrificePipeTest, SplitsTheDropConsistently) {
  const OilParams oil;
  const PipeConstants pipe = PipeConstants::From(PipeParams{0.010, 0.2, 1e-5}, oil);
  const double k = FlowCoefficientFromRating(units::Lpm(100.0), 3.5e6);
  const double dp_t = 0.05e6;
  for (double x : {0.001, 0.1, 0.5, 1.0}) {
    for (double dp : {-20e6, -1e5, -1e3, 0.0, 2e3, 0.3e6, 3.5e6, 24e6}) {
      const SeriesFlow<double> s = SolveSeriesOrificePipe(k * x, dp, dp_t, pipe);
      double slope;
      // Each element sees its own drop at the common flow: the Newton solve converged.
      EXPECT_NEAR(s.q, k * x * OrificeG(s.dp_orifice, dp_t), 1e-12);
      EXPECT_NEAR(PipePressureDrop(pipe, s.q, &slope), s.dp_pipe, 1e-6 * std::abs(dp) + 1e-6)
          << "x " << x << " dp " << dp;
      EXPECT_DOUBLE_EQ(s.dp_orifice + s.dp_pipe, dp);
      // The pipe only takes a small part and the flow follows the drop's sign.
      EXPECT_GE(s.q * dp, 0.0);
      EXPECT_LE(std::abs(s.q), std::abs(k * x * OrificeG(dp, dp_t)) + 1e-15);
    }
  }
  // Wide open at 100 L/min the 10 mm line takes a few percent of the drop.
  const SeriesFlow<double> rated = SolveSeriesOrificePipe(k, 3.5e6, dp_t, pipe);
  EXPECT_GT(rated.dp_pipe, 0.01 * 3.5e6);
  EXPECT_LT(rated.dp_pipe, 0.1 * 3.5e6);
  // A closed edge passes nothing.
  const SeriesFlow<double> closed = SolveSeriesOrificePipe(0.0, 20e6, dp_t, pipe);
  EXPECT_EQ(closed.q, 0.0);
  EXPECT_EQ(closed.dp_pipe, 0.0);
}

}  // namespace
}  // namespace digihyd

namespace digihyd {
namespace {

// The series solve ends at rounding level over the whole operating range, from the default
// short actuator line (pipe share ~1 %, laminar) to long narrow rough lines where the pipe takes
// most of the drop (turbulent), both flow directions, edges from nearly closed to wide open.
TEST(SeriesOrificePipeTest, ConvergesToRoundingLevelOverTheOperatingRange) {
  const OilParams oil;
  const double dp_t = oil.orifice_transition_pa;
  for (const PipeParams& line : {PipeParams{0.010, 0.2, 1e-5}, PipeParams{0.010, 2.0, 1e-5},
                                 PipeParams{0.006, 2.0, 1e-3}, PipeParams{0.019, 2.0, 1e-5}}) {
    const PipeConstants pipe = PipeConstants::From(line, oil);
    double worst = 0.0;
    for (double rating_lpm : {10.0, 100.0, 400.0}) {
      const double k_full = FlowCoefficientFromRating(units::Lpm(rating_lpm), 3.5e6);
      for (double x = 1e-4; x <= 1.0; x *= 1.7) {
        for (double dp = 1.0; dp < 4e7; dp *= 1.4) {
          for (double sign : {1.0, -1.0}) {
            const SeriesFlow<double> s = SolveSeriesOrificePipe(k_full * x, sign * dp, dp_t, pipe);
            double slope;
            const double residual = PipePressureDrop(pipe, s.q, &slope) - s.dp_pipe;
            worst = std::max(worst, std::abs(residual) / dp);
            const double q_orifice = k_full * x * OrificeG(s.dp_orifice, dp_t);
            ASSERT_NEAR(s.q, q_orifice, 1e-13 * std::abs(q_orifice));
          }
        }
      }
    }
    EXPECT_LT(worst, 1e-11) << "D " << line.diameter_m << " m, L " << line.length_m << " m";
  }
}

}  // namespace
}  // namespace digihyd
