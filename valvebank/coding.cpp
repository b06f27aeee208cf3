#include "valvebank/coding.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "core/config.h"

namespace digihyd {

std::string_view CodingSchemeName(CodingScheme scheme) {
  switch (scheme) {
    case CodingScheme::kBinary:
      return "binary";
    case CodingScheme::kFibonacci:
      return "fibonacci";
    case CodingScheme::kEqual:
      return "equal";
    case CodingScheme::kCustom:
      return "custom";
  }
  return "unknown";
}

std::vector<double> CodingMultiples(CodingScheme scheme, int count, FibonacciVariant fibonacci) {
  if (count < 1 || count > kMaxBankValves) {
    throw std::invalid_argument("coding: valve count must be in 1.." +
                                std::to_string(kMaxBankValves) + ", got " + std::to_string(count));
  }
  std::vector<double> m(static_cast<std::size_t>(count));
  switch (scheme) {
    case CodingScheme::kBinary:
      for (int i = 0; i < count; ++i) m[i] = std::ldexp(1.0, i);
      break;
    case CodingScheme::kFibonacci: {
      // (1, 2, 3, 5, ...) or (1, 1, 2, 3, 5, ...): m_i = m_{i-1} + m_{i-2}.
      double a = 1.0;
      double b = fibonacci == FibonacciVariant::kOneTwo ? 2.0 : 1.0;
      for (int i = 0; i < count; ++i) {
        m[i] = a;
        const double next = a + b;
        a = b;
        b = next;
      }
      break;
    }
    case CodingScheme::kEqual:
      for (int i = 0; i < count; ++i) m[i] = 1.0;
      break;
    case CodingScheme::kCustom:
      throw std::invalid_argument("coding: a custom coding has no multiples of Q_1");
  }
  return m;
}

std::vector<double> CodingRatingsM3s(const BankCoding& coding) {
  if (coding.count < 1 || coding.count > kMaxBankValves) {
    throw InputError("valve bank: the number of valves must be in 1.." +
                     std::to_string(kMaxBankValves) + ", got " + std::to_string(coding.count));
  }
  if (coding.scheme == CodingScheme::kCustom) {
    if (coding.custom_ratings_m3s.size() != static_cast<std::size_t>(coding.count)) {
      throw InputError("valve bank: a custom coding needs " + std::to_string(coding.count) +
                       " ratings (one per valve), got " +
                       std::to_string(coding.custom_ratings_m3s.size()));
    }
    for (double q : coding.custom_ratings_m3s) {
      if (!std::isfinite(q) || q <= 0.0) {
        throw InputError("valve bank: every custom rating must be > 0, got " + std::to_string(q));
      }
    }
    return coding.custom_ratings_m3s;
  }
  if (!std::isfinite(coding.first_rating_m3s) || coding.first_rating_m3s <= 0.0) {
    throw InputError("valve bank: the first (smallest) rating must be > 0, got " +
                     std::to_string(coding.first_rating_m3s));
  }
  std::vector<double> ratings = CodingMultiples(coding.scheme, coding.count, coding.fibonacci);
  for (double& r : ratings) r *= coding.first_rating_m3s;
  return ratings;
}

}  // namespace digihyd
