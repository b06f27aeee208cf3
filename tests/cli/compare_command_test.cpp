// End-to-end tests of `digihyd compare`: the seven default rows on one point for a few cycles,
// a controller list of its own, and one clear message with nothing written for bad input.

#include <algorithm>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/cli/digihyd_process.h"

namespace fs = std::filesystem;

namespace {

using digihyd::test_support::Slurp;
using Result = digihyd::test_support::ProcessResult;

class CompareCommandTest : public digihyd::test_support::DigihydProcessTest {
 protected:
  Result Compare(const std::string& args) const { return Run("compare " + args); }
  fs::path OnePoint() const {
    return Write("points.csv", "lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa\n17,900,2,25\n");
  }
};

TEST_F(CompareCommandTest, DefaultControllersOnOnePoint) {
  const fs::path out = dir_ / "cmp";
  const Result r =
      Compare("--points " + OnePoint().string() + " --cycles 3 --jobs 2 --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("compare: 7/7 runs"), std::string::npos) << r.err;
  const std::string csv = Slurp(out / "comparison.csv");
  EXPECT_EQ(csv.rfind("controller,lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa,", 0), 0u) << csv;
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 8) << csv;
  for (const char* name :
       {"\np,", "\nstate,", "\np+ilc,", "\nmbc,", "\nmbc+ilc,", "\nmbdc-3p3,", "\nmbdc-3p3+ilc,"}) {
    EXPECT_NE(csv.find(name), std::string::npos) << name;
  }
  EXPECT_EQ(csv.find("failed"), std::string::npos) << csv;
  const nlohmann::json j = nlohmann::json::parse(Slurp(out / "comparison.json"));
  ASSERT_EQ(j["rows"].size(), 7u);
  for (const auto& row : j["rows"]) {
    EXPECT_EQ(row["per_cycle_max_abs_error_m"].size(), 3u);
    EXPECT_GT(row["settled_max_abs_error_mm"].get<double>(), 0.0);
    EXPECT_GT(row["step_time_ns"].get<double>(), 0.0);
    EXPECT_GT(row["tuning_parameters"].get<int>(), 0);
  }
  EXPECT_NE(Slurp(out / "comparison.md").find("| mbdc-3p3+ilc |"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "cmp.partial"));
}

TEST_F(CompareCommandTest, ControllerListOfItsOwn) {
  const fs::path list =
      Write("rows.yaml",
            "controllers:\n"
            "  - {name: p, config: w20-exhaust-p.yaml}\n"
            "  - {name: p-fast-ilc, config: w20-exhaust-p.yaml,\n"
            "     set: \"controller.ilc.enabled=true; controller.ilc.gain=0.2\"}\n");
  const fs::path out = dir_ / "cmp";
  const Result r = Compare("--config " + list.string() + " --points " + OnePoint().string() +
                           " --cycles 2 --no-progress --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(Slurp(out / "comparison.json"));
  ASSERT_EQ(j["rows"].size(), 2u);
  EXPECT_EQ(j["rows"][1]["controller"], "p-fast-ilc");
  EXPECT_EQ(j["rows"][1]["tuning_parameters"], 7);
}

TEST_F(CompareCommandTest, BadInputOneMessageNothingWritten) {
  const fs::path out = dir_ / "cmp";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--config " + Write("a.yaml",
                           "controllers:\n  - {name: p, config: w20-exhaust-p.yaml, "
                           "colour: red}\n")
                         .string(),
       "colour"},
      {"--config " +
           Write(
               "b.yaml",
               "controllers:\n  - {name: p, config: w20-exhaust-p.yaml, set: \"engine.rpmm=4\"}\n")
               .string(),
       "rpmm"},
      {"--config " +
           Write("c.yaml", "controllers:\n  - {name: p, config: nowhere.yaml}\n").string(),
       "nowhere.yaml"},
      {"--points " + Write("p.csv", "lift_mm,rpm\n17,900\n").string(), "p.csv"},
  };
  for (const auto& [args, needle] : cases) {
    const Result r = Compare(args + " --cycles 2 --out " + out.string());
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    ExpectOneLine(r.err);
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << args;
    EXPECT_FALSE(fs::exists(dir_ / "cmp.partial")) << args;
  }
}

}  // namespace
