#include "study/tune.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "core/config.h"
#include "sim/run_config.h"

namespace digihyd {
namespace {

namespace fs = std::filesystem;

std::string ShippedText(const std::string& name) {
  std::ifstream f(std::string(DIGIHYD_SOURCE) + "/configs/" + name);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The shipped 3+3 MBDC case with a deliberately poor constant table (low feedback gains).
std::shared_ptr<const ConfigSource> PoorlyTuned() {
  std::string text = ShippedText("w20-exhaust-3p3.yaml");
  const std::size_t c = text.find("controller:");
  const std::size_t s = text.find("simulation:");
  text = text.substr(0, c) +
         "controller:\n  kind: mbdc\n  schedule:\n"
         "    - [17, 900, 2, 60, 40, 0.7, 0.7, 0.6]\n"
         "  mbc:\n    start_boost_lift_mm: 0.3\n  mbdc:\n    request_lead_ms: 0.5\n" +
         text.substr(s);
  auto src = std::make_shared<ConfigSource>();
  src->name = std::string(DIGIHYD_SOURCE) + "/configs/poor.yaml";
  src->yaml_text = text;
  return src;
}

class TuneTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("digihyd-tune-test-" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  TuneOptions Options(int budget) const {
    TuneOptions o;
    o.cycles = 4;
    o.settled_cycles = 2;
    o.budget = budget;
    o.threads = 1;
    o.results_dir = dir_.string();
    o.progress.enabled = false;
    return o;
  }
  fs::path dir_;
};

TEST_F(TuneTest, ImprovesTheWorstErrorOverItsStartingTable) {
  OperatingGrid grid;
  grid.name = "two";
  grid.points = {{17.0, 900.0, 2.0, 25.0}, {17.0, 900.0, 2.0, 22.0}};
  grid.origins = {"two #1", "two #2"};
  const TuneResult r = TuneGains(PoorlyTuned(), {}, grid, Options(12));
  ASSERT_TRUE(r.complete);
  ASSERT_EQ(r.nodes.size(), 1u);  // both points share the node (17 mm, 900 rpm, dp_evo 2 MPa)
  const TunedNode& n = r.nodes[0];
  EXPECT_TRUE(n.tuned_here);
  EXPECT_LE(n.evaluations, 12);
  ASSERT_EQ(n.points.size(), 2u);
  EXPECT_LT(n.objective, n.start_objective);
  double start_worst = 0.0, worst = 0.0;
  for (const TunedPointResult& p : n.points) {
    ASSERT_TRUE(p.ran) << p.error;
    EXPECT_EQ(p.settled_cycles, 2);
    start_worst = std::max(start_worst, p.start_worst_error_m);
    worst = std::max(worst, p.worst_error_m);
  }
  EXPECT_LT(worst, start_worst);
  EXPECT_DOUBLE_EQ(n.start.gains.kp_open_per_s, 60.0);
  EXPECT_NE(n.tuned.gains.kp_open_per_s, 60.0);
  ASSERT_EQ(r.schedule.size(), 1u);
}

// Issue 7 "Done when": `digihyd tune` reproduces a shipped table from its starting point on the
// small grid. Started from the shipped 3+3 table, every node of the small grid starts at the
// shipped row (the table is read, not re-initialised), the search never leaves a node worse than
// that start, and at a budget of one run the tuned table IS the shipped one at every tuned
// node. (Few cycles and a small budget: the test runs under ASan too.)
TEST_F(TuneTest, ReproducesTheShippedTableFromItsStartingPointOnTheSmallGrid) {
  auto shipped = std::make_shared<ConfigSource>();
  shipped->name = std::string(DIGIHYD_SOURCE) + "/configs/w20-exhaust-3p3.yaml";
  shipped->yaml_text = ShippedText("w20-exhaust-3p3.yaml");
  const AdaptiveGainTable table(StartingSchedule(*shipped, {}));
  const OperatingGrid grid = SmallGrid();
  ASSERT_EQ(grid.points.size(), 4u);
  TuneOptions o = Options(1);
  o.cycles = 3;
  o.settled_cycles = 1;
  for (int budget : {1, 3}) {
    SCOPED_TRACE(budget);
    o.budget = budget;
    fs::remove_all(dir_);
    const TuneResult r = TuneGains(shipped, {}, grid, o);
    ASSERT_TRUE(r.complete);
    ASSERT_EQ(r.nodes.size(), 8u);  // lift {8.5, 17} x rpm {400, 900} x dp_evo {0, 2.8}
    int tuned = 0;
    for (const TunedNode& n : r.nodes) {
      if (!n.tuned_here) continue;
      ++tuned;
      ModelBasedGains shipped_gains;
      table.Lookup(n.start.lift_m, n.start.rpm, n.start.dp_evo_pa, &shipped_gains);
      const auto start = GainsAsArray(n.start.gains), want = GainsAsArray(shipped_gains),
                 got = GainsAsArray(n.tuned.gains);
      for (int k = 0; k < kScheduledGainCount; ++k) {
        EXPECT_DOUBLE_EQ(start[k], want[k]) << k;
        if (budget == 1) {
          EXPECT_DOUBLE_EQ(got[k], want[k]) << k;
        }
      }
      EXPECT_LE(n.evaluations, budget);
      EXPECT_LE(n.objective, n.start_objective);
      for (const TunedPointResult& p : n.points) ASSERT_TRUE(p.ran) << p.error;
    }
    EXPECT_EQ(tuned, 4);
    EXPECT_NO_THROW(AdaptiveGainTable{r.schedule});
  }
}

TEST_F(TuneTest, NodesWithoutPointsAreFilledFromTheirNeighbours) {
  OperatingGrid grid;
  grid.name = "diagonal";
  grid.points = {{17.0, 900.0, 2.0, 25.0}, {8.5, 900.0, 0.0, 25.0}};
  grid.origins = {"d #1", "d #2"};
  // Budget 1: only the start runs, so the tuned nodes keep the starting gains.
  auto base = std::make_shared<ConfigSource>(*PoorlyTuned());
  const std::string row = "    - [17, 900, 2, 60, 40, 0.7, 0.7, 0.6]\n";
  base->yaml_text.replace(base->yaml_text.find(row), row.size(),
                          row + "    - [8.5, 900, 2, 120, 40, 0.7, 0.7, 0.6]\n");
  const TuneResult r = TuneGains(base, {}, grid, Options(1));
  ASSERT_TRUE(r.complete);
  ASSERT_EQ(r.nodes.size(), 4u);  // lift {8.5, 17} x rpm {900} x dp_evo {0, 2}
  ASSERT_EQ(r.schedule.size(), 4u);
  int tuned = 0;
  for (const TunedNode& n : r.nodes) {
    tuned += n.tuned_here ? 1 : 0;
    EXPECT_EQ(n.evaluations, n.tuned_here ? 1 : 0);
    EXPECT_GE(n.tuned.gains.kp_open_per_s, 60.0 - 1e-9);
    EXPECT_LE(n.tuned.gains.kp_open_per_s, 120.0 + 1e-9);
  }
  EXPECT_EQ(tuned, 2);
  // (8.5, 900, 2) is as far from both tuned nodes (8.5, 0) and (17, 2): their mean.
  EXPECT_NEAR(r.nodes[1].tuned.gains.kp_open_per_s, 90.0, 1e-9);
  EXPECT_FALSE(r.nodes[1].tuned_here);
  // The complete table loads as a schedule.
  EXPECT_NO_THROW(AdaptiveGainTable{r.schedule});
}

// --between: a node is also judged at the midpoints to its neighbouring table nodes, with the
// whole table (its row the candidate, the neighbour's its start value): the midpoint's result
// depends on the neighbour's gains, the node's own points do not.
TEST_F(TuneTest, BetweenPointsJudgeTheNodeWithItsNeighbourAtTheMidpoints) {
  OperatingGrid grid;
  grid.name = "900";
  grid.points = {{17.0, 900.0, 2.0, 28.0}, {17.0, 900.0, 2.0, 22.0}};
  grid.origins = {"900 #1", "900 #2"};
  TuneOptions o = Options(1);  // the start only
  o.between_points = true;
  std::vector<TuneResult> results;
  for (const char* neighbour : {"    - [17, 400, 2, 60, 40, 0.7, 0.7, 0.6]\n",
                                "    - [17, 400, 2, 400, 300, 0.9, 0.85, 0.2]\n"}) {
    auto base = std::make_shared<ConfigSource>(*PoorlyTuned());
    const std::string row = "    - [17, 900, 2, 60, 40, 0.7, 0.7, 0.6]\n";
    base->yaml_text.replace(base->yaml_text.find(row), row.size(), neighbour + row);
    fs::remove_all(dir_);
    results.push_back(TuneGains(base, {}, grid, o));
    const TuneResult& r = results.back();
    ASSERT_TRUE(r.complete);
    ASSERT_EQ(r.nodes.size(), 1u);  // the grid's node; 400 rpm is the table's neighbour
    const TunedNode& n = r.nodes[0];
    ASSERT_TRUE(n.tuned_here);
    ASSERT_EQ(n.points.size(), 2u);
    ASSERT_EQ(n.between.size(), 1u);  // rpm only: lift and dp_evo have one node each
    const TunedPointResult& mid = n.between[0];
    EXPECT_EQ(mid.point.rpm, 650.0);
    EXPECT_EQ(mid.point.lift_mm, 17.0);
    EXPECT_EQ(mid.point.dp_evo_mpa, 2.0);
    EXPECT_EQ(mid.point.supply_pressure_mpa, 22.0);  // the lower median of the node's points
    ASSERT_TRUE(mid.ran) << mid.error;
    EXPECT_EQ(mid.settled_cycles, 2);
    EXPECT_DOUBLE_EQ(n.objective, n.start_objective);
  }
  const TunedNode &a = results[0].nodes[0], &b = results[1].nodes[0];
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i].worst_error_m, b.points[i].worst_error_m) << i;
  }
  EXPECT_NE(a.between[0].worst_error_m, b.between[0].worst_error_m);
}

// J (tune.h): worst plus mean error in mm, and penalties for seating, unseated cycles, the
// opening and closing durations beyond 14 ms (the requirement is 15 ms) and failed runs.
TEST(TuningObjectiveTest, PenalisesSlowEventsBeyondTheMargin) {
  TunedPointResult a;
  a.ran = true;
  a.worst_error_m = 0.4e-3;
  a.mean_error_m = 0.3e-3;
  a.worst_seating_m_s = 0.3;
  a.worst_opening_duration_s = 10e-3;
  a.worst_closing_duration_s = 11e-3;
  a.settled_cycles = 10;
  TunedPointResult b = a;
  b.worst_error_m = 0.2e-3;
  b.mean_error_m = 0.1e-3;
  EXPECT_NEAR(TuningObjective({a, b}), 0.4 + 0.2, 1e-12);  // max worst + mean of means
  TunedPointResult slow = a;
  slow.worst_closing_duration_s = 30e-3;  // a valve creeping onto its seat
  EXPECT_NEAR(TuningObjective({slow}), 0.4 + 0.3 + 0.2 * 16.0, 1e-9);
  slow.worst_closing_duration_s = 14e-3;  // within the margin: no penalty
  EXPECT_NEAR(TuningObjective({slow}), 0.7, 1e-12);
  TunedPointResult never = a;
  never.worst_opening_duration_s = NAN;  // never opened: as if 28 ms
  EXPECT_NEAR(TuningObjective({never}), 0.7 + 0.2 * 14.0, 1e-9);
  TunedPointResult seat = a;
  seat.worst_seating_m_s = 0.55;
  seat.cycles_unseated = 5;
  EXPECT_NEAR(TuningObjective({seat}), 0.7 + 20.0 * 0.1 + 2.0 * 0.5, 1e-9);
  TunedPointResult failed;
  EXPECT_NEAR(TuningObjective({a, failed}), 0.4 + 0.3 / 2.0 + 100.0, 1e-9);
}

TEST(TuneYamlTest, TunedControllerSectionReplacesTheTable) {
  ConfigSource base;
  base.name = "c.yaml";
  base.yaml_text = ShippedText("w20-exhaust-3p3.yaml");
  const std::string stripped = WithoutGainTable(base.yaml_text, base.name);
  EXPECT_EQ(stripped.find("table"), std::string::npos) << stripped;
  EXPECT_NE(stripped.find("start_boost_lift_mm"), std::string::npos) << stripped;
  const std::string yaml = TunedControllerYaml(
      base, {{0.017, 900, {650, 300, 0.9, 0.85, 0.6}, 2e6}}, {"tuned on grid small"});
  EXPECT_EQ(yaml.rfind("# tuned on grid small\ncontroller:\n", 0), 0u) << yaml;
  const ConfigNode root = ConfigNode::FromString(yaml, "tuned.yaml");
  const std::vector<AdaptiveGainRow> rows =
      LoadGainSchedule(root.Section("controller"), "schedule");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_DOUBLE_EQ(rows[0].dp_evo_pa, 2e6);
  EXPECT_DOUBLE_EQ(rows[0].gains.kff_close, 0.85);
}

TEST(TuneYamlTest, ThePControllerHasNoTableToTune) {
  ConfigSource base;
  base.name = "p.yaml";
  base.yaml_text = "controller:\n  kind: p\n";
  EXPECT_THROW(StartingSchedule(base, {}), InputError);
}

}  // namespace
}  // namespace digihyd
