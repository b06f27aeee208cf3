// End-to-end tests of `digihyd diagnose`: a verdict per valve from a closed-loop log with an
// injected fault, and bad input with one line (file, line, key), exit 2 and nothing written.

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/cli/digihyd_process.h"

namespace fs = std::filesystem;

namespace {

class DiagnoseCommandTest : public digihyd::test_support::DigihydProcessTest {};

TEST_F(DiagnoseCommandTest, FindsTheDegradedValveOfAClosedLoopLog) {
  const std::string config = digihyd::test_support::Slurp(Config("w20-exhaust-3p3.yaml"));
  std::string faulty = config;
  const std::string marker = "controller:\n";
  faulty.replace(faulty.find(marker), marker.size(),
                 "  faults:\n    - {edge: tank, valve: 2, kind: degraded, factor: 0.5}\n" + marker);
  const fs::path cfg = Write("faulty.yaml", faulty);
  const fs::path log = dir_ / "log.csv";
  ASSERT_EQ(Run("rig-log --config " + cfg.string() + " --out " + log.string() +
                " --duration 0.2 --excitation tracking --seed 3")
                .status,
            0);
  const fs::path out = dir_ / "diag";
  const auto r = Run("diagnose --config " + Config("w20-exhaust-3p3.yaml") + " --log " +
                     log.string() + " --json --threads 1 --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["valves"].size(), 6u);
  EXPECT_EQ(j["valves"][4]["verdict"], "degraded");
  EXPECT_EQ(j["valves"][0]["verdict"], "healthy");
  EXPECT_TRUE(j["any_fault"].get<bool>());
  EXPECT_TRUE(fs::exists(out / "diagnosis.json"));
  EXPECT_TRUE(fs::exists(out / "diagnosis.txt"));
}

TEST_F(DiagnoseCommandTest, BadInputGivesOneLineExitTwoAndNothingWritten) {
  const fs::path out = dir_ / "diag";
  // A log whose time goes backwards (line 4).
  const fs::path log = Write("bad.csv",
                             "time_s,position_m,p_supply_pa,p_a_pa,p_tank_pa,cmd_p1,cmd_p2,cmd_p3,"
                             "cmd_t1,cmd_t2,cmd_t3\n"
                             "0.0,0,2.5e7,1e6,1e5,0,0,0,0,0,0\n"
                             "0.1,0,2.5e7,1e6,1e5,0,0,0,0,0,0\n"
                             "0.05,0,2.5e7,1e6,1e5,0,0,0,0,0,0\n");
  auto r = Run("diagnose --config " + Config("w20-exhaust-3p3.yaml") + " --log " + log.string() +
               " --out " + out.string());
  EXPECT_EQ(r.status, 2);
  ExpectOneLine(r.err);
  EXPECT_NE(r.err.find("bad.csv"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("4"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  // An unknown configuration key.
  const fs::path cfg = Write("bad.yaml", "plant:\n  no_such_key: 1\n");
  r = Run("diagnose --config " + cfg.string() + " --log " + log.string() + " --out " +
          out.string());
  EXPECT_EQ(r.status, 2);
  ExpectOneLine(r.err);
  EXPECT_NE(r.err.find("no_such_key"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  // A missing log.
  r = Run("diagnose --config " + Config("w20-exhaust-3p3.yaml") + " --log " +
          (dir_ / "missing.csv").string());
  EXPECT_EQ(r.status, 2);
  ExpectOneLine(r.err);
}

}  // namespace
