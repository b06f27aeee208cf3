#pragma once
// SI units inside the code. Conversions from the engineering units used in config keys.

namespace digihyd::units {

inline constexpr double kAtmosphericPa = 101325.0;
inline constexpr double kPaPerMPa = 1e6;
inline constexpr double kPaPerBar = 1e5;
inline constexpr double kM3sPerLpm = 1e-3 / 60.0;
inline constexpr double kMPerMm = 1e-3;
inline constexpr double kSPerMs = 1e-3;
inline constexpr double kPi = 3.14159265358979323846;

constexpr double MPa(double v) { return v * kPaPerMPa; }
constexpr double Bar(double v) { return v * kPaPerBar; }
constexpr double Lpm(double v) { return v * kM3sPerLpm; }
constexpr double Mm(double v) { return v * kMPerMm; }
constexpr double Ms(double v) { return v * kSPerMs; }
constexpr double ToMPa(double pa) { return pa / kPaPerMPa; }
constexpr double ToLpm(double m3s) { return m3s / kM3sPerLpm; }
constexpr double ToMm(double m) { return m / kMPerMm; }
constexpr double ToMs(double s) { return s / kSPerMs; }

}  // namespace digihyd::units
