// End-to-end tests of `digihyd sweep`: the CSV and plots, one clear message and nothing written
// for bad keys and values, and an interrupted sweep resumed writing the same rows.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "tests/cli/digihyd_process.h"

namespace fs = std::filesystem;

namespace {

using digihyd::test_support::Slurp;
using Result = digihyd::test_support::ProcessResult;
using digihyd::test_support::CountLines;
using digihyd::test_support::RunUntilRecordsThenSignal;

class SweepCommandTest : public digihyd::test_support::DigihydProcessTest {
 protected:
  std::string Command(const std::string& args) const {
    return DigihydProcessTest::Command("sweep " + args);
  }
  Result Run(const std::string& args) const { return Collect(std::system(Command(args).c_str())); }
  static std::string Config() { return DigihydProcessTest::Config("w20-exhaust-p.yaml"); }
};

TEST_F(SweepCommandTest, WritesOneRowPerRunAndThePlots) {
  const fs::path out = dir_ / "sw";
  const Result r = Run("--config " + Config() +
                       " --vary supply.supply_pressure_mpa=22,25 --vary plant.spring_preload_n=1500"
                       " --set plant.area_a_m2=7.5e-4"
                       " --cycles 2 --settled 1 --jobs 2 --plot pump_energy_j,system_efficiency"
                       " --out " +
                       out.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string csv = Slurp(out / "sweep.csv");
  EXPECT_EQ(CountLines(csv), 4) << csv;  // header + 3 runs (one key at a time)
  EXPECT_EQ(csv.rfind("id,supply.supply_pressure_mpa,plant.spring_preload_n,status,", 0), 0u);
  EXPECT_NE(csv.find("\nsupply.supply_pressure_mpa=22,22,,ok,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\nplant.spring_preload_n=1500,,1500,ok,"), std::string::npos) << csv;
  EXPECT_NE(r.err.find("sweep: 3/3 runs"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("supply.supply_pressure_mpa=25"), std::string::npos) << r.out;
  if (r.err.find("plots skipped") == std::string::npos &&
      r.err.find("gnuplot not found") == std::string::npos) {
    EXPECT_TRUE(fs::exists(out / "sweep_pump_energy_j.png"));
    EXPECT_TRUE(fs::exists(out / "sweep_system_efficiency.png"));
  }
  EXPECT_FALSE(fs::exists(dir_ / "sw.partial"));
}

TEST_F(SweepCommandTest, BadKeysAndValuesExitTwoNamingTheKeyAndWriteNothing) {
  struct Case {
    std::string args, expected;
  };
  const std::string cfg = "--config " + Config();
  for (const Case& c : {
           Case{cfg + " --vary plant.no_such_key_n=1,2", "plant.no_such_key_n"},
           Case{cfg + " --vary supply.supply_pressure_mpa=25,abc", "supply.supply_pressure_mpa"},
           Case{cfg + " --vary supply.supply_pressure_mpa=25,25", "supply.supply_pressure_mpa"},
           Case{cfg + " --vary supply.supply_pressure_mpa", "supply.supply_pressure_mpa"},
           Case{cfg + " --vary engine.rpm=900 --vary engine.rpm=800", "engine.rpm"},
           Case{cfg + " --vary engine.rpm=900 --plot no_such_metric", "no_such_metric"},
           Case{cfg + " --vary engine.rpm=900 --set engine.rpm=800", "engine.rpm"},
           Case{cfg + " --vary engine.rpm=900 --set plant.area_a_m2=-1", "plant.area_a_m2"},
       }) {
    SCOPED_TRACE(c.args);
    const fs::path out = dir_ / "out";
    const Result r = Run(c.args + " --cycles 1 --settled 1 --out " + out.string());
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
    ExpectOneLine(r.err);
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(dir_ / "out.partial"));
  }
}

TEST_F(SweepCommandTest, InterruptedThenResumedSweepWritesTheSameRows) {
  const std::string args = "--config " + Config() +
                           " --vary supply.supply_pressure_mpa=21,22,23,24,25,26 --cycles 2"
                           " --settled 1 --jobs 1 --no-progress --out ";
  const Result whole = Run(args + (dir_ / "whole").string());
  ASSERT_EQ(whole.status, 0) << whole.err;

  // Ctrl-C once the first run is stored.
  const fs::path results = dir_ / "sw.partial" / "results.jsonl";
  const int raw =
      RunUntilRecordsThenSignal(Command(args + (dir_ / "sw").string()), results, 1, SIGINT);
  const Result stopped = Collect(raw);
  ASSERT_EQ(stopped.status, 130) << stopped.err;
  EXPECT_FALSE(fs::exists(dir_ / "sw"));
  const int done = CountLines(Slurp(results)) - 1;
  ASSERT_GE(done, 1);
  ASSERT_LT(done, 6);
  // The rows of the finished runs were streamed as they finished.
  EXPECT_EQ(CountLines(Slurp(dir_ / "sw.partial" / "sweep.csv")), done + 1);

  const Result resumed = Run(args + (dir_ / "sw").string() + " --resume");
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_EQ(Slurp(dir_ / "sw" / "sweep.csv"), Slurp(dir_ / "whole" / "sweep.csv"));
  EXPECT_FALSE(fs::exists(dir_ / "sw.partial"));
}

}  // namespace
