#include "valvebank/flow_state_table.h"

#include <gtest/gtest.h>

#include "core/allocation_counter.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <map>
#include <numeric>
#include <random>

#include "valvebank/coding.h"

namespace digihyd {
namespace {

constexpr double kK1 = 1e-7;  // flow coefficient of the smallest valve [m^3/s/sqrt(Pa)]

std::vector<double> Ks(CodingScheme scheme, int n, FibonacciVariant v = FibonacciVariant::kOneTwo) {
  std::vector<double> k = CodingMultiples(scheme, n, v);
  for (double& x : k) x *= kK1;
  return k;
}

// Independent brute-force check of the table for integer multiples m_i of kK1.
void CheckAgainstIntegerMultiples(const FlowStateTable& t, const std::vector<double>& m) {
  const int n = static_cast<int>(m.size());
  // Sum in integer units -> (fewest valves, lowest code) among the codes with that sum.
  std::map<long, std::pair<int, std::uint32_t>> best;
  std::map<long, int> multiplicity;
  for (std::uint32_t c = 0; c < (1u << n); ++c) {
    long sum = 0;
    for (int i = 0; i < n; ++i) sum += ((c >> i) & 1) ? static_cast<long>(m[i]) : 0;
    const std::pair<int, std::uint32_t> key{std::popcount(c), c};
    auto it = best.find(sum);
    if (it == best.end() || key < it->second) best[sum] = key;
    ++multiplicity[sum];
    EXPECT_NEAR(t.KSum(c), static_cast<double>(sum) * kK1, 1e-12 * kK1 * (1 << n));
  }
  ASSERT_EQ(t.distinct_state_count(), static_cast<int>(best.size()));
  int i = 0;
  long max_gap = 0, prev = -1, total = best.rbegin()->first;
  for (const auto& [sum, key] : best) {
    const FlowState& e = t.entries()[i];
    EXPECT_NEAR(e.k_sum, static_cast<double>(sum) * kK1, 1e-12 * kK1 * (1 << n));
    EXPECT_EQ(e.code, key.second) << "state " << i;
    EXPECT_EQ(e.open_valves, key.first);
    EXPECT_EQ(e.merged_codes, multiplicity[sum]);
    if (prev >= 0) max_gap = std::max(max_gap, sum - prev);
    prev = sum;
    ++i;
  }
  EXPECT_NEAR(t.resolution(), static_cast<double>(max_gap) / static_cast<double>(total), 1e-12);
  EXPECT_NEAR(t.full_k(), static_cast<double>(total) * kK1, 1e-12 * kK1 * (1 << n));
  // Sorted strictly ascending, every code belongs to the state with its K_sum.
  for (int j = 1; j < t.distinct_state_count(); ++j) {
    EXPECT_LT(t.entries()[j - 1].k_sum, t.entries()[j].k_sum);
  }
  for (std::uint32_t c = 0; c < (1u << n); ++c) {
    EXPECT_NEAR(t.entries()[t.EntryIndexOfCode(c)].k_sum, t.KSum(c), 1e-9 * t.full_k());
  }
}

class FlowStateTableBySize : public ::testing::TestWithParam<int> {};

TEST_P(FlowStateTableBySize, BinaryHasAllStatesAndUniformResolution) {
  const int n = GetParam();
  const FlowStateTable t(Ks(CodingScheme::kBinary, n));
  EXPECT_EQ(t.valve_count(), n);
  EXPECT_EQ(t.code_count(), 1 << n);
  EXPECT_EQ(t.distinct_state_count(), 1 << n);
  EXPECT_NEAR(t.resolution(), 1.0 / ((1 << n) - 1), 1e-12);
  // K_sum is proportional to the code itself: state i is code i, gaps all equal to K_1.
  for (int i = 0; i < (1 << n); ++i) {
    EXPECT_EQ(t.entries()[i].code, static_cast<std::uint32_t>(i));
    EXPECT_NEAR(t.entries()[i].k_sum, i * kK1, 1e-9 * kK1);
  }
  CheckAgainstIntegerMultiples(t, CodingMultiples(CodingScheme::kBinary, n));
}

TEST_P(FlowStateTableBySize, EqualCodingHasNPlusOneStates) {
  const int n = GetParam();
  const FlowStateTable t(Ks(CodingScheme::kEqual, n));
  EXPECT_EQ(t.distinct_state_count(), n + 1);
  EXPECT_NEAR(t.resolution(), 1.0 / n, 1e-12);
  for (int j = 0; j <= n; ++j) {
    const FlowState& e = t.entries()[j];
    EXPECT_EQ(e.open_valves, j);
    EXPECT_EQ(e.code, (1u << j) - 1);  // fewest valves, then lowest code: the low bits
  }
  CheckAgainstIntegerMultiples(t, CodingMultiples(CodingScheme::kEqual, n));
}

TEST_P(FlowStateTableBySize, FibonacciMergesDuplicatesKeepingFewestValves) {
  const int n = GetParam();
  for (FibonacciVariant v : {FibonacciVariant::kOneTwo, FibonacciVariant::kOneOne}) {
    const FlowStateTable t(Ks(CodingScheme::kFibonacci, n, v));
    const std::vector<double> m = CodingMultiples(CodingScheme::kFibonacci, n, v);
    CheckAgainstIntegerMultiples(t, m);
    // Subset sums of (1, 2, 3, 5, ...) cover every integer up to the total: uniform steps.
    const double total = std::accumulate(m.begin(), m.end(), 0.0);
    EXPECT_EQ(t.distinct_state_count(), static_cast<int>(total) + 1);
    EXPECT_NEAR(t.resolution(), 1.0 / total, 1e-12);
    if (n >= 3 && v == FibonacciVariant::kOneTwo) {
      // 3 = 1 + 2 = 3: the single valve 2 (code 0b100) represents it.
      const int i = t.EntryIndexOfCode(0b011);
      EXPECT_EQ(t.entries()[i].code, 0b100u);
      EXPECT_EQ(t.entries()[i].merged_codes, 2);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(N1To8, FlowStateTableBySize, ::testing::Range(1, 9));

TEST(FlowStateTableTest, ThesisBankIsSortedLikeBinaryWithUnevenGaps) {
  const double k = 1.0 / std::sqrt(0.5e6) / 60e3;  // per L/min at 0.5 MPa
  const std::vector<double> ks{3.1 * k, 4.7 * k, 9.5 * k};
  const FlowStateTable t(ks);
  ASSERT_EQ(t.distinct_state_count(), 8);
  const double expected_lpm[] = {0, 3.1, 4.7, 7.8, 9.5, 12.6, 14.2, 17.3};
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(t.entries()[i].code, static_cast<std::uint32_t>(i));
    EXPECT_NEAR(t.entries()[i].k_sum / k, expected_lpm[i], 1e-9);
  }
  EXPECT_NEAR(t.resolution(), 3.1 / 17.3, 1e-9);
}

TEST(FlowStateTableTest, FaultyValvesChangeTheStates) {
  const std::vector<double> k = Ks(CodingScheme::kBinary, 3);  // 1, 2, 4
  FlowStateTable t;
  // Valve 1 stuck closed: contributes nothing either way.
  t.Rebuild(std::vector<double>{k[0], 0.0, k[2]}, std::vector<double>{0.0, 0.0, 0.0});
  EXPECT_EQ(t.distinct_state_count(), 4);
  for (const FlowState& e : t.entries()) EXPECT_EQ(e.code & 0b010u, 0u);  // never commands it
  EXPECT_NEAR(t.full_k(), 5 * kK1, 1e-15);
  EXPECT_NEAR(t.resolution(), 3.0 / 5.0, 1e-12);  // gap 1 -> 4
  // Valve 0 stuck open: always passes K_0; the table never wastes a command on it.
  t.Rebuild(k, std::vector<double>{k[0], 0.0, 0.0});
  EXPECT_EQ(t.distinct_state_count(), 4);
  EXPECT_NEAR(t.min_k(), kK1, 1e-15);
  for (const FlowState& e : t.entries()) EXPECT_EQ(e.code & 0b001u, 0u);
  EXPECT_NEAR(t.KSum(0b001), t.KSum(0b000), 1e-20);
}

TEST(FlowStateTableTest, MergeTolerance) {
  const std::vector<double> k{kK1, kK1 * (1.0 + 1e-9)};
  EXPECT_EQ(FlowStateTable(k).distinct_state_count(), 3);       // default 1e-6 merges
  EXPECT_EQ(FlowStateTable(k, 0.0).distinct_state_count(), 4);  // exact: no merge
  const std::vector<double> k2{kK1, kK1 * 1.05};
  EXPECT_EQ(FlowStateTable(k2, 0.01).distinct_state_count(), 4);  // 5 % of 1 K vs 1 % of full
  EXPECT_EQ(FlowStateTable(k2, 0.03).distinct_state_count(), 3);  // 0.05 K < 3 % of 2.05 K
}

TEST(FlowStateTableTest, NearestFloorAndCeilAgreeWithLinearScan) {
  const FlowStateTable t(Ks(CodingScheme::kFibonacci, 6, FibonacciVariant::kOneOne));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> target(-2 * kK1, t.full_k() + 2 * kK1);
  const auto e = t.entries();
  for (int trial = 0; trial < 2000; ++trial) {
    const double k = target(rng);
    int nearest = 0, floor_i = 0, ceil_i = static_cast<int>(e.size()) - 1;
    for (int i = 0; i < static_cast<int>(e.size()); ++i) {
      if (std::abs(e[i].k_sum - k) < std::abs(e[nearest].k_sum - k)) nearest = i;
      if (e[i].k_sum <= k) floor_i = i;
    }
    for (int i = static_cast<int>(e.size()) - 1; i >= 0; --i) {
      if (e[i].k_sum >= k) ceil_i = i;
    }
    EXPECT_EQ(t.NearestIndex(k), nearest) << k;
    EXPECT_EQ(t.FloorIndex(k), floor_i) << k;
    EXPECT_EQ(t.CeilIndex(k), ceil_i) << k;
  }
  // Exactly on a state and exactly half-way (tie -> lower).
  const FlowStateTable b(Ks(CodingScheme::kBinary, 3));
  EXPECT_EQ(b.NearestIndex(3 * kK1), 3);
  EXPECT_EQ(b.FloorIndex(3 * kK1), 3);
  EXPECT_EQ(b.CeilIndex(3 * kK1), 3);
  EXPECT_EQ(b.NearestIndex(2.5 * kK1), 2);
}

void* volatile g_escape = nullptr;

TEST(FlowStateTableTest, AllocationCounterSeesAllocations) {
  allocation_count::Window window;
  std::vector<double>* v = new std::vector<double>(100);
  g_escape = v;
  const long n = window.Stop();
  delete v;
  EXPECT_GE(n, 2);
}

TEST(FlowStateTableTest, RebuildAllocatesNothing) {
  FlowStateTable t(Ks(CodingScheme::kBinary, 8));
  const std::array<double, 8> k_open{1e-7, 2e-7, 3e-7, 5e-7, 8e-7, 13e-7, 21e-7, 34e-7};
  const std::array<double, 8> k_closed{0, 0, 3e-7, 0, 0, 0, 0, 0};
  allocation_count::Window window;
  t.Rebuild(k_open, k_closed);
  const int states = t.distinct_state_count();
  const int nearest = t.NearestIndex(1e-6);
  EXPECT_EQ(window.Stop(), 0);
  EXPECT_GT(states, 1);
  EXPECT_GE(nearest, 0);
}

TEST(FlowStateTableTest, BadInput) {
  FlowStateTable t;
  EXPECT_EQ(t.distinct_state_count(), 1);
  EXPECT_THROW(t.Rebuild(std::vector<double>{}), std::invalid_argument);
  EXPECT_THROW(t.Rebuild(std::vector<double>(9, kK1)), std::invalid_argument);
  EXPECT_THROW(t.Rebuild(std::vector<double>{kK1, -kK1}), std::invalid_argument);
  EXPECT_THROW(t.Rebuild(std::vector<double>{kK1}, std::vector<double>{0, 0}),
               std::invalid_argument);
  EXPECT_THROW(t.Rebuild(std::vector<double>{kK1}, -1.0), std::invalid_argument);
  t.Rebuild(std::vector<double>{kK1, kK1});
  EXPECT_THROW(t.KSum(4), std::out_of_range);
  EXPECT_EQ(SwitchesBetween(0b1010, 0b0110), 2);
}

}  // namespace
}  // namespace digihyd
