// End-to-end tests of the digihyd program: exit statuses, one clear message per bad input, no
// output folder left behind, and the documented outputs of the good paths.

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/cli/digihyd_process.h"

namespace fs = std::filesystem;

namespace {

using digihyd::test_support::Slurp;
using Result = digihyd::test_support::ProcessResult;
using CliTest = digihyd::test_support::DigihydProcessTest;

TEST_F(CliTest, MissingConfigFile) {
  const fs::path out = dir_ / "out";
  const Result r =
      Run("simulate --config " + (dir_ / "nope.yaml").string() + " --out " + out.string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("nope.yaml"), std::string::npos) << r.err;
  ExpectOneLine(r.err);
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, MalformedYamlNamesLine) {
  const fs::path cfg = Write("bad.yaml", "plant:\n  actuator_mass_kg: 0.5\n  [oops\n");
  const fs::path out = dir_ / "out";
  const Result r = Run("simulate --config " + cfg.string() + " --out " + out.string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bad.yaml:"), std::string::npos) << r.err;
  ExpectOneLine(r.err);
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, UnknownKeyNamesFileLineAndKey) {
  const fs::path cfg =
      Write("typo.yaml", "plant:\n  actuator_mass_kg: 0.5\n  actuator_mas_kg: 1\n");
  const fs::path out = dir_ / "out";
  const Result r = Run("simulate --config " + cfg.string() + " --out " + out.string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("typo.yaml:3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("actuator_mas_kg"), std::string::npos) << r.err;
  ExpectOneLine(r.err);
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, OutOfRangeValueNamesKeyAndExpectation) {
  const fs::path cfg = Write("range.yaml", "supply:\n  supply_pressure_mpa: -3\n");
  const Result r = Run("simulate --config " + cfg.string() + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("supply_pressure_mpa"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("range.yaml:2"), std::string::npos) << r.err;
  ExpectOneLine(r.err);
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

TEST_F(CliTest, WrongUnitString) {
  const fs::path cfg = Write("unit.yaml", "supply:\n  supply_pressure_mpa: \"25 mm\"\n");
  const Result r = Run("simulate --config " + cfg.string() + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("supply_pressure_mpa"), std::string::npos) << r.err;
  ExpectOneLine(r.err);
}

TEST_F(CliTest, UnknownSubcommandAndFlag) {
  Result r = Run("simulat");
  EXPECT_EQ(r.status, 2);
  ExpectOneLine(r.err);
  r = Run("simulate --cycels 3");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("cycels"), std::string::npos) << r.err;
  ExpectOneLine(r.err);
  r = Run("");
  EXPECT_EQ(r.status, 2);
}

TEST_F(CliTest, BadBankConfig) {
  const fs::path cfg = Write("bank.yaml",
                             "valves:\n  kind: banks\n  supply_bank:\n    coding: binary\n"
                             "    count: 9\n    first_rating_lpm: 2.5\n");
  const Result r = Run("simulate --config " + cfg.string() + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("count"), std::string::npos) << r.err;
  ExpectOneLine(r.err);
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

TEST_F(CliTest, DivergenceNamesTimeCrankAngleAndState) {
  // A 100 us RK4 step (the reference method) is far outside the stability region of the contact
  // and chamber modes.
  const fs::path cfg = Write("diverge.yaml",
                             "controller:\n  period_ms: 1\nsimulation:\n  integrator: reference\n"
                             "  step_us: 100\n");
  const fs::path out = dir_ / "out";
  const Result r = Run("simulate --config " + cfg.string() + " --cycles 1 --out " + out.string());
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_NE(r.err.find("t = "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("crank angle"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("state"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

// After the supervisor's fast shutdown the valve is held shut: the last cycle draws no pump
// energy, and its balance is shown as a residual in joules, not as a share of ~0 J (which read
// 38078 %).
TEST_F(CliTest, ACycleWithoutPumpEnergyShowsItsResidualInJoules) {
  const Result r = Run("simulate --config " + Config("w20-exhaust-3p3-faults.yaml") +
                       " --cycles 4 --out " + (dir_ / "o").string());
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_NE(r.out.find("fast_shutdown"), std::string::npos) << r.out;
  const std::size_t at = r.out.find("pump energy           0.0 J   (balance residual ");
  ASSERT_NE(at, std::string::npos) << r.out;
  const std::string line = r.out.substr(at, r.out.find('\n', at) - at);
  EXPECT_NE(line.find(" J)"), std::string::npos) << line;
  EXPECT_EQ(line.find('%'), std::string::npos) << line;
}

TEST_F(CliTest, SimulateWritesTraceSummaryAndJson) {
  const fs::path out = dir_ / "out";
  const Result r = Run("simulate --config " + Config("w20-exhaust-p.yaml") +
                       " --cycles 2 --json --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "trace.csv"));
  ASSERT_TRUE(fs::exists(out / "summary.json"));
  const auto j = nlohmann::json::parse(Slurp(out / "summary.json"));
  for (const char* k : {"max_abs_tracking_error_m", "rms_tracking_error_m", "opening_duration_s",
                        "closing_duration_s", "seating_velocity_m_s", "pump_energy_j"}) {
    EXPECT_TRUE(j["last_cycle"].contains(k)) << k;
  }
  EXPECT_EQ(j["per_cycle"].size(), 2u);
  EXPECT_TRUE(j.contains("events"));
  EXPECT_TRUE(j.contains("config"));
  // --json prints the same summary on stdout.
  const auto printed = nlohmann::json::parse(r.out);
  EXPECT_EQ(printed["last_cycle"]["pump_energy_j"], j["last_cycle"]["pump_energy_j"]);
  // No staging folder remains next to the output.
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".out.tmp"), std::string::npos);
  }
}

TEST_F(CliTest, LinearizeJsonHasTheAnalysisKeys) {
  const Result r = Run("linearize --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"natural_frequency_hz", "gain_margin_db", "phase_crossover_hz", "kp_6db",
                        "phase_margin_deg", "closed_loop_bandwidth_hz",
                        "closed_loop_phase_deg_at_25hz", "closed_loop_delay_s_at_25hz"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
}

// digihyd bench on the default configuration (every bank and mode, a short recording): every
// row replays the recorded steps without allocating, and its percentiles are ordered.
TEST_F(CliTest, BenchOnTheDefaultConfigAllocatesNothingAndOrdersItsPercentiles) {
  const fs::path out = dir_ / "bench";
  const Result r = Run("bench --cycles 2 --repeat 2 --json --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["controller"], "mbdc");
  EXPECT_GT(j["steps"].get<int>(), 1300);  // 2 cycles of 133 ms at 0.2 ms
  EXPECT_TRUE(j["noise"].contains("median_spread"));
  ASSERT_EQ(j["rows"].size(), 20u);  // 2+2 .. 6+6, four modes
  for (const auto& row : j["rows"]) {
    const std::string what =
        row["banks"].get<std::string>() + " " + row["search"].get<std::string>();
    EXPECT_EQ(row["allocations"].get<long>(), 0) << what;
    EXPECT_GE(row["p99_ns"].get<double>(), row["median_ns"].get<double>()) << what;
    EXPECT_GE(row["p99_9_ns"].get<double>(), row["p99_ns"].get<double>()) << what;
    EXPECT_GE(row["max_ns"].get<double>(), row["p99_9_ns"].get<double>()) << what;
    EXPECT_GT(row["codes_per_step"].get<double>(), 0.0) << what;
  }
  EXPECT_EQ(j["rows"][4]["banks"], "3+3");
  EXPECT_TRUE(j["rows"][4]["config_bank"].get<bool>());
  EXPECT_EQ(j["rows"][4]["codes_per_step"].get<double>(), 64.0);  // exhaustive 3+3
  // The closed-phase mode vents and pre-fills without a search; it tracks the rest of the time.
  EXPECT_GT(j["rows"][4]["search_share"].get<double>(), 0.5);
  EXPECT_LT(j["rows"][4]["search_share"].get<double>(), 1.0);
  ASSERT_TRUE(fs::exists(out / "bench.csv"));
  std::ifstream csv(out / "bench.csv");
  std::string header, first;
  std::getline(csv, header);
  std::getline(csv, first);
  EXPECT_EQ(std::count(header.begin(), header.end(), ','),
            std::count(first.begin(), first.end(), ','));
  EXPECT_TRUE(fs::exists(out / "bench.json"));
}

TEST_F(CliTest, BenchBadInputExitsTwoWithoutOutput) {
  const fs::path out = dir_ / "bench";
  const fs::path bad_yaml = Write("bad.yaml", "engine:\n  rpm: [900\n");
  for (const std::string& args :
       {std::string("--search fastest"), std::string("--banks 3x3"), std::string("--banks 9+9"),
        std::string("--banks 2+2,"), "--config " + (dir_ / "nope.yaml").string(),
        "--config " + bad_yaml.string(),
        "--config " + Config("w20-exhaust-p.yaml") + " --search exhaustive"}) {
    const Result r = Run("bench " + args + " --out " + out.string());
    EXPECT_EQ(r.status, 2) << args;
    ExpectOneLine(r.err);
    EXPECT_FALSE(fs::exists(out)) << args;
  }
}

}  // namespace
