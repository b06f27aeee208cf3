#include "study/sweep.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/config.h"

namespace digihyd {
namespace {

using nlohmann::json;

TEST(SweepTest, ParsesAxesWithListsAndRejectsBadOnes) {
  const SweepAxis a = ParseSweepAxis("supply.supply_pressure_mpa = 20, 25,30");
  EXPECT_EQ(a.key, "supply.supply_pressure_mpa");
  EXPECT_EQ(a.values, (std::vector<std::string>{"20", "25", "30"}));
  EXPECT_TRUE(a.Numeric());
  const SweepAxis b = ParseSweepAxis("x.table=[1, 2],[3, 4],3way");
  EXPECT_EQ(b.values, (std::vector<std::string>{"[1, 2]", "[3, 4]", "3way"}));
  EXPECT_FALSE(b.Numeric());
  for (const char* bad : {"nokey", "=1,2", "k=1,,2", "k=1,1", "k=", "a..b=1"}) {
    SCOPED_TRACE(bad);
    EXPECT_THROW(ParseSweepAxis(bad), InputError);
  }
}

TEST(SweepTest, OneAtATimeAndFullFactorialCases) {
  const std::vector<SweepAxis> axes = {ParseSweepAxis("a=1,2,3"), ParseSweepAxis("b=x,y")};
  const std::vector<SweepCase> oat = SweepCases(axes, false);
  ASSERT_EQ(oat.size(), 5u);
  EXPECT_EQ(oat[0].id, "a=1");
  EXPECT_EQ(oat[4].id, "b=y");
  ASSERT_EQ(oat[4].overrides.size(), 1u);
  const std::vector<SweepCase> ff = SweepCases(axes, true);
  ASSERT_EQ(ff.size(), 6u);
  EXPECT_EQ(ff[0].id, "a=1;b=x");
  EXPECT_EQ(ff[1].id, "a=1;b=y");
  EXPECT_EQ(ff[5].id, "a=3;b=y");
  EXPECT_THROW(SweepCases({}, false), InputError);
  EXPECT_THROW(SweepCases({axes[0], axes[0]}, false), InputError);
}

json Cycle(double pump, const json& eff) {
  return {{"max_abs_tracking_error_m", 1e-4},
          {"requirements", {{"met", true}}},
          {"energy", {{"pump_j", pump}}},
          {"energy_per_event",
           {{"efficiency", eff},
            {"opening", {{"line_loss_j", {{"actuator_line", 0.5}}}}},
            {"closing", {{"line_loss_j", {{"actuator_line", 0.25}}}}}}}};
}

TEST(SweepTest, MetricsAreMeansOverTheRecordedCyclesSkippingNulls) {
  const json result = {{"per_cycle", json::array({Cycle(100.0, 0.5), Cycle(110.0, nullptr)})}};
  const std::vector<double> v = SweepMetricValues(result);
  const std::vector<std::string>& names = SweepMetricNames();
  ASSERT_EQ(v.size(), names.size());
  auto at = [&](const std::string& n) {
    return v[std::find(names.begin(), names.end(), n) - names.begin()];
  };
  EXPECT_DOUBLE_EQ(at("pump_energy_j"), 105.0);
  EXPECT_DOUBLE_EQ(at("system_efficiency"), 0.5);
  EXPECT_DOUBLE_EQ(at("requirements_met"), 1.0);
  EXPECT_DOUBLE_EQ(at("line_loss_actuator_j"), 0.75);  // opening + closing
  EXPECT_TRUE(std::isnan(at("seating_velocity_m_s")));
  EXPECT_NO_THROW(CheckSweepMetricNames({"pump_energy_j", "opening_efficiency"}));
  EXPECT_THROW(CheckSweepMetricNames({"pump_energy"}), InputError);
}

TEST(SweepTest, CsvRowsAndPlotScript) {
  const std::vector<SweepAxis> axes = {ParseSweepAxis("a=1,2")};
  const std::vector<SweepCase> cases = SweepCases(axes, false);
  JobRecord ok;
  ok.ok = true;
  ok.result = {{"per_cycle", json::array({Cycle(100.0, 0.5)})}};
  JobRecord failed;
  failed.error = "plant diverged, at t = 1";
  const std::string header = SweepCsvHeader(axes);
  const std::string row_ok = SweepCsvRow(axes, cases[0], ok);
  const std::string row_failed = SweepCsvRow(axes, cases[1], failed);
  auto fields = [](const std::string& s) { return std::count(s.begin(), s.end(), ','); };
  EXPECT_EQ(fields(row_ok), fields(header));
  EXPECT_EQ(row_ok.rfind("a=1,1,ok,", 0), 0u) << row_ok;
  EXPECT_NE(row_failed.find(",failed,"), std::string::npos);
  EXPECT_NE(row_failed.find("\"plant diverged, at t = 1\""), std::string::npos) << row_failed;
  const std::string script =
      SweepPlotScript(axes, false, cases, {&ok, &failed}, {"pump_energy_j"}, "/tmp/x");
  EXPECT_NE(script.find("/tmp/x/sweep_pump_energy_j.png"), std::string::npos);
  EXPECT_NE(script.find("1 \"1\" 100\n"), std::string::npos) << script;
  EXPECT_EQ(script.find("\"2\""), std::string::npos) << script;  // failed: no point
}

}  // namespace
}  // namespace digihyd
