#include "core/number_format.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>

#include <fmt/format.h>

namespace digihyd {
namespace {

constexpr int kMaxFastPrecision = 12;
constexpr int kMaxExactPow10 = 22;  // 10^22 is the largest power of ten a double holds exactly

constexpr std::array<double, kMaxExactPow10 + 1> kPow10 = [] {
  std::array<double, kMaxExactPow10 + 1> p{};
  double x = 1.0;
  for (int i = 0; i <= kMaxExactPow10; ++i, x *= 10.0) p[i] = x;
  return p;
}();

constexpr std::array<std::uint64_t, kMaxFastPrecision + 2> kPow10Int = [] {
  std::array<std::uint64_t, kMaxFastPrecision + 2> p{};
  std::uint64_t x = 1;
  for (auto& e : p) {
    e = x;
    x *= 10;
  }
  return p;
}();

char* Fallback(double v, int precision, char* out) {
  return fmt::format_to(out, "{:.{}g}", v, precision);
}

constexpr char kDigitPairs[] =
    "0001020304050607080910111213141516171819202122232425262728293031323334353637383940414243444546"
    "4748495051525354555657585960616263646566676869707172737475767778798081828384858687888990919293"
    "949596979899";

// Decimal digits of n (< 10^20) into digits[0 ..), most significant first; returns the count.
int Digits(std::uint64_t n, char* digits) {
  char tmp[24];
  char* end = tmp + sizeof(tmp);
  char* p = end;
  while (n >= 100) {
    const auto r = static_cast<unsigned>(n % 100);
    n /= 100;
    p -= 2;
    std::memcpy(p, kDigitPairs + 2 * r, 2);
  }
  if (n >= 10) {
    p -= 2;
    std::memcpy(p, kDigitPairs + 2 * n, 2);
  } else {
    *--p = static_cast<char>('0' + n);
  }
  const int len = static_cast<int>(end - p);
  std::memcpy(digits, p, static_cast<std::size_t>(len));
  return len;
}

}  // namespace

char* FormatGeneral(double v, int precision, char* out) {
  if (precision < 1 || precision > kMaxFastPrecision || !std::isfinite(v)) {
    return Fallback(v, precision, out);
  }
  if (v == 0.0) {
    if (std::signbit(v)) *out++ = '-';
    *out++ = '0';
    return out;
  }
  const double a = std::fabs(v);
  const double p_max = kPow10[precision];
  // Exact integers below 10^P: all their digits are significant and %g prints them plainly.
  if (a < p_max) {
    const auto whole = static_cast<std::uint64_t>(a);
    if (static_cast<double>(whole) == a) {
      if (v < 0.0) *out++ = '-';
      return out + Digits(whole, out);
    }
  }
  // Decimal exponent X = floor(log10 a): floor(e2 * log10(2)) or one more.
  std::uint64_t bits = 0;
  std::memcpy(&bits, &a, sizeof(a));
  const int e2 = static_cast<int>(bits >> 52) - 1023;  // a = 1.f * 2^e2 (normal numbers)
  int x = (e2 * 78913) >> 18;                          // floor(e2 * log10(2)) for |e2| < 2^11
  const int j0 = precision - 1 - x;                    // s = a * 10^j lies in [10^(P-1), 10^P)
  if (j0 - 1 < -kMaxExactPow10 || j0 > kMaxExactPow10) return Fallback(v, precision, out);
  double s = j0 >= 0 ? a * kPow10[j0] : a / kPow10[-j0];
  if (s >= p_max) {
    ++x;
    s = j0 >= 1 ? a * kPow10[j0 - 1] : a / kPow10[1 - j0];
  }
  if (!(s >= kPow10[precision - 1] && s < p_max)) return Fallback(v, precision, out);
  // s carries at most half an ulp of error; if that could move it across a rounding boundary
  // (fraction near 1/2), the exact decimal expansion decides.
  const auto whole = static_cast<std::int64_t>(s);   // floor: s > 0
  const double fr = s - static_cast<double>(whole);  // exact: s < 2^52
  if (std::fabs(fr - 0.5) <= p_max * 0x1p-52) return Fallback(v, precision, out);  // >= ulp(s)
  auto n = static_cast<std::uint64_t>(whole) + (fr > 0.5 ? 1u : 0u);
  if (n == kPow10Int[precision]) {  // rounded up to the next decade
    n = kPow10Int[precision - 1];
    ++x;
  }
  // The P digits, then blocks of 16 bytes copied at once (the caller provides
  // kMaxFormattedDoubleChars bytes).
  char d[16] = {};
  Digits(n, d);
  int last = precision - 1;  // trailing zeros are not printed
  while (last > 0 && d[last] == '0') --last;

  if (v < 0.0) *out++ = '-';
  if (x >= -4 && x < precision) {
    if (x >= 0) {
      std::memcpy(out, d, 16);
      if (last <= x) return out + x + 1;
      out[x + 1] = '.';
      std::memcpy(out + x + 2, d + x + 1, 16 - 1 - x);
      return out + last + 2;
    }
    std::memcpy(out, "0.00000", 8);
    out += 1 - x;  // "0." and -X-1 zeros
    std::memcpy(out, d, 16);
    return out + last + 1;
  }
  out[0] = d[0];
  if (last > 0) {
    out[1] = '.';
    std::memcpy(out + 2, d + 1, 15);
    out += last + 2;
  } else {
    ++out;
  }
  *out++ = 'e';
  *out++ = x < 0 ? '-' : '+';
  const int ax = x < 0 ? -x : x;
  if (ax >= 100) *out++ = static_cast<char>('0' + ax / 100);
  *out++ = static_cast<char>('0' + ax / 10 % 10);
  *out++ = static_cast<char>('0' + ax % 10);
  return out;
}

}  // namespace digihyd
