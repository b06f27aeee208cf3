// The gain rule: the reference gains at the reference bank, coarser banks get a lower opening
// gain, and on both shipped banks the rule's gains land within 0.1 mm of the hand-tuned ones
// (settled max |e| at the default point: 17 mm, 900 rpm, dp_evo 2 MPa, 25 MPa).

#include "size/gain_rule.h"
#include "study/tune.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include <gtest/gtest.h>

#include "sim/closed_loop.h"
#include "sim/run_config.h"
#include "study/study_job.h"

namespace digihyd {
namespace {

std::string SourceDir() {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return s ? s : ".";
}

TEST(GainRuleTest, ReferenceBankGetsTheReferenceGains) {
  const RuleGains g = GainsFromRule({{2.5, 5, 10}, {4.5, 9, 18}});
  EXPECT_DOUBLE_EQ(g.kp_open_per_s, 650.0);
  EXPECT_DOUBLE_EQ(g.kp_close_per_s, 300.0);
  EXPECT_DOUBLE_EQ(g.kff_open, 0.9);
  EXPECT_DOUBLE_EQ(g.kff_close, 0.85);
}

TEST(GainRuleTest, CoarserSupplyEdgeLowersTheOpeningGain) {
  const RuleGains fine = GainsFromRule({{1.25, 2.5, 5, 10}, {4.5, 9, 18}});
  const RuleGains coarse = GainsFromRule({{5.8, 11.7}, {10.5, 21}});
  EXPECT_GT(fine.kp_open_per_s, 650.0);
  EXPECT_NEAR(coarse.kp_open_per_s, 200.0, 10.0);  // the shipped 2+2's hand-tuned 200 1/s
  EXPECT_GT(coarse.kff_open, 0.9);
  EXPECT_LT(coarse.kff_open, 1.0);
  // The overrides are a valid two-row table.
  const ConfigSource base = ConfigSource::FromFile(SourceDir() + "/configs/w20-exhaust-3p3.yaml");
  const RunConfig r = ParseRunConfig(WithoutGainTable(base.yaml_text, base.name), base.name,
                                     RuleGainOverrides(coarse));
  ASSERT_EQ(r.controller.mbc.gain_rows.size(), 2u);
}

// Worst max |e| over the last `settled` of `cycles` cycles.
double SettledWorst(const RunConfig& config, int cycles, int settled) {
  RunOptions o;
  o.cycles = cycles;
  o.record_trace = false;
  const RunResult r = RunClosedLoop(config, o);
  double worst = 0.0;
  for (int i = cycles - settled; i < cycles; ++i) {
    worst = std::max(worst, r.cycles[static_cast<std::size_t>(i)].metrics.max_abs_tracking_error_m);
  }
  return worst;
}

class GainRuleShippedBankTest : public ::testing::TestWithParam<const char*> {};

TEST_P(GainRuleShippedBankTest, RuleLandsWithinATenthOfAMillimetreOfHandTuned) {
  const ConfigSource base = ConfigSource::FromFile(SourceDir() + "/configs/" + GetParam());
  const RunConfig tuned = ParseRunConfig(base.yaml_text, base.name);
  BankCandidate bank;
  for (const auto& v : tuned.banks.supply_bank.valves)
    bank.supply_lpm.push_back(units::ToLpm(v.rating_m3s));
  for (const auto& v : tuned.banks.tank_bank.valves)
    bank.tank_lpm.push_back(units::ToLpm(v.rating_m3s));
  const RunConfig rule = ParseRunConfig(WithoutGainTable(base.yaml_text, base.name), base.name,
                                        RuleGainOverrides(GainsFromRule(bank)));
  const double e_tuned = SettledWorst(tuned, 12, 5);
  const double e_rule = SettledWorst(rule, 12, 5);
  RecordProperty("tuned_mm", std::to_string(e_tuned * 1e3));
  RecordProperty("rule_mm", std::to_string(e_rule * 1e3));
  EXPECT_NEAR(e_rule, e_tuned, 0.1e-3)
      << "hand-tuned " << e_tuned * 1e3 << " mm, rule " << e_rule * 1e3 << " mm";
}

INSTANTIATE_TEST_SUITE_P(Shipped, GainRuleShippedBankTest,
                         ::testing::Values("w20-exhaust-3p3.yaml", "w20-exhaust-2p2.yaml"));

}  // namespace
}  // namespace digihyd
