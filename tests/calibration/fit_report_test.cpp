#include "calibration/fit_report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/config.h"
#include "core/units.h"
#include "core/version.h"
#include "valvebank/bank_config.h"

namespace digihyd {
namespace {

// A summary as FitValveBanks would give it for a 3+2 bank (values chosen by hand).
FitSummary ExampleSummary() {
  FitSummary s;
  const double ratings[5] = {2.61, 4.83, 10.4, 4.41, 9.37};
  for (int v = 0; v < 5; ++v) {
    FitValveEstimate e;
    e.edge = v < 3 ? 'P' : 'T';
    e.index = v < 3 ? v + 1 : v - 2;
    e.rating_lpm = ratings[v];
    e.rating_lpm_sigma = 0.01 * (v + 1);
    e.rating_dp_pa = 0.5e6;
    e.delay_on_s = 0.45e-3 + 0.01e-3 * v;
    e.transition_on_s = 0.55e-3;
    e.delay_off_s = 0.5e-3;
    e.transition_off_s = 0.6e-3 - 0.02e-3 * v;
    e.delay_on_s_sigma = std::numeric_limits<double>::quiet_NaN();
    s.valves.push_back(e);
    s.parameters.push_back({"rating_" + std::string(1, v < 3 ? 'p' : 't') + std::to_string(e.index),
                            "L/min", ratings[v], 0.01, 2.5, true});
  }
  s.parameters.push_back({"bulk_modulus", "MPa", 1234.5, 3.2, 1200.0, true});
  s.parameters.push_back({"dead_volume_a", "cm^3", 47.0, std::nan(""), 47.0, false});
  s.bulk_modulus_pa = 1234.5e6;
  s.bulk_modulus_pa_sigma = 3.2e6;
  s.samples_total = 5001;
  s.samples_used = 4951;
  s.samples_discounted = 37;
  s.residual_rms = 21e3;
  s.residual_unit = "Pa";
  s.final_stage = "output_error";
  s.correlations.push_back({"delay_on_p1", "transition_on_p1", -0.97});
  for (int k = 0; k < 50; ++k) {
    s.trace.time_s.push_back(1e-4 * k);
    s.trace.log_index.push_back(0);
    s.trace.measured_pa.push_back(3e6 + 1e4 * k);
    s.trace.fitted_pa.push_back(3e6 + 1e4 * k + 100.0);
    s.trace.residual.push_back(100.0);
  }
  return s;
}

FitModel ExampleModel() {
  FitModel m;
  m.supply_valves.resize(3);
  m.tank_valves.resize(2);
  return m;
}

TEST(FitReportTest, YamlFragmentLoadsWithTheValveBankLoader) {
  const FitSummary s = ExampleSummary();
  const std::string yaml = FitYamlFragment(s, ExampleModel());
  const ConfigNode root = ConfigNode::FromString(yaml, "valves_fit.yaml");
  // The composer reads valves.kind; the bank loader reads the rest; nothing is left unread.
  EXPECT_EQ(root.Section("valves").Choice("kind", "proportional", {"proportional", "banks"}),
            "banks");
  const ValveBanksConfig banks = LoadValveBanks(root);
  EXPECT_NO_THROW(root.Finish());
  ASSERT_EQ(banks.supply_bank.valves.size(), 3u);
  ASSERT_EQ(banks.tank_bank.valves.size(), 2u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(units::ToLpm(banks.supply_bank.valves[i].rating_m3s), s.valves[i].rating_lpm, 1e-6);
    EXPECT_DOUBLE_EQ(banks.supply_bank.valves[i].rating_dp_pa, 0.5e6);
  }
  EXPECT_NEAR(units::ToLpm(banks.tank_bank.valves[1].rating_m3s), 9.37, 1e-9);
  // One set of times per bank: the median of the valves.
  EXPECT_NEAR(banks.supply_bank.valves[0].delay_on_s, 0.46e-3, 1e-9);
  EXPECT_NEAR(banks.tank_bank.valves[0].transition_off_s, 0.53e-3, 1e-9);
  EXPECT_EQ(banks.supply_bank.coding.scheme, CodingScheme::kCustom);
}

TEST(FitReportTest, JsonHasTheDocumentedFields) {
  const nlohmann::json j = nlohmann::json::parse(FitSummaryJson(ExampleSummary()));
  ASSERT_EQ(j["valves"].size(), 5u);
  EXPECT_EQ(j["valves"][0]["edge"], "P");
  EXPECT_EQ(j["valves"][0]["index"], 1);
  EXPECT_EQ(j["valves"][3]["edge"], "T");
  EXPECT_EQ(j["valves"][3]["index"], 1);
  EXPECT_DOUBLE_EQ(j["valves"][2]["rating_lpm"].get<double>(), 10.4);
  EXPECT_DOUBLE_EQ(j["valves"][2]["rating_dp_mpa"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["valves"][1]["rating_lpm_sigma"].get<double>(), 0.02);
  EXPECT_TRUE(j["valves"][1]["delay_on_s_sigma"].is_null());  // NaN -> null
  for (const char* key : {"delay_on_s", "transition_on_s", "delay_off_s", "transition_off_s"}) {
    EXPECT_TRUE(j["valves"][4][key].is_number()) << key;
  }
  EXPECT_DOUBLE_EQ(j["bulk_modulus_pa"].get<double>(), 1234.5e6);
  EXPECT_DOUBLE_EQ(j["bulk_modulus_pa_sigma"].get<double>(), 3.2e6);
  EXPECT_EQ(j["samples_used"], 4951);
  EXPECT_EQ(j["samples_discounted"], 37);
  EXPECT_DOUBLE_EQ(j["residual_rms"].get<double>(), 21e3);
  EXPECT_EQ(j["digihyd_version"], VersionString());
}

TEST(FitReportTest, TableListsFittedParametersWithSigmaAndInitialValue) {
  const std::string table = FitSummaryTable(ExampleSummary());
  EXPECT_NE(table.find("rating_p3"), std::string::npos);
  EXPECT_NE(table.find("bulk_modulus"), std::string::npos);
  EXPECT_NE(table.find("1234.5"), std::string::npos);
  EXPECT_NE(table.find("1200"), std::string::npos);
  EXPECT_NE(table.find("37 discounted"), std::string::npos);
  EXPECT_NE(table.find("held at the configured value"), std::string::npos);
  EXPECT_NE(table.find("residual RMS 2.1e+04 Pa"), std::string::npos) << table;
}

// Several logs side by side: one row per log with its residual, noise floor and B (its own or
// the shared one), and the same in the JSON's logs array.
TEST(FitReportTest, SeveralLogsAreShownSideBySideWithTheirBulkModulus) {
  FitSummary s = ExampleSummary();
  s.bulk_modulus_per_log = true;
  const double bulk[2] = {1234.5e6, 1050.25e6};
  for (int i = 0; i < 2; ++i) {
    FitLogStatistics l;
    l.file = i == 0 ? "cool.csv" : "warm.csv";
    l.samples_used = 2000u + static_cast<std::size_t>(i);
    l.residual_rms = 20e3 + 5e3 * i;
    l.noise_floor_pa = 10e3;
    l.bulk_modulus_pa = bulk[i];
    l.bulk_modulus_pa_sigma_sandwich = 2.5e6;
    s.logs.push_back(l);
  }
  const std::string table = FitSummaryTable(s);
  EXPECT_NE(table.find("B own [MPa]"), std::string::npos) << table;
  const std::size_t row2 = table.find("  log 2 ");
  ASSERT_NE(row2, std::string::npos) << table;
  const std::string line = table.substr(row2, table.find('\n', row2) - row2);
  EXPECT_NE(line.find("2001"), std::string::npos) << line;
  EXPECT_NE(line.find("2.5e+04"), std::string::npos) << line;
  EXPECT_NE(line.find("2.50"), std::string::npos) << line;  // residual / noise floor
  EXPECT_NE(line.find("1050.2"), std::string::npos) << line;
  EXPECT_NE(line.find("warm.csv"), std::string::npos) << line;
  const nlohmann::json j = nlohmann::json::parse(FitSummaryJson(s));
  EXPECT_TRUE(j["bulk_modulus_per_log"].get<bool>());
  ASSERT_EQ(j["logs"].size(), 2u);
  EXPECT_EQ(j["logs"][1]["file"], "warm.csv");
  EXPECT_DOUBLE_EQ(j["logs"][1]["bulk_modulus_pa"].get<double>(), 1050.25e6);
  EXPECT_DOUBLE_EQ(j["logs"][0]["bulk_modulus_pa_sigma_sandwich"].get<double>(), 2.5e6);
}

TEST(FitReportTest, OutputFolderIsWrittenWholeIntoANewOrExistingFolder) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "digihyd_fit_report_test";
  fs::remove_all(dir);
  const FitOutputFiles files = WriteFitOutputs(dir.string(), ExampleSummary(), ExampleModel());
  for (const char* name : {"fit.json", "valves_fit.yaml", "residuals.csv", "fit_table.txt"}) {
    EXPECT_TRUE(fs::exists(dir / name)) << name;
  }
  EXPECT_EQ(files.plot_written, fs::exists(dir / "residuals.png"));
  // Again into the existing folder: replaced, no temporary folder left behind.
  {
    std::ofstream stale(dir / "stale.txt");
    stale << "old";
  }
  WriteFitOutputs(dir.string(), ExampleSummary(), ExampleModel());
  EXPECT_FALSE(fs::exists(dir / "stale.txt"));
  int siblings = 0;
  for (const auto& entry : fs::directory_iterator(dir.parent_path())) {
    const std::string name = entry.path().filename().string();
    if (name.find("digihyd_fit_report_test") != std::string::npos && name != dir.filename()) {
      ++siblings;
    }
  }
  EXPECT_EQ(siblings, 0);
  std::ifstream yaml(dir / "valves_fit.yaml");
  std::stringstream text;
  text << yaml.rdbuf();
  EXPECT_NE(text.str().find("ratings_lpm: [2.61, 4.83, 10.4]"), std::string::npos) << text.str();
  fs::remove_all(dir);
}

TEST(FitReportTest, UnwritableFolderIsAnInputError) {
  EXPECT_THROW(WriteFitOutputs("/proc/digihyd/none", ExampleSummary(), ExampleModel()), InputError);
}

}  // namespace
}  // namespace digihyd
