#include "plant/rk4_step.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace digihyd {
namespace {

// dx/dt = -x + sin(t): fourth order, halving h divides the error by about 16.
TEST(Rk4StepTest, ConvergesAtFourthOrder) {
  auto rate = [](double t, double x) { return -x + std::sin(t); };
  auto exact = [](double t) { return 1.5 * std::exp(-t) + 0.5 * (std::sin(t) - std::cos(t)); };
  auto error = [&](int steps) {
    double x = 1.0;  // exact(0)
    const double h = 1.0 / steps;
    for (int i = 0; i < steps; ++i) x = Rk4Step(i * h, h, x, rate);
    return std::abs(x - exact(1.0));
  };
  const double ratio = error(10) / error(20);
  EXPECT_GT(ratio, 14.0);
  EXPECT_LT(ratio, 18.0);
}

TEST(Rk4StepTest, StageTimesAreInOrder) {
  std::vector<double> times;
  Rk4Step(2.0, 0.5, 0.0, [&](double t, double) {
    times.push_back(t);
    return 1.0;
  });
  EXPECT_EQ(times, (std::vector<double>{2.0, 2.25, 2.25, 2.5}));
}

}  // namespace
}  // namespace digihyd
