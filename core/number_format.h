#pragma once
// Fast "%.<P>g" formatting of doubles for bulk text output (trace.csv, plot data).
//
// The result is the same string printf("%.Pg") and fmt "{:.Pg}" give: P significant digits,
// correctly rounded from the exact binary value, trailing zeros removed, fixed notation for
// decimal exponents -4 <= X < P and d.ddde+XX otherwise. The fast path scales |v| by one exact
// power of ten, s = |v| * 10^(P-1-X) (one correctly rounded operation, error <= ulp(s)/2), and
// rounds s to an integer; when the fraction of s lies within the error bound of 1/2 (or the
// scale is not an exact power of ten, or P > 12) it falls back to fmt. Exact integers below
// 10^P are printed directly.

namespace digihyd {

// Longest output: sign, 12 digits, point, "e-308": 24 characters.
inline constexpr int kMaxFormattedDoubleChars = 32;

// Writes v with `precision` (1 .. 12) significant digits at out and returns the end. It may
// write (scratch) up to kMaxFormattedDoubleChars bytes from out on. Non-finite values, and
// precision above 12, as fmt writes them.
char* FormatGeneral(double v, int precision, char* out);

}  // namespace digihyd
