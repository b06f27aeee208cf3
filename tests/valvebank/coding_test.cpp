#include "valvebank/coding.h"

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/units.h"

namespace digihyd {
namespace {

TEST(CodingTest, BinaryDoublesEachRating) {
  BankCoding c;
  c.scheme = CodingScheme::kBinary;
  c.count = 3;
  c.first_rating_m3s = units::Lpm(2.5);
  const std::vector<double> q = CodingRatingsM3s(c);
  ASSERT_EQ(q.size(), 3u);
  EXPECT_NEAR(units::ToLpm(q[0]), 2.5, 1e-12);
  EXPECT_NEAR(units::ToLpm(q[1]), 5.0, 1e-12);
  EXPECT_NEAR(units::ToLpm(q[2]), 10.0, 1e-12);
  c.count = 8;
  EXPECT_NEAR(CodingRatingsM3s(c)[7] / c.first_rating_m3s, 128.0, 1e-12);
}

TEST(CodingTest, FibonacciVariants) {
  const std::vector<double> one_two =
      CodingMultiples(CodingScheme::kFibonacci, 8, FibonacciVariant::kOneTwo);
  EXPECT_EQ(one_two, (std::vector<double>{1, 2, 3, 5, 8, 13, 21, 34}));
  const std::vector<double> one_one =
      CodingMultiples(CodingScheme::kFibonacci, 8, FibonacciVariant::kOneOne);
  EXPECT_EQ(one_one, (std::vector<double>{1, 1, 2, 3, 5, 8, 13, 21}));
  EXPECT_EQ(CodingMultiples(CodingScheme::kFibonacci, 1), (std::vector<double>{1}));
  // Each multiple is the sum of the two before it.
  for (std::size_t i = 2; i < one_two.size(); ++i) {
    EXPECT_EQ(one_two[i], one_two[i - 1] + one_two[i - 2]);
  }
  BankCoding c;
  c.scheme = CodingScheme::kFibonacci;
  c.count = 4;
  c.first_rating_m3s = units::Lpm(1.5);
  const std::vector<double> q = CodingRatingsM3s(c);
  EXPECT_NEAR(units::ToLpm(q[3]), 7.5, 1e-12);  // 5 * 1.5
}

TEST(CodingTest, EqualAndCustom) {
  EXPECT_EQ(CodingMultiples(CodingScheme::kEqual, 5), (std::vector<double>(5, 1.0)));
  BankCoding c;
  c.scheme = CodingScheme::kCustom;
  c.count = 3;
  c.custom_ratings_m3s = {units::Lpm(3.1), units::Lpm(4.7), units::Lpm(9.5)};
  EXPECT_EQ(CodingRatingsM3s(c), c.custom_ratings_m3s);
  EXPECT_THROW(CodingMultiples(CodingScheme::kCustom, 3), std::invalid_argument);
  EXPECT_EQ(CodingSchemeName(CodingScheme::kFibonacci), "fibonacci");
}

TEST(CodingTest, BadCodingsAreInputErrors) {
  BankCoding c;
  c.count = 0;
  EXPECT_THROW(CodingRatingsM3s(c), InputError);
  c.count = 9;
  EXPECT_THROW(CodingRatingsM3s(c), InputError);
  c.count = 3;
  c.first_rating_m3s = 0.0;
  EXPECT_THROW(CodingRatingsM3s(c), InputError);
  c.first_rating_m3s = -1e-5;
  EXPECT_THROW(CodingRatingsM3s(c), InputError);
  c.scheme = CodingScheme::kCustom;
  c.custom_ratings_m3s = {1e-5, 2e-5};  // two ratings for three valves
  EXPECT_THROW(CodingRatingsM3s(c), InputError);
  c.custom_ratings_m3s = {1e-5, 0.0, 2e-5};
  EXPECT_THROW(CodingRatingsM3s(c), InputError);
  EXPECT_THROW(CodingMultiples(CodingScheme::kBinary, 0), std::invalid_argument);
}

}  // namespace
}  // namespace digihyd
