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
