#include "mbdc/mbdc_cost.h"

#include <bit>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

struct Terms {
  EdgeCostTerms p, t;
  std::array<double, kMaxBankCodes> q_p{}, q_t{};
  std::array<std::uint8_t, kMaxBankCodes> open{};
  Terms() {
    for (int c = 0; c < kMaxBankCodes; ++c)
      open[c] = static_cast<std::uint8_t>(std::popcount(static_cast<unsigned>(c)));
  }
};

// Terms of random flows. quantum > 0 rounds the conductances to multiples of it, so that many
// codes share a flow and J ties (the tie-break must then decide).
void FillRandom(std::mt19937& rng, int n_p, int n_t, bool pressure, double quantum, Terms* out) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::array<double, kMaxBankCodes> kp{}, kt{};
  auto conductance = [&](int c, int n) {
    double k = 0.0;
    for (int i = 0; i < n; ++i) k += ((c >> i) & 1) ? (1 << i) * 1e-8 * (0.9 + 0.2 * u(rng)) : 0.0;
    return quantum > 0.0 ? std::round(k / quantum) * quantum : k;
  };
  for (int c = 0; c < (1 << n_p); ++c) kp[c] = conductance(c, n_p);
  for (int c = 0; c < (1 << n_t); ++c) kt[c] = conductance(c, n_t);
  CostScales k;
  k.velocity_per_flow = 1.0 / 7.07e-4 * 10.0;
  k.velocity_offset = 10.0 * (u(rng) * 6.0 - 3.0);
  k.cross_per_flow = std::sqrt(quantum > 0.0 ? 0.0 : 1000.0) / (7.07e-4 * 0.1);
  k.pressure_per_flow = pressure ? 1e-6 * 0.2e-3 / (4.7e-5 / 1.2e9) : 0.0;
  k.pressure_offset = pressure ? 1e-6 * (u(rng) * 10e6 - 5e6) : 0.0;
  k.switching = quantum > 0.0 ? 0.0 : 0.02;
  k.with_pressure = pressure;
  const double g_p = 4000.0 * u(rng), g_t = 3000.0 * u(rng);
  const std::uint32_t prev_p = static_cast<std::uint32_t>(rng() % (1u << n_p));
  const std::uint32_t prev_t = static_cast<std::uint32_t>(rng() % (1u << n_t));
  FillEdgeCostTerms(k, true, kp.data(), g_p, 1 << n_p, prev_p, out->q_p.data(), &out->p);
  FillEdgeCostTerms(k, false, kt.data(), g_t, 1 << n_t, prev_t, out->q_t.data(), &out->t);
}

// The definition of the search: lowest J, then fewest open valves, then lowest combined code.
template <bool kPressure>
void BruteForce(const Terms& s, int n_p, int n_t, std::uint32_t* bp, std::uint32_t* bt) {
  double best = INFINITY;
  int best_open = 1 << 20;
  *bp = *bt = 0;
  for (std::uint32_t t = 0; t < (1u << n_t); ++t) {
    for (std::uint32_t p = 0; p < (1u << n_p); ++p) {
      const double j = CodeCostOf<kPressure>(s.p, p, s.t, t);
      const int open = s.open[p] + s.open[t];
      if (j < best || (j == best && open < best_open)) {
        best = j;
        best_open = open;
        *bp = p;
        *bt = t;
      }
    }
  }
}

template <bool kPressure>
void CheckExhaustive(double quantum, unsigned seed) {
  std::mt19937 rng(seed);
  std::array<double, kMaxBankCodes> buffer{};
  for (int n_p = 1; n_p <= 6; ++n_p) {
    for (int n_t = 1; n_t <= 6; ++n_t) {
      for (int trial = 0; trial < 30; ++trial) {
        Terms s;
        FillRandom(rng, n_p, n_t, kPressure, quantum, &s);
        std::uint32_t ep, et, bp, bt;
        ExhaustiveSearch<kPressure>(s.p, 1 << n_p, s.t, 1 << n_t, buffer.data(), &ep, &et);
        BruteForce<kPressure>(s, n_p, n_t, &bp, &bt);
        ASSERT_EQ(ep, bp) << n_p << "+" << n_t << " trial " << trial;
        ASSERT_EQ(et, bt) << n_p << "+" << n_t << " trial " << trial;
      }
    }
  }
}

// On every CPU path (AVX-512, AVX2 or SSE2 lanes) the vector search picks the code a plain
// loop over CodeCostOf() picks, also with many exact ties.
TEST(MbdcCostTest, ExhaustiveSearchEqualsBruteForce) {
  CheckExhaustive<false>(0.0, 1);
  CheckExhaustive<true>(0.0, 2);
}

TEST(MbdcCostTest, ExhaustiveSearchBreaksExactTiesByOpenValvesThenCode) {
  CheckExhaustive<false>(2e-8, 3);
  CheckExhaustive<true>(2e-8, 4);
  EXPECT_TRUE(ExhaustiveSearchLanes() == 2 || ExhaustiveSearchLanes() == 4 ||
              ExhaustiveSearchLanes() == 8);
}

// The per-code terms reproduce the header's J term by term.
TEST(MbdcCostTest, TermsReproduceTheHeaderCost) {
  const double area = 7.07e-4, vs = 0.1, ps = 1e6, period = 0.2e-3, cap = 4.7e-5 / 1.2e9;
  const double w_v = 1.0, w_x = 1000.0, w_s = 0.02, w_p = 0.3;
  const double v_req = 0.8, v_ref = 0.5, p_a = 8e6, p_ref = 7e6;
  CostScales k;
  k.velocity_per_flow = std::sqrt(w_v) / vs / area;
  k.velocity_offset = std::sqrt(w_v) / vs * v_req;
  k.cross_per_flow = std::sqrt(w_x) / (area * vs);
  k.pressure_per_flow = std::sqrt(w_p) / ps * period / cap;
  k.pressure_offset = std::sqrt(w_p) / ps * (p_a - p_ref - period / cap * area * v_ref);
  k.switching = w_s;
  k.with_pressure = true;
  const std::array<double, 4> kp = {0.0, 1e-8, 2e-8, 3e-8}, kt = {0.0, 2e-8, 4e-8, 6e-8};
  const double g_p = 4000.0, g_t = 2500.0;
  Terms s;
  FillEdgeCostTerms(k, true, kp.data(), g_p, 4, 0b01, s.q_p.data(), &s.p);
  FillEdgeCostTerms(k, false, kt.data(), g_t, 4, 0b10, s.q_t.data(), &s.t);
  for (std::uint32_t p = 0; p < 4; ++p) {
    for (std::uint32_t t = 0; t < 4; ++t) {
      const double qp = kp[p] * g_p, qt = kt[t] * g_t, q = qp - qt;
      const double vel = w_v * std::pow((v_req - q / area) / vs, 2);
      const double cross = w_x * std::pow(std::max(0.0, std::min(qp, qt)) / (area * vs), 2);
      const double sw = w_s * (std::popcount(p ^ 0b01u) + std::popcount(t ^ 0b10u));
      const double press =
          w_p * std::pow((p_a + (q - area * v_ref) * period / cap - p_ref) / ps, 2);
      CodeCostParts<double> parts;
      const double j = CodeCostOf<true>(s.p, p, s.t, t, &parts);
      EXPECT_NEAR(parts.velocity, vel, 1e-12 * (1.0 + vel));
      EXPECT_NEAR(parts.cross_flow, cross, 1e-12 * (1.0 + cross));
      EXPECT_NEAR(parts.pressure, press, 1e-12 * (1.0 + press));
      EXPECT_DOUBLE_EQ(parts.switching, sw);
      EXPECT_EQ(j, parts.velocity + parts.cross_flow + parts.pressure + parts.switching);
    }
  }
  // Codes past 2^N pad the vector lanes with J = +inf.
  for (int c = 4; c < kMaxCostLanes; ++c) EXPECT_EQ(s.p.switching[c], INFINITY);
}

// The vector form of CodeCost() rounds like the scalar form, lane by lane.
TEST(MbdcCostTest, VectorAndScalarCostAreBitEqual) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 10000; ++i) {
    const double a[2] = {u(rng), u(rng)}, x[2] = {u(rng), u(rng)}, b[2] = {u(rng), u(rng)},
                 sw[2] = {std::abs(u(rng)), std::abs(u(rng))};
    const double pu = u(rng), px = u(rng), pz = u(rng), ps = std::abs(u(rng));
    const TankCodeTerms<CostVector> rows{{a[0], a[1]}, {x[0], x[1]}, {b[0], b[1]}, {sw[0], sw[1]}};
    const CostVector jv = CodeCost<true>(rows, CostVector{pu, pu}, CostVector{px, px},
                                         CostVector{pz, pz}, CostVector{ps, ps});
    for (int lane = 0; lane < 2; ++lane) {
      const TankCodeTerms<double> row{a[lane], x[lane], b[lane], sw[lane]};
      ASSERT_EQ(jv[lane], CodeCost<true>(row, pu, px, pz, ps));
    }
  }
}

}  // namespace
}  // namespace digihyd
