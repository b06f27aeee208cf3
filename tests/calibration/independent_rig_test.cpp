// The fit on logs of the independent rig simulator (tests/calibration/independent_rig/), a plant
// that is not the fit's model: another orifice law, a first-order-lag valve opening, its own
// supply, tank, line and sensor dynamics. Bounds from issue 12: ratings within 3 %, bulk modulus
// within 5 %, and the mismatch is reported.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "calibration/fit_report.h"
#include "calibration/rig_log.h"
#include "calibration/valve_fit.h"
#include "independent_rig.h"
#include "plant/plant_params.h"
#include "valvebank/bank_config.h"

namespace digihyd {
namespace {

ValveBanksConfig NominalBanks(int n) {
  ValveBanksConfig b = DefaultValveBanksConfig();
  b.supply_bank.valves.resize(static_cast<std::size_t>(n));
  b.tank_bank.valves.resize(static_cast<std::size_t>(n));
  if (n == 2) {  // configs/w20-exhaust-2p2.yaml
    const double p[2] = {5.8, 11.7}, t[2] = {10.5, 21.0};
    for (int i = 0; i < 2; ++i) {
      b.supply_bank.valves[static_cast<std::size_t>(i)].rating_m3s = p[i] * 1e-3 / 60.0;
      b.tank_bank.valves[static_cast<std::size_t>(i)].rating_m3s = t[i] * 1e-3 / 60.0;
    }
  }
  return b;
}

struct Outcome {
  FitSummary fit;
  independent_rig::RigParams rig;
  double worst_rating = 0.0, bulk = 0.0;
};

Outcome FitIndependentLog(int valves, double rate_hz, std::uint64_t seed, double duration_s) {
  Outcome o;
  o.rig = independent_rig::NominalRig(valves, 0.1, seed);
  independent_rig::RigRun run;
  run.sample_rate_hz = rate_hz;
  run.duration_s = duration_s;
  run.seed = seed;
  const std::string csv = independent_rig::ToCsv(independent_rig::Simulate(o.rig, run));
  const FitModel model = FitModelFromConfig(PlantParams{}, NominalBanks(valves));
  const RigLog log = ParseRigLog(csv, "independent.csv", RigLogLayoutOf(model));
  FitOptions options;
  o.fit = FitValveBanks(model, {log}, options);
  for (const FitValveEstimate& v : o.fit.valves) {
    const auto& bank = v.edge == 'P' ? o.rig.supply_valves : o.rig.tank_valves;
    const double q = bank[static_cast<std::size_t>(v.index - 1)].rating_lpm;
    o.worst_rating = std::max(o.worst_rating, std::abs(v.rating_lpm - q) / q);
  }
  o.bulk = std::abs(o.fit.bulk_modulus_pa - o.rig.bulk_modulus_pa) / o.rig.bulk_modulus_pa;
  return o;
}

void ExpectWithinBounds(int valves, double rate_hz, std::uint64_t seed) {
  const Outcome o = FitIndependentLog(valves, rate_hz, seed, 0.4);
  std::printf(
      "  %d+%d at %.0f kHz: worst rating error %.2f %%, bulk modulus error %+.2f %% (%.1f "
      "sigma GN, %.1f sigma HAC), residual %.1fx the noise floor %.1f kPa\n",
      valves, valves, rate_hz * 1e-3, 100 * o.worst_rating,
      100 * (o.fit.bulk_modulus_pa / o.rig.bulk_modulus_pa - 1.0),
      o.bulk * o.rig.bulk_modulus_pa / o.fit.bulk_modulus_pa_sigma,
      o.bulk * o.rig.bulk_modulus_pa / o.fit.bulk_modulus_pa_sigma_sandwich,
      o.fit.residual_to_noise, o.fit.noise_floor_pa * 1e-3);
  EXPECT_LT(o.worst_rating, 0.03);
  EXPECT_LT(o.bulk, 0.05);
  // The sensor noise (15 kPa) is recovered from the log, and the mismatch is reported.
  EXPECT_NEAR(o.fit.noise_floor_pa, 15e3, 6e3);
  EXPECT_TRUE(o.fit.model_mismatch);
  EXPECT_GT(o.fit.residual_to_noise, 3.0);
  ASSERT_FALSE(o.fit.largest_residual_windows.empty());
  const std::string warning = ModelMismatchWarning(o.fit);
  EXPECT_NE(warning.find("model mismatch: residual"), std::string::npos);
  EXPECT_NE(warning.find("see residuals.png"), std::string::npos);
  EXPECT_GT(o.fit.bulk_modulus_pa_sigma_sandwich, 0.0);
}

TEST(IndependentRigTest, Fit2plus2At5kHz) { ExpectWithinBounds(2, 5000, 11); }
TEST(IndependentRigTest, Fit2plus2At10kHz) { ExpectWithinBounds(2, 10000, 12); }
TEST(IndependentRigTest, Fit3plus3At5kHz) { ExpectWithinBounds(3, 5000, 13); }
TEST(IndependentRigTest, Fit3plus3At10kHz) { ExpectWithinBounds(3, 10000, 14); }

TEST(IndependentRigTest, SimulatorIsDeterministicAndWritesTheRigLogFormat) {
  const independent_rig::RigParams rig = independent_rig::NominalRig(3, 0.1, 5);
  independent_rig::RigRun run;
  run.duration_s = 0.05;
  run.sensors.pressure_spike_rate = 0.01;
  run.sensors.position_dropout_rate = 0.01;
  const std::string a = independent_rig::ToCsv(independent_rig::Simulate(rig, run));
  const std::string b = independent_rig::ToCsv(independent_rig::Simulate(rig, run));
  EXPECT_EQ(a, b);
  const RigLog log = ParseRigLog(a, "x.csv", RigLogLayout{3, 3, false});
  EXPECT_EQ(log.size(), 501u);
  EXPECT_EQ(log.metadata.at("opening_curve"), "first_order_lag");
  EXPECT_GT(log.p_supply_pa[0], 19e6);
}

}  // namespace
}  // namespace digihyd
