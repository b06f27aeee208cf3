#include "core/gnuplot.h"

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

}  // namespace
}  // namespace digihyd
