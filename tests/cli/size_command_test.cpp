// End-to-end tests of `digihyd size`: the outputs, --evaluate against simulate, bad input (exit
// 2, one line, nothing written), kill -9 then --resume giving the uninterrupted ranking, and
// mpirun ranks giving the threaded ranking when built with MPI.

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

class SizeCommandTest : public digihyd::test_support::DigihydProcessTest {
 protected:
  std::string Command(const std::string& args) const {
    return DigihydProcessTest::Command("size " + args);
  }
  Result Run(const std::string& args) const { return Collect(std::system(Command(args).c_str())); }
  fs::path Grid(const std::string& rows) const {
    return Write("grid.csv", "lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n" + rows);
  }
  fs::path Catalogue() const { return Write("catalogue.txt", "5\n8\n12.5\n20\n"); }
  static std::string Config() { return DigihydProcessTest::Config("w20-exhaust-3p3.yaml"); }
  // A tiny exhaustive 2+2 study: 4 x 3 candidates (equal coding), 2 points, 3 cycles.
  std::string TinyArgs() const {
    return "--config " + Config() + " --bank 2+2 --coding equal --catalogue " +
           Catalogue().string() + " --grid " + Grid("17,900,2.0,25\n12.5,900,0,25\n").string() +
           " --faults none --search exhaustive --budget 16 --cycles 3 --settled 2 --out ";
  }
};

TEST_F(SizeCommandTest, WritesRankingReportBestYamlAndPlots) {
  const fs::path out = dir_ / "size";
  const Result r = Run(TinyArgs() + out.string() + " --jobs 2");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string csv = Slurp(out / "ranking.csv");
  EXPECT_EQ(CountLines(csv), 1 + 12) << csv;
  EXPECT_EQ(csv.find("rank,supply_ratings_lpm,tank_ratings_lpm,worst_case_error_m,points_meeting,"
                     "points_total,fault_worst_case_error_m"),
            0u);
  EXPECT_NE(csv.find(",rule,exhaustive\n"), std::string::npos);
  const std::string md = Slurp(out / "report.md");
  EXPECT_NE(md.find("## Best candidate"), std::string::npos);
  EXPECT_NE(md.find("flow states"), std::string::npos);
  EXPECT_NE(md.find("### Where it fails"), std::string::npos);
  // best.yaml drops into simulate as it is.
  const Result sim = Collect(
      std::system(DigihydProcessTest::Command("simulate --config " + (out / "best.yaml").string() +
                                              " --cycles 1 --out " + (dir_ / "sim").string())
                      .c_str()));
  EXPECT_EQ(sim.status, 0) << sim.err;
  EXPECT_EQ(CountLines(Slurp(out / "results.jsonl")), 24);
  EXPECT_TRUE(fs::exists(out / "heatmap.png"));
  EXPECT_TRUE(fs::exists(out / "pareto.png"));
  EXPECT_FALSE(fs::exists(dir_ / "size.partial"));
}

// --evaluate of the default 3+3 with the rule's gains (equal to the file's at this bank) gives
// what simulate gives at the same point.
TEST_F(SizeCommandTest, EvaluateOfTheDefaultBankReproducesSimulate) {
  const Result sim = Collect(
      std::system(DigihydProcessTest::Command("simulate --config " + Config() +
                                              " --cycles 6 --json --out " + (dir_ / "sim").string())
                      .c_str()));
  ASSERT_EQ(sim.status, 0) << sim.err;
  const nlohmann::json summary = nlohmann::json::parse(Slurp(dir_ / "sim" / "summary.json"));
  double worst = 0.0;
  const auto& per = summary.at("per_cycle");
  for (std::size_t i = per.size() - 3; i < per.size(); ++i) {
    worst = std::max(worst, per[i].at("max_abs_tracking_error_m").get<double>());
  }
  const Result r =
      Run("--config " + Config() + " --evaluate \"P=2.5,5,10;T=4.5,9,18\" --grid " +
          Grid("17,900,2.0,25\n").string() +
          " --faults none --gains config --cycles 6 --settled 3 --out " + (dir_ / "size").string());
  ASSERT_EQ(r.status, 0) << r.err;
  std::istringstream csv(Slurp(dir_ / "size" / "ranking.csv"));
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  std::vector<std::string> cells;
  std::stringstream cs(row);
  for (std::string c; std::getline(cs, c, ',');) cells.push_back(c);
  ASSERT_GE(cells.size(), 5u) << row;
  EXPECT_EQ(cells[1], "2.5 5 10");
  EXPECT_EQ(cells[2], "4.5 9 18");
  EXPECT_NEAR(std::stod(cells[3]), worst, 1e-9) << row;
}

TEST_F(SizeCommandTest, BadInputExitsTwoWithOneLineAndWritesNothing) {
  const fs::path bad_grid = Grid("17,900,2,25\n17,fast,2,25\n");
  const fs::path bad_cat = Write("bad-cat.txt", "5\nten\n");
  const fs::path prop = fs::path(Config()).parent_path() / "w20-exhaust-mbc.yaml";
  const std::string cfg = " --config " + Config();
  struct Case {
    std::string args, expected;
  };
  for (const Case& c : {
           Case{" --config " + (dir_ / "nope.yaml").string() + " --grid small", "nope.yaml"},
           Case{cfg + " --grid " + bad_grid.string(), "grid.csv:3"},
           Case{cfg + " --bank 3", "--bank '3'"},
           Case{cfg + " --bank 9+3", "--bank '9+3'"},
           Case{cfg + " --catalogue " + bad_cat.string(), "bad-cat.txt:2"},
           Case{cfg + " --catalogue " + (dir_ / "none.txt").string(), "none.txt"},
           Case{cfg + " --evaluate P=2.5,5", "both edges"},
           Case{cfg + " --evaluate \"P=2.5,x;T=4\"", "'x' is not a positive"},
           Case{cfg + " --cycles 2 --settled 5", "--settled 5 is more than --cycles 2"},
           Case{cfg + " --faults some", "--faults"},
           Case{" --config " + prop.string(), "valves.kind: banks"},
           Case{cfg + " --catalogue " + Write("small.txt", "0.1\n").string(), "no rating"},
       }) {
    SCOPED_TRACE(c.args);
    const fs::path out = dir_ / "out";
    const Result r = Run(c.args + " --out " + out.string());
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
    ExpectOneLine(r.err);
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(dir_ / "out.partial"));
  }
}

TEST_F(SizeCommandTest, KillNineThenResumeGivesTheUninterruptedRanking) {
  // The optimizer path: its candidates depend on the results, so a resumed study must find the
  // same ones.
  const std::string args = "--config " + Config() + " --bank 2+2 --coding equal --catalogue " +
                           Catalogue().string() + " --grid " +
                           Grid("17,900,2.0,25\n12.5,900,0,25\n").string() +
                           " --faults none --budget 8 --cycles 3 --settled 2 --jobs 1 --out ";
  const fs::path results = dir_ / "size.partial" / "results.jsonl";
  const int raw =
      RunUntilRecordsThenSignal(Command(args + (dir_ / "size").string()), results, 5, SIGKILL);
  ASSERT_TRUE(WIFSIGNALED(raw));
  EXPECT_FALSE(fs::exists(dir_ / "size"));
  const int done = CountLines(Slurp(results)) - 1;
  EXPECT_GE(done, 5);
  const Result whole = Run(args + (dir_ / "whole").string());
  ASSERT_EQ(whole.status, 0) << whole.err;
  const Result resumed = Run(args + (dir_ / "size").string() + " --resume");
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("from before"), std::string::npos) << resumed.err;
  EXPECT_EQ(Slurp(dir_ / "size" / "ranking.csv"), Slurp(dir_ / "whole" / "ranking.csv"));
  EXPECT_FALSE(fs::exists(dir_ / "size.partial"));
}

TEST_F(SizeCommandTest, MpirunRanksGiveTheThreadedRanking) {
#ifndef DIGIHYD_MPIEXEC
  GTEST_SKIP() << "built without MPI (-DDIGIHYD_WITH_MPI=ON)";
#else
  const Result threaded =
      Run("--jobs 2 --no-progress " + TinyArgs() + (dir_ / "threaded").string());
  ASSERT_EQ(threaded.status, 0) << threaded.err;
  const std::string root = geteuid() == 0 ? " --allow-run-as-root" : "";
  const std::string command = std::string(DIGIHYD_MPIEXEC) + root + " --oversubscribe -n 3 " +
                              DIGIHYD_EXE + " size --jobs 1 --no-progress " + TinyArgs() +
                              (dir_ / "ranks").string() + " >" + (dir_ / "stdout.txt").string() +
                              " 2>" + (dir_ / "stderr.txt").string();
  const Result ranks = Collect(std::system(command.c_str()));
  ASSERT_EQ(ranks.status, 0) << ranks.err;
  EXPECT_EQ(Slurp(dir_ / "ranks" / "ranking.csv"), Slurp(dir_ / "threaded" / "ranking.csv"));
  EXPECT_FALSE(fs::exists(dir_ / "ranks.partial"));
#endif
}

}  // namespace
