#include "mbdc/reference_generator.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/config.h"

namespace digihyd {
namespace {

// Minimum width of a blend window [deg] when the plateau is too short for both advances.
constexpr double kMinBlendWidthDeg = 2.0;

// 3-4-5 polynomial s(tau) and its derivatives on [0, 1].
void SmoothStep(double tau, double* s, double* ds, double* d2s) {
  const double t2 = tau * tau;
  *s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2);
  *ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2);
  *d2s = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2);
}

void CheckAdvance(const ReferenceAdvance& a) {
  if (!std::isfinite(a.open_s) || !std::isfinite(a.close_s)) {
    throw InputError("reference advance must be finite (open " + std::to_string(a.open_s) +
                     " s, close " + std::to_string(a.close_s) + " s)");
  }
}

}  // namespace

ReferenceGenerator::ReferenceGenerator(LiftProfile profile, ReferenceAdvance advance)
    : profile_(std::move(profile)), advance_(advance) {
  CheckAdvance(advance_);
  open_start_deg_ = profile_.OpenStartDeg();
  open_end_deg_ = open_start_deg_ + WrapCrankAngleDeg(profile_.OpenEndDeg() - open_start_deg_);
  close_start_deg_ = open_end_deg_ + WrapCrankAngleDeg(profile_.CloseStartDeg() - open_end_deg_);
  close_end_deg_ = close_start_deg_ + WrapCrankAngleDeg(profile_.CloseEndDeg() - close_start_deg_);
  if (close_end_deg_ - open_start_deg_ > kDegPerCycle)
    close_end_deg_ = open_start_deg_ + kDegPerCycle;
}

void ReferenceGenerator::SetAdvance(const ReferenceAdvance& advance) {
  CheckAdvance(advance);
  advance_ = advance;
}

void ReferenceGenerator::BlendWeight(double theta_deg, double rpm, double* w, double* dw,
                                     double* d2w) const {
  const double rate = CrankRateDegPerS(rpm);
  const double a_open = advance_.open_s * rate;
  const double a_close = advance_.close_s * rate;
  const double a_min = std::min(a_open, a_close);
  const double a_max = std::max(a_open, a_close);
  const double spread = a_max - a_min;

  // Window 1 (w: 0 -> 1): theta with both theta + a in [open_end, close_start].
  double start1 = open_end_deg_ - a_min;
  double width1 = (close_start_deg_ - open_end_deg_) - spread;
  if (width1 < kMinBlendWidthDeg) {
    const double centre = 0.5 * (open_end_deg_ + close_start_deg_) - 0.5 * (a_min + a_max);
    width1 = kMinBlendWidthDeg;
    start1 = centre - 0.5 * width1;
  }
  // Window 2 (w: 1 -> 0): theta with both theta + a in [close_end, open_start + 720].
  const double closed_len = open_start_deg_ + kDegPerCycle - close_end_deg_;
  double start2 = close_end_deg_ - a_min;
  double width2 = closed_len - spread;
  if (width2 < kMinBlendWidthDeg) {
    const double centre =
        0.5 * (close_end_deg_ + open_start_deg_ + kDegPerCycle) - 0.5 * (a_min + a_max);
    width2 = kMinBlendWidthDeg;
    start2 = centre - 0.5 * width2;
  }
  // Positions relative to the start of window 1, in [0, 720).
  const double d = WrapCrankAngleDeg(theta_deg - start1);
  double gap = WrapCrankAngleDeg(start2 - start1);  // start of window 2
  gap = std::max(gap, width1);
  width2 = std::min(width2, kDegPerCycle - gap);

  double s, ds, d2s;
  if (d < width1) {
    SmoothStep(d / width1, &s, &ds, &d2s);
    *w = s;
    *dw = ds / width1;
    *d2w = d2s / (width1 * width1);
  } else if (d < gap) {
    *w = 1.0;
    *dw = 0.0;
    *d2w = 0.0;
  } else if (width2 > 0.0 && d < gap + width2) {
    SmoothStep((d - gap) / width2, &s, &ds, &d2s);
    *w = 1.0 - s;
    *dw = -ds / width2;
    *d2w = -d2s / (width2 * width2);
  } else {
    *w = 0.0;
    *dw = 0.0;
    *d2w = 0.0;
  }
}

void ReferenceGenerator::Sample(double theta_deg, double rpm, ReferenceSample* out) const {
  const double rate = CrankRateDegPerS(rpm);  // deg/s
  const ProfileSample target = profile_.Sample(theta_deg);
  out->target_m = target.lift_m;
  out->max_lift_m = profile_.MaxLiftM();

  const ProfileSample s_open = profile_.Sample(theta_deg + advance_.open_s * rate);
  double w = 0.0, dw = 0.0, d2w = 0.0;
  if (advance_.open_s == advance_.close_s) {
    out->position_m = s_open.lift_m;
    out->velocity_m_s = s_open.rate_m_per_deg * rate;
    out->accel_m_s2 = s_open.accel_m_per_deg2 * rate * rate;
    out->phase = s_open.phase;
    return;
  }
  const ProfileSample s_close = profile_.Sample(theta_deg + advance_.close_s * rate);
  BlendWeight(theta_deg, rpm, &w, &dw, &d2w);
  const double dy = s_close.lift_m - s_open.lift_m;
  const double drate = s_close.rate_m_per_deg - s_open.rate_m_per_deg;
  const double daccel = s_close.accel_m_per_deg2 - s_open.accel_m_per_deg2;
  // y = y1 + w dy;  y' = y1' + w dy' + w' dy;  y'' = y1'' + w dy'' + 2 w' dy' + w'' dy.
  const double y = s_open.lift_m + w * dy;
  const double y_deg = s_open.rate_m_per_deg + w * drate + dw * dy;
  const double y_deg2 = s_open.accel_m_per_deg2 + w * daccel + 2.0 * dw * drate + d2w * dy;
  out->position_m = y;
  out->velocity_m_s = y_deg * rate;
  out->accel_m_s2 = y_deg2 * rate * rate;
  out->phase = (w < 0.5) ? s_open.phase : s_close.phase;
}

void ReferenceGenerator::SampleAtTime(double t_s, const CrankClock& clock,
                                      ReferenceSample* out) const {
  Sample(AngleAtTime(t_s, clock), clock.rpm, out);
}

}  // namespace digihyd
