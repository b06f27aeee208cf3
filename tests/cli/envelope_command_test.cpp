// End-to-end tests of `digihyd envelope`: the outputs, one clear message and nothing written for
// every bad input, and Ctrl-C then --resume giving the uninterrupted envelope.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/cli/digihyd_process.h"

namespace fs = std::filesystem;

namespace {

using digihyd::test_support::Slurp;
using Result = digihyd::test_support::ProcessResult;

using digihyd::test_support::CountLines;
using digihyd::test_support::RunUntilRecordsThenSignal;

class EnvelopeCommandTest : public digihyd::test_support::DigihydProcessTest {
 protected:
  std::string Command(const std::string& args) const {
    return DigihydProcessTest::Command("envelope " + args);
  }
  Result Run(const std::string& args) const { return Collect(std::system(Command(args).c_str())); }

  // A grid of `n` points at 820 and 900 rpm (short cycles), all distinct.
  fs::path Grid(int n) const {
    std::string text = "lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n";
    for (int i = 0; i < n; ++i) {
      text += std::to_string(i % 2 ? 17.0 : 12.5) + "," + (i % 4 < 2 ? "900" : "820") + "," +
              std::to_string(0.4 * (i / 4)) + ",25\n";
    }
    return Write("grid.csv", text);
  }
  static std::string Config() { return DigihydProcessTest::Config("w20-exhaust-3p3.yaml"); }
};

TEST_F(EnvelopeCommandTest, WritesTableCsvJsonAndResults) {
  const fs::path out = dir_ / "env";
  const Result r = Run("--config " + Config() + " --grid " + Grid(2).string() +
                       " --cycles 2 --settled 2 --jobs 2 --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("within +-0.5 mm on every settled cycle:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("worst point: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("worst seating: "), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("envelope: 2/2 points"), std::string::npos) << r.err;
  // Two points: a header and two rows after the metadata lines.
  const std::string csv = Slurp(out / "envelope.csv");
  EXPECT_NE(csv.find("lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\n12.5,900,0,25,2,"), std::string::npos) << csv;
  const nlohmann::json j = nlohmann::json::parse(Slurp(out / "envelope.json"));
  EXPECT_EQ(j.at("points").size(), 2u);
  EXPECT_EQ(j.at("settled_cycles"), 2);
  EXPECT_EQ(j.at("points")[1].at("settled_cycles"), 2);
  // results.jsonl: one record per point, in grid order.
  std::istringstream results(Slurp(out / "results.jsonl"));
  std::string line;
  std::vector<std::string> ids;
  while (std::getline(results, line)) ids.push_back(nlohmann::json::parse(line).at("id"));
  EXPECT_EQ(ids,
            (std::vector<std::string>{"lift_mm=12.5,rpm=900,dp_evo_mpa=0,supply_pressure_mpa=25",
                                      "lift_mm=17,rpm=900,dp_evo_mpa=0,supply_pressure_mpa=25"}));
  EXPECT_FALSE(fs::exists(dir_ / "env.partial"));
}

TEST_F(EnvelopeCommandTest, BadInputExitsTwoWithOneLineAndWritesNothing) {
  const fs::path constant = Write("constant.yaml", "load:\n  kind: constant\n  dp_mpa: 1\n");
  const fs::path bad_grid =
      Write("bad.csv", "lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n8.5,400,0,22\n8.5,fast,0,22\n");
  struct Case {
    std::string args, expected;
  };
  const std::string cfg = " --config " + Config();
  for (const Case& c : {
           Case{" --config " + (dir_ / "nope.yaml").string() + " --grid small", "nope.yaml"},
           Case{cfg + " --grid " + bad_grid.string(), "bad.csv:3"},
           Case{cfg + " --grid " + (dir_ / "none.csv").string(), "none.csv"},
           Case{cfg + " --grid small --cycles 2 --settled 5",
                "--settled 5 is more than --cycles 2"},
           Case{cfg + " --grid small --set engine.rpmm=400", "override 'engine.rpmm=400'"},
           Case{cfg + " --grid small --set controller.mbdc", "override 'controller.mbdc'"},
           Case{cfg + " --grid small --set supply.supply_pressure_mpa=25",
                "override 'supply.supply_pressure_mpa=25': supply.supply_pressure_mpa is set by "
                "each operating point"},
           Case{" --config " + constant.string() + " --grid small", "constant.yaml:2"},
           Case{cfg + " --grid small --jobs -1", "--jobs"},
       }) {
    SCOPED_TRACE(c.args);
    const fs::path out = dir_ / "out";
    fs::remove_all(out);
    const Result r = Run(c.args + " --out " + out.string());
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
    ExpectOneLine(r.err);
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(dir_ / "out.partial"));
  }
  const Result no_parent = Run(cfg + " --grid small --out " + (dir_ / "missing" / "out").string());
  EXPECT_EQ(no_parent.status, 2);
  ExpectOneLine(no_parent.err);
  EXPECT_EQ(Run("--grid small --out " + (dir_ / "out").string()).status, 2);  // --config needed
}

TEST_F(EnvelopeCommandTest, LeftoverPartialResultsNeedResume) {
  fs::create_directories(dir_ / "env.partial");
  const Result r = Run("--config " + Config() + " --grid small --out " + (dir_ / "env").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("add --resume to continue it"), std::string::npos) << r.err;
  ExpectOneLine(r.err);
  EXPECT_TRUE(fs::exists(dir_ / "env.partial"));
  EXPECT_FALSE(fs::exists(dir_ / "env"));
}

class EnvelopeResumeTest : public EnvelopeCommandTest {
 protected:
  std::string Args() const {
    return "--config " + Config() + " --grid " + Grid(10).string() +
           " --cycles 3 --settled 2 --jobs 1 --out ";
  }
  // After an interruption: --resume skips the finished points (`done` of them) and gives the
  // envelope of an uninterrupted run.
  void ExpectResumeGivesTheUninterruptedEnvelope(int done) {
    const Result whole = Run(Args() + (dir_ / "whole").string());
    ASSERT_EQ(whole.status, 0) << whole.err;
    const Result resumed = Run(Args() + (dir_ / "env").string() + " --resume");
    ASSERT_EQ(resumed.status, 0) << resumed.err;
    EXPECT_NE(resumed.err.find(std::to_string(done) + " from before"), std::string::npos)
        << resumed.err;
    EXPECT_EQ(Slurp(dir_ / "env" / "envelope.csv"), Slurp(dir_ / "whole" / "envelope.csv"));
    EXPECT_EQ(CountLines(Slurp(dir_ / "env" / "results.jsonl")), 10);
    EXPECT_FALSE(fs::exists(dir_ / "env.partial"));
  }
  fs::path Results() const { return dir_ / "env.partial" / "results.jsonl"; }
};

TEST_F(EnvelopeResumeTest, CtrlCThenResumeGivesTheUninterruptedEnvelope) {
  const Result stopped = Collect(
      RunUntilRecordsThenSignal(Command(Args() + (dir_ / "env").string()), Results(), 2, SIGINT));
  ASSERT_EQ(stopped.status, 130) << stopped.err;
  EXPECT_NE(stopped.err.find("envelope interrupted"), std::string::npos) << stopped.err;
  EXPECT_NE(stopped.err.find("resume with: "), std::string::npos) << stopped.err;
  EXPECT_NE(stopped.err.find(" --resume\n"), std::string::npos) << stopped.err;
  EXPECT_FALSE(fs::exists(dir_ / "env"));
  const int done = CountLines(Slurp(Results())) - 1;
  EXPECT_GE(done, 2);
  EXPECT_LT(done, 10);
  // And a later kill cut a write short.
  std::ofstream(Results(), std::ios::app) << "{\"id\": \"lift_mm=17,rpm=82";
  ExpectResumeGivesTheUninterruptedEnvelope(done);
}

TEST_F(EnvelopeResumeTest, KillNineThenResumeGivesTheUninterruptedEnvelope) {
  const int raw =
      RunUntilRecordsThenSignal(Command(Args() + (dir_ / "env").string()), Results(), 3, SIGKILL);
  ASSERT_TRUE(WIFSIGNALED(raw));
  EXPECT_FALSE(fs::exists(dir_ / "env"));
  const int done = CountLines(Slurp(Results())) - 1;
  EXPECT_GE(done, 3);
  EXPECT_LT(done, 10);
  ExpectResumeGivesTheUninterruptedEnvelope(done);
}

TEST_F(EnvelopeCommandTest, MpirunWithoutMpiSupportIsRefused) {
#ifdef DIGIHYD_MPIEXEC
  GTEST_SKIP() << "built with MPI";
#else
  // What mpirun tells each rank it starts.
  const Result r = Collect(std::system(
      ("OMPI_COMM_WORLD_SIZE=3 OMPI_COMM_WORLD_RANK=1 " +
       Command("--config " + Config() + " --grid small --out " + (dir_ / "out").string()))
          .c_str()));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("built without MPI"), std::string::npos) << r.err;
  ExpectOneLine(r.err);
  EXPECT_FALSE(fs::exists(dir_ / "out"));
#endif
}

TEST_F(EnvelopeCommandTest, MpirunRanksGiveTheThreadedEnvelope) {
#ifndef DIGIHYD_MPIEXEC
  GTEST_SKIP() << "built without MPI (-DDIGIHYD_WITH_MPI=ON)";
#else
  const std::string args = "--config " + Config() + " --grid " + Grid(5).string() +
                           " --cycles 2 --settled 2 --no-progress --out ";
  const Result threaded = Run("--jobs 2 " + args + (dir_ / "threaded").string());
  ASSERT_EQ(threaded.status, 0) << threaded.err;
  const std::string root = geteuid() == 0 ? " --allow-run-as-root" : "";
  const std::string command = std::string(DIGIHYD_MPIEXEC) + root + " --oversubscribe -n 3 " +
                              DIGIHYD_EXE + " envelope --jobs 1 " + args +
                              (dir_ / "ranks").string() + " >" + (dir_ / "stdout.txt").string() +
                              " 2>" + (dir_ / "stderr.txt").string();
  const Result ranks = Collect(std::system(command.c_str()));
  ASSERT_EQ(ranks.status, 0) << ranks.err;
  EXPECT_EQ(Slurp(dir_ / "ranks" / "envelope.csv"), Slurp(dir_ / "threaded" / "envelope.csv"));
  EXPECT_EQ(CountLines(ranks.out), CountLines(threaded.out));  // one table, from rank 0
  EXPECT_FALSE(fs::exists(dir_ / "ranks.partial"));
#endif
}

}  // namespace
