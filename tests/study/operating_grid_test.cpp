#include "study/operating_grid.h"

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "core/config.h"
#include "tests/core/error_message.h"

namespace digihyd {
namespace {

using test_support::Contains;
using test_support::ErrorOf;

class GridFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("digihyd-grid-" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(const std::string& text) {
    const std::string p = (dir_ / "points.csv").string();
    std::ofstream(p) << text;
    return p;
  }
  std::filesystem::path dir_;
};

TEST(OperatingGridTest, DefaultIsTheSizingGridOfValveBanksSection3) {
  const OperatingGrid g = DefaultGrid();
  ASSERT_EQ(g.points.size(), 81u);
  ASSERT_EQ(g.origins.size(), 81u);
  std::set<double> lifts, rpms, dps, supplies;
  std::set<std::string> ids;
  for (const OperatingPoint& p : g.points) {
    lifts.insert(p.lift_mm);
    rpms.insert(p.rpm);
    dps.insert(p.dp_evo_mpa);
    supplies.insert(p.supply_pressure_mpa);
    ids.insert(PointId(p));
  }
  EXPECT_EQ(lifts, (std::set<double>{8.5, 12.5, 17.0}));
  EXPECT_EQ(rpms, (std::set<double>{400.0, 820.0, 900.0}));
  EXPECT_EQ(dps, (std::set<double>{0.0, 1.4, 2.8}));
  EXPECT_EQ(supplies, (std::set<double>{22.0, 25.0, 28.0}));
  EXPECT_EQ(ids.size(), 81u);  // every point its own id
}

TEST(OperatingGridTest, SmallSpansEachFactorAtBothEnds) {
  const OperatingGrid g = SmallGrid();
  ASSERT_EQ(g.points.size(), 4u);
  for (double OperatingPoint::*f :
       {&OperatingPoint::lift_mm, &OperatingPoint::rpm, &OperatingPoint::dp_evo_mpa,
        &OperatingPoint::supply_pressure_mpa}) {
    std::multiset<double> v;
    for (const OperatingPoint& p : g.points) v.insert(p.*f);
    EXPECT_EQ(v.size(), 4u);
    EXPECT_EQ(v.count(*v.begin()), 2u);   // low end twice
    EXPECT_EQ(v.count(*v.rbegin()), 2u);  // high end twice
  }
  // Low and high lift each at low and high load.
  std::set<std::pair<double, double>> lift_load;
  for (const OperatingPoint& p : g.points) lift_load.insert({p.lift_mm, p.dp_evo_mpa});
  EXPECT_EQ(lift_load.size(), 4u);
}

TEST(OperatingGridTest, BetweenLiesBetweenTheDefaultGridsValues) {
  const OperatingGrid g = LoadGrid("between");
  ASSERT_EQ(g.points.size(), 159u);
  ASSERT_EQ(g.origins.size(), 159u);
  const OperatingGrid d = DefaultGrid();
  std::set<std::string> ids;
  for (const OperatingPoint& p : g.points) {
    ids.insert(PointId(p));
    // Off the default grid's nodes: either the rpm or both lift and dp_evo between its values,
    // every key within its range.
    const bool rpm_node = p.rpm == 400.0 || p.rpm == 820.0 || p.rpm == 900.0;
    const bool lift_node = p.lift_mm == 8.5 || p.lift_mm == 12.5 || p.lift_mm == 17.0;
    const bool dp_node = p.dp_evo_mpa == 0.0 || p.dp_evo_mpa == 1.4 || p.dp_evo_mpa == 2.8;
    EXPECT_TRUE(!rpm_node || (!lift_node && !dp_node)) << PointLabel(p);
    EXPECT_GE(p.lift_mm, 8.5);
    EXPECT_LE(p.lift_mm, 17.0);
    EXPECT_GT(p.rpm, 400.0 - 1e-9);
    EXPECT_LT(p.rpm, 900.0 + 1e-9);
    EXPECT_LE(p.dp_evo_mpa, 2.8);
    for (const OperatingPoint& q : d.points) EXPECT_NE(PointId(p), PointId(q));
  }
  EXPECT_EQ(ids.size(), 159u);
}

TEST(OperatingGridTest, IdLabelAndOverrides) {
  const OperatingPoint p{8.5, 400.0, 0.0, 22.0};
  EXPECT_EQ(PointId(p), "lift_mm=8.5,rpm=400,dp_evo_mpa=0,supply_pressure_mpa=22");
  EXPECT_EQ(PointLabel(p), "8.5 mm, 400 rpm, dp_evo 0 MPa, 22 MPa");
  const std::vector<ConfigOverride> o = PointOverrides({12.5, 820.0, 1.4, 28.0});
  ASSERT_EQ(o.size(), 4u);
  EXPECT_EQ(o[0].Text(), "profile.max_lift_mm=12.5");
  EXPECT_EQ(o[1].Text(), "engine.rpm=820");
  EXPECT_EQ(o[2].Text(), "load.dp_evo_mpa=1.4");
  EXPECT_EQ(o[3].Text(), "supply.supply_pressure_mpa=28");
}

TEST_F(GridFileTest, ReadsPointsInAnyColumnOrder) {
  const OperatingGrid g = ReadGridFile(
      Write("# my points\nrpm,lift_mm,supply_pressure_mpa,dp_evo_mpa\n400,8.5,22,0\n900,17,28,"
            "2.8\n"));
  ASSERT_EQ(g.points.size(), 2u);
  EXPECT_EQ(g.points[1], (OperatingPoint{17.0, 900.0, 2.8, 28.0}));
  EXPECT_TRUE(Contains(g.origins[0], "points.csv:3")) << g.origins[0];
  EXPECT_EQ(LoadGrid(g.name).points.size(), 2u);
}

TEST_F(GridFileTest, BadFilesNameFileLineAndColumn) {
  struct Case {
    const char* text;
    const char* expected;
  };
  const std::string header = "lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n";
  for (const Case& c : {
           Case{"lift_mm,rpm,dp_evo_mpa\n8.5,400,0\n", "points.csv:1: missing column supply"},
           Case{"lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa,x\n1,2,3,4,5\n",
                "points.csv:1: column 5 (x): unknown column"},
           Case{"lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n8.5,fast,0,22\n", "points.csv:2"},
           Case{"lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n8.5,400,0,22\n-1,400,0,22\n",
                "points.csv:3: column 1 (lift_mm): expected a number > 0"},
           Case{"lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n8.5,,0,22\n",
                "points.csv:2: column 2 (rpm): expected a number"},
           Case{"lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n8.5,400,0,22\n8.5,400,0,22\n",
                "points.csv:3: point 8.5 mm, 400 rpm, dp_evo 0 MPa, 22 MPa repeats"},
           Case{"lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n", "no operating points"},
       }) {
    SCOPED_TRACE(c.text);
    const std::string path = Write(c.text);
    const std::string msg = ErrorOf([&] { ReadGridFile(path); });
    EXPECT_TRUE(Contains(msg, c.expected)) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
  EXPECT_TRUE(Contains(ErrorOf([&] { LoadGrid((dir_ / "none.csv").string()); }), "none.csv"));
}

TEST(OperatingGridTest, ConfigMustTakeThePointsKeys) {
  CheckConfigTakesOperatingPoints("engine:\n  rpm: 900\n", "ok.yaml");
  CheckConfigTakesOperatingPoints("profile:\n  kind: polynomial\nload:\n  kind: generated\n",
                                  "ok.yaml");
  const std::string table =
      ErrorOf([] { CheckConfigTakesOperatingPoints("profile:\n  kind: table\n", "t.yaml"); });
  EXPECT_TRUE(Contains(table, "t.yaml:2")) << table;
  EXPECT_TRUE(Contains(table, "polynomial")) << table;
  const std::string load =
      ErrorOf([] { CheckConfigTakesOperatingPoints("load:\n  kind: constant\n", "l.yaml"); });
  EXPECT_TRUE(Contains(load, "l.yaml:2")) << load;
  EXPECT_TRUE(Contains(load, "generated")) << load;
}

}  // namespace
}  // namespace digihyd
