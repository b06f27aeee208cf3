#include "calibration/fit_solve.h"

#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Dense>

#include "calibration/rig_log_synthesis.h"
#include "core/units.h"
#include "plant/plant_params.h"

namespace digihyd::fit {
namespace {

// Frisch-Waugh-Lovell: profiling out per-window nuisance columns leaves the reported block of the
// full (J'J)^-1 (3 reported columns, 4 windows of 5 rows with a start column each).
TEST(FitSolveTest, ProfilingOutNuisanceGivesTheMarginalCovariance) {
  const int p = 3, windows = 4, per = 5, n = windows * per;
  Eigen::MatrixXd full = Eigen::MatrixXd::Zero(n, p + windows);
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < p; ++c) full(i, c) = std::sin(1.3 * i + 0.7 * c) + 0.1 * c;
    full(i, p + i / per) = 1.0 + 0.2 * std::cos(0.9 * i);
  }
  ceres::CRSMatrix crs;
  crs.num_rows = n;
  crs.num_cols = p + windows;
  crs.rows.push_back(0);
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < p + windows; ++c) {
      if (full(i, c) == 0.0) continue;
      crs.cols.push_back(c);
      crs.values.push_back(full(i, c));
    }
    crs.rows.push_back(static_cast<int>(crs.cols.size()));
  }
  const ceres::CRSMatrix profiled = ProfileOutNuisance(crs, p);
  ASSERT_EQ(profiled.num_cols, p);
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(n, p);
  for (int i = 0; i < n; ++i) {
    for (int k = profiled.rows[i]; k < profiled.rows[i + 1]; ++k) {
      j(i, profiled.cols[k]) = profiled.values[k];
    }
  }
  const Eigen::MatrixXd marginal = (full.transpose() * full).inverse().topLeftCorner(p, p);
  const Eigen::MatrixXd from_profiled = (j.transpose() * j).inverse();
  EXPECT_LT((marginal - from_profiled).norm(), 1e-9 * marginal.norm());
  // Conditional on the starts (the columns simply dropped) the covariance is smaller.
  const Eigen::MatrixXd conditional = (full.leftCols(p).transpose() * full.leftCols(p)).inverse();
  EXPECT_LT(conditional(0, 0), marginal(0, 0));
}

TEST(FitSolveTest, RobustScaleIsTheMadOfTheResidualsThatExist) {
  EXPECT_NEAR(RobustScale({1.0, -2.0, 3.0, 100.0}, {1, 1, 1, 0}), kMadToSigma * 2.0, 1e-12);
  EXPECT_EQ(MakeLoss(FitLoss::kNone, 3.0), nullptr);
  EXPECT_NE(MakeLoss(FitLoss::kHuber, 3.0), nullptr);
  EXPECT_NE(MakeLoss(FitLoss::kCauchy, 3.0), nullptr);
}

// Stage 1 alone on a synthesized 2+2 log with B per log: the solve moves ratings and B from the
// nominal start toward the truth, and both covariances come out finite and positive.
TEST(FitSolveTest, EquationErrorStageSolvesAndGivesBothCovariances) {
  ValveBanksConfig banks = DefaultValveBanksConfig();
  banks.supply_bank.valves.resize(2);
  banks.tank_bank.valves.resize(2);
  RigLogSynthesisOptions so;
  so.duration_s = 0.15;
  so.rating_perturbation = 0.1;
  so.bulk_modulus_perturbation = 0.1;
  so.seed = 5;
  const SynthesizedRigLog truth = SynthesizeRigLog(PlantParams{}, banks, so);
  const FitModel model = FitModelFromConfig(PlantParams{}, banks);
  FitOptions o;
  std::vector<PreparedLog> logs = {PrepareLog(truth.log, model, o)};
  std::vector<Segment> chunks = MakeSegments(logs, 50, 4, 6e-3, false);
  const ModelConstants mc = MakeConstants(model);
  ParameterStore store;
  store.bulk = {model.bulk_modulus_pa / kPaPerSolverBulk};
  store.dead_volume = model.dead_volume_a_m3 / kM3PerSolverVolume;
  store.dpt = model.transition_dp_pa / kPaPerSolverDpt;
  for (const auto* bank : {&model.supply_valves, &model.tank_valves}) {
    for (const FitValveInitial& v : *bank) {
      store.rating.push_back({v.rating_lpm});
      store.timing.push_back({v.delay_on_s / kSPerSolverTime, v.transition_on_s / kSPerSolverTime,
                              v.delay_off_s / kSPerSolverTime,
                              v.transition_off_s / kSPerSolverTime});
    }
  }
  StageProblem stage(false, &chunks, &mc, &store, o, model);
  EXPECT_FALSE(stage.output_error());
  const StageResult r = SolveStage(&stage, o, 25, 2);
  EXPECT_GT(r.iterations, 0);
  const auto error = [&](std::size_t v) {
    const ValveBankParams& bank = v < 2 ? truth.true_banks.supply_bank : truth.true_banks.tank_bank;
    const double q = units::ToLpm(bank.valves[v % 2].rating_m3s);
    return std::abs(store.rating[v][0] - q) / q;
  };
  for (std::size_t v = 0; v < 4; ++v) EXPECT_LT(error(v), 0.03) << v;
  EXPECT_LT(std::abs(store.bulk[0] * kPaPerSolverBulk / truth.true_bulk_modulus_pa - 1.0), 0.05);

  std::vector<ParameterEntry> entries;
  for (std::size_t v = 0; v < 4; ++v)
    entries.push_back({"rating", "L/min", store.rating[v].data()});
  entries.push_back({"bulk_modulus", "MPa", &store.bulk[0]});
  entries.push_back({"dead_volume_a", "cm^3", &store.dead_volume});  // held: no sigma
  const std::vector<double> raw = stage.RawResiduals();
  const std::vector<std::uint8_t> exists = stage.ResidualExists();
  ASSERT_EQ(raw.size(), exists.size());
  std::size_t used = 0;
  for (std::uint8_t e : exists) used += e;
  const std::vector<int> series(raw.size(), 0);
  const ParameterUncertainty u =
      EstimateUncertainty(&stage, entries, series, used, RobustScale(raw, exists), o);
  for (std::size_t e = 0; e < 5; ++e) {
    EXPECT_GT(u.sigma[e], 0.0) << e;
    EXPECT_GT(u.sigma_sandwich[e], 0.0) << e;
  }
  EXPECT_TRUE(std::isnan(u.sigma[5]));
  EXPECT_GT(u.hac_bandwidth, 0);
  EXPECT_FALSE(u.correlations.empty());
}

}  // namespace
}  // namespace digihyd::fit
