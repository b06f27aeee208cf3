#include "calibration/signal_conditioning.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace digihyd {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(SignalConditioningTest, NoiseSigmaIgnoresTheSmoothSignalAndIsolatedGlitches) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<double> x;
  for (int k = 0; k < 20000; ++k) {
    const double t = 1e-4 * k;
    double v = 5e6 * std::sin(2.0 * 3.14159 * 20.0 * t) + 20e3 * gauss(rng);
    if (k % 997 == 0) v += 4e6;  // spikes
    x.push_back(v);
  }
  x[100] = kNaN;
  EXPECT_NEAR(RobustNoiseSigma(x), 20e3, 0.05 * 20e3);
}

TEST(SignalConditioningTest, HampelFlagsSpikesAndDropoutsButNotRampsOrSteps) {
  std::vector<double> x;
  for (int k = 0; k < 200; ++k) {
    // a fast ramp (2.7 MPa per sample, a pressure rise through a wide-open valve), then flat
    x.push_back(k < 50 ? 0.2e6 : (k < 60 ? 0.2e6 + 2.7e6 * (k - 50) : 27.2e6));
  }
  std::vector<double> with_glitch = x;
  with_glitch[30] += 5e6;  // spike on the flat part
  with_glitch[150] = 0.0;  // dropout
  std::vector<double> cleaned;
  std::vector<std::uint8_t> flagged;
  const std::size_t n = HampelFilter(with_glitch, 3, 6.0, 10e3, &cleaned, &flagged);
  EXPECT_EQ(n, 2u);
  EXPECT_TRUE(flagged[30]);
  EXPECT_TRUE(flagged[150]);
  EXPECT_DOUBLE_EQ(cleaned[30], x[30]);
  EXPECT_DOUBLE_EQ(cleaned[150], x[150]);
  for (int k = 45; k < 65; ++k) EXPECT_FALSE(flagged[k]) << k;  // the ramp and its corners
}

TEST(SignalConditioningTest, HampelFindsADropoutOnAFastRamp) {
  // Actuator moving at 0.3 mm per sample (3 m/s at 10 kHz), one sample reads 0.
  std::vector<double> y;
  for (int k = 0; k < 40; ++k) y.push_back(6.2e-3 - 0.3e-3 * k + 1e-5 * k * k);
  std::vector<double> glitched = y;
  glitched[15] = 0.0;
  std::vector<double> cleaned;
  std::vector<std::uint8_t> flagged;
  EXPECT_EQ(HampelFilter(glitched, 3, 6.0, 1e-6, &cleaned, &flagged), 1u);
  EXPECT_TRUE(flagged[15]);
  EXPECT_NEAR(cleaned[15], y[15], 1e-4);  // within the local curvature
}

TEST(SignalConditioningTest, LocalPolynomialIsExactForPolynomialsOnAnIrregularGrid) {
  std::vector<double> t, x;
  double tk = 0.0;
  for (int k = 0; k < 100; ++k) {
    tk += 1e-4 * (1.0 + 0.3 * std::sin(1.7 * k));  // non-uniform sampling
    t.push_back(tk);
    x.push_back(2.0 + 30.0 * tk - 400.0 * tk * tk + 1e4 * tk * tk * tk);
  }
  x[40] = kNaN;  // a missing sample
  std::vector<double> value, slope;
  LocalPolynomialFit(t, x, 5, 3, &value, &slope);
  for (int k = 0; k < 100; ++k) {
    const double tt = t[k];
    EXPECT_NEAR(value[k], 2.0 + 30.0 * tt - 400.0 * tt * tt + 1e4 * tt * tt * tt, 1e-9) << k;
    EXPECT_NEAR(slope[k], 30.0 - 800.0 * tt + 3e4 * tt * tt, 1e-6) << k;
  }
}

TEST(SignalConditioningTest, SlopeOfANoisySineIsUnbiasedAndSmoothed) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double w = 2.0 * 3.14159265 * 50.0;
  std::vector<double> t, x;
  for (int k = 0; k < 2000; ++k) {
    t.push_back(1e-4 * k);
    x.push_back(std::sin(w * t.back()) + 1e-3 * gauss(rng));
  }
  std::vector<double> slope;
  LocalPolynomialFit(t, x, 6, 3, nullptr, &slope);
  double sum_sq = 0.0;
  for (int k = 10; k < 1990; ++k) {
    const double e = slope[k] - w * std::cos(w * t[k]);
    sum_sq += e * e;
  }
  // The raw difference quotient would have noise sqrt(2)*1e-3/1e-4 = 14 1/s.
  EXPECT_LT(std::sqrt(sum_sq / 1980.0), 0.03 * w);
}

TEST(SignalConditioningTest, MissingTimesAtTheWindowEdgeDoNotSpoilTheFit) {
  std::vector<double> t, x;
  for (int k = 0; k < 40; ++k) {
    t.push_back(1e-4 * k);
    x.push_back(3.0 + 2e3 * t.back());
  }
  t[20] = kNaN;  // a sample without a time (unusable)
  x[20] = kNaN;
  std::vector<double> value, slope;
  LocalPolynomialFit(t, x, 4, 2, &value, &slope);
  for (int k = 0; k < 40; ++k) {
    if (k == 20) continue;
    EXPECT_NEAR(value[k], 3.0 + 2e3 * t[k], 1e-9) << k;
    EXPECT_NEAR(slope[k], 2e3, 1e-6) << k;
  }
}

TEST(SignalConditioningTest, TooFewSamplesGiveNaN) {
  std::vector<double> t = {0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0};
  std::vector<double> x = {1.0, kNaN, kNaN, kNaN, kNaN, kNaN, 2.0};
  std::vector<double> value;
  LocalPolynomialFit(t, x, 3, 2, &value, nullptr);
  EXPECT_TRUE(std::isnan(value[3]));
  EXPECT_THROW(LocalPolynomialFit(t, x, 1, 2, &value, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace digihyd
