// The fit on logs of the independent rig simulator (tests/calibration/independent_rig/), a plant
// that is not the fit's model: another orifice law, a first-order-lag valve opening, its own
// supply, tank, line and sensor dynamics. Bounds from issue 12: ratings within 3 %, bulk modulus
// within 5 %, and the mismatch is reported.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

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
  EXPECT_GT(o.fit.residual_to_noise, FitOptions{}.mismatch_ratio);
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

// Two logs of the same hardware at two operating points: 20 MPa supply with cool oil (B = 1.25
// GPa) and 28 MPa with warm oil (B = 1.05 GPa). By default each log gets its own B and the
// valves one set of parameters; with a shared B the one value lies between the two.
TEST(IndependentRigTest, TwoLogsAtTwoOperatingPointsGetOneBulkModulusEach) {
  const independent_rig::RigParams base = independent_rig::NominalRig(2, 0.1, 21);
  const double set_pa[2] = {20e6, 28e6}, bulk_pa[2] = {1.25e9, 1.05e9};
  const FitModel model = FitModelFromConfig(PlantParams{}, NominalBanks(2));
  std::vector<RigLog> logs;
  for (int i = 0; i < 2; ++i) {
    independent_rig::RigParams rig = base;
    rig.set_pressures_pa = {set_pa[i]};
    rig.bulk_modulus_pa = bulk_pa[i];
    independent_rig::RigRun run;
    run.sample_rate_hz = 5000;
    run.duration_s = 0.3;
    run.seed = static_cast<std::uint64_t>(31 + i);
    logs.push_back(ParseRigLog(independent_rig::ToCsv(independent_rig::Simulate(rig, run)),
                               "log" + std::to_string(i + 1) + ".csv", RigLogLayoutOf(model)));
  }
  auto worst_rating = [&](const FitSummary& fit) {
    double worst = 0.0;
    for (const FitValveEstimate& v : fit.valves) {
      const auto& bank = v.edge == 'P' ? base.supply_valves : base.tank_valves;
      const double q = bank[static_cast<std::size_t>(v.index - 1)].rating_lpm;
      worst = std::max(worst, std::abs(v.rating_lpm - q) / q);
    }
    return worst;
  };
  const FitSummary own = FitValveBanks(model, logs, FitOptions{});
  ASSERT_EQ(own.logs.size(), 2u);
  EXPECT_TRUE(own.bulk_modulus_per_log);
  const double e1 = own.logs[0].bulk_modulus_pa / bulk_pa[0] - 1.0;
  const double e2 = own.logs[1].bulk_modulus_pa / bulk_pa[1] - 1.0;
  std::printf(
      "  B per log: %+.2f %%, %+.2f %% (HAC sigma %.2f %%, %.2f %%), worst rating %.2f %%; "
      "residual RMS %.1f / %.1f kPa\n",
      100 * e1, 100 * e2, 100 * own.logs[0].bulk_modulus_pa_sigma_sandwich / bulk_pa[0],
      100 * own.logs[1].bulk_modulus_pa_sigma_sandwich / bulk_pa[1], 100 * worst_rating(own),
      own.logs[0].residual_rms * 1e-3, own.logs[1].residual_rms * 1e-3);
  EXPECT_LT(std::abs(e1), 0.05);
  EXPECT_LT(std::abs(e2), 0.05);
  EXPECT_LT(worst_rating(own), 0.03);
  EXPECT_EQ(own.logs[0].file, "log1.csv");
  int bulk_rows = 0;
  for (const FitParameter& p : own.parameters) bulk_rows += p.name.rfind("bulk_modulus", 0) == 0;
  EXPECT_EQ(bulk_rows, 2);
  EXPECT_NE(FitSummaryTable(own).find("log2.csv"), std::string::npos);

  FitOptions shared_options;
  shared_options.share_bulk_modulus = true;
  const FitSummary shared = FitValveBanks(model, logs, shared_options);
  EXPECT_FALSE(shared.bulk_modulus_per_log);
  EXPECT_DOUBLE_EQ(shared.logs[0].bulk_modulus_pa, shared.logs[1].bulk_modulus_pa);
  EXPECT_GT(shared.bulk_modulus_pa, own.logs[1].bulk_modulus_pa);
  EXPECT_LT(shared.bulk_modulus_pa, own.logs[0].bulk_modulus_pa);
  std::printf("  shared B %.0f MPa, residual RMS %.1f / %.1f kPa\n", shared.bulk_modulus_pa * 1e-6,
              shared.logs[0].residual_rms * 1e-3, shared.logs[1].residual_rms * 1e-3);
}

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

// Twenty seeded independent-rig logs (2+2, 10 kHz, 0.3 s; ratings perturbed by up to 10 %):
// every fit within the bounds and every log flagged as a model mismatch. With the sensor
// lag fitted (22 us against the rig's 30 us first-order lag) B is -0.32 % off on average (RMS
// 0.33 %; -2.23 % without it); the ratings within 0.72 %. The coverage of 2 sigma stays low
// (GN / HAC: P1 1/4, P2 7/17, T1 0/0, T2 3/6, B 0/0 of 20): what is left are biases of the
// mismatch (the rig's piecewise orifice and laminar line), larger than the noise's sigma; the
// report says so (ModelMismatchWarning, residual 2.5-4.2x the noise floor here).
TEST(IndependentRigTest, TwentySeededLogsStayWithinBoundsAndAreFlaggedAsMismatch) {
  double worst_rating = 0.0, worst_bulk = 0.0, bulk_mean = 0.0;
  int flagged = 0;
  const int logs = 20;
  std::vector<int> covered_gn(5, 0), covered_hac(5, 0);
  for (int seed = 1; seed <= logs; ++seed) {
    const Outcome o = FitIndependentLog(2, 10000, static_cast<std::uint64_t>(100 + seed), 0.3);
    worst_rating = std::max(worst_rating, o.worst_rating);
    worst_bulk = std::max(worst_bulk, o.bulk);
    bulk_mean += (o.fit.bulk_modulus_pa / o.rig.bulk_modulus_pa - 1.0) / logs;
    flagged += o.fit.model_mismatch ? 1 : 0;
    for (std::size_t v = 0; v < 4; ++v) {
      const FitValveEstimate& e = o.fit.valves[v];
      const auto& bank = e.edge == 'P' ? o.rig.supply_valves : o.rig.tank_valves;
      const double q = bank[static_cast<std::size_t>(e.index - 1)].rating_lpm;
      covered_gn[v] += std::abs(e.rating_lpm - q) <= 2.0 * e.rating_lpm_sigma;
      covered_hac[v] += std::abs(e.rating_lpm - q) <= 2.0 * e.rating_lpm_sigma_sandwich;
    }
    const double db = std::abs(o.fit.bulk_modulus_pa - o.rig.bulk_modulus_pa);
    covered_gn[4] += db <= 2.0 * o.fit.bulk_modulus_pa_sigma;
    covered_hac[4] += db <= 2.0 * o.fit.bulk_modulus_pa_sigma_sandwich;
  }
  std::printf("  coverage GN/HAC: P1 %d/%d P2 %d/%d T1 %d/%d T2 %d/%d B %d/%d\n", covered_gn[0],
              covered_hac[0], covered_gn[1], covered_hac[1], covered_gn[2], covered_hac[2],
              covered_gn[3], covered_hac[3], covered_gn[4], covered_hac[4]);
  std::printf(
      "  20 logs: worst rating error %.2f %%, worst bulk modulus error %.2f %% (mean %+.2f %%), "
      "%d flagged as mismatch\n",
      100 * worst_rating, 100 * worst_bulk, 100 * bulk_mean, flagged);
  EXPECT_LT(worst_rating, 0.03);
  EXPECT_LT(worst_bulk, 0.05);
  EXPECT_LT(std::abs(bulk_mean), 0.01);  // the sensor lag fitted: -2.2 % without it
  EXPECT_EQ(flagged, logs);
}

}  // namespace
}  // namespace digihyd
