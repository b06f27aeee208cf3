#include "calibration/valve_response_model.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "valvebank/on_off_valve.h"

namespace digihyd {
namespace {

// The replay from a recorded command history must be the valvebank valve, edge for edge.
void CompareWithOnOffValve(ValveRamp ramp, std::uint64_t seed) {
  OnOffValveParams params;
  params.delay_on_s = 0.45e-3;
  params.transition_on_s = 0.6e-3;
  params.delay_off_s = 0.55e-3;
  params.transition_off_s = 0.4e-3;
  params.ramp = ramp;
  const OnOffValve valve(params);
  OnOffValveState state;
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> gap_samples(1, 25);  // 0.1 .. 2.5 ms between edges
  std::vector<double> time_s;
  std::vector<std::uint8_t> command;
  bool open = false;
  int next_edge = 5;
  for (int k = 0; k < 4000; ++k) {
    if (k == next_edge) {
      open = !open;
      next_edge = k + gap_samples(rng);
    }
    time_s.push_back(1e-4 * k);
    command.push_back(open ? 1 : 0);
  }
  bool initially_open = true;
  const std::vector<CommandEdge> edges = ExtractCommandEdges(time_s, command, &initially_open);
  EXPECT_FALSE(initially_open);
  ValveResponseReplay<double> replay;
  replay.Start(edges.data(), edges.size(), false,
               ValveTimes<double>{params.delay_on_s, params.transition_on_s, params.delay_off_s,
                                  params.transition_off_s},
               ramp == ValveRamp::kSmooth);
  int partial = 0;
  for (std::size_t k = 0; k < time_s.size(); ++k) {
    valve.Command(command[k] != 0, time_s[k], &state);
    for (double frac : {0.0, 0.37, 0.81}) {  // between samples, as an integrator asks
      const double t = time_s[k] + frac * 1e-4;
      const double expected = valve.Opening(t, state);
      EXPECT_NEAR(replay.At(t), expected, 1e-12) << "t = " << t;
      if (expected > 0.01 && expected < 0.99) ++partial;
    }
  }
  EXPECT_GT(partial, 500);  // the sequence exercises reversals mid-transition
}

TEST(ValveResponseModelTest, ReplayMatchesOnOffValveLinear) {
  CompareWithOnOffValve(ValveRamp::kLinear, 1);
}

TEST(ValveResponseModelTest, ReplayMatchesOnOffValveSmooth) {
  CompareWithOnOffValve(ValveRamp::kSmooth, 2);
}

TEST(ValveResponseModelTest, JetDerivativesMatchFiniteDifferences) {
  const std::vector<CommandEdge> edges = {{1e-3, true}, {1.8e-3, false}, {4e-3, true}};
  using J = ceres::Jet<double, 4>;
  const double base[4] = {0.5e-3, 0.6e-3, 0.4e-3, 0.7e-3};
  for (double t : {1.2e-3, 1.7e-3, 2.0e-3, 2.5e-3, 4.6e-3, 4.9e-3}) {
    ValveResponseReplay<J> replay;
    replay.Start(edges.data(), edges.size(), false,
                 ValveTimes<J>{J(base[0], 0), J(base[1], 1), J(base[2], 2), J(base[3], 3)}, false);
    const J x = replay.At(t);
    for (int q = 0; q < 4; ++q) {
      const double h = 1e-9;
      double plus[4] = {base[0], base[1], base[2], base[3]};
      double minus[4] = {base[0], base[1], base[2], base[3]};
      plus[q] += h;
      minus[q] -= h;
      ValveResponseReplay<double> rp, rm;
      rp.Start(edges.data(), edges.size(), false,
               ValveTimes<double>{plus[0], plus[1], plus[2], plus[3]}, false);
      rm.Start(edges.data(), edges.size(), false,
               ValveTimes<double>{minus[0], minus[1], minus[2], minus[3]}, false);
      const double fd = (rp.At(t) - rm.At(t)) / (2 * h);
      EXPECT_NEAR(x.v[q], fd, 1e-3 * (1.0 + std::abs(fd))) << "t " << t << " parameter " << q;
    }
  }
}

TEST(ValveResponseModelTest, PulseShorterThanTheDelayIsCancelled) {
  const std::vector<CommandEdge> edges = {{1e-3, true}, {1.3e-3, false}};
  ValveResponseReplay<double> replay;
  replay.Start(edges.data(), edges.size(), false,
               ValveTimes<double>{0.5e-3, 0.5e-3, 0.5e-3, 0.5e-3}, false);
  for (double t = 0.0; t < 4e-3; t += 1e-4) EXPECT_EQ(replay.At(t), 0.0);
}

}  // namespace
}  // namespace digihyd
