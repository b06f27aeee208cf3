// End-to-end tests of `digihyd tune`: its outputs drop into a config, and every bad input gets
// exit 2, one line and no output folder.

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/cli/digihyd_process.h"

namespace fs = std::filesystem;

namespace {

using digihyd::test_support::Slurp;
using Result = digihyd::test_support::ProcessResult;

class TuneCommandTest : public digihyd::test_support::DigihydProcessTest {
 protected:
  Result Run(const std::string& args) const {
    return Collect(std::system(Command("tune " + args).c_str()));
  }
  static std::string Config() { return DigihydProcessTest::Config("w20-exhaust-3p3.yaml"); }
};

TEST_F(TuneCommandTest, WritesTunedYamlThatDropsIntoTheConfig) {
  const fs::path grid =
      Write("grid.csv", "lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n17,900,2,25\n");
  const fs::path out = dir_ / "tuned";
  const Result r = Run("--config " + Config() + " --grid " + grid.string() +
                       " --cycles 3 --settled 1 --budget 2 --jobs 1 --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("17 mm, 900 rpm, dp_evo 2 MPa, 25 MPa"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("tune: 1/1 nodes"), std::string::npos) << r.err;
  const std::string tuned = Slurp(out / "tuned.yaml");
  EXPECT_NE(tuned.find("controller:\n"), std::string::npos) << tuned;
  EXPECT_NE(tuned.find("  schedule:\n"), std::string::npos) << tuned;
  EXPECT_NE(tuned.find("    - [17, 900, 2, "), std::string::npos) << tuned;
  EXPECT_EQ(tuned.find("table:"), std::string::npos) << tuned;
  const std::string csv = Slurp(out / "tuning.csv");
  EXPECT_NE(csv.find("\n17,900,2,25,"), std::string::npos) << csv;
  const nlohmann::json j = nlohmann::json::parse(Slurp(out / "tuning.json"));
  EXPECT_EQ(j.at("nodes").size(), 1u);
  EXPECT_LE(j.at("nodes")[0].at("evaluations").get<int>(), 2);
  EXPECT_FALSE(fs::exists(dir_ / "tuned.partial"));

  // The config without its controller section plus tuned.yaml is a valid run configuration.
  std::string config = Slurp(Config());
  config = config.substr(0, config.find("controller:")) + tuned +
           config.substr(config.find("simulation:"));
  const fs::path merged = Write("merged.yaml", config);
  const Result sim =
      Run("--config " + merged.string() + " --grid " + grid.string() +
          " --evaluate --cycles 2 --settled 1 --jobs 1 --out " + (dir_ / "env").string());
  ASSERT_EQ(sim.status, 0) << sim.err;
  EXPECT_NE(sim.out.find("within +-0.5 mm on every settled cycle:"), std::string::npos) << sim.out;
  EXPECT_TRUE(fs::exists(dir_ / "env" / "envelope.csv"));
}

TEST_F(TuneCommandTest, BadInputExitsTwoWithOneLineAndWritesNothing) {
  const fs::path p_config = Write("p.yaml", "controller:\n  kind: p\n");
  const fs::path bad_grid =
      Write("bad.csv", "lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n8.5,400,0,22\n8.5,fast,0,22\n");
  struct Case {
    std::string args, expected;
  };
  const std::string cfg = " --config " + Config();
  for (const Case& c : {
           Case{" --config " + (dir_ / "nope.yaml").string() + " --grid small", "nope.yaml"},
           Case{" --config " + p_config.string() + " --grid small", "controller.kind is p"},
           Case{cfg + " --grid " + bad_grid.string(), "bad.csv:3"},
           Case{cfg + " --grid small --cycles 2 --settled 5",
                "--settled 5 is more than --cycles 2"},
           Case{cfg + " --grid small --budget 0", "--budget"},
           Case{cfg + " --grid small --set engine.rpmm=400", "override 'engine.rpmm=400'"},
           Case{cfg + " --grid small --set controller.schedule=[]",
                "controller.schedule is set by tune"},
           Case{cfg + " --grid small --set controller.mbc.table=[]",
                "controller.mbc.table is set by tune"},
           Case{cfg + " --grid small --set engine.rpm=400", "engine.rpm is set by tune"},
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

}  // namespace
