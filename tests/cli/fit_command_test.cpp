// End-to-end tests of `digihyd fit` with several logs: two logs of the independent rig
// (tests/calibration/independent_rig) at two supply pressures and oil temperatures get one
// bulk modulus each, or a shared one with --share bulk_modulus, shown side by side; bad input
// gives one line, exit 2 and nothing written.

#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/cli/digihyd_process.h"

namespace fs = std::filesystem;

namespace {

class FitCommandTest : public digihyd::test_support::DigihydProcessTest {
 protected:
  // A 2+2 log of the independent rig, 5 kHz, 0.2 s, the same valves (rig_seed) in every log.
  fs::path RigLog(const std::string& name, double set_mpa, double bulk_mpa, int seed) const {
    const fs::path p = dir_ / name;
    const std::string cmd = std::string(INDEPENDENT_RIG_LOG) + " " + p.string() + " 2 5000 0.2 " +
                            std::to_string(seed) +
                            " lag 0 set_pressure_mpa=" + std::to_string(set_mpa) +
                            " bulk_modulus_mpa=" + std::to_string(bulk_mpa) + " rig_seed=21";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return p;
  }
};

TEST_F(FitCommandTest, TwoLogsGetOneBulkModulusEachOrASharedOne) {
  const fs::path a = RigLog("cool.csv", 20.0, 1250.0, 31);
  const fs::path b = RigLog("warm.csv", 28.0, 1050.0, 32);
  const std::string base = "fit --config " + Config("w20-exhaust-2p2.yaml") +
                           " --threads 1 --log " + a.string() + " --log " + b.string();
  const auto r = Run(base + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["bulk_modulus_per_log"].get<bool>());
  ASSERT_EQ(j["logs"].size(), 2u);
  const double b1 = j["logs"][0]["bulk_modulus_pa"], b2 = j["logs"][1]["bulk_modulus_pa"];
  EXPECT_NEAR(b1 / 1250e6, 1.0, 0.05);
  EXPECT_NEAR(b2 / 1050e6, 1.0, 0.05);
  EXPECT_EQ(j["logs"][1]["file"], b.string());
  EXPECT_GT(j["logs"][1]["residual_rms"].get<double>(), 0.0);

  const auto shared = Run(base + " --share bulk_modulus");
  ASSERT_EQ(shared.status, 0) << shared.err;
  // The table: the logs side by side, with the one shared B.
  EXPECT_NE(shared.out.find("B shared [MPa]"), std::string::npos) << shared.out;
  EXPECT_NE(shared.out.find("cool.csv"), std::string::npos);
  EXPECT_NE(shared.out.find("warm.csv"), std::string::npos);
  EXPECT_NE(shared.out.find("bulk_modulus "), std::string::npos);
  EXPECT_EQ(shared.out.find("bulk_modulus_log"), std::string::npos);
}

TEST_F(FitCommandTest, BadInputGivesOneLineExitTwoAndNothingWritten) {
  const fs::path good = RigLog("good.csv", 24.0, 1200.0, 3);
  // A second log of another bank layout (3+3 command columns).
  const fs::path other = dir_ / "other.csv";
  ASSERT_EQ(std::system(
                (std::string(INDEPENDENT_RIG_LOG) + " " + other.string() + " 3 5000 0.02").c_str()),
            0);
  const fs::path out = dir_ / "fit";
  auto r = Run("fit --config " + Config("w20-exhaust-2p2.yaml") + " --log " + good.string() +
               " --log " + other.string() + " --out " + out.string());
  EXPECT_EQ(r.status, 2);
  ExpectOneLine(r.err);
  EXPECT_NE(r.err.find("other.csv"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_FALSE(fs::exists(out));
  // Only the bulk modulus can be shared or not.
  r = Run("fit --config " + Config("w20-exhaust-2p2.yaml") + " --log " + good.string() + " --log " +
          good.string() + " --share delay_on --out " + out.string());
  EXPECT_EQ(r.status, 2);
  ExpectOneLine(r.err);
  EXPECT_NE(r.err.find("--share"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_FALSE(fs::exists(out));
  // An opening shape that is none of select, linear, smooth, configured.
  r = Run("fit --config " + Config("w20-exhaust-2p2.yaml") + " --log " + good.string() +
          " --opening-shape cubic --out " + out.string());
  EXPECT_EQ(r.status, 2);
  ExpectOneLine(r.err);
  EXPECT_NE(r.err.find("--opening-shape"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

// The sensor lag and the opening shape in the JSON: fitted and selected by default; held at 0
// with --ideal-sensor and as configured with --opening-shape configured (the 2+2 config: linear).
TEST_F(FitCommandTest, SensorLagAndOpeningShapeAreFittedOrHeldAsAsked) {
  const fs::path log = RigLog("rig.csv", 24.0, 1200.0, 5);
  const std::string base = "fit --config " + Config("w20-exhaust-2p2.yaml") +
                           " --threads 1 --json --log " + log.string();
  const auto fitted = Run(base);
  ASSERT_EQ(fitted.status, 0) << fitted.err;
  const auto j = nlohmann::json::parse(fitted.out);
  // The independent rig's sensor has a 30 us first-order lag.
  EXPECT_GT(j["pressure_sensor_lag_s"].get<double>(), 10e-6);
  EXPECT_LT(j["pressure_sensor_lag_s"].get<double>(), 40e-6);
  EXPECT_TRUE(j["residual_rms_linear_pa"].is_number());
  EXPECT_TRUE(j["residual_rms_smooth_pa"].is_number());
  const auto held = Run(base + " --ideal-sensor --opening-shape configured");
  ASSERT_EQ(held.status, 0) << held.err;
  const auto k = nlohmann::json::parse(held.out);
  EXPECT_EQ(k["pressure_sensor_lag_s"].get<double>(), 0.0);
  EXPECT_EQ(k["opening_shape"], "linear");
  EXPECT_TRUE(k["residual_rms_linear_pa"].is_null());
  // Without the lag the model misses the rig by more.
  EXPECT_GT(k["residual_rms"].get<double>(), j["residual_rms"].get<double>());
}

}  // namespace
