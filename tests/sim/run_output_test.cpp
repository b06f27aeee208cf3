#include "sim/run_output.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "core/config.h"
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
  r.events.push_back({0.01, 54.0, "contact_loss", "test"});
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

}  // namespace
}  // namespace digihyd
