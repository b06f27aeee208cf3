#include "calibration/rig_log.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>

#include "core/config.h"

namespace digihyd {
namespace {

const RigLogLayout k2plus2{2, 2, false};

const char* kHeader2x2 =
    "time_s,position_m,p_supply_pa,p_a_pa,p_tank_pa,cmd_p1,cmd_p2,cmd_t1,cmd_t2\n";

// Line numbers: 1 "# rig", 2 "# sample_rate_hz", 3 header, 4.. samples.
std::string Log2x2(const std::string& body) {
  return std::string("# rig = bench 2+2\n# sample_rate_hz = 10000\n") + kHeader2x2 + body;
}

const char* kGoodBody =
    "0.0000,1.0e-05,2.50e+07,2.9e+06,1.7e+05,0,0,0,0\n"
    "0.0001,1.1e-05,2.50e+07,3.9e+06,1.7e+05,1,0,0,0\n"
    "0.0002,1.3e-05,2.49e+07,5.0e+06,1.7e+05,1,1,0,0\n";

// The error message must name the file, the line and (when given) the column.
void ExpectInputError(const std::string& text, const std::string& line_number,
                      std::initializer_list<std::string> fragments,
                      const RigLogLayout& layout = k2plus2) {
  try {
    ParseRigLog(text, "rig.csv", layout);
    FAIL() << "expected InputError for:\n" << text;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("rig.csv"), std::string::npos) << what;
    EXPECT_NE(what.find(line_number), std::string::npos) << "line " << line_number << ": " << what;
    for (const std::string& f : fragments) {
      EXPECT_NE(what.find(f), std::string::npos) << "'" << f << "' not in: " << what;
    }
  }
}

TEST(RigLogTest, ReadsSignalsCommandsAndMetadata) {
  const RigLog log = ParseRigLog(Log2x2(kGoodBody), "rig.csv", k2plus2);
  ASSERT_EQ(log.size(), 3u);
  EXPECT_EQ(log.metadata.at("rig"), "bench 2+2");
  EXPECT_EQ(log.metadata.at("sample_rate_hz"), "10000");
  EXPECT_DOUBLE_EQ(log.time_s[2], 0.0002);
  EXPECT_DOUBLE_EQ(log.position_m[1], 1.1e-5);
  EXPECT_DOUBLE_EQ(log.p_supply_pa[2], 2.49e7);
  EXPECT_DOUBLE_EQ(log.p_a_pa[1], 3.9e6);
  EXPECT_DOUBLE_EQ(log.p_tank_pa[0], 1.7e5);
  ASSERT_EQ(log.cmd_supply.size(), 2u);
  ASSERT_EQ(log.cmd_tank.size(), 2u);
  EXPECT_EQ(log.cmd_supply[0][0], 0);
  EXPECT_EQ(log.cmd_supply[0][1], 1);
  EXPECT_EQ(log.cmd_supply[1][1], 0);
  EXPECT_EQ(log.cmd_supply[1][2], 1);
  EXPECT_EQ(log.line[0], 4);
  EXPECT_EQ(log.line[2], 6);
  EXPECT_TRUE(log.unknown_columns.empty());
  for (std::size_t k = 0; k < log.size(); ++k) EXPECT_TRUE(log.UsableForChamberA(k));
  EXPECT_TRUE(log.p_b_pa.empty());
}

TEST(RigLogTest, ColumnsMayComeInAnyOrderAndOptionalColumnsAreRead) {
  const std::string text =
      "cmd_t2,cmd_t1,rpm,time_s,p_a_pa,position_m,p_tank_pa,p_supply_pa,cmd_p2,cmd_p1\n"
      "1,0,900,0.0,3e6,0.001,2e5,2.5e7,0,1\n";
  const RigLog log = ParseRigLog(text, "rig.csv", k2plus2);
  ASSERT_EQ(log.size(), 1u);
  EXPECT_EQ(log.cmd_tank[1][0], 1);
  EXPECT_EQ(log.cmd_tank[0][0], 0);
  EXPECT_EQ(log.cmd_supply[0][0], 1);
  EXPECT_DOUBLE_EQ(log.position_m[0], 0.001);
  ASSERT_EQ(log.rpm.size(), 1u);
  EXPECT_DOUBLE_EQ(log.rpm[0], 900.0);
}

TEST(RigLogTest, UnknownColumnsAreListedOnceAndIgnored) {
  const std::string text =
      "time_s,position_m,temperature_c,p_supply_pa,p_a_pa,p_tank_pa,cmd_p1,cmd_p2,cmd_t1,cmd_t2,"
      "flow_lpm\n"
      "0.0,0.0,40,2.5e7,3e6,2e5,0,0,0,0,1.5\n"
      "0.1,0.0,41,2.5e7,3e6,2e5,0,0,0,0,1.6\n";
  const RigLog log = ParseRigLog(text, "rig.csv", k2plus2);
  ASSERT_EQ(log.unknown_columns.size(), 2u);
  EXPECT_EQ(log.unknown_columns[0], "temperature_c");
  EXPECT_EQ(log.unknown_columns[1], "flow_lpm");
  EXPECT_DOUBLE_EQ(log.p_supply_pa[1], 2.5e7);
}

TEST(RigLogTest, EmptyAndNanFieldsMakeTheSampleUnusableButAreNoError) {
  const std::string body =
      "0.0000,1.0e-05,2.50e+07,2.9e+06,1.7e+05,0,0,0,0\n"
      "0.0001,,2.50e+07,3.9e+06,1.7e+05,1,0,0,0\n"
      "0.0002,1.3e-05,2.49e+07,nan,1.7e+05,1,1,0,0\n"
      "0.0003,1.4e-05,2.49e+07,5.1e+06,1.7e+05,nan,1,0,0\n"
      "0.0004,1.5e-05,2.49e+07,5.2e+06,1.7e+05,0,1,0,0\n";
  const RigLog log = ParseRigLog(Log2x2(body), "rig.csv", k2plus2);
  ASSERT_EQ(log.size(), 5u);
  EXPECT_TRUE(log.UsableForChamberA(0));
  EXPECT_FALSE(log.UsableForChamberA(1));  // empty position
  EXPECT_TRUE(std::isnan(log.position_m[1]));
  EXPECT_FALSE(log.UsableForChamberA(2));  // nan p_A
  EXPECT_FALSE(log.UsableForChamberA(3));  // unknown command
  EXPECT_EQ(log.cmd_supply[0][3], 1);      // held from the previous sample
  EXPECT_TRUE(log.UsableForChamberA(4));
  EXPECT_EQ(log.cmd_supply[0][4], 0);
}

TEST(RigLogTest, MissingRequiredColumnNamesTheColumnAndTheHeaderLine) {
  const std::string text =
      "# rig = x\ntime_s,position_m,p_supply_pa,p_tank_pa,cmd_p1,cmd_p2,cmd_t1,cmd_t2\n"
      "0.0,0.0,2.5e7,2e5,0,0,0,0\n";
  ExpectInputError(text, ":2", {"p_a_pa", "missing"});
}

TEST(RigLogTest, MissingCommandColumnOfTheConfiguredBankIsAnError) {
  ExpectInputError(Log2x2(kGoodBody), ":3", {"cmd_p3", "missing", "3+2"},
                   RigLogLayout{3, 2, false});
}

TEST(RigLogTest, CommandColumnBeyondTheConfiguredBankIsAnError) {
  const std::string text =
      "time_s,position_m,p_supply_pa,p_a_pa,p_tank_pa,cmd_p1,cmd_p2,cmd_p3,cmd_t1,cmd_t2\n"
      "0.0,0.0,2.5e7,3e6,2e5,0,0,0,0,0\n";
  ExpectInputError(text, ":1", {"cmd_p3", "column 8", "2 valves"});
}

TEST(RigLogTest, DuplicateColumnIsAnError) {
  const std::string text =
      "time_s,position_m,p_supply_pa,p_a_pa,p_tank_pa,cmd_p1,cmd_p2,cmd_t1,cmd_t2,p_a_pa\n"
      "0.0,0.0,2.5e7,3e6,2e5,0,0,0,0,3e6\n";
  ExpectInputError(text, ":1", {"p_a_pa", "duplicate", "column 10"});
}

TEST(RigLogTest, WrongFieldCountNamesTheLine) {
  const std::string body =
      "0.0000,1.0e-05,2.50e+07,2.9e+06,1.7e+05,0,0,0,0\n"
      "0.0001,1.1e-05,2.50e+07,3.9e+06,1.7e+05,1,0,0\n"
      "0.0002,1.3e-05,2.49e+07,5.0e+06,1.7e+05,1,1,0,0\n";
  ExpectInputError(Log2x2(body), "5", {});
}

TEST(RigLogTest, NonNumericFieldNamesLineAndColumn) {
  const std::string body =
      "0.0000,1.0e-05,2.50e+07,2.9e+06,1.7e+05,0,0,0,0\n"
      "0.0001,1.1e-05,2.50e+07,3.9e+06,1.7e+05,1,0,0,0\n"
      "0.0002,1.3e-05,2.49e+07,5.0e+06,1.7bar,1,1,0,0\n";
  ExpectInputError(Log2x2(body), "6", {"5"});  // line 6, column 5
}

TEST(RigLogTest, TimeNotIncreasingNamesLineAndTimeColumn) {
  const std::string body =
      "0.0000,1.0e-05,2.50e+07,2.9e+06,1.7e+05,0,0,0,0\n"
      "0.0002,1.1e-05,2.50e+07,3.9e+06,1.7e+05,1,0,0,0\n"
      "0.0001,1.3e-05,2.49e+07,5.0e+06,1.7e+05,1,1,0,0\n";
  ExpectInputError(Log2x2(body), ":6", {"time_s", "increasing", "column 1"});
  const std::string repeated =
      "0.0000,1.0e-05,2.50e+07,2.9e+06,1.7e+05,0,0,0,0\n"
      "0.0000,1.1e-05,2.50e+07,3.9e+06,1.7e+05,1,0,0,0\n";
  ExpectInputError(Log2x2(repeated), ":5", {"time_s", "increasing"});
}

TEST(RigLogTest, TimeIsCheckedAcrossAMissingTimeField) {
  const std::string body =
      "0.0000,1.0e-05,2.50e+07,2.9e+06,1.7e+05,0,0,0,0\n"
      "nan,1.1e-05,2.50e+07,3.9e+06,1.7e+05,1,0,0,0\n"
      "0.0000,1.3e-05,2.49e+07,5.0e+06,1.7e+05,1,1,0,0\n";
  ExpectInputError(Log2x2(body), ":6", {"time_s", "line 4"});
}

TEST(RigLogTest, CommandOtherThanZeroOrOneIsAnError) {
  const std::string body =
      "0.0000,1.0e-05,2.50e+07,2.9e+06,1.7e+05,0,0,0,0\n"
      "0.0001,1.1e-05,2.50e+07,3.9e+06,1.7e+05,1,0,0.5,0\n";
  ExpectInputError(Log2x2(body), ":5", {"cmd_t1", "column 8", "0 or 1"});
}

TEST(RigLogTest, TruncatedLastLineIsAnError) {
  const std::string body =
      "0.0000,1.0e-05,2.50e+07,2.9e+06,1.7e+05,0,0,0,0\n"
      "0.0001,1.1e-05,2.50e+07,3.9e+";
  ExpectInputError(Log2x2(body), "5", {});
}

TEST(RigLogTest, EmptyFileAndHeaderOnlyAreErrors) {
  EXPECT_THROW(ParseRigLog("", "rig.csv", k2plus2), InputError);
  ExpectInputError(Log2x2(""), ":3", {"no samples"});
}

TEST(RigLogTest, ProportionalRigNeedsTheSpoolDemand) {
  const RigLogLayout proportional{0, 0, true};
  const std::string good =
      "time_s,position_m,p_supply_pa,p_a_pa,p_tank_pa,u,spool_pos\n"
      "0.0,0.0,2.5e7,3e6,2e5,0.25,0.2\n";
  const RigLog log = ParseRigLog(good, "rig.csv", proportional);
  ASSERT_EQ(log.u.size(), 1u);
  EXPECT_DOUBLE_EQ(log.u[0], 0.25);
  EXPECT_DOUBLE_EQ(log.spool_pos[0], 0.2);
  EXPECT_TRUE(log.cmd_supply.empty());
  ExpectInputError("time_s,position_m,p_supply_pa,p_a_pa,p_tank_pa\n0,0,2.5e7,3e6,2e5\n", ":1",
                   {"'u'", "missing"}, proportional);
  ExpectInputError(Log2x2(kGoodBody), ":3", {"cmd_p1"}, proportional);
}

TEST(RigLogTest, WriterRoundTripsThroughTheReader) {
  RigLog log = RigLog::Empty(RigLogLayout{3, 2, false});
  log.metadata["rig"] = "synthetic";
  log.metadata["sample_rate_hz"] = "10000";
  log.metadata["true_rating_p1_lpm"] = "2.61";
  for (int k = 0; k < 50; ++k) {
    const double t = 1e-4 * k;
    log.AppendBankSample(t, 1e-3 * std::sin(100.0 * t), 2.5e7 + k, 3e6 + 1000.0 * k, 1.7e5,
                         static_cast<std::uint32_t>(k % 8), static_cast<std::uint32_t>(k % 4));
  }
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "digihyd_rig_log_round_trip.csv";
  WriteRigLog(path.string(), log);
  const RigLog back = ReadRigLog(path.string(), RigLogLayout{3, 2, false});
  std::filesystem::remove(path);
  ASSERT_EQ(back.size(), log.size());
  EXPECT_EQ(back.metadata.at("rig"), "synthetic");
  EXPECT_EQ(back.metadata.at("true_rating_p1_lpm"), "2.61");
  for (std::size_t k = 0; k < log.size(); ++k) {
    EXPECT_NEAR(back.time_s[k], log.time_s[k], 1e-12);
    EXPECT_NEAR(back.position_m[k], log.position_m[k], 1e-12);
    EXPECT_NEAR(back.p_a_pa[k], log.p_a_pa[k], 1e-2);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(back.cmd_supply[i][k], log.cmd_supply[i][k]);
    for (int i = 0; i < 2; ++i) EXPECT_EQ(back.cmd_tank[i][k], log.cmd_tank[i][k]);
  }
}

TEST(RigLogTest, ReadingAMissingFileIsAnInputError) {
  EXPECT_THROW(ReadRigLog("/nonexistent/dir/rig.csv", k2plus2), InputError);
}

}  // namespace
}  // namespace digihyd
