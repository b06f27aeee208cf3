#include "core/number_format.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

namespace digihyd {
namespace {

std::string Fast(double v, int precision) {
  char buf[64];
  char* end = FormatGeneral(v, precision, buf);
  return std::string(buf, end);
}

std::string Reference(double v, int precision) { return fmt::format("{:.{}g}", v, precision); }

TEST(FormatGeneralTest, MatchesPrintfRulesOnHandPickedValues) {
  EXPECT_EQ(Fast(0.0, 9), "0");
  EXPECT_EQ(Fast(-0.0, 9), "-0");
  EXPECT_EQ(Fast(1.0, 9), "1");
  EXPECT_EQ(Fast(1000.0, 9), "1000");
  EXPECT_EQ(Fast(123456789.0, 9), "123456789");
  EXPECT_EQ(Fast(1234567890.0, 9), "1.23456789e+09");
  EXPECT_EQ(Fast(999999999.5, 9), "1e+09");  // rounds up into the next decade
  EXPECT_EQ(Fast(0.1, 9), "0.1");
  EXPECT_EQ(Fast(0.0001, 9), "0.0001");
  EXPECT_EQ(Fast(0.00001, 9), "1e-05");
  EXPECT_EQ(Fast(-2.5e-3, 9), "-0.0025");
  EXPECT_EQ(Fast(24999999.87654321, 9), "24999999.9");
  EXPECT_EQ(Fast(1.0 / 3.0, 9), "0.333333333");
  EXPECT_EQ(Fast(1e-300, 9), "1e-300");
  EXPECT_EQ(Fast(std::numeric_limits<double>::infinity(), 9), "inf");
  EXPECT_EQ(Fast(std::numeric_limits<double>::quiet_NaN(), 9), "nan");
}

// The fast path must give fmt's (= printf's) string for every value: magnitudes across the
// whole range, random bit patterns, values next to decade and rounding boundaries, and every
// precision 1 .. 12 (the fast range) plus a few above (fallback).
TEST(FormatGeneralTest, EqualsFmtOnRandomAndBoundaryValues) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> exponent(-30.0, 30.0), mantissa(1.0, 10.0);
  int checked = 0;
  auto check = [&](double v, int precision) {
    ASSERT_EQ(Fast(v, precision), Reference(v, precision)) << fmt::format("{:.17g}", v);
    ++checked;
  };
  for (int i = 0; i < 100000; ++i) {
    double v = mantissa(rng) * std::pow(10.0, std::floor(exponent(rng)));
    if (rng() & 1u) v = -v;
    check(v, 9);
    check(v, 1 + static_cast<int>(rng() % 14));
    const std::uint64_t bits = rng();
    double w = 0.0;
    std::memcpy(&w, &bits, sizeof(w));
    check(w, 9);
    // Nine-digit decimals, their neighbours and exact halves between them.
    const double scale = std::pow(10.0, std::floor(exponent(rng) / 3.0));
    const double q = std::round(mantissa(rng) * 1e8) / 1e8 * scale;
    check(q, 9);
    check(std::nextafter(q, 0.0), 9);
    check(std::nextafter(q, 1e300), 9);
    check((std::floor(mantissa(rng) * 1e8) + 0.5) / 1e8 * scale, 9);
  }
  for (int k = -320; k <= 308; ++k) {
    const double p = std::pow(10.0, k);
    for (const double v : {p, std::nextafter(p, 0.0), std::nextafter(p, 1e308), 9.9999999995 * p,
                           9.99999999949 * p, 0.5 * p}) {
      for (int precision = 1; precision <= 12; ++precision) check(v, precision);
    }
  }
  EXPECT_GT(checked, 700000);
}

}  // namespace
}  // namespace digihyd
