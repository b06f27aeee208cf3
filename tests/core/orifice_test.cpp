#include "core/orifice.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/units.h"

namespace digihyd {
namespace {

constexpr double kDpT = 0.05e6;  // transition pressure [Pa]

TEST(OrificeTest, FiniteSlopeAtZeroIsOneOverSqrtDpT) {
  EXPECT_DOUBLE_EQ(OrificeG(0.0, kDpT), 0.0);
  EXPECT_NEAR(OrificeGDerivative(0.0, kDpT), 1.0 / std::sqrt(kDpT), 1e-15);
  // Near zero the law is laminar: g ~ dp / sqrt(dp_t).
  const double dp = 1e-3 * kDpT;
  EXPECT_NEAR(OrificeG(dp, kDpT) / (dp / std::sqrt(kDpT)), 1.0, 1e-6);
}

TEST(OrificeTest, OddSoReverseFlowThroughAnOpenValve) {
  for (double dp : {1.0, 1e3, 0.05e6, 3.5e6, 25e6}) {
    EXPECT_DOUBLE_EQ(OrificeG(-dp, kDpT), -OrificeG(dp, kDpT)) << dp;
    EXPECT_DOUBLE_EQ(OrificeGDerivative(-dp, kDpT), OrificeGDerivative(dp, kDpT)) << dp;
  }
  const double k = FlowCoefficientFromRating(units::Lpm(100.0), units::MPa(3.5));
  EXPECT_LT(OrificeFlow(k, 1.0, -1e6, kDpT), 0.0);
}

TEST(OrificeTest, TurbulentSqrtAsymptote) {
  // g / sqrt(dp) = (1 + (dp_t/dp)^2)^(-1/4) -> 1 - (dp_t/dp)^2 / 4.
  for (double dp : {1e6, 3.5e6, 25e6}) {
    const double ratio = OrificeG(dp, kDpT) / std::sqrt(dp);
    EXPECT_NEAR(ratio, std::pow(1.0 + (kDpT / dp) * (kDpT / dp), -0.25), 1e-14);
    EXPECT_NEAR(ratio, 1.0, 0.25 * (kDpT / dp) * (kDpT / dp) * 1.01) << dp;
  }
}

TEST(OrificeTest, RatingReproducesNominalFlow) {
  // 100 L/min at 3.5 MPa: a fully open edge passes the rating at the rating pressure drop
  // (the laminar rounding at dp_t = 0.05 MPa costs 0.005 %).
  const double k = FlowCoefficientFromRating(units::Lpm(100.0), units::MPa(3.5));
  const double q = OrificeFlow(k, 1.0, units::MPa(3.5), kDpT);
  EXPECT_NEAR(units::ToLpm(q), 100.0, 0.01);
  EXPECT_NEAR(OrificeFlow(k, 0.5, units::MPa(3.5), kDpT), 0.5 * q, 1e-15);  // linear in x
  // Four times the pressure drop gives twice the flow.
  EXPECT_NEAR(OrificeFlow(k, 1.0, units::MPa(14.0), kDpT) / q, 2.0, 1e-4);
}

TEST(OrificeTest, DerivativeMatchesFiniteDifference) {
  for (double dp : {-20e6, -1e6, -0.05e6, -1e3, 0.0, 1e3, 0.02e6, 0.05e6, 0.3e6, 5e6, 20e6}) {
    const double h = 1e-4 * std::max(kDpT, std::abs(dp));
    const double numeric = (OrificeG(dp + h, kDpT) - OrificeG(dp - h, kDpT)) / (2 * h);
    EXPECT_NEAR(OrificeGDerivative(dp, kDpT), numeric, 1e-7 * std::abs(numeric) + 1e-12) << dp;
  }
}

TEST(OrificeTest, ContinuousAndMonotoneThroughZero) {
  double prev = OrificeG(-0.2e6, kDpT);
  for (double dp = -0.2e6 + 50.0; dp <= 0.2e6; dp += 50.0) {
    const double g = OrificeG(dp, kDpT);
    EXPECT_GT(g, prev) << dp;  // strictly increasing: no flat spot, no jump
    EXPECT_LT(g - prev, 50.0 / std::sqrt(kDpT) * 1.0001) << dp;  // slope bounded by g'(0)
    prev = g;
  }
}

// The controllers' two-lane form: within 4 ulps of OrificeG() (3 seen) from the laminar band to the
// relief pressure, both signs, zero and both lanes independent of each other.
TEST(OrificeTest, PairWithinFourUlpsOfOrificeG) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> exponent(-2.0, 8.0);  // |dp| 0.01 Pa .. 100 MPa
  std::bernoulli_distribution negative(0.3);
  int max_ulps = 0;
  for (int k = 0; k < 20000; ++k) {
    double dp[2];
    for (double& d : dp) d = (negative(rng) ? -1.0 : 1.0) * std::pow(10.0, exponent(rng));
    if (k == 0) dp[0] = 0.0;
    double g[2];
    OrificeGPair(dp[0], dp[1], kDpT, &g[0], &g[1]);
    for (int i = 0; i < 2; ++i) {
      const double ref = OrificeG(dp[i], kDpT);
      ASSERT_EQ(std::signbit(g[i]), std::signbit(ref)) << dp[i];
      const double ulp = std::nextafter(std::abs(ref), INFINITY) - std::abs(ref);
      const int ulps = ref == 0.0 ? (g[i] == 0.0 ? 0 : 99)
                                  : static_cast<int>(std::lround(std::abs(g[i] - ref) / ulp));
      max_ulps = std::max(max_ulps, ulps);
      ASSERT_LE(ulps, 4) << "dp " << dp[i] << " g " << g[i] << " OrificeG " << ref;
    }
  }
  RecordProperty("max_ulps", max_ulps);
}

TEST(OrificeTest, WorksWithFloatTemplateArgument) {
  const float g = OrificeG(1.0e6f, 5.0e4f);
  EXPECT_NEAR(g, std::sqrt(1e6) * std::pow(1.0 + 0.0025, -0.25), 0.1);
}

}  // namespace
}  // namespace digihyd
