#include "valvebank/bank_config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "core/units.h"

namespace digihyd {
namespace {

ValveBanksConfig Load(const std::string& yaml) {
  const ConfigNode root = ConfigNode::FromString(yaml, "banks.yaml");
  ValveBanksConfig c = LoadValveBanks(root);
  root.Finish();
  return c;
}

// The error of loading `yaml`; fails the test if there is none.
ConfigError ErrorOf(const std::string& yaml) {
  try {
    Load(yaml);
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError for:\n" << yaml;
  return ConfigError("", 0, "", "");
}

std::vector<double> RatingsLpm(const ValveBankParams& p) {
  std::vector<double> r;
  for (const OnOffValveParams& v : p.valves) r.push_back(units::ToLpm(v.rating_m3s));
  return r;
}

void ExpectRatingsLpm(const ValveBankParams& p, const std::vector<double>& lpm) {
  const std::vector<double> r = RatingsLpm(p);
  ASSERT_EQ(r.size(), lpm.size());
  for (std::size_t i = 0; i < r.size(); ++i) EXPECT_NEAR(r[i], lpm[i], 1e-9) << i;
}

TEST(BankConfigTest, DefaultsAreTheBinaryThreePlusThreeBank) {
  const ValveBanksConfig c = Load("{}");
  ExpectRatingsLpm(c.supply_bank, {2.5, 5.0, 10.0});
  ExpectRatingsLpm(c.tank_bank, {4.5, 9.0, 18.0});
  for (const OnOffValveParams& v : c.tank_bank.valves) {
    EXPECT_DOUBLE_EQ(v.rating_dp_pa, 0.5e6);
    EXPECT_DOUBLE_EQ(v.delay_on_s, 0.5e-3);
    EXPECT_DOUBLE_EQ(v.transition_off_s, 0.5e-3);
    EXPECT_DOUBLE_EQ(v.leakage_m3s_per_pa, 0.0);
  }
  EXPECT_TRUE(c.supply_bank.scheduled_faults.empty());
  EXPECT_EQ(c.supply_bank.coding.scheme, CodingScheme::kBinary);
  // The defaults build a valid bank.
  EXPECT_EQ(ValveBank(c.supply_bank).healthy_table().distinct_state_count(), 8);
}

TEST(BankConfigTest, ReadsEveryKey) {
  const ValveBanksConfig c = Load(R"(
valves:
  supply_bank: {coding: fibonacci, fibonacci_variant: one_one, count: 4, first_rating_lpm: 2,
                rating_dp_mpa: 1.0, delay_on_ms: 0.4, transition_on_ms: 0.6, delay_off_ms: 0.7,
                transition_off_ms: 0.8, leakage_lpm_per_mpa: 0.01, ramp: smooth,
                rated_switching_cycles: 2e9, merge_tolerance: 1e-4}
  tank_bank:
    coding: custom
    ratings_lpm: [3.1, 4.7, 9.5]
)");
  ExpectRatingsLpm(c.supply_bank, {2, 2, 4, 6});
  const OnOffValveParams& v = c.supply_bank.valves[3];
  EXPECT_DOUBLE_EQ(v.rating_dp_pa, 1.0e6);
  EXPECT_NEAR(v.delay_on_s, 0.4e-3, 1e-15);
  EXPECT_NEAR(v.transition_on_s, 0.6e-3, 1e-15);
  EXPECT_NEAR(v.delay_off_s, 0.7e-3, 1e-15);
  EXPECT_NEAR(v.transition_off_s, 0.8e-3, 1e-15);
  // 0.01 L/min per MPa = 1.667e-7 m^3/s per 1e6 Pa.
  EXPECT_NEAR(v.leakage_m3s_per_pa, 0.01e-3 / 60.0 / 1e6, 1e-24);
  EXPECT_EQ(v.ramp, ValveRamp::kSmooth);
  EXPECT_DOUBLE_EQ(v.rated_switching_cycles, 2e9);
  EXPECT_DOUBLE_EQ(c.supply_bank.merge_tolerance, 1e-4);
  EXPECT_EQ(c.supply_bank.coding.fibonacci, FibonacciVariant::kOneOne);
  ExpectRatingsLpm(c.tank_bank, {3.1, 4.7, 9.5});
  EXPECT_EQ(c.tank_bank.coding.scheme, CodingScheme::kCustom);
  EXPECT_EQ(c.tank_bank.coding.count, 3);
}

TEST(BankConfigTest, EqualCodingAndBinaryExample) {
  const ValveBanksConfig c = Load(R"(
valves:
  supply_bank: {coding: binary, count: 3, first_rating_lpm: 2.5, rating_dp_mpa: 0.5,
                delay_on_ms: 0.5, transition_on_ms: 0.5, delay_off_ms: 0.5,
                transition_off_ms: 0.5, leakage_lpm_per_mpa: 0}
  tank_bank: {coding: equal, count: 5, first_rating_lpm: 4}
)");
  ExpectRatingsLpm(c.supply_bank, {2.5, 5, 10});
  ExpectRatingsLpm(c.tank_bank, {4, 4, 4, 4, 4});
  EXPECT_EQ(ValveBank(c.tank_bank).healthy_table().distinct_state_count(), 6);
}

TEST(BankConfigTest, FaultsGoToTheirBankWithZeroBasedIndices) {
  const ValveBanksConfig c = Load(R"(
valves:
  faults:
    - {edge: supply, valve: 3, kind: stuck_closed, at_s: 0.5}
    - {edge: tank, valve: 1, kind: degraded, factor: 0.6}
    - {edge: tank, valve: 2, kind: stuck_open, at_s: 1.25}
)");
  ASSERT_EQ(c.supply_bank.scheduled_faults.size(), 1u);
  EXPECT_EQ(c.supply_bank.scheduled_faults[0].valve, 2);
  EXPECT_EQ(c.supply_bank.scheduled_faults[0].kind, ValveFault::kStuckClosed);
  EXPECT_DOUBLE_EQ(c.supply_bank.scheduled_faults[0].at_s, 0.5);
  ASSERT_EQ(c.tank_bank.scheduled_faults.size(), 2u);
  EXPECT_EQ(c.tank_bank.scheduled_faults[0].valve, 0);
  EXPECT_EQ(c.tank_bank.scheduled_faults[0].kind, ValveFault::kDegraded);
  EXPECT_DOUBLE_EQ(c.tank_bank.scheduled_faults[0].factor, 0.6);
  EXPECT_DOUBLE_EQ(c.tank_bank.scheduled_faults[0].at_s, 0.0);
  EXPECT_EQ(c.tank_bank.scheduled_faults[1].kind, ValveFault::kStuckOpen);
  // The bank accepts and schedules them.
  const ValveBank tank(c.tank_bank);
  ValveBankState s = tank.InitialState();
  EXPECT_TRUE(tank.ApplyScheduledFaults(0.0, &s));
  EXPECT_EQ(s.valves[0].fault, ValveFault::kDegraded);
  EXPECT_EQ(s.valves[1].fault, ValveFault::kHealthy);
}

struct BadCase {
  const char* yaml;
  const char* key;  // expected in the error's key and message
};

TEST(BankConfigTest, BadInputNamesTheKeyAndLine) {
  const BadCase cases[] = {
      {"valves:\n  supply_bank: {count: 0}\n", "count"},
      {"valves:\n  supply_bank: {count: 9}\n", "count"},
      {"valves:\n  tank_bank: {first_rating_lpm: 0}\n", "first_rating_lpm"},
      {"valves:\n  tank_bank: {first_rating_lpm: -2.5}\n", "first_rating_lpm"},
      {"valves:\n  supply_bank: {coding: ternary}\n", "coding"},
      {"valves:\n  supply_bank: {coding: custom, count: 3, ratings_lpm: [3.1, 4.7]}\n",
       "ratings_lpm"},
      {"valves:\n  supply_bank: {coding: custom, ratings_lpm: [3.1, -4.7]}\n", "ratings_lpm"},
      {"valves:\n  supply_bank: {coding: custom}\n", "ratings_lpm"},
      {"valves:\n  supply_bank: {coding: custom, ratings_lpm: [1,2,3,4,5,6,7,8,9]}\n",
       "ratings_lpm"},
      {"valves:\n  supply_bank: {coding: binary, ratings_lpm: [1, 2]}\n", "ratings_lpm"},
      {"valves:\n  supply_bank: {delay_on_ms: -0.1}\n", "delay_on_ms"},
      {"valves:\n  tank_bank: {transition_off_ms: -1}\n", "transition_off_ms"},
      {"valves:\n  tank_bank: {rating_dp_mpa: 0}\n", "rating_dp_mpa"},
      {"valves:\n  tank_bank: {ramp: cubic}\n", "ramp"},
      {"valves:\n  faults:\n    - {edge: supply, valve: 1, kind: broken}\n", "kind"},
      {"valves:\n  faults:\n    - {edge: supply, valve: 4, kind: stuck_open}\n", "valve"},
      {"valves:\n  faults:\n    - {edge: tank, valve: 0, kind: stuck_open}\n", "valve"},
      {"valves:\n  supply_bank: {count: 2}\n  faults:\n    - {edge: supply, valve: 3, kind: "
       "stuck_open}\n",
       "valve"},
      {"valves:\n  faults:\n    - {valve: 1, kind: stuck_open}\n", "edge"},
      {"valves:\n  faults:\n    - {edge: pump, valve: 1, kind: stuck_open}\n", "edge"},
      {"valves:\n  faults:\n    - {edge: tank, kind: stuck_open}\n", "valve"},
      {"valves:\n  faults:\n    - {edge: tank, valve: 1, kind: degraded}\n", "factor"},
      {"valves:\n  faults:\n    - {edge: tank, valve: 1, kind: stuck_open, factor: 0.5}\n",
       "factor"},
      {"valves:\n  faults:\n    - {edge: tank, valve: 1, kind: stuck_open, at_s: -1}\n", "at_s"},
      {"valves:\n  supply_bank: {delay_on_s: 0.5}\n", "delay_on_s"},  // unknown: wrong unit
  };
  for (const BadCase& c : cases) {
    const ConfigError e = ErrorOf(c.yaml);
    EXPECT_NE(e.key().find(c.key), std::string::npos) << c.yaml << " -> key " << e.key();
    EXPECT_NE(std::string(e.what()).find(c.key), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("banks.yaml"), std::string::npos) << e.what();
    EXPECT_GE(e.line(), 2) << c.yaml << " -> " << e.what();
  }
}

TEST(BankConfigTest, ErrorsFromAFileNameItsPathAndLine) {
  const std::string path = ::testing::TempDir() + "valvebank_bad_banks.yaml";
  {
    std::ofstream f(path);
    f << "valves:\n  supply_bank:\n    coding: binary\n    count: 3\n    delay_off_ms: -2\n";
  }
  try {
    LoadValveBanks(ConfigNode::LoadFile(path));
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.line(), 5);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("delay_off_ms"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

TEST(BankConfigTest, SectionLoaderStartsFromTheGivenDefaults) {
  ValveBankParams defaults = DefaultValveBanksConfig().tank_bank;
  defaults.valves[0].delay_on_s = 0.9e-3;
  const ConfigNode root = ConfigNode::FromString("bank: {count: 4}\n", "d.yaml");
  const ValveBankParams p = LoadValveBankSection(root.Section("bank"), defaults);
  root.Finish();
  ExpectRatingsLpm(p, {4.5, 9, 18, 36});
  EXPECT_DOUBLE_EQ(p.valves[3].delay_on_s, 0.9e-3);
}

}  // namespace
}  // namespace digihyd
