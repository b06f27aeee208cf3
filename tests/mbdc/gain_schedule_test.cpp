#include "mbdc/gain_schedule.h"

#include <random>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

TEST(AdaptiveGainTableTest, GridPointsReproduceTheDefaultRows) {
  const AdaptiveGainTable t = AdaptiveGainTable::Default();
  for (const AdaptiveGainRow& row : AdaptiveGainTable::DefaultRows()) {
    ModelBasedGains g;
    t.Lookup(row.lift_m, row.rpm, row.dp_evo_pa, &g);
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
  t.Lookup(0.5 * (0.0125 + 0.017), 610.0, 0.0, &g);
  EXPECT_NEAR(g.start_velocity_m_s, (1.2 + 0.9 + 0.4 + 0.4) / 4.0, 1e-12);
  EXPECT_NEAR(g.kff_close, (1.2 + 1.15 + 1.1 + 1.0) / 4.0, 1e-12);
  // Along one edge only: linear.
  t.Lookup(0.017, 400.0 + 0.25 * 420.0, 0.0, &g);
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
    t.Lookup(l, r, 0.0, &g);
    EXPECT_NEAR(g.kp_open_per_s, f(l, r), 1e-9);
    EXPECT_NEAR(g.kp_close_per_s, 2 * f(l, r), 1e-9);
  }
  // Clamped outside the grid (no extrapolation).
  ModelBasedGains g;
  t.Lookup(0.030, 2000.0, 0.0, &g);
  EXPECT_NEAR(g.kp_open_per_s, f(0.017, 900.0), 1e-9);
  t.Lookup(0.001, 10.0, 0.0, &g);
  EXPECT_NEAR(g.kp_open_per_s, f(0.006, 300.0), 1e-9);
}

TEST(AdaptiveGainTableTest, OneRowIsAConstant) {
  const AdaptiveGainTable t({{0.017, 900.0, {100, 90, 0.9, 1.0, 0.8}}});
  ModelBasedGains g;
  t.Lookup(0.005, 400.0, 0.0, &g);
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

TEST(AdaptiveGainTableTest, TrilinearInLiftRpmAndLoad) {
  // f = a + b l + c r + d p + e l r p is reproduced exactly by multilinear interpolation.
  auto f = [](double l, double r, double p) {
    return 10.0 + 3000.0 * l + 0.05 * r + 4e-6 * p + 1e-7 * l * r * p;
  };
  std::vector<AdaptiveGainRow> rows;
  for (double l : {0.0085, 0.0125, 0.017}) {
    for (double r : {400.0, 820.0, 900.0}) {
      for (double p : {0.0, 1.4e6, 2.8e6}) {
        rows.push_back({l, r, {f(l, r, p), 1.0, 0.5, 0.5, f(l, r, p) / 100}, p});
      }
    }
  }
  std::shuffle(rows.begin(), rows.end(), std::mt19937(5));
  const AdaptiveGainTable t(rows);
  EXPECT_EQ(t.dp_evos_pa().size(), 3u);
  ModelBasedGains g;
  // Exact at every node.
  for (const AdaptiveGainRow& row : rows) {
    t.Lookup(row.lift_m, row.rpm, row.dp_evo_pa, &g);
    EXPECT_EQ(g.kp_open_per_s, row.gains.kp_open_per_s);
  }
  // Between the rows.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ul(0.0085, 0.017), ur(400.0, 900.0), up(0.0, 2.8e6);
  for (int i = 0; i < 200; ++i) {
    const double l = ul(rng), r = ur(rng), p = up(rng);
    t.Lookup(l, r, p, &g);
    EXPECT_NEAR(g.kp_open_per_s, f(l, r, p), 1e-9);
    EXPECT_NEAR(g.start_velocity_m_s, f(l, r, p) / 100, 1e-11);
  }
  // Half way between two loads at a node of lift and rpm: the mean of the two rows.
  t.Lookup(0.0125, 820.0, 0.7e6, &g);
  EXPECT_NEAR(g.kp_open_per_s, 0.5 * (f(0.0125, 820, 0) + f(0.0125, 820, 1.4e6)), 1e-9);
  // Clamped in each key on its own.
  t.Lookup(0.0125, 820.0, 5e6, &g);
  EXPECT_NEAR(g.kp_open_per_s, f(0.0125, 820, 2.8e6), 1e-9);
  t.Lookup(0.0125, 820.0, -1e6, &g);
  EXPECT_NEAR(g.kp_open_per_s, f(0.0125, 820, 0.0), 1e-9);
  t.Lookup(0.030, 200.0, 1.4e6, &g);
  EXPECT_NEAR(g.kp_open_per_s, f(0.017, 400, 1.4e6), 1e-9);
}

TEST(AdaptiveGainTableTest, RowsComeBackInGridOrder) {
  const AdaptiveGainTable t(
      {{0.017, 900, {1, 1, 1, 1, 1}, 2.8e6}, {0.017, 900, {2, 1, 1, 1, 1}, 0.0}});
  const std::vector<AdaptiveGainRow> rows = t.Rows();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].dp_evo_pa, 0.0);
  EXPECT_EQ(rows[0].gains.kp_open_per_s, 2.0);
  EXPECT_EQ(GainScheduleRowText(rows[1]), "[17, 900, 2.8, 1, 1, 1, 1, 1]");
}

TEST(AdaptiveGainTableTest, IncompleteLoadGridNamesTheMissingNode) {
  try {
    AdaptiveGainTable({{0.017, 900, {}, 0.0}, {0.017, 900, {}, 2.8e6}, {0.0085, 900, {}, 0.0}});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing the node lift 8.5 mm, 900 rpm, dp_evo 2.8 MPa"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(AdaptiveGainTable({{0.017, 900, {}, NAN}}), InputError);
}

std::vector<AdaptiveGainRow> Schedule(const std::string& yaml) {
  const ConfigNode root = ConfigNode::FromString(yaml, "s.yaml");
  return LoadGainSchedule(root, "schedule");
}

std::string ScheduleError(const std::string& yaml) {
  try {
    Schedule(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(GainScheduleConfigTest, ReadsRowsInMmAndMpaAndWritesThemBack) {
  const std::vector<AdaptiveGainRow> rows = Schedule(
      "schedule:\n  - [17, 900, 0, 650, 300, 0.9, 0.85, 0.6]\n"
      "  - [17, 900, 2.8, 700, 310, 0.95, 0.8, 0.5]\n");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_DOUBLE_EQ(rows[1].lift_m, 0.017);
  EXPECT_DOUBLE_EQ(rows[1].dp_evo_pa, 2.8e6);
  EXPECT_DOUBLE_EQ(rows[1].gains.kp_open_per_s, 700);
  EXPECT_DOUBLE_EQ(rows[1].gains.start_velocity_m_s, 0.5);
  const std::vector<AdaptiveGainRow> again = Schedule("schedule:\n" + GainScheduleYaml(rows, "  "));
  ASSERT_EQ(again.size(), 2u);
  EXPECT_DOUBLE_EQ(again[1].gains.kff_open, 0.95);
}

TEST(GainScheduleConfigTest, BadTablesNameFileLineAndKey) {
  struct Case {
    const char* yaml;
    const char* says;
  };
  for (const Case& c : {
           Case{"schedule:\n  - [17, 900, 0, 650, 300, 0.9, 0.85]\n", "expected 8 numbers"},
           Case{"schedule: 3\n", "a non-empty list of rows of 8 numbers"},
           Case{"schedule:\n  - [17, 900, 0, 650, 300, 0.9, 0.85, fast]\n", "plain number"},
           Case{"schedule:\n  - [17, 900, 0, -650, 300, 0.9, 0.85, 0.6]\n", "gains >= 0"},
           Case{"schedule:\n  - [0, 900, 0, 650, 300, 0.9, 0.85, 0.6]\n", "lift must be > 0"},
           Case{"schedule:\n  - [17, 900, 0, 650, 300, 0.9, 0.85, 0.6]\n"
                "  - [17, 900, 0, 600, 300, 0.9, 0.85, 0.6]\n",
                "repeats the node"},
           Case{"schedule:\n  - [17, 900, 0, 650, 300, 0.9, 0.85, 0.6]\n"
                "  - [8.5, 400, 0, 600, 300, 0.9, 0.85, 0.6]\n",
                "complete lift x rpm x dp_evo grid"},
       }) {
    const std::string e = ScheduleError(c.yaml);
    EXPECT_NE(e.find("s.yaml:"), std::string::npos) << e;
    EXPECT_NE(e.find("schedule"), std::string::npos) << e;
    EXPECT_NE(e.find(c.says), std::string::npos) << c.yaml << " -> " << e;
  }
}

}  // namespace
}  // namespace digihyd
