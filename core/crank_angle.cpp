#include "core/crank_angle.h"

#include <cmath>
#include <cstdint>
#include <string>

#include "core/config.h"
#include "core/units.h"

namespace digihyd {

double WrapCrankAngleDeg(double theta_deg) {
  if (theta_deg >= 0.0 && theta_deg < kDegPerCycle) return theta_deg;
  // theta - k 720 with k = floor(theta / 720), the value fmod() gives (+720 below zero), at a
  // fraction of its cost (it runs in every derivative of the plant, via the cylinder pressure).
  // Exact: k 720 is an exact integer and theta lies within a factor 2 of it (Sterbenz), or
  // k = -1 and the one addition rounds as `fmod + 720` does; a k off by one from the rounded
  // quotient is corrected by one exact step to the representable remainder. Positive angles
  // below 2^53 deg truncate through an integer (floor is a library call without SSE4.1).
  const double q = theta_deg / kDegPerCycle;
  double k;
  if (q > 0.0 && q < 9.0e15) {
    k = static_cast<double>(static_cast<std::int64_t>(q));
  } else if (std::isfinite(q)) {
    k = std::floor(q);
  } else {
    return std::fmod(theta_deg, kDegPerCycle);  // NaN for NaN and infinities, as fmod
  }
  double w = theta_deg - k * kDegPerCycle;
  if (w < 0.0) w += kDegPerCycle;
  if (w >= kDegPerCycle) w -= kDegPerCycle;
  if (w >= kDegPerCycle || w < 0.0) w = 0.0;  // -1e-18 + 720 rounds to 720
  return w;
}

double CrankClock::AngleDeg(double t_s) const { return theta0_deg + CrankRateDegPerS(rpm) * t_s; }

double CrankClock::WrappedAngleDeg(double t_s) const { return WrapCrankAngleDeg(AngleDeg(t_s)); }

double CrankClock::TimeAtAngleS(double theta_deg) const {
  return (theta_deg - theta0_deg) / CrankRateDegPerS(rpm);
}

void ValidateEngineGeometry(const EngineGeometry& g) {
  auto bad = [](const std::string& what) { throw InputError("engine geometry: " + what); };
  if (!(g.bore_m > 0.0) || !std::isfinite(g.bore_m)) bad("bore must be > 0");
  if (!(g.stroke_m > 0.0) || !std::isfinite(g.stroke_m)) bad("stroke must be > 0");
  if (!(g.rod_length_m > 0.5 * g.stroke_m) || !std::isfinite(g.rod_length_m)) {
    bad("connecting rod must be longer than the crank radius (stroke / 2)");
  }
  if (!(g.valve_clearance_at_tdc_m >= 0.0)) bad("valve clearance at TDC must be >= 0");
  if (!(g.safety_zone_m >= 0.0)) bad("safety zone must be >= 0");
}

double PistonDistanceFromTdcM(const EngineGeometry& g, double theta_deg) {
  // x = r (1 - cos th) + l - sqrt(l^2 - r^2 sin^2 th), r = stroke / 2.
  const double r = 0.5 * g.stroke_m;
  const double l = g.rod_length_m;
  const double th = theta_deg * units::kPi / 180.0;
  const double s = r * std::sin(th);
  return r * (1.0 - std::cos(th)) + l - std::sqrt(l * l - s * s);
}

double PistonCurveM(const EngineGeometry& g, double theta_deg) {
  return g.valve_clearance_at_tdc_m + PistonDistanceFromTdcM(g, theta_deg);
}

double CylinderVolumeM3(const EngineGeometry& g, double compression_ratio, double theta_deg) {
  if (!(compression_ratio > 1.0)) {
    throw InputError("compression ratio must be > 1, got " + std::to_string(compression_ratio));
  }
  // V = V_c + A_piston x(theta), V_c = V_d / (cr - 1).
  const double area = 0.25 * units::kPi * g.bore_m * g.bore_m;
  const double v_clearance = area * g.stroke_m / (compression_ratio - 1.0);
  return v_clearance + area * PistonDistanceFromTdcM(g, theta_deg);
}

}  // namespace digihyd
