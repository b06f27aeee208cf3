#pragma once
// Coding schemes of a digital flow control unit (valve-banks.md §2): the ratings of the N
// valves from the smallest one, Q_1.
//
//   binary (PCM)   Q_i = Q_1 * 2^i                      i = 0 .. N-1
//   Fibonacci      Q_1 * (1, 2, 3, 5, 8, ...)           default variant
//                  Q_1 * (1, 1, 2, 3, 5, ...)           variant kOneOne
//   equal / PNM    Q_i = Q_1
//   custom         a list of ratings
//
// Valve i of the list is bit i of a bank code.

#include <string_view>
#include <vector>

#include "core/units.h"

namespace digihyd {

inline constexpr int kMaxBankValves = 8;
inline constexpr int kMaxBankCodes = 1 << kMaxBankValves;  // 256

enum class CodingScheme { kBinary, kFibonacci, kEqual, kCustom };
enum class FibonacciVariant { kOneTwo, kOneOne };

std::string_view CodingSchemeName(CodingScheme scheme);  // "binary", "fibonacci", ...

struct BankCoding {
  CodingScheme scheme = CodingScheme::kBinary;
  int count = 3;                              // N, 1 .. kMaxBankValves
  double first_rating_m3s = units::Lpm(2.5);  // Q_1 (not used by kCustom)
  FibonacciVariant fibonacci = FibonacciVariant::kOneTwo;
  std::vector<double> custom_ratings_m3s;  // kCustom: exactly `count` ratings
};

// Multiples m_i of Q_1 for the generated schemes (kCustom: throws std::invalid_argument).
std::vector<double> CodingMultiples(CodingScheme scheme, int count,
                                    FibonacciVariant fibonacci = FibonacciVariant::kOneTwo);

// Ratings Q_i [m^3/s] of the N valves. Throws InputError for N outside 1..8, a non-positive
// Q_1 or custom rating, or a custom list whose length differs from count.
std::vector<double> CodingRatingsM3s(const BankCoding& coding);

}  // namespace digihyd
