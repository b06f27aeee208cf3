#include "sim/variability.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "sim/closed_loop.h"
#include "sim/run_config.h"
#include "sim/run_output.h"

namespace digihyd {
namespace {

RunConfig NoisyP(const std::string& noise) {
  return ParseRunConfig(
      "controller:\n  kind: p\n  p: {kp_open_per_m: 76.3, close_factor: 1.6}\n"
      "  advance: {open_ms: 2.65, close_ms: 2.5}\nnoise:\n" +
          noise,
      "noisy.yaml");
}

// summary.json without the two wall-clock fields (the only ones a machine's load changes).
std::string Summary(const RunConfig& cfg, int cycles) {
  RunOptions o;
  o.cycles = cycles;
  o.record_trace = false;
  const RunResult r = RunClosedLoop(cfg, o);
  nlohmann::json j = SummaryJson(r, cfg.yaml_text, cfg.simulation.settled_cycles);
  j.erase("wall_time_s");
  j.erase("real_time_factor");
  return j.dump(2);
}

TEST(VariabilityTest, DefaultPresetAndOverrides) {
  const RunConfig c = NoisyP("  level: default\n  seed: 7\n  supply_ripple_mpa: 0.5\n");
  EXPECT_DOUBLE_EQ(c.noise.position_noise_m, 5e-6);
  EXPECT_DOUBLE_EQ(c.noise.cylinder_pressure_variation, 0.03);
  EXPECT_DOUBLE_EQ(c.noise.supply_ripple_pa, 0.5e6);
  EXPECT_EQ(c.noise.seed, 7u);
  EXPECT_TRUE(c.noise.VariesPlant());
  const RunConfig none = NoisyP("  level: none\n");
  EXPECT_FALSE(none.noise.VariesPlant());
  EXPECT_EQ(none.noise.position_noise_m, 0.0);
  EXPECT_THROW(NoisyP("  level: loud\n"), ConfigError);
}

TEST(VariabilityTest, SameSeedSameSummaryByteForByte) {
  const RunConfig a = NoisyP("  level: default\n  seed: 11\n");
  const std::string s1 = Summary(a, 3), s2 = Summary(a, 3);
  EXPECT_EQ(s1, s2);
  const RunConfig b = NoisyP("  level: default\n  seed: 12\n");
  EXPECT_NE(Summary(b, 3), s1);
}

TEST(VariabilityTest, CycleDrawsScaleTheLoadAndMoveTheSupply) {
  const RunConfig cfg = NoisyP("  cylinder_pressure_variation: 0.1\n  supply_variation_mpa: 0.5\n");
  ActuatorPlant plant(cfg.plant, cfg.cylinder_pressure);
  RunVariability v(cfg.noise, cfg.plant, cfg.cylinder_pressure);
  const double theta = cfg.profile.OpenStartDeg();
  const double dp0 = cfg.cylinder_pressure.DifferentialPa(theta);
  ASSERT_GT(dp0, 1e5);
  double lo = 10.0, hi = 0.0;
  for (int i = 0; i < 50; ++i) {
    v.BeginCycle(&plant);
    const double s = plant.cylinder_pressure().DifferentialPa(theta) / dp0;
    EXPECT_NEAR(s, v.cycle_load_scale(), 1e-9);
    EXPECT_DOUBLE_EQ(plant.params().supply.set_pressure_pa, v.cycle_supply_pa());
    // The accumulator's charge and the relief setting stay where they were.
    EXPECT_NEAR(plant.params().supply.PrechargePressurePa(), cfg.plant.supply.PrechargePressurePa(),
                1e-3);
    EXPECT_NEAR(plant.params().supply.ReliefCrackPressurePa(),
                cfg.plant.supply.ReliefCrackPressurePa(), 1e-3);
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  EXPECT_LT(lo, 0.95);
  EXPECT_GT(hi, 1.05);
}

TEST(VariabilityTest, RippleFollowsTheSinusoid) {
  const RunConfig cfg = NoisyP("  supply_ripple_mpa: 0.2\n  supply_ripple_hz: 100\n");
  ActuatorPlant plant(cfg.plant, cfg.cylinder_pressure);
  RunVariability v(cfg.noise, cfg.plant, cfg.cylinder_pressure);
  v.BeginCycle(&plant);
  double lo = 1e99, hi = -1e99;
  for (int k = 0; k < 100; ++k) {  // one period at 0.1 ms
    const double r = v.SupplyRipplePa(k * 1e-4);
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  EXPECT_NEAR(hi - lo, 0.4e6, 0.01e6);
  EXPECT_NEAR(0.5 * (hi + lo), 0.0, 0.01e6);
  // One period later the same value (the phase is fixed per run).
  EXPECT_NEAR(v.SupplyRipplePa(0.0123), v.SupplyRipplePa(0.0123 + 0.01), 1e-3);
  // Without ripple: nothing.
  const RunConfig quiet = NoisyP("  supply_ripple_mpa: 0\n");
  RunVariability none(quiet.noise, quiet.plant, quiet.cylinder_pressure);
  EXPECT_EQ(none.SupplyRipplePa(0.0042), 0.0);
}

// The ripple reaches the plant as its compensator setting: in a closed-loop run with only a
// ripple the supply rail follows it: a 0.5 MPa ripple widens the rail pressure's spread over a
// cycle by 0.27 MPa (the accumulator filters it; the former plant rebuild gave the same).
TEST(VariabilityTest, RippleMovesTheSupplyRail) {
  auto rail_spread = [](const std::string& noise) {
    RunConfig cfg = NoisyP(noise);
    RunOptions o;
    o.cycles = 2;
    o.record_trace = true;
    const RunResult r = RunClosedLoop(cfg, o);
    const auto it = std::find(r.trace.columns.begin(), r.trace.columns.end(), "p_rail_pa");
    EXPECT_NE(it, r.trace.columns.end());
    const std::size_t col = static_cast<std::size_t>(it - r.trace.columns.begin());
    const std::size_t width = r.trace.columns.size();
    double lo = 1e99, hi = -1e99;
    for (std::size_t i = r.trace.rows() / 2; i < r.trace.rows(); ++i) {  // the second cycle
      lo = std::min(lo, r.trace.values[i * width + col]);
      hi = std::max(hi, r.trace.values[i * width + col]);
    }
    return hi - lo;
  };
  const double calm = rail_spread("  supply_ripple_mpa: 0\n");
  const double rippled = rail_spread("  supply_ripple_mpa: 0.5\n  supply_ripple_hz: 225\n");
  EXPECT_GT(rippled, calm + 0.2e6) << "calm " << calm << " Pa, rippled " << rippled << " Pa";
}

}  // namespace
}  // namespace digihyd
