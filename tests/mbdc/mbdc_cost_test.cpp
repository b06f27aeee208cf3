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
  PadEdgeCostTerms(1 << n_p, &out->p);
  PadEdgeCostTerms(1 << n_t, &out->t);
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
        BruteForce<kPressure>(s, n_p, n_t, &bp, &bt);
        ExhaustiveSearch<kPressure>(s.p, 1 << n_p, s.t, 1 << n_t, buffer.data(), &ep, &et);
        ASSERT_EQ(ep, bp) << n_p << "+" << n_t << " trial " << trial;
        ASSERT_EQ(et, bt) << n_p << "+" << n_t << " trial " << trial;
        for (const int lanes : {2, 4, 8}) {  // every kernel this CPU has
          if (lanes > ExhaustiveSearchLanes()) continue;
          ExhaustiveSearchOnLanes<kPressure>(lanes, s.p, 1 << n_p, s.t, 1 << n_t, buffer.data(),
                                             &ep, &et);
          ASSERT_EQ(ep, bp) << n_p << "+" << n_t << " trial " << trial << " lanes " << lanes;
          ASSERT_EQ(et, bt) << n_p << "+" << n_t << " trial " << trial << " lanes " << lanes;
        }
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

// The fused fill + search kernel (2+2, 3+3, 4+4 with AVX2) fills the terms FillEdgeCostTerms()
// fills, bit for bit, and picks the code of the plain loop, also with exact ties and with
// negative flows (a pressure difference against the edge).
TEST(MbdcCostTest, FusedExhaustiveFillsTheSameTermsAndPicksTheBruteForceCode) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const int n : {2, 3, 4}) {
    const FusedSearchFn fused = SelectFusedExhaustiveKernel(1 << n, 1 << n);
    if (fused == nullptr) GTEST_SKIP() << "no fused kernel on this CPU";
    for (int trial = 0; trial < 400; ++trial) {
      const double quantum = trial % 2 == 0 ? 2e-8 : 0.0;
      std::array<double, kMaxBankCodes> kp{}, kt{};
      for (int c = 0; c < (1 << n); ++c) {
        double a = 0.0, b = 0.0;
        for (int i = 0; i < n; ++i) {
          if ((c >> i) & 1) {
            a += (1 << i) * 1e-8 * (0.9 + 0.2 * u(rng));
            b += (1 << i) * 1.8e-8 * (0.9 + 0.2 * u(rng));
          }
        }
        kp[c] = quantum > 0.0 ? std::round(a / quantum) * quantum : a;
        kt[c] = quantum > 0.0 ? std::round(b / quantum) * quantum : b;
      }
      CostScales k;
      k.velocity_per_flow = 1.0 / 7.07e-4 * 10.0;
      k.velocity_offset = 10.0 * (u(rng) * 6.0 - 3.0);
      k.cross_per_flow = trial % 3 == 0 ? 0.0 : std::sqrt(1000.0) / (7.07e-4 * 0.1);
      k.switching = trial % 4 == 0 ? 0.0 : 0.02;
      const double g_p = 4000.0 * (u(rng) - 0.1), g_t = 3000.0 * (u(rng) - 0.1);
      const auto prev_p = static_cast<std::uint32_t>(rng() % (1u << n));
      const auto prev_t = static_cast<std::uint32_t>(rng() % (1u << n));
      Terms want, got;
      PadEdgeCostTerms(1 << n, &want.p);
      PadEdgeCostTerms(1 << n, &want.t);
      PadEdgeCostTerms(1 << n, &got.p);
      PadEdgeCostTerms(1 << n, &got.t);
      FillEdgeCostTerms(k, true, kp.data(), g_p, 1 << n, prev_p, want.q_p.data(), &want.p);
      FillEdgeCostTerms(k, false, kt.data(), g_t, 1 << n, prev_t, want.q_t.data(), &want.t);
      std::array<double, kMaxBankCodes> buffer{};
      FusedExhaustiveArgs a;
      a.scales = &k;
      a.code_k_p = kp.data();
      a.code_k_t = kt.data();
      a.g_p = g_p;
      a.g_t = g_t;
      a.previous_p = prev_p;
      a.previous_t = prev_t;
      a.q_p = got.q_p.data();
      a.q_t = got.q_t.data();
      a.terms_p = &got.p;
      a.terms_t = &got.t;
      a.j_buffer = buffer.data();
      // Both forms of the cross-flow term: the clamp at 0, and without it where no flow is
      // negative.
      a.flows_nonnegative = trial % 5 != 0 && g_p >= 0.0 && g_t >= 0.0;
      std::uint32_t fp, ft, bp, bt;
      DecodeSearchKey(fused(a), 1 << n, &fp, &ft);
      for (int c = 0; c < (1 << n); ++c) {
        ASSERT_EQ(std::bit_cast<std::uint64_t>(got.q_p[c]),
                  std::bit_cast<std::uint64_t>(want.q_p[c]));
        ASSERT_EQ(std::bit_cast<std::uint64_t>(got.q_t[c]),
                  std::bit_cast<std::uint64_t>(want.q_t[c]));
        for (const auto member :
             {&EdgeCostTerms::velocity, &EdgeCostTerms::cross_flow, &EdgeCostTerms::switching}) {
          ASSERT_EQ(std::bit_cast<std::uint64_t>((got.p.*member)[c]),
                    std::bit_cast<std::uint64_t>((want.p.*member)[c]));
          ASSERT_EQ(std::bit_cast<std::uint64_t>((got.t.*member)[c]),
                    std::bit_cast<std::uint64_t>((want.t.*member)[c]));
        }
      }
      BruteForce<false>(want, n, n, &bp, &bt);
      ASSERT_EQ(fp, bp) << n << "+" << n << " trial " << trial;
      ASSERT_EQ(ft, bt) << n << "+" << n << " trial " << trial;
    }
  }
}

// Crossfree over the codes with c_P = 0 or c_T = 0, against a plain loop, with and without
// exact ties.
TEST(MbdcCostTest, CrossFreeSearchEqualsBruteForceOverItsCodes) {
  std::mt19937 rng(6);
  for (const double quantum : {0.0, 2e-8}) {
    for (int n_p = 1; n_p <= 6; ++n_p) {
      for (int n_t = 1; n_t <= 6; ++n_t) {
        for (int trial = 0; trial < 30; ++trial) {
          Terms s;
          FillRandom(rng, n_p, n_t, trial % 2 == 1, quantum, &s);
          std::uint32_t fp, ft;
          auto search = [&](int lanes) {
            if (lanes == 0 && trial % 2 == 1) {
              CrossFreeSearch<true>(s.p, 1 << n_p, s.t, 1 << n_t, &fp, &ft);
            } else if (lanes == 0) {
              CrossFreeSearch<false>(s.p, 1 << n_p, s.t, 1 << n_t, &fp, &ft);
            } else if (trial % 2 == 1) {
              CrossFreeSearchOnLanes<true>(lanes, s.p, 1 << n_p, s.t, 1 << n_t, &fp, &ft);
            } else {
              CrossFreeSearchOnLanes<false>(lanes, s.p, 1 << n_p, s.t, 1 << n_t, &fp, &ft);
            }
          };
          double best = INFINITY;
          int best_open = 1 << 20;
          std::uint32_t bp = 0, bt = 0;
          auto offer = [&](std::uint32_t p, std::uint32_t t) {
            const double j = trial % 2 == 1 ? CodeCostOf<true>(s.p, p, s.t, t)
                                            : CodeCostOf<false>(s.p, p, s.t, t);
            const int open = s.open[p] + s.open[t];
            const std::uint32_t comb = p | (t << n_p), best_comb = bp | (bt << n_p);
            if (j < best ||
                (j == best && (open < best_open || (open == best_open && comb < best_comb)))) {
              best = j;
              best_open = open;
              bp = p;
              bt = t;
            }
          };
          for (std::uint32_t p = 0; p < (1u << n_p); ++p) offer(p, 0);
          for (std::uint32_t t = 1; t < (1u << n_t); ++t) offer(0, t);
          for (const int lanes : {0, 2, 4, 8}) {  // 0: the dispatched search
            if (lanes > ExhaustiveSearchLanes()) continue;
            search(lanes);
            ASSERT_EQ(fp, bp) << n_p << "+" << n_t << " trial " << trial << " lanes " << lanes;
            ASSERT_EQ(ft, bt) << n_p << "+" << n_t << " trial " << trial << " lanes " << lanes;
          }
        }
      }
    }
  }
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
  PadEdgeCostTerms(4, &s.p);
  PadEdgeCostTerms(4, &s.t);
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
