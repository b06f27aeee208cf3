#include "core/gnuplot.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

// Only the quoting is tested: whether gnuplot is installed is the machine's business.
TEST(GnuplotTest, QuotesPathsForSingleQuotedStringLiterals) {
  EXPECT_EQ(GnuplotQuote("out/lift.png"), "'out/lift.png'");
  EXPECT_EQ(GnuplotQuote("it's here.csv"), "'it''s here.csv'");
  EXPECT_EQ(GnuplotQuote(""), "''");
  // Double quotes and backslashes are literal inside gnuplot single quotes.
  EXPECT_EQ(GnuplotQuote("a\"b\\c"), "'a\"b\\c'");
}

TEST(GnuplotTest, EnvelopeKeepsEveryBinsExtremesInOrder) {
  // Few samples: all of them.
  const std::vector<double> short_y = {3.0, 1.0, 2.0};
  EXPECT_EQ(EnvelopeSampleIndices({short_y.data()}, 3, 10), (std::vector<std::size_t>{0, 1, 2}));
  // 1000 samples into 10 bins of 100: a spike at 537 and a dip at 538 survive, NaN is ignored.
  std::vector<double> y(1000), z(1000, 0.0);
  for (std::size_t i = 0; i < y.size(); ++i) y[i] = 0.001 * static_cast<double>(i % 7);
  y[537] = 50.0;
  y[538] = -50.0;
  z[10] = std::nan("");
  z[20] = 1.0;
  const std::vector<std::size_t> keep = EnvelopeSampleIndices({y.data(), z.data()}, 1000, 10);
  EXPECT_LE(keep.size(), 10u * 6u);
  EXPECT_TRUE(std::is_sorted(keep.begin(), keep.end()));
  for (const std::size_t i : {0, 20, 99, 100, 537, 538, 999}) {
    EXPECT_TRUE(std::find(keep.begin(), keep.end(), i) != keep.end()) << i;
  }
  EXPECT_TRUE(std::find(keep.begin(), keep.end(), 10u) == keep.end());
}

TEST(GnuplotTest, FailingScriptReportsGnuplotsMessage) {
  if (!GnuplotAvailable()) GTEST_SKIP() << "gnuplot not installed";
  std::string error;
  EXPECT_TRUE(RunGnuplot("set terminal dumb\nset output '/dev/null'\nplot x\n", &error));
  EXPECT_FALSE(
      RunGnuplot("set terminal dumb\nset output '/dev/null'\nplot undefined_f(x)\n", &error));
  EXPECT_NE(error.find("line 3"), std::string::npos) << error;
  EXPECT_NE(error.find("undefined"), std::string::npos) << error;
}

}  // namespace
}  // namespace digihyd
