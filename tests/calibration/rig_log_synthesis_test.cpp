#include "calibration/rig_log_synthesis.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "core/config.h"
#include "core/units.h"

namespace digihyd {
namespace {

RigLogSynthesisOptions ShortClean() {
  RigLogSynthesisOptions o;
  o.duration_s = 0.4;
  o.add_noise = false;
  o.seed = 11;
  return o;
}

std::uint32_t Code(const std::vector<std::vector<std::uint8_t>>& cmd, std::size_t k) {
  std::uint32_t c = 0;
  for (std::size_t i = 0; i < cmd.size(); ++i) c |= static_cast<std::uint32_t>(cmd[i][k]) << i;
  return c;
}

TEST(RigLogSynthesisTest, PerturbedTrueRatingsAreReturnedAndWrittenAsMetadata) {
  RigLogSynthesisOptions o = ShortClean();
  o.rating_perturbation = 0.1;
  o.bulk_modulus_perturbation = 0.1;
  const ValveBanksConfig nominal = DefaultValveBanksConfig();
  const SynthesizedRigLog s = SynthesizeRigLog(PlantParams{}, nominal, o);
  int changed = 0;
  for (int e = 0; e < 2; ++e) {
    const ValveBankParams& n = e == 0 ? nominal.supply_bank : nominal.tank_bank;
    const ValveBankParams& t = e == 0 ? s.true_banks.supply_bank : s.true_banks.tank_bank;
    ASSERT_EQ(n.valves.size(), t.valves.size());
    for (std::size_t i = 0; i < n.valves.size(); ++i) {
      const double ratio = t.valves[i].rating_m3s / n.valves[i].rating_m3s;
      EXPECT_GE(ratio, 0.9);
      EXPECT_LE(ratio, 1.1);
      if (std::abs(ratio - 1.0) > 1e-3) ++changed;
      const std::string key =
          std::string("true_rating_") + (e == 0 ? "p" : "t") + std::to_string(i + 1) + "_lpm";
      EXPECT_NEAR(std::stod(s.log.metadata.at(key)), units::ToLpm(t.valves[i].rating_m3s), 1e-6);
    }
  }
  EXPECT_GE(changed, 5);
  EXPECT_NEAR(std::stod(s.log.metadata.at("true_bulk_modulus_mpa")),
              units::ToMPa(s.true_bulk_modulus_pa), 1e-3);
  EXPECT_EQ(s.log.metadata.at("sample_rate_hz"), "10000");
}

TEST(RigLogSynthesisTest, SeededAndDeterministic) {
  RigLogSynthesisOptions o = ShortClean();
  o.duration_s = 0.1;
  o.add_noise = true;
  o.rating_perturbation = 0.1;
  const SynthesizedRigLog a = SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o);
  const SynthesizedRigLog b = SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o);
  o.seed = 12;
  const SynthesizedRigLog c = SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o);
  ASSERT_EQ(a.log.size(), 1001u);
  EXPECT_EQ(a.log.p_a_pa, b.log.p_a_pa);
  EXPECT_EQ(a.log.position_m, b.log.position_m);
  EXPECT_NE(a.log.p_a_pa, c.log.p_a_pa);
}

TEST(RigLogSynthesisTest, PulseProgramExcitesEveryValveAloneAndInCombinations) {
  RigLogSynthesisOptions o = ShortClean();
  const SynthesizedRigLog s = SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o);
  std::set<std::uint32_t> supply_codes, tank_codes;
  for (std::size_t k = 0; k < s.log.size(); ++k) {
    supply_codes.insert(Code(s.log.cmd_supply, k));
    tank_codes.insert(Code(s.log.cmd_tank, k));
    // Never both edges at once in the open-loop program.
    EXPECT_TRUE(Code(s.log.cmd_supply, k) == 0 || Code(s.log.cmd_tank, k) == 0);
  }
  for (std::uint32_t c = 0; c < 8; ++c) {
    EXPECT_TRUE(supply_codes.count(c)) << "supply code " << c;
    EXPECT_TRUE(tank_codes.count(c)) << "tank code " << c;
  }
  // Several supply pressure levels (22, 25, 28 MPa set points).
  const auto [lo, hi] = std::minmax_element(s.log.p_supply_pa.begin(), s.log.p_supply_pa.end());
  EXPECT_GT(*hi - *lo, 3e6);
  // The actuator is lifted several millimetres and returns to its stop.
  const double y_max = *std::max_element(s.log.position_m.begin(), s.log.position_m.end());
  EXPECT_GT(y_max, 5e-3);
  EXPECT_LT(y_max, PlantParams{}.geometry.stroke_max_m);
  int returns = 0;  // lifted above 3 mm, then back below 0.5 mm
  bool lifted = false;
  for (double y : s.log.position_m) {
    if (y > 3e-3) lifted = true;
    if (lifted && y < 0.5e-3) {
      ++returns;
      lifted = false;
    }
  }
  EXPECT_GE(returns, 5);
}

TEST(RigLogSynthesisTest, PressureRespondsOnlyAfterTheValveDelay) {
  const PlantParams plant;
  const SynthesizedRigLog s = SynthesizeRigLog(plant, DefaultValveBanksConfig(), ShortClean());
  // First supply edge (a short pulse of valve 1 at rest, default delay 0.5 ms).
  std::size_t k0 = 0;
  while (k0 < s.log.size() && s.log.cmd_supply[0][k0] == 0) ++k0;
  ASSERT_LT(k0 + 20, s.log.size());
  const double p0 = s.log.p_a_pa[k0];
  EXPECT_NEAR(s.log.p_a_pa[k0 + 4], p0, 1e3);    // 0.4 ms: the valve has not moved yet
  EXPECT_GT(s.log.p_a_pa[k0 + 10], p0 + 0.5e6);  // 1.0 ms: it has opened
  // Physical ranges everywhere.
  for (std::size_t k = 0; k < s.log.size(); ++k) {
    EXPECT_GE(s.log.p_a_pa[k], plant.oil.vapour_pressure_pa - 1.0);
    EXPECT_LT(s.log.p_a_pa[k], 30e6);
    EXPECT_GT(s.log.position_m[k], -1e-4);
  }
}

TEST(RigLogSynthesisTest, SensorNoiseQuantizationAndGlitchesHaveTheRequestedStatistics) {
  RigLogSynthesisOptions o = ShortClean();
  const SynthesizedRigLog clean = SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o);
  o.add_noise = true;
  o.glitches.position_dropout_rate = 0.002;
  o.glitches.pressure_spike_rate = 0.002;
  const SynthesizedRigLog noisy = SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o);
  ASSERT_EQ(clean.log.size(), noisy.log.size());
  double sum = 0.0, sum_sq = 0.0, y_sq = 0.0;
  std::size_t n = 0, ny = 0, big = 0, zeros = 0;
  for (std::size_t k = 0; k < clean.log.size(); ++k) {
    const double e = noisy.log.p_a_pa[k] - clean.log.p_a_pa[k];
    if (std::abs(e) > 1e6) {
      ++big;
      continue;
    }
    sum += e;
    sum_sq += e * e;
    ++n;
    // quantized to the LSB
    const double q = noisy.log.p_a_pa[k] / o.noise.pressure_lsb_pa;
    EXPECT_NEAR(q, std::round(q), 1e-6);
    if (noisy.log.position_m[k] == 0.0) {
      if (clean.log.position_m[k] > 1e-3) ++zeros;  // a dropout while lifted
    } else {
      const double ey = noisy.log.position_m[k] - clean.log.position_m[k];
      y_sq += ey * ey;
      ++ny;
    }
  }
  const double samples = static_cast<double>(n), kept = static_cast<double>(ny);
  EXPECT_NEAR(sum / samples, 0.0, 3e3);
  EXPECT_NEAR(std::sqrt(sum_sq / samples), o.noise.pressure_sigma_pa,
              0.1 * o.noise.pressure_sigma_pa);
  EXPECT_NEAR(std::sqrt(y_sq / kept), o.noise.position_sigma_m, 0.15 * o.noise.position_sigma_m);
  EXPECT_GT(noisy.pressure_spikes, 0u);
  EXPECT_GT(noisy.position_dropouts, 0u);
  EXPECT_LE(big, noisy.pressure_spikes);
  EXPECT_GT(big, 0u);
  EXPECT_LE(zeros, noisy.position_dropouts);
  EXPECT_EQ(noisy.log.metadata.at("glitch_pressure_spikes"), std::to_string(noisy.pressure_spikes));
}

TEST(RigLogSynthesisTest, TrackingExcitationFollowsLiftEvents) {
  RigLogSynthesisOptions o = ShortClean();
  o.excitation = RigExcitation::kTracking;
  o.duration_s = 0.15;
  const SynthesizedRigLog s = SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o);
  const double y_max = *std::max_element(s.log.position_m.begin(), s.log.position_m.end());
  EXPECT_GT(y_max, 10e-3);  // the 12.5 and 17 mm events
  EXPECT_LT(y_max, PlantParams{}.geometry.stroke_max_m);
  std::set<std::uint32_t> codes;
  for (std::size_t k = 0; k < s.log.size(); ++k) codes.insert(Code(s.log.cmd_supply, k));
  EXPECT_GE(codes.size(), 4u);
  EXPECT_EQ(s.log.metadata.at("excitation"), "tracking");
}

TEST(RigLogSynthesisTest, WrittenLogReadsBackWithTheConfiguredLayout) {
  RigLogSynthesisOptions o = ShortClean();
  o.duration_s = 0.05;
  ValveBanksConfig banks = DefaultValveBanksConfig();
  banks.supply_bank.valves.resize(2);
  const SynthesizedRigLog s = SynthesizeRigLog(PlantParams{}, banks, o);
  const auto path = std::filesystem::temp_directory_path() / "digihyd_synth_test.csv";
  WriteRigLog(path.string(), s.log);
  const RigLog back = ReadRigLog(path.string(), RigLogLayout{2, 3, false});
  std::filesystem::remove(path);
  ASSERT_EQ(back.size(), s.log.size());
  EXPECT_EQ(back.metadata.at("true_rating_t3_lpm"), s.log.metadata.at("true_rating_t3_lpm"));
  EXPECT_NEAR(back.p_a_pa[200], s.log.p_a_pa[200], 1e-8 * s.log.p_a_pa[200]);  // %.9g
}

TEST(RigLogSynthesisTest, InvalidOptionsAreInputErrors) {
  RigLogSynthesisOptions o = ShortClean();
  o.duration_s = -1.0;
  EXPECT_THROW(SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o), InputError);
  o = ShortClean();
  o.rating_perturbation = 1.5;
  EXPECT_THROW(SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o), InputError);
  o = ShortClean();
  o.plant_step_s = 1e-3;  // longer than the sample interval
  EXPECT_THROW(SynthesizeRigLog(PlantParams{}, DefaultValveBanksConfig(), o), InputError);
}

}  // namespace
}  // namespace digihyd
