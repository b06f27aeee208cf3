#include "mbdc/velocity_request.h"

#include <random>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

TEST(AdaptiveGainTableTest, GridPointsReproduceTheDefaultRows) {
  const AdaptiveGainTable t = AdaptiveGainTable::Default();
  for (const AdaptiveGainRow& row : AdaptiveGainTable::DefaultRows()) {
    ModelBasedGains g;
    t.Lookup(row.lift_m, row.rpm, &g);
    EXPECT_DOUBLE_EQ(g.kp_open_per_s, row.gains.kp_open_per_s);
    EXPECT_DOUBLE_EQ(g.kp_close_per_s, row.gains.kp_close_per_s);
    EXPECT_DOUBLE_EQ(g.kff_close, row.gains.kff_close);
    EXPECT_DOUBLE_EQ(g.start_velocity_m_s, row.gains.start_velocity_m_s);
  }
  EXPECT_EQ(t.lifts_m().size(), 3u);
  EXPECT_EQ(t.rpms().size(), 2u);
}

TEST(AdaptiveGainTableTest, BilinearBetweenTheFourCorners) {
  const AdaptiveGainTable t = AdaptiveGainTable::Default();
  ModelBasedGains g;
  // Centre of the cell lift 12.5..17 mm, rpm 400..820: mean of the four corners.
  t.Lookup(0.5 * (0.0125 + 0.017), 610.0, &g);
  EXPECT_NEAR(g.start_velocity_m_s, (1.2 + 0.9 + 0.4 + 0.4) / 4.0, 1e-12);
  EXPECT_NEAR(g.kff_close, (1.2 + 1.15 + 1.1 + 1.0) / 4.0, 1e-12);
  // Along one edge only: linear.
  t.Lookup(0.017, 400.0 + 0.25 * 420.0, &g);
  EXPECT_NEAR(g.start_velocity_m_s, 0.4 + 0.25 * 0.8, 1e-12);
}

TEST(AdaptiveGainTableTest, ReproducesABilinearFunctionExactly) {
  // f(l, r) = a + b l + c r + d l r is reproduced exactly by bilinear interpolation.
  auto f = [](double l, double r) { return 10.0 + 3000.0 * l + 0.05 * r + 2.0 * l * r; };
  std::vector<AdaptiveGainRow> rows;
  for (double l : {0.006, 0.0085, 0.0125, 0.017}) {
    for (double r : {300.0, 600.0, 900.0}) {
      rows.push_back({l, r, {f(l, r), 2 * f(l, r), 0.5, 0.5, 1.0}});
    }
  }
  std::shuffle(rows.begin(), rows.end(), std::mt19937(3));
  const AdaptiveGainTable t(rows);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ul(0.006, 0.017), ur(300.0, 900.0);
  for (int i = 0; i < 200; ++i) {
    const double l = ul(rng), r = ur(rng);
    ModelBasedGains g;
    t.Lookup(l, r, &g);
    EXPECT_NEAR(g.kp_open_per_s, f(l, r), 1e-9);
    EXPECT_NEAR(g.kp_close_per_s, 2 * f(l, r), 1e-9);
  }
  // Clamped outside the grid (no extrapolation).
  ModelBasedGains g;
  t.Lookup(0.030, 2000.0, &g);
  EXPECT_NEAR(g.kp_open_per_s, f(0.017, 900.0), 1e-9);
  t.Lookup(0.001, 10.0, &g);
  EXPECT_NEAR(g.kp_open_per_s, f(0.006, 300.0), 1e-9);
}

TEST(AdaptiveGainTableTest, OneRowIsAConstant) {
  const AdaptiveGainTable t({{0.017, 900.0, {100, 90, 0.9, 1.0, 0.8}}});
  ModelBasedGains g;
  t.Lookup(0.005, 400.0, &g);
  EXPECT_DOUBLE_EQ(g.kp_open_per_s, 100.0);
  EXPECT_DOUBLE_EQ(g.start_velocity_m_s, 0.8);
}

TEST(AdaptiveGainTableTest, RejectsIncompleteOrBadGrids) {
  EXPECT_THROW(AdaptiveGainTable({}), InputError);
  // Missing (0.0085, 400).
  EXPECT_THROW(AdaptiveGainTable({{0.017, 820, {}}, {0.0085, 820, {}}, {0.017, 400, {}}}),
               InputError);
  EXPECT_THROW(AdaptiveGainTable({{0.017, 820, {}}, {0.017, 820, {}}}), InputError);
  EXPECT_THROW(AdaptiveGainTable({{-0.017, 820, {}}}), InputError);
  EXPECT_THROW(AdaptiveGainTable({{0.017, 820, {-1, 1, 1, 1, 1}}}), InputError);
}

TEST(VelocityRequestTest, DirectionDependentFeedforwardAndFeedback) {
  ModelBasedGains g{130, 95, 0.86, 1.2, 1.2};
  ReferenceSample r;
  r.position_m = 0.010;
  r.velocity_m_s = 2.0;
  r.phase = ProfilePhase::kOpening;
  EXPECT_NEAR(VelocityRequest(g, r, 0.009), 0.86 * 2.0 + 130 * 0.001, 1e-12);
  r.velocity_m_s = -2.0;
  r.phase = ProfilePhase::kClosing;
  EXPECT_NEAR(VelocityRequest(g, r, 0.011), 1.2 * -2.0 + 95 * -0.001, 1e-12);
}

TEST(StartBoostTest, ActiveFromTheStartOfTheRiseUntilTheThreshold) {
  StartBoost b(1e-3);
  // Closed: no boost.
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kClosed, 0.0), 0.1);
  EXPECT_FALSE(b.active());
  // Rise starts, lift below the threshold: at least the start velocity.
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kOpening, 0.0), 1.2);
  EXPECT_TRUE(b.active());
  EXPECT_EQ(b.Apply(2.0, 1.2, ProfilePhase::kOpening, 0.5e-3), 2.0);  // larger request kept
  // Lift passes the threshold: over for this event, even if it dips again.
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kOpening, 1.1e-3), 0.1);
  EXPECT_FALSE(b.active());
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kOpening, 0.9e-3), 0.1);
  // Next event re-arms.
  b.Apply(-1.0, 1.2, ProfilePhase::kClosing, 5e-3);
  b.Apply(0.0, 1.2, ProfilePhase::kClosed, 0.0);
  EXPECT_EQ(b.Apply(0.2, 1.2, ProfilePhase::kOpening, 0.0), 1.2);
  // Threshold 0 disables the boost.
  StartBoost off(0.0);
  EXPECT_EQ(off.Apply(0.1, 1.2, ProfilePhase::kOpening, 0.0), 0.1);
  // ... also when the seated actuator reads slightly below 0 (seat-contact penetration).
  EXPECT_EQ(off.Apply(0.1, 1.2, ProfilePhase::kOpening, -2e-5), 0.1);
  EXPECT_FALSE(off.active());
  EXPECT_THROW(StartBoost(-1e-3), InputError);
}

}  // namespace
}  // namespace digihyd
