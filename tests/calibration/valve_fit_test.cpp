#include "calibration/valve_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <string>

#include "calibration/rig_log_synthesis.h"
#include "core/config.h"
#include "core/units.h"

namespace digihyd {
namespace {

// Round trips: a log generated with ratings and bulk modulus perturbed by up to +-10 % from the
// configuration; the fit starts from the configuration (nominal) values.
struct Case {
  int valves = 3;  // N+N bank
  bool noise = false;
  double glitch_rate = 0.0;
  std::uint64_t seed = 1;
};

ValveBanksConfig Banks(int n) {
  ValveBanksConfig b = DefaultValveBanksConfig();
  b.supply_bank.valves.resize(static_cast<std::size_t>(n));
  b.tank_bank.valves.resize(static_cast<std::size_t>(n));
  return b;
}

const SynthesizedRigLog& Log(const Case& c) {
  static std::map<std::string, SynthesizedRigLog> cache;
  const std::string key = std::to_string(c.valves) + (c.noise ? "n" : "c") +
                          std::to_string(c.glitch_rate) + "s" + std::to_string(c.seed);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  RigLogSynthesisOptions o;
  o.duration_s = 0.5;
  o.rating_perturbation = 0.1;
  o.bulk_modulus_perturbation = 0.1;
  o.add_noise = c.noise;
  o.glitches.position_dropout_rate = c.glitch_rate;
  o.glitches.pressure_spike_rate = c.glitch_rate;
  o.seed = c.seed;
  return cache.emplace(key, SynthesizeRigLog(PlantParams{}, Banks(c.valves), o)).first->second;
}

struct Errors {
  double worst_rating = 0.0;  // relative
  double bulk = 0.0;          // relative
};

Errors Compare(const FitSummary& fit, const SynthesizedRigLog& truth) {
  Errors e;
  for (const FitValveEstimate& v : fit.valves) {
    const ValveBankParams& bank =
        v.edge == 'P' ? truth.true_banks.supply_bank : truth.true_banks.tank_bank;
    const double q = units::ToLpm(bank.valves[static_cast<std::size_t>(v.index - 1)].rating_m3s);
    e.worst_rating = std::max(e.worst_rating, std::abs(v.rating_lpm - q) / q);
  }
  e.bulk = std::abs(fit.bulk_modulus_pa - truth.true_bulk_modulus_pa) / truth.true_bulk_modulus_pa;
  return e;
}

FitSummary Fit(const Case& c, FitLoss loss = FitLoss::kHuber, bool reject_glitches = true) {
  FitOptions o;
  o.loss = loss;
  o.reject_input_glitches = reject_glitches;
  const FitModel model = FitModelFromConfig(PlantParams{}, Banks(c.valves));
  return FitValveBanks(model, {Log(c).log}, o);
}

void ExpectRecovered(const Case& c) {
  const FitSummary fit = Fit(c);
  const SynthesizedRigLog& truth = Log(c);
  const Errors e = Compare(fit, truth);
  EXPECT_LT(e.worst_rating, 0.02);
  EXPECT_LT(e.bulk, 0.05);
  ASSERT_EQ(fit.valves.size(), static_cast<std::size_t>(2 * c.valves));
  for (const FitValveEstimate& v : fit.valves) {
    const ValveBankParams& bank =
        v.edge == 'P' ? truth.true_banks.supply_bank : truth.true_banks.tank_bank;
    const OnOffValveParams& t = bank.valves[static_cast<std::size_t>(v.index - 1)];
    // Delay and transition are correlated; the mid-stroke time delay + transition/2 is sharp.
    EXPECT_NEAR(v.delay_on_s + 0.5 * v.transition_on_s, t.delay_on_s + 0.5 * t.transition_on_s,
                0.06e-3)
        << v.edge << v.index;
    EXPECT_NEAR(v.delay_off_s + 0.5 * v.transition_off_s, t.delay_off_s + 0.5 * t.transition_off_s,
                0.06e-3)
        << v.edge << v.index;
    EXPECT_TRUE(std::isfinite(v.rating_lpm_sigma));
    EXPECT_GT(v.rating_lpm_sigma, 0.0);
    EXPECT_DOUBLE_EQ(v.rating_dp_pa, 0.5e6);
  }
  EXPECT_EQ(fit.final_stage, "output_error");
  EXPECT_EQ(fit.samples_total, truth.log.size());
  EXPECT_GT(fit.samples_used, truth.log.size() * 9 / 10);
  EXPECT_TRUE(std::isfinite(fit.bulk_modulus_pa_sigma));
  ::testing::Test::RecordProperty("worst_rating_error_percent",
                                  std::to_string(100 * e.worst_rating));
  ::testing::Test::RecordProperty("bulk_modulus_error_percent", std::to_string(100 * e.bulk));
  std::printf("  %d+%d %s: worst rating error %.3f %%, bulk modulus error %.3f %%\n", c.valves,
              c.valves, c.noise ? "noisy" : "clean", 100 * e.worst_rating, 100 * e.bulk);
}

TEST(ValveFitTest, RecoversRatingsAndBulkModulus2plus2Clean) { ExpectRecovered({2, false, 0, 3}); }
TEST(ValveFitTest, RecoversRatingsAndBulkModulus2plus2Noisy) { ExpectRecovered({2, true, 0, 4}); }
TEST(ValveFitTest, RecoversRatingsAndBulkModulus3plus3Clean) { ExpectRecovered({3, false, 0, 5}); }
TEST(ValveFitTest, RecoversRatingsAndBulkModulus3plus3Noisy) { ExpectRecovered({3, true, 0, 6}); }

TEST(ValveFitTest, RobustFitToleratesGlitchesWherePlainLeastSquaresDoesWorse) {
  const Case c{3, true, 0.005, 2};
  const SynthesizedRigLog& truth = Log(c);
  ASSERT_GT(truth.pressure_spikes, 20u);
  ASSERT_GT(truth.position_dropouts, 5u);
  // Robust: glitches on the regressors rejected (Hampel), p_A spikes under a robust loss.
  const FitSummary huber = Fit(c, FitLoss::kHuber);
  const FitSummary cauchy = Fit(c, FitLoss::kCauchy);
  // Plain least squares on the same data: no loss, no rejection.
  const FitSummary plain = Fit(c, FitLoss::kNone, false);
  // Least squares with the regressors cleaned, p_A spikes unweighted.
  const FitSummary cleaned_plain = Fit(c, FitLoss::kNone, true);
  const Errors eh = Compare(huber, truth);
  const Errors ec = Compare(cauchy, truth);
  const Errors ep = Compare(plain, truth);
  const Errors ecp = Compare(cleaned_plain, truth);
  std::printf(
      "  glitches (worst rating / bulk modulus error): huber %.3f %% / %.3f %%, cauchy %.3f %% / "
      "%.3f %%, plain least squares %.3f %% / %.3f %%, least squares on cleaned inputs %.3f %% / "
      "%.3f %%\n",
      100 * eh.worst_rating, 100 * eh.bulk, 100 * ec.worst_rating, 100 * ec.bulk,
      100 * ep.worst_rating, 100 * ep.bulk, 100 * ecp.worst_rating, 100 * ecp.bulk);
  EXPECT_LT(eh.worst_rating, 0.02);
  EXPECT_LT(eh.bulk, 0.05);
  EXPECT_LT(ec.worst_rating, 0.02);
  EXPECT_LT(ec.bulk, 0.05);
  EXPECT_GT(ep.worst_rating, 3.0 * eh.worst_rating);
  EXPECT_GT(ep.bulk, 3.0 * eh.bulk);
  EXPECT_GT(ep.worst_rating, 0.02);  // fails the bound that the robust fit meets
  // The glitches are counted: position and pressure-input glitches flagged, p_A spikes beyond
  // the robust threshold.
  EXPECT_GT(huber.input_glitches, truth.position_dropouts / 3);
  EXPECT_GE(huber.samples_discounted, huber.input_glitches + huber.residual_outliers);
  EXPECT_GE(huber.residual_outliers, truth.pressure_spikes / 6);
  EXPECT_EQ(plain.input_glitches, 0u);
}

TEST(ValveFitTest, UnusableSamplesAreSkippedAndCounted) {
  const Case c{2, true, 0, 7};
  RigLog log = Log(c).log;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 1000; k < 1010; ++k) log.p_a_pa[k] = nan;
  log.position_m[2500] = nan;
  log.command_known[3000] = 0;
  FitOptions o;
  const FitModel model = FitModelFromConfig(PlantParams{}, Banks(2));
  const FitSummary fit = FitValveBanks(model, {log}, o);
  EXPECT_EQ(fit.samples_unusable, 12u);
  EXPECT_GE(fit.samples_discounted, 12u);
  const Errors e = Compare(fit, Log(c));
  EXPECT_LT(e.worst_rating, 0.02);
  EXPECT_LT(e.bulk, 0.05);
}

TEST(ValveFitTest, SeveralLogsShareTheParametersAndOnSharedBulkModulus) {
  const Case a{2, true, 0, 8};
  RigLogSynthesisOptions o;
  o.duration_s = 0.3;
  o.add_noise = true;
  o.seed = 9;
  // The same hardware (true banks of log a) in a second, shorter test.
  const SynthesizedRigLog& first = Log(a);
  PlantParams plant;
  plant.oil.bulk_modulus_pa = first.true_bulk_modulus_pa;
  const SynthesizedRigLog second = SynthesizeRigLog(plant, first.true_banks, o);
  const FitModel model = FitModelFromConfig(PlantParams{}, Banks(2));
  FitOptions shared;
  shared.share_bulk_modulus = true;
  const FitSummary fit = FitValveBanks(model, {first.log, second.log}, shared);
  EXPECT_EQ(fit.samples_total, first.log.size() + second.log.size());
  EXPECT_FALSE(fit.bulk_modulus_per_log);
  ASSERT_EQ(fit.logs.size(), 2u);
  EXPECT_DOUBLE_EQ(fit.logs[1].bulk_modulus_pa, fit.bulk_modulus_pa);
  const Errors e = Compare(fit, first);
  EXPECT_LT(e.worst_rating, 0.02);
  EXPECT_LT(e.bulk, 0.05);
}

TEST(ValveFitTest, ConfiguredLeakageOfClosedValvesIsPartOfTheModel) {
  ValveBanksConfig leaky = Banks(2);
  for (ValveBankParams* bank : {&leaky.supply_bank, &leaky.tank_bank}) {
    for (OnOffValveParams& v : bank->valves) {
      v.leakage_m3s_per_pa = units::Lpm(0.05) / 1e6;  // 0.05 L/min per MPa: ~1 L/min at 20 MPa
    }
  }
  RigLogSynthesisOptions o;
  o.duration_s = 0.3;
  o.rating_perturbation = 0.1;
  o.seed = 21;
  const SynthesizedRigLog truth = SynthesizeRigLog(PlantParams{}, leaky, o);
  const FitSummary with = FitValveBanks(FitModelFromConfig(PlantParams{}, leaky), {truth.log}, {});
  FitModel no_leak = FitModelFromConfig(PlantParams{}, leaky);
  for (auto* bank : {&no_leak.supply_valves, &no_leak.tank_valves}) {
    for (FitValveInitial& v : *bank) v.leakage_m3s_per_pa = 0.0;
  }
  const FitSummary without = FitValveBanks(no_leak, {truth.log}, {});
  const Errors ew = Compare(with, truth);
  const Errors en = Compare(without, truth);
  std::printf("  leakage modelled: %.3f %% / %.3f %%, ignored: %.3f %% / %.3f %% (rating / bulk)\n",
              100 * ew.worst_rating, 100 * ew.bulk, 100 * en.worst_rating, 100 * en.bulk);
  EXPECT_LT(ew.worst_rating, 0.02);
  EXPECT_LT(ew.bulk, 0.05);
  EXPECT_GT(en.worst_rating + en.bulk, 3.0 * (ew.worst_rating + ew.bulk));
}

TEST(ValveFitTest, EquationErrorStageAloneGivesAGoodStart) {
  const Case c{2, false, 0, 3};
  FitOptions o;
  o.output_error = false;
  const FitModel model = FitModelFromConfig(PlantParams{}, Banks(2));
  const FitSummary fit = FitValveBanks(model, {Log(c).log}, o);
  EXPECT_EQ(fit.final_stage, "equation_error");
  EXPECT_EQ(fit.residual_unit, "m^3/s");
  const Errors e = Compare(fit, Log(c));
  EXPECT_LT(e.worst_rating, 0.03);
  EXPECT_LT(e.bulk, 0.05);
}

TEST(ValveFitTest, OptionsAreValidated) {
  FitOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.loss_scale = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("loss_scale"), std::string::npos);
  o = FitOptions{};
  o.derivative_half_width = 1;
  EXPECT_FALSE(o.IsValid(&why));
  o = FitOptions{};
  o.max_stiffness_step = 3.0;  // beyond RK4's stability limit
  EXPECT_FALSE(o.IsValid(&why));
  o = FitOptions{};
  o.window_s = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  o = FitOptions{};
  o.max_sensor_lag_s = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_sensor_lag_s"), std::string::npos);
  FitModel bad_lag = FitModelFromConfig(PlantParams{}, Banks(2));
  bad_lag.pressure_sensor_lag_s = -1e-6;
  EXPECT_FALSE(bad_lag.Validate(&why));
  EXPECT_NE(why.find("pressure_sensor_lag_s"), std::string::npos);
  o = FitOptions{};
  o.window_s = -1.0;
  const FitModel model = FitModelFromConfig(PlantParams{}, Banks(2));
  EXPECT_THROW(FitValveBanks(model, {Log({2, false, 0, 3}).log}, o), InputError);
}

TEST(ValveFitTest, LogWithAnotherBankLayoutIsAnInputError) {
  const FitModel model = FitModelFromConfig(PlantParams{}, Banks(3));
  try {
    FitValveBanks(model, {Log({2, false, 0, 3}).log}, FitOptions{});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("2+2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(FitValveBanks(model, {}, FitOptions{}), InputError);
}

// The opening shape is selected from the log: a log of valves with linear ramps and one of
// smooth (3-4-5) ramps, both fitted from the linear configuration; the shape the fit keeps is the
// log's, with the smaller clipped residual, and the wrong shape fixed costs accuracy.
TEST(ValveFitTest, OpeningShapeSelectionFindsTheLogsRamp) {
  for (const bool smooth : {false, true}) {
    ValveBanksConfig truth_banks = Banks(2);
    for (auto* bank : {&truth_banks.supply_bank, &truth_banks.tank_bank}) {
      for (OnOffValveParams& v : bank->valves) {
        v.ramp = smooth ? ValveRamp::kSmooth : ValveRamp::kLinear;
        v.transition_on_s = v.transition_off_s = 1.0e-3;  // long ramps: the shape matters
      }
    }
    RigLogSynthesisOptions o;
    o.duration_s = 0.3;
    o.rating_perturbation = 0.05;
    o.seed = 7;
    const SynthesizedRigLog truth = SynthesizeRigLog(PlantParams{}, truth_banks, o);
    const FitModel model = FitModelFromConfig(PlantParams{}, Banks(2));  // linear ramps
    FitOptions fo;
    fo.keep_residual_trace = false;
    const FitSummary fit = FitValveBanks(model, {truth.log}, fo);
    EXPECT_EQ(fit.opening_shape, smooth ? "smooth" : "linear");
    EXPECT_LT(smooth ? fit.residual_rms_smooth : fit.residual_rms_linear,
              smooth ? fit.residual_rms_linear : fit.residual_rms_smooth);
    fo.opening_shape = FitOptions::OpeningShape::kConfigured;
    const FitSummary fixed = FitValveBanks(model, {truth.log}, fo);
    EXPECT_EQ(fixed.opening_shape, "linear");
    EXPECT_TRUE(std::isnan(fixed.residual_rms_linear));
    const Errors selected = Compare(fit, truth), configured = Compare(fixed, truth);
    std::printf("  %s log: worst rating error %.3f %% selected, %.3f %% with linear fixed\n",
                smooth ? "smooth" : "linear", 100 * selected.worst_rating,
                100 * configured.worst_rating);
    if (smooth) {
      EXPECT_LT(selected.worst_rating, configured.worst_rating);
    } else {
      EXPECT_DOUBLE_EQ(selected.worst_rating, configured.worst_rating);
    }
  }
}

// The former stage 2 (window start at the smoothed measurement, straight position path, no
// sensor lag, configured shape) still recovers a noisy 3+3 log within the bounds: the options
// are alternatives, not dead code.
TEST(ValveFitTest, FixedWindowStartsStillRecoverTheValves) {
  const SynthesizedRigLog& truth = Log({3, true, 0.0, 2});
  const FitModel model = FitModelFromConfig(PlantParams{}, Banks(3));
  FitOptions o;
  o.keep_residual_trace = false;
  o.fit_window_start = false;
  o.cubic_position = false;
  o.fit_sensor_lag = false;
  o.opening_shape = FitOptions::OpeningShape::kConfigured;
  const FitSummary fixed = FitValveBanks(model, {truth.log}, o);
  const Errors e = Compare(fixed, truth);
  EXPECT_LT(e.worst_rating, 0.02);
  EXPECT_LT(e.bulk, 0.05);
  EXPECT_EQ(fixed.pressure_sensor_lag_s, 0.0);
}

}  // namespace
}  // namespace digihyd
