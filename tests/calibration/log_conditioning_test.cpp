#include "calibration/log_conditioning.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "plant/plant_params.h"

namespace digihyd::fit {
namespace {

ValveBanksConfig Banks(int n) {
  ValveBanksConfig b = DefaultValveBanksConfig();
  b.supply_bank.valves.resize(static_cast<std::size_t>(n));
  b.tank_bank.valves.resize(static_cast<std::size_t>(n));
  return b;
}

// A hand-made 2+2 log: 10 kHz, at rest, p_A flat at 5 MPa plus seeded white noise of `sigma`;
// valve P1 pulses at `pulse_at` samples.
RigLog HandLog(std::size_t n, double sigma, std::size_t pulse_at, std::size_t pulse_length) {
  RigLogLayout layout;
  layout.supply_valves = 2;
  layout.tank_valves = 2;
  RigLog log = RigLog::Empty(layout);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, sigma);
  for (std::size_t k = 0; k < n; ++k) {
    const bool open = k >= pulse_at && k < pulse_at + pulse_length;
    log.AppendBankSample(1e-4 * static_cast<double>(k), 0.0, 25e6, 5e6 + noise(rng), 0.2e6,
                         open ? 1u : 0u, 0u);
  }
  return log;
}

TEST(LogConditioningTest, NoiseFloorIsTheSensorNoiseOfTheQuietSamples) {
  const FitModel model = FitModelFromConfig(PlantParams{}, Banks(2));
  const RigLog log = HandLog(2000, 15e3, 1000, 10);
  const PreparedLog p = PrepareLog(log, model, FitOptions{});
  // Quiet: every valve closed and settled (2 x the longest response, >= 1 ms) after the pulse.
  EXPECT_GT(p.quiet_samples, 1800u);
  EXPECT_LT(p.quiet_samples, 1990u);
  EXPECT_NEAR(p.noise_floor_pa, 15e3, 1.5e3);
}

TEST(LogConditioningTest, InputGlitchesAreFlaggedAndTheMeasuredOutputKeptRaw) {
  const FitModel model = FitModelFromConfig(PlantParams{}, Banks(2));
  RigLog log = HandLog(600, 10e3, 100, 10);
  log.p_supply_pa[300] += 5e6;  // a spike on an input
  log.p_a_pa[400] += 5e6;       // a spike on the output
  const PreparedLog p = PrepareLog(log, model, FitOptions{});
  EXPECT_TRUE(p.input_glitch[300]);
  EXPECT_FALSE(p.input_glitch[400]);
  EXPECT_TRUE(p.pa_glitch[400]);
  EXPECT_NEAR(p.ps2[300], 25e6, 0.1e6);        // cleaned input
  EXPECT_EQ(p.pa_meas[400], log.p_a_pa[400]);  // stage 2 output as measured
  // Command edges of P1 at the samples that first show the new command.
  ASSERT_EQ(p.edges[0].size(), 2u);
  EXPECT_NEAR(p.edges[0][0].time_s, 0.0100, 1e-12);
  EXPECT_TRUE(p.edges[0][0].open);
  EXPECT_NEAR(p.edges[0][1].time_s, 0.0110, 1e-12);
  EXPECT_FALSE(p.initially_open[0]);
  EXPECT_NEAR(MedianSampleInterval(p), 1e-4, 1e-12);
}

TEST(LogConditioningTest, UnusableSamplesAreMaskedOut) {
  const FitModel model = FitModelFromConfig(PlantParams{}, Banks(2));
  RigLog log = HandLog(400, 10e3, 100, 10);
  log.position_m[200] = std::nan("");
  const PreparedLog p = PrepareLog(log, model, FitOptions{});
  EXPECT_FALSE(p.usable[200]);
  EXPECT_TRUE(std::isnan(p.pa_meas[200]));
  EXPECT_TRUE(p.usable[199]);
}

// A replay must start where the valve was at rest: back over edges closer than settle_s.
TEST(LogConditioningTest, TracksReachBackToTheLastEdgeAtRest) {
  PreparedLog log;
  log.edges.resize(3);
  log.initially_open = {false, false, true};
  log.edges[0] = {{1.000, true}, {1.010, false}, {1.0105, true}, {1.012, false}};
  // valve 1: no edges, closed throughout; valve 2: open throughout
  const double settle = 6e-3;
  const std::vector<ValveTrack> t = TracksFor(log, 1.011, 1.020, settle);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].valve, 0);
  // 1.0105 lies within settle of 1.010, which lies 10 ms after 1.000: the valve rested open
  // before 1.010, and the replay starts there.
  EXPECT_EQ(t[0].edges, log.edges[0].data() + 1);
  EXPECT_EQ(t[0].count, 3u);
  EXPECT_TRUE(t[0].initially_open);
  EXPECT_EQ(t[1].valve, 2);
  EXPECT_TRUE(t[1].initially_open);
  EXPECT_EQ(t[1].count, 0u);
  // Long after the last edge the valve rests at its last command: no edges to replay.
  EXPECT_TRUE(TracksFor(log, 1.100, 1.200, settle).size() == 1u);
}

TEST(LogConditioningTest, MedianAbsOfSignedValues) {
  EXPECT_DOUBLE_EQ(MedianAbs({-3.0, 1.0, 2.0}), 2.0);
  EXPECT_DOUBLE_EQ(MedianAbs({}), 0.0);
}

}  // namespace
}  // namespace digihyd::fit
