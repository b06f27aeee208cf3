#include "valvebank/valve_bank.h"

#include <gtest/gtest.h>

#include "core/allocation_counter.h"

#include <bit>
#include <cmath>
#include <limits>
#include <random>

#include "core/config.h"
#include "core/units.h"

namespace digihyd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

ValveBankParams BinaryBank(int n, ValveRamp ramp = ValveRamp::kLinear) {
  BankCoding c;
  c.scheme = CodingScheme::kBinary;
  c.count = n;
  c.first_rating_m3s = units::Lpm(2.5);
  OnOffValveParams v;
  v.delay_on_s = 0.4e-3;
  v.transition_on_s = 0.6e-3;
  v.delay_off_s = 0.3e-3;
  v.transition_off_s = 0.9e-3;
  v.leakage_m3s_per_pa = 1e-14;
  v.ramp = ramp;
  return MakeValveBankParams(c, v);
}

TEST(ValveBankTest, MakeParamsTakesRatingsFromTheCodingAndTimesFromTheTemplate) {
  const ValveBankParams p = BinaryBank(3);
  ASSERT_EQ(p.valves.size(), 3u);
  EXPECT_NEAR(units::ToLpm(p.valves[2].rating_m3s), 10.0, 1e-12);
  EXPECT_DOUBLE_EQ(p.valves[2].delay_off_s, 0.3e-3);
  EXPECT_DOUBLE_EQ(p.valves[1].rating_dp_pa, 0.5e6);
}

TEST(ValveBankTest, SettledKSumEqualsTheTableForEveryCode) {
  const ValveBank bank(BinaryBank(4));
  ValveBankState s = bank.InitialState();
  double t = 0.0;
  for (std::uint32_t code : {5u, 15u, 0u, 9u, 6u, 10u, 3u, 12u, 0u}) {
    bank.ApplyCode(code, t, &s);
    BankEdgeValues e;
    bank.Evaluate(t + 5e-3, s, &e);
    EXPECT_NEAR(e.k_sum, bank.healthy_table().KSum(code), 1e-15) << code;
    EXPECT_DOUBLE_EQ(e.dk_sum_dt, 0.0);
    // Leakage of the closed valves only.
    EXPECT_NEAR(e.leak_conductance, 1e-14 * (4 - std::popcount(code)), 1e-24);
    t += 5e-3;
  }
  EXPECT_NEAR(bank.FullFlowCoefficient(), 15 * units::Lpm(2.5) / std::sqrt(0.5e6), 1e-15);
}

TEST(ValveBankTest, KSumRateMatchesFiniteDifferenceDuringSwitching) {
  for (ValveRamp ramp : {ValveRamp::kLinear, ValveRamp::kSmooth}) {
    const ValveBank bank(BinaryBank(3, ramp));
    ValveBankState s = bank.InitialState();
    // Codes every 0.2 ms, faster than a full response: valves reverse mid-transition.
    std::mt19937 rng(3);
    const double h = 1e-9;
    int checked = 0;
    for (int step = 0; step < 60; ++step) {
      const double t0 = step * 0.2e-3;
      bank.ApplyCode(rng() % 8, t0, &s);
      for (double t = t0 + 0.013e-3; t < t0 + 0.2e-3; t += 0.037e-3) {
        if (bank.NextKinkTime(t - 2 * h, s) < t + 2 * h) continue;  // at a kink
        BankEdgeValues e, ep, em;
        bank.Evaluate(t, s, &e);
        bank.Evaluate(t + h, s, &ep);
        bank.Evaluate(t - h, s, &em);
        const double fd = (ep.k_sum - em.k_sum) / (2 * h);
        EXPECT_NEAR(e.dk_sum_dt, fd,
                    1e-6 * bank.FullFlowCoefficient() / 1e-3 + 1e-3 * std::abs(fd));
        ++checked;
      }
    }
    EXPECT_GT(checked, 200);
  }
}

TEST(ValveBankTest, LinearRampsGiveAPiecewiseLinearEdgeBetweenKinks) {
  const ValveBank bank(BinaryBank(3));
  ValveBankState s = bank.InitialState();
  bank.ApplyCode(0b011, 0.0, &s);
  bank.ApplyCode(0b110, 0.7e-3, &s);  // valve 0 reverses mid-ramp, valve 1 keeps opening
  double t = 0.0;
  int segments = 0;
  while (true) {
    const double next = bank.NextKinkTime(t, s);
    if (next == kInf) break;
    ASSERT_GT(next, t);
    BankEdgeValues a, b, mid;
    bank.Evaluate(t, s, &a);
    bank.Evaluate(next, s, &b);
    bank.Evaluate(0.5 * (t + next), s, &mid);
    EXPECT_NEAR(mid.k_sum, 0.5 * (a.k_sum + b.k_sum), 1e-12 * bank.FullFlowCoefficient());
    // The right derivative at the segment start predicts the segment end.
    EXPECT_NEAR(a.k_sum + a.dk_sum_dt * (next - t), b.k_sum, 1e-9 * bank.FullFlowCoefficient());
    t = next;
    ++segments;
  }
  EXPECT_GE(segments, 4);
  BankEdgeValues end;
  bank.Evaluate(t, s, &end);
  EXPECT_NEAR(end.k_sum, bank.healthy_table().KSum(0b110), 1e-15);
}

TEST(ValveBankTest, ApplyCodeCountsSwitchedValves) {
  const ValveBank bank(BinaryBank(3));
  ValveBankState s = bank.InitialState();
  EXPECT_EQ(bank.ApplyCode(0b101, 0.0, &s), 2);
  EXPECT_EQ(bank.ApplyCode(0b101, 1e-3, &s), 0);
  EXPECT_EQ(bank.ApplyCode(0b010, 2e-3, &s), 3);
  EXPECT_EQ(bank.ApplyCode(0b011, 3e-3, &s), 1);
  EXPECT_EQ(bank.TotalSwitchCount(s), 6u);
  EXPECT_EQ(s.valves[0].switch_count, 3u);
  EXPECT_EQ(s.valves[1].switch_count, 1u);
  EXPECT_EQ(s.valves[2].switch_count, 2u);
  EXPECT_EQ(s.code, 0b011u);
  EXPECT_THROW(bank.ApplyCode(8, 4e-3, &s), std::out_of_range);
}

TEST(ValveBankTest, PredictEdgeIncludesTheDelaysAndLeavesTheStateAlone) {
  const ValveBank bank(BinaryBank(3));
  ValveBankState s = bank.InitialState();
  bank.ApplyCode(0b001, 0.0, &s);
  const ValveBankState before = s;
  BankEdgeValues p;
  bank.PredictEdge(0b100, 2e-3, 2e-3 + 0.4e-3, s, &p);  // valve 2 not yet moving, 0 closing
  const double k0 = bank.valve(0).NominalFlowCoefficient();
  EXPECT_NEAR(p.k_sum, k0 * (1.0 - 0.1e-3 / 0.9e-3), 1e-15);
  bank.PredictEdge(0b100, 2e-3, 10e-3, s, &p);
  EXPECT_NEAR(p.k_sum, bank.healthy_table().KSum(0b100), 1e-15);
  EXPECT_EQ(s.code, before.code);
  EXPECT_EQ(bank.TotalSwitchCount(s), bank.TotalSwitchCount(before));
}

TEST(ValveBankTest, FaultsChangeTheEdgeAndTheFaultyTable) {
  ValveBankParams p = BinaryBank(3);
  p.scheduled_faults = {{2, ValveFault::kDegraded, 0.5, 0.03},
                        {1, ValveFault::kStuckClosed, 1.0, 0.01}};
  const ValveBank bank(p);
  ASSERT_EQ(bank.fault_schedule().size(), 2u);
  EXPECT_EQ(bank.fault_schedule()[0].valve, 1);  // sorted by time
  const double k[3] = {bank.valve(0).NominalFlowCoefficient(),
                       bank.valve(1).NominalFlowCoefficient(),
                       bank.valve(2).NominalFlowCoefficient()};
  ValveBankState s = bank.InitialState();
  bank.ApplyCode(0b111, 0.0, &s);
  EXPECT_FALSE(bank.ApplyScheduledFaults(0.005, &s));
  EXPECT_DOUBLE_EQ(bank.NextScheduledFaultTime(s), 0.01);
  BankEdgeValues e;
  bank.Evaluate(0.005, s, &e);
  EXPECT_NEAR(e.k_sum, k[0] + k[1] + k[2], 1e-15);

  EXPECT_TRUE(bank.ApplyScheduledFaults(0.01, &s));
  bank.Evaluate(0.011, s, &e);
  EXPECT_NEAR(e.k_sum, k[0] + k[2], 1e-15);       // stuck closed: K_eff 0 although commanded open
  EXPECT_NEAR(e.leak_conductance, 1e-14, 1e-24);  // leaks like a closed valve
  FlowStateTable faulty;
  bank.BuildFlowTable(s, &faulty);
  EXPECT_EQ(faulty.distinct_state_count(), 4);
  EXPECT_NEAR(faulty.full_k(), k[0] + k[2], 1e-15);

  EXPECT_TRUE(bank.ApplyScheduledFaults(0.05, &s));
  EXPECT_EQ(bank.NextScheduledFaultTime(s), kInf);
  bank.Evaluate(0.05, s, &e);
  EXPECT_NEAR(e.k_sum, k[0] + 0.5 * k[2], 1e-15);
  bank.BuildFlowTable(s, &faulty);
  EXPECT_NEAR(faulty.KSum(0b100), 0.5 * k[2], 1e-15);
  // The healthy table is unchanged.
  EXPECT_EQ(bank.healthy_table().distinct_state_count(), 8);

  // Stuck open: full K though commanded closed; tables hold it in every code.
  bank.SetFault(0, ValveFault::kStuckOpen, 1.0, 0.06, &s);
  bank.ApplyCode(0b000, 0.06, &s);
  bank.Evaluate(0.07, s, &e);
  EXPECT_NEAR(e.k_sum, k[0], 1e-15);
  std::array<double, kMaxBankValves> k_open{}, k_closed{};
  bank.TableCoefficients(s, &k_open, &k_closed);
  EXPECT_NEAR(k_closed[0], k[0], 1e-18);
  EXPECT_DOUBLE_EQ(k_open[1], 0.0);
  EXPECT_NEAR(k_open[2], 0.5 * k[2], 1e-18);
  EXPECT_THROW(bank.SetFault(3, ValveFault::kStuckOpen, 1.0, 0.0, &s), std::out_of_range);
}

TEST(ValveBankTest, StuckValvesAreTheOnesACommandCannotMove) {
  const ValveBank bank(BinaryBank(3));
  ValveBankState s = bank.InitialState();
  EXPECT_EQ(bank.StuckValves(s), 0u);
  bank.SetFault(0, ValveFault::kStuckOpen, 1.0, 0.0, &s);
  bank.SetFault(1, ValveFault::kDegraded, 0.5, 0.0, &s);  // degraded still moves
  bank.SetFault(2, ValveFault::kStuckClosed, 1.0, 0.0, &s);
  EXPECT_EQ(bank.StuckValves(s), 0b101u);
  bank.SetFault(0, ValveFault::kHealthy, 1.0, 0.01, &s);
  EXPECT_EQ(bank.StuckValves(s), 0b100u);
}

TEST(ValveBankTest, PerStepFunctionsAllocateNothing) {
  ValveBankParams p = BinaryBank(8);
  p.scheduled_faults = {{3, ValveFault::kStuckClosed, 1.0, 1e-3}};
  const ValveBank bank(p);
  ValveBankState s = bank.InitialState();
  FlowStateTable table;
  BankEdgeValues e;
  double sum = 0.0;
  allocation_count::Window window;
  for (int step = 0; step < 100; ++step) {
    const double t = step * 0.2e-3;
    bank.ApplyScheduledFaults(t, &s);
    bank.ApplyCode(static_cast<std::uint32_t>((step * 37) % 256), t, &s);
    bank.Evaluate(t + 0.1e-3, s, &e);
    bank.PredictEdge(0xFF, t, t + 1e-3, s, &e);
    sum += e.k_sum + bank.NextKinkTime(t, s);
  }
  bank.BuildFlowTable(s, &table);
  EXPECT_EQ(window.Stop(), 0);
  EXPECT_GT(sum, 0.0);
  EXPECT_EQ(table.distinct_state_count(), 128);
}

TEST(ValveBankTest, MaxSwitchingFrequencyIsTheSlowestValves) {
  ValveBankParams p = BinaryBank(2);
  p.valves[1].transition_off_s = 2e-3;
  const ValveBank bank(p);
  EXPECT_NEAR(bank.MaxSwitchingFrequencyHz(), 1.0 / (0.4e-3 + 0.6e-3 + 0.3e-3 + 2e-3), 1e-9);
}

TEST(ValveBankTest, InvalidBanksAreInputErrors) {
  ValveBankParams p;
  EXPECT_THROW(ValveBank{p}, InputError);  // no valves
  p.valves.assign(9, OnOffValveParams{});
  EXPECT_THROW(ValveBank{p}, InputError);
  p.valves.assign(2, OnOffValveParams{});
  p.scheduled_faults = {{2, ValveFault::kStuckClosed, 1.0, 0.0}};
  EXPECT_THROW(ValveBank{p}, InputError);
  p.scheduled_faults = {{1, ValveFault::kDegraded, -0.5, 0.0}};
  EXPECT_THROW(ValveBank{p}, InputError);
  p.scheduled_faults = {{1, ValveFault::kStuckOpen, 1.0, -1.0}};
  EXPECT_THROW(ValveBank{p}, InputError);
  p.scheduled_faults.clear();
  p.valves[1].rating_m3s = -1.0;
  EXPECT_THROW(ValveBank{p}, InputError);
}

}  // namespace
}  // namespace digihyd
