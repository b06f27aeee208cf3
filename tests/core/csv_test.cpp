#include "core/csv.h"

#include <gtest/gtest.h>

#include "tests/core/error_message.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "core/config.h"

namespace digihyd {
namespace {

using test_support::Contains;
using test_support::ErrorOf;

TEST(CsvTest, ParsesMetadataHeaderAndRows) {
  const CsvTable t = ParseCsv(
      "# rig = TUT test bench\n"
      "# sample_rate_hz = 10000\n"
      "time_s,position_m,p_supply_pa\n"
      "0.0,1.0e-05,2.50e+07\n"
      "0.0001, 2e-05 ,+2.4e7\n",
      "log.csv");
  EXPECT_EQ(t.metadata.at("rig"), "TUT test bench");
  EXPECT_EQ(t.metadata.at("sample_rate_hz"), "10000");
  ASSERT_EQ(t.columns.size(), 3u);
  EXPECT_EQ(t.ColumnIndex("position_m"), 1);
  EXPECT_EQ(t.ColumnIndex("p_a_pa"), -1);
  EXPECT_EQ(t.header_line, 3);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_DOUBLE_EQ(t.rows[1][0], 1e-4);
  EXPECT_DOUBLE_EQ(t.rows[1][1], 2e-5);
  EXPECT_DOUBLE_EQ(t.rows[1][2], 2.4e7);
  EXPECT_EQ(t.LineOfRow(0), 4);
  EXPECT_EQ(t.LineOfRow(1), 5);
}

TEST(CsvTest, EmptyAndNanFieldsAreNan) {
  const CsvTable t = ParseCsv("a,b,c\n1,,nan\nNaN,2,\n", "x.csv");
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_DOUBLE_EQ(t.rows[0][0], 1.0);
  EXPECT_TRUE(std::isnan(t.rows[0][1]));
  EXPECT_TRUE(std::isnan(t.rows[0][2]));
  EXPECT_TRUE(std::isnan(t.rows[1][0]));
  EXPECT_TRUE(std::isnan(t.rows[1][2]));
}

TEST(CsvTest, HandlesCrlfAndMissingFinalNewline) {
  const CsvTable t = ParseCsv("# k = v\r\ntime_s,u\r\n0,1\r\n1,0", "crlf.csv");
  EXPECT_EQ(t.metadata.at("k"), "v");
  EXPECT_EQ(t.columns[1], "u");
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_DOUBLE_EQ(t.rows[1][0], 1.0);  // a complete last line without newline is fine
}

TEST(CsvTest, WrongFieldCountNamesFileAndLine) {
  const std::string msg = ErrorOf([] { ParseCsv("time_s,a,b\n0,1,2\n1,2\n2,3,4\n", "log.csv"); });
  EXPECT_TRUE(Contains(msg, "log.csv:3:")) << msg;
  EXPECT_TRUE(Contains(msg, "expected 3 fields")) << msg;
  EXPECT_TRUE(Contains(msg, "got 2")) << msg;
}

TEST(CsvTest, NonNumericFieldNamesLineColumnNumberAndName) {
  const std::string msg =
      ErrorOf([] { ParseCsv("# r = x\ntime_s,position_m,p_a_pa\n0,1,2\n1,2,3x\n", "log.csv"); });
  EXPECT_EQ(msg, "log.csv:4: column 3 (p_a_pa): non-numeric field '3x'");
}

TEST(CsvTest, TruncatedLastLine) {
  const std::string msg = ErrorOf([] { ParseCsv("a,b,c\n1,2,3\n4,5", "cut.csv"); });
  EXPECT_TRUE(Contains(msg, "cut.csv:3: truncated last line")) << msg;
}

TEST(CsvTest, EmptyFileAndMissingHeader) {
  EXPECT_TRUE(Contains(ErrorOf([] { ParseCsv("", "e.csv"); }), "e.csv: empty file"));
  EXPECT_TRUE(Contains(ErrorOf([] { ParseCsv("# only = comments\n\n", "c.csv"); }), "c.csv:"));
  const std::string msg = ErrorOf([] { ParseCsv("0,1,2\n3,4,5\n", "n.csv"); });
  EXPECT_TRUE(Contains(msg, "n.csv:1: missing header")) << msg;
  EXPECT_TRUE(Contains(ErrorOf([] { ParseCsv("a,,c\n", "h.csv"); }), "h.csv:1: column 2"));
  EXPECT_TRUE(Contains(ErrorOf([] { ParseCsv("a,b,a\n", "d.csv"); }), "duplicate column"));
}

TEST(CsvTest, UnreadableFile) {
  const std::string msg = ErrorOf([] { ReadCsvFile("/nonexistent/log.csv"); });
  EXPECT_TRUE(Contains(msg, "/nonexistent/log.csv: cannot read CSV file")) << msg;
  EXPECT_TRUE(Contains(ErrorOf([] { ReadCsvFile(::testing::TempDir()); }), "cannot read CSV file"));
}

TEST(CsvTest, WriterRoundTripsThroughReader) {
  const std::string path = ::testing::TempDir() + "/digihyd_csv_test.csv";
  {
    CsvWriter w(path, {"time_s", "position_m", "p_a_pa"}, {"rig = simulated", "note = x"});
    for (int i = 0; i < 1000; ++i) {
      const double row[3] = {i * 1e-4, 0.017 * std::sin(i * 0.01), i == 5 ? NAN : 2.5e7 + i};
      w.WriteRow(row);
    }
    w.Close();
  }
  const CsvTable t = ReadCsvFile(path);
  EXPECT_EQ(t.metadata.at("rig"), "simulated");
  ASSERT_EQ(t.rows.size(), 1000u);
  for (int i = 0; i < 1000; ++i) {
    // %.9g keeps 9 significant digits.
    EXPECT_NEAR(t.rows[i][0], i * 1e-4, 1e-12);
    EXPECT_NEAR(t.rows[i][1], 0.017 * std::sin(i * 0.01), 1e-10);
    if (i == 5) {
      EXPECT_TRUE(std::isnan(t.rows[i][2]));
    } else {
      EXPECT_NEAR(t.rows[i][2], 2.5e7 + i, 1.0);
    }
  }
  std::remove(path.c_str());
}

TEST(CsvTest, WriterFormatsWithNineSignificantDigits) {
  const std::string path = ::testing::TempDir() + "/digihyd_csv_fmt.csv";
  {
    CsvWriter w(path, {"a", "b"});
    const double row[2] = {1.0 / 3.0, -1.25e-300};
    w.WriteRow(row);
  }  // the destructor closes
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), "a,b\n0.333333333,-1.25e-300\n");
  std::remove(path.c_str());
}

TEST(CsvTest, WriterToUnwritablePathIsAnInputError) {
  EXPECT_THROW(CsvWriter("/nonexistent/dir/out.csv", {"a"}), InputError);
}

}  // namespace
}  // namespace digihyd
