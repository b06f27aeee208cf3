#include "sim/run_output.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/gnuplot.h"
#include "core/version.h"

namespace digihyd {
namespace {

namespace fs = std::filesystem;

RunResult SmallResult() {
  RunResult r;
  r.controller = "p";
  r.valve_kind = "proportional";
  r.trace.columns = {"time_s", "crank_deg", "target_m"};
  r.trace.values = {0.0, 0.0, 0.0, 1e-4, 0.54, 1e-6};
  CycleReport c;
  c.metrics.cycle = 0;
  c.metrics.max_abs_tracking_error_m = 1e-4;
  c.energy.balance.pump_j = 12.5;
  r.cycles.push_back(c);
  r.events.push_back({0.01, 54.0, "contact_loss", "test", ""});
  return r;
}

TEST(RunOutputTest, SummaryHasTheContractKeysAndNullForNotReached) {
  const auto j = SummaryJson(SmallResult(), "echo: 1\n", 5);
  EXPECT_DOUBLE_EQ(j["last_cycle"]["max_abs_tracking_error_m"].get<double>(), 1e-4);
  EXPECT_DOUBLE_EQ(j["last_cycle"]["pump_energy_j"].get<double>(), 12.5);
  // NaN (never crossed) is null in JSON, not a number.
  EXPECT_TRUE(j["last_cycle"]["opening_duration_s"].is_null());
  EXPECT_EQ(j["per_cycle"].size(), 1u);
  EXPECT_EQ(j["events"][0]["kind"], "contact_loss");
  EXPECT_EQ(j["config"], "echo: 1\n");
  EXPECT_EQ(j["settled"]["cycles"], 1);
  EXPECT_EQ(j["digihyd_version"], VersionString());
}

TEST(RunOutputTest, SeatedBetweenEventsAndRequirementsPerCycle) {
  RunResult r = SmallResult();
  ClosedPhaseMetrics& cp = r.cycles[0].metrics.closed_phase;
  cp.judged = true;
  cp.start_deg = 380.0;
  cp.end_deg = 110.0;
  cp.duration_s = 0.08;
  cp.unseated_s = 0.04;
  cp.unseated_fraction = 0.5;
  cp.max_valve_lift_m = 0.3e-3;
  const auto j = SummaryJson(r, "", 5);
  const auto& l = j["last_cycle"];
  EXPECT_EQ(l["seated"], false);
  EXPECT_DOUBLE_EQ(l["closed_phase"]["unseated_fraction"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(l["closed_phase"]["max_valve_lift_m"].get<double>(), 0.3e-3);
  EXPECT_EQ(l["closed_phase"]["complete"], false);
  EXPECT_EQ(j["per_cycle"][0]["seated"], false);
  EXPECT_EQ(l["requirements"]["met"], false);
  // The cycle has an event without a seat impact: seating is missed as well.
  EXPECT_EQ(l["requirements"]["missed"][0], "seating_velocity");
  EXPECT_EQ(l["requirements"]["missed"][1], "seated");
  EXPECT_EQ(j["settled"]["unseated_cycles"], 1);
  EXPECT_EQ(j["settled"]["cycles_meeting_requirements"], 0);
  // Not judged: null, not false.
  EXPECT_TRUE(SummaryJson(SmallResult(), "", 5)["last_cycle"]["seated"].is_null());
}

TEST(RunOutputTest, WritesTraceAndSummary) {
  const fs::path dir = fs::temp_directory_path() / "digihyd-run-output-test";
  fs::remove_all(dir);
  const RunResult r = SmallResult();
  const OutputReport rep = WriteRunOutputs(r, dir.string(), SummaryJson(r, "", 5));
  EXPECT_TRUE(fs::exists(dir / "trace.csv"));
  EXPECT_TRUE(fs::exists(dir / "summary.json"));
  std::ifstream f(dir / "trace.csv");
  std::string header;
  std::getline(f, header);
  EXPECT_EQ(header, "time_s,crank_deg,target_m");
  fs::remove_all(dir);
}

// Three 0.1 s cycles of a 1+1 bank at 1 ms rows: the supply valve opens once per cycle.
RunResult BankResult() {
  RunResult r;
  r.controller = "mbdc";
  r.valve_kind = "banks";
  r.supply_valves = r.tank_valves = 1;
  r.trace.columns = {"time_s",       "crank_deg", "target_m",         "reference_m",
                     "y_actuator_m", "y_valve_m", "tracking_error_m", "p_a_pa",
                     "p_rail_pa",    "p_tank_pa", "cmd_p1",           "x_p1",
                     "cmd_t1",       "x_t1"};
  for (int cycle = 0; cycle < 3; ++cycle) {
    CycleReport c;
    c.metrics.cycle = cycle;
    c.metrics.start_time_s = 0.1 * cycle;
    r.cycles.push_back(c);
    for (int k = 0; k < 100; ++k) {
      const double t = 0.1 * cycle + 1e-3 * k;
      const double cmd = (k >= 20 && k < 40) ? 1.0 : 0.0;
      const double x = std::clamp((k - 22) / 3.0, 0.0, 1.0) * (k < 42 ? 1.0 : 0.0);
      r.trace.values.insert(r.trace.values.end(), {t, 7.2 * k, 0.01, 0.01, 0.009, 0.009, 0.001, 8e6,
                                                   25e6, 0.3e6, cmd, x, 0.0, 0.0});
    }
  }
  return r;
}

// Rows of the data block `name` in a plot script.
int BlockRows(const std::string& script, const std::string& name) {
  const std::size_t start = script.find("$" + name + " << EOD\n");
  if (start == std::string::npos) return -1;
  const std::size_t end = script.find("EOD\n", start + name.size() + 8);
  int rows = 0;
  for (std::size_t i = script.find('\n', start) + 1; i < end; ++i) rows += script[i] == '\n';
  return rows;
}

TEST(RunOutputTest, PlotScriptCarriesOnlyTheLastCycle) {
  const std::string s = RunPlotScript(BankResult(), "/out");
  EXPECT_EQ(BlockRows(s, "C"), 100);  // of 300 trace rows
  // The command raster keeps the ends of its constant runs only: 0 (0..19), 1 (20..39),
  // 0 (40..99).
  EXPECT_EQ(BlockRows(s, "V0"), 6);
  EXPECT_EQ(BlockRows(s, "V2"), 2);  // the tank valve never moves
  EXPECT_NE(s.find("plot $C using 1:2"), std::string::npos);
  EXPECT_EQ(s.find("trace.csv"), std::string::npos);  // gnuplot never reads the trace
}

TEST(RunOutputTest, WritesTheFourPlotsWhenGnuplotIsInstalled) {
  if (!GnuplotAvailable()) GTEST_SKIP() << "gnuplot not installed";
  const fs::path dir = fs::temp_directory_path() / "digihyd-run-output-plot-test";
  fs::remove_all(dir);
  const RunResult r = BankResult();
  const OutputReport rep = WriteRunOutputs(r, dir.string(), SummaryJson(r, "", 5));
  EXPECT_FALSE(rep.plots_skipped) << rep.plots_note;
  for (const char* png : {"lift.png", "pressures.png", "valves.png", "energy.png"}) {
    EXPECT_GT(fs::file_size(dir / png), 1000u) << png;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace digihyd
