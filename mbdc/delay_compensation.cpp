#include "mbdc/delay_compensation.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/config.h"

namespace digihyd {
namespace {

[[noreturn]] void Bad(const std::string& what) { throw InputError("delay compensation: " + what); }

// Time at which a signal going from a (at t0) to b (at t1) crosses `level`.
double CrossingTime(double t0, double a, double t1, double b, double level) {
  const double span = b - a;
  if (span == 0.0) return t1;
  return t0 + (level - a) / span * (t1 - t0);
}

double ApplyLag(double advance, double lag, const DelayCompensationParams& p) {
  if (std::abs(lag) <= p.deadband_s) return advance;
  return std::clamp(advance + p.gain * lag, 0.0, p.max_s);
}

}  // namespace

void ValidateDelayCompensationParams(const DelayCompensationParams& p) {
  if (!(p.gain > 0.0 && p.gain < 2.0)) {
    Bad("gain must be in (0, 2), got " + std::to_string(p.gain));
  }
  if (!(p.deadband_s >= 0.0) || !std::isfinite(p.deadband_s)) {
    Bad("deadband must be >= 0, got " + std::to_string(p.deadband_s) + " s");
  }
  if (!(p.lift_fraction > 0.0 && p.lift_fraction < 1.0)) {
    Bad("lift fraction must be in (0, 1), got " + std::to_string(p.lift_fraction));
  }
  if (!(p.max_s >= 0.0) || !std::isfinite(p.max_s)) {
    Bad("max advance must be >= 0, got " + std::to_string(p.max_s) + " s");
  }
  if (!(p.tolerance_s >= 0.0) || !std::isfinite(p.tolerance_s)) {
    Bad("tolerance must be >= 0, got " + std::to_string(p.tolerance_s) + " s");
  }
  if (!(p.open_s >= 0.0 && p.open_s <= p.max_s)) {
    Bad("opening advance must be in [0, max], got " + std::to_string(p.open_s) + " s");
  }
  if (!(p.close_s >= 0.0 && p.close_s <= p.max_s)) {
    Bad("closing advance must be in [0, max], got " + std::to_string(p.close_s) + " s");
  }
}

FlankLags MeasureFlankLags(std::span<const double> time_s, std::span<const double> target_m,
                           std::span<const double> measured_m, double lift_fraction) {
  if (time_s.size() != target_m.size() || time_s.size() != measured_m.size()) {
    throw InputError("MeasureFlankLags: time, target and measured have different lengths (" +
                     std::to_string(time_s.size()) + ", " + std::to_string(target_m.size()) + ", " +
                     std::to_string(measured_m.size()) + ")");
  }
  if (!(lift_fraction > 0.0 && lift_fraction < 1.0)) {
    throw InputError("MeasureFlankLags: lift fraction must be in (0, 1), got " +
                     std::to_string(lift_fraction));
  }
  double max_lift = 0.0;
  for (double y : target_m) max_lift = std::max(max_lift, y);
  FlankLagMeter meter(max_lift, lift_fraction);
  for (std::size_t i = 0; i < time_s.size(); ++i) meter.Add(time_s[i], target_m[i], measured_m[i]);
  return meter.Lags();
}

FlankLagMeter::FlankLagMeter(double max_lift_m, double lift_fraction) : fraction_(lift_fraction) {
  if (!(lift_fraction > 0.0 && lift_fraction < 1.0)) {
    throw InputError("FlankLagMeter: lift fraction must be in (0, 1), got " +
                     std::to_string(lift_fraction));
  }
  Restart(max_lift_m);
}

void FlankLagMeter::Restart() {
  has_prev_ = false;
  target_up_found_ = measured_up_found_ = target_down_found_ = measured_down_found_ = false;
}

void FlankLagMeter::Restart(double max_lift_m) {
  level_m_ = fraction_ * max_lift_m;
  Restart();
}

void FlankLagMeter::Add(double t, double target, double measured) {
  if (has_prev_ && level_m_ > 0.0) {
    const double l = level_m_;
    if (!target_up_found_ && prev_target_ < l && target >= l) {
      target_up_found_ = true;
      target_up_s_ = CrossingTime(prev_t_, prev_target_, t, target, l);
    }
    if (!measured_up_found_ && prev_measured_ < l && measured >= l) {
      measured_up_found_ = true;
      measured_up_s_ = CrossingTime(prev_t_, prev_measured_, t, measured, l);
    }
    if (prev_target_ >= l && target < l) {  // keep the last one
      target_down_found_ = true;
      target_down_s_ = CrossingTime(prev_t_, prev_target_, t, target, l);
    }
    if (prev_measured_ >= l && measured < l) {
      measured_down_found_ = true;
      measured_down_s_ = CrossingTime(prev_t_, prev_measured_, t, measured, l);
    }
  }
  has_prev_ = true;
  prev_t_ = t;
  prev_target_ = target;
  prev_measured_ = measured;
}

FlankLags FlankLagMeter::Lags() const {
  FlankLags lags;
  lags.opening_valid = target_up_found_ && measured_up_found_;
  if (lags.opening_valid) lags.opening_lag_s = measured_up_s_ - target_up_s_;
  lags.closing_valid = target_down_found_ && measured_down_found_;
  if (lags.closing_valid) lags.closing_lag_s = measured_down_s_ - target_down_s_;
  return lags;
}

DelayCompensation::DelayCompensation(const DelayCompensationParams& params) : params_(params) {
  ValidateDelayCompensationParams(params_);
  Reset();
}

void DelayCompensation::Reset() {
  advance_ = {params_.open_s, params_.close_s};
  moved_ = false;
}

bool DelayCompensation::Update(const FlankLags& lags) {
  const ReferenceAdvance before = advance_;
  if (params_.adapt) {
    if (lags.opening_valid)
      advance_.open_s = ApplyLag(advance_.open_s, lags.opening_lag_s, params_);
    if (lags.closing_valid) {
      advance_.close_s = ApplyLag(advance_.close_s, lags.closing_lag_s, params_);
    }
  }
  moved_ = std::abs(advance_.open_s - before.open_s) > params_.tolerance_s ||
           std::abs(advance_.close_s - before.close_s) > params_.tolerance_s;
  return moved_;
}

}  // namespace digihyd
