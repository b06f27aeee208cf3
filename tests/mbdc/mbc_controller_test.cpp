#include "mbdc/mbc_controller.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/orifice.h"

namespace digihyd {
namespace {

TEST(MbcControllerTest, SearchSpaceContainsClosedAndBothFullOpenings) {
  MbcParams p;
  MbcController c101(p);
  ASSERT_EQ(c101.openings().size(), 101u);
  EXPECT_EQ(c101.openings()[0], 0.0);
  int pos = 0, neg = 0;
  for (double u : c101.openings()) {
    pos += u > 0;
    neg += u < 0;
    // 2 % steps: every opening is a multiple of 0.02.
    EXPECT_NEAR(std::remainder(u, 0.02), 0.0, 1e-12);
  }
  EXPECT_EQ(pos, 50);
  EXPECT_EQ(neg, 50);
  p.states = 100;
  MbcController c100(p);
  ASSERT_EQ(c100.openings().size(), 100u);
  EXPECT_DOUBLE_EQ(*std::max_element(c100.openings().begin(), c100.openings().end()), 1.0);
  EXPECT_DOUBLE_EQ(*std::min_element(c100.openings().begin(), c100.openings().end()), -1.0);
  p.states = 2;
  EXPECT_THROW(MbcController{p}, InputError);
}

TEST(MbcControllerTest, PicksTheOpeningWhoseFlowMatchesTheRequest) {
  const MbcParams p;
  const MbcController c(p);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ps(20e6, 30e6), pt(0.1e6, 1e6), f(0.05, 0.95),
      v(-6.0, 6.0);
  for (int i = 0; i < 2000; ++i) {
    const double p_s = ps(rng), p_t = pt(rng);
    const double p_a = p_t + f(rng) * (p_s - p_t);
    const double v_req = v(rng);
    const double u = c.BestOpening(v_req, p_s, p_a, p_t);
    // Brute force over the same openings, predicted velocity from the orifice law.
    auto vel = [&](double x) {
      const double dp = x > 0 ? p_s - p_a : p_a - p_t;
      return x * p.k_vpa * OrificeG(dp, p.transition_dp_pa) / p.area_a_m2;
    };
    double best = INFINITY;
    for (double x : c.openings()) best = std::min(best, std::abs(v_req - vel(x)));
    ASSERT_NEAR(std::abs(v_req - vel(u)), best, 1e-12);
    // Sign follows the request (closing opens A->T).
    if (std::abs(v_req) > 0.2) {
      ASSERT_EQ(u > 0, v_req > 0);
    }
  }
}

TEST(MbcControllerTest, ZeroRequestClosesAndLargeRequestSaturates) {
  const MbcController c(MbcParams{});
  EXPECT_EQ(c.BestOpening(0.0, 25e6, 8e6, 0.3e6), 0.0);
  EXPECT_EQ(c.BestOpening(50.0, 25e6, 8e6, 0.3e6), 1.0);
  EXPECT_EQ(c.BestOpening(-50.0, 25e6, 8e6, 0.3e6), -1.0);
  // No pressure drop across P->A: opening it cannot help, the search stays closed.
  EXPECT_EQ(c.BestOpening(1.0, 8e6, 8e6, 0.3e6), 0.0);
}

TEST(MbcControllerTest, StepUsesTheTableGainsAndTheStartBoost) {
  MbcParams p;
  p.start_boost_lift_m = 1e-3;
  MbcController c(p);
  Measurements m;
  m.rpm = 820.0;
  m.p_supply_pa = 25e6;
  m.p_a_pa = 5e6;
  m.p_tank_pa = 0.3e6;
  ReferenceSample r;
  r.max_lift_m = 0.017;
  r.phase = ProfilePhase::kOpening;
  r.position_m = 0.2e-3;
  r.velocity_m_s = 0.3;
  ValveCommand out;
  // Start of the rise, lift 0: boost to at least 1.2 m/s (table, 17 mm at 820 rpm).
  m.position_m = 0.0;
  c.Step(m, r, &out);
  EXPECT_TRUE(c.start_boost_active());
  EXPECT_DOUBLE_EQ(c.last_velocity_request_m_s(), 1.2);
  EXPECT_EQ(out.spool_demand, c.BestOpening(1.2, 25e6, 5e6, 0.3e6));
  const double boosted = out.spool_demand;
  // Past the threshold: v_req = Kff_open v_ref + Kp_open e.
  m.position_m = 1.5e-3;
  r.position_m = 1.6e-3;
  c.Step(m, r, &out);
  EXPECT_FALSE(c.start_boost_active());
  EXPECT_NEAR(c.last_velocity_request_m_s(), 0.86 * 0.3 + 130 * 0.1e-3, 1e-12);
  EXPECT_LT(out.spool_demand, boosted);
  // Falling: close gains.
  r.phase = ProfilePhase::kClosing;
  r.velocity_m_s = -1.0;
  r.position_m = 5e-3;
  m.position_m = 5.2e-3;
  c.Step(m, r, &out);
  EXPECT_NEAR(c.last_velocity_request_m_s(), 1.2 * -1.0 + 95 * -0.2e-3, 1e-12);
  EXPECT_LT(out.spool_demand, 0.0);
  EXPECT_EQ(out.spool_demand, c.BestOpening(c.last_velocity_request_m_s(), 25e6, 5e6, 0.3e6));
}

}  // namespace
}  // namespace digihyd
