#include "sim/cycle_metrics.h"

#include <algorithm>
#include <cmath>

#include "core/crank_angle.h"

namespace digihyd {

namespace {

double Lerp(double a, double b, double f) { return a + (b - a) * f; }

// Valve-train speed at the seat onset between samples i-1 (lifted) and i (on the seat). The seat
// contact (critically damped, ~20 us) takes much of the speed away within one sample interval,
// so the sample after the onset says little unless it is just past it (an integrator that ends
// a step at the onset); otherwise the approach is extrapolated from the samples before it with
// a constant acceleration: y + v dt + a dt^2 / 2 = 0.
double ImpactSpeed(const std::vector<CycleSample>& s, std::size_t i) {
  constexpr double kJustPastOnsetM = 1e-6;
  const CycleSample& a = s[i - 1];
  const CycleSample& b = s[i];
  if (-b.valve_lift_m <= kJustPastOnsetM || i < 2 || !(a.valve_velocity_m_s < 0.0)) {
    const double f = (a.valve_lift_m - 0.0) / (a.valve_lift_m - b.valve_lift_m);
    return std::abs(-b.valve_lift_m <= kJustPastOnsetM
                        ? b.valve_velocity_m_s
                        : a.valve_velocity_m_s + f * (b.valve_velocity_m_s - a.valve_velocity_m_s));
  }
  const CycleSample& p = s[i - 2];
  const double accel = (a.valve_velocity_m_s - p.valve_velocity_m_s) / (a.t_s - p.t_s);
  const double y = a.valve_lift_m, v = a.valve_velocity_m_s;
  // Smallest positive root of (accel/2) dt^2 + v dt + y = 0 (v < 0, y > 0), within the interval.
  double dt = -y / v;
  if (std::abs(accel) * dt > 1e-9 * std::abs(v)) {
    const double disc = v * v - 2.0 * accel * y;
    if (disc >= 0.0) dt = (-v - std::sqrt(disc)) / accel;
    if (!(dt > 0.0)) dt = -y / v;
  }
  dt = std::min(dt, b.t_s - a.t_s);
  return std::abs(v + accel * dt);
}

// Fraction at which a linear segment from va to vb reaches level.
double SegmentFraction(double va, double vb, double level) {
  const double d = vb - va;
  return d == 0.0 ? 0.0 : std::clamp((level - va) / d, 0.0, 1.0);
}

}  // namespace

double CrossingTime(const std::vector<CycleSample>& s, double CycleSample::*field, double level,
                    bool rising, std::size_t begin, std::size_t end, std::size_t* index) {
  end = std::min(end, s.size());
  for (std::size_t i = std::max<std::size_t>(begin, 1); i < end; ++i) {
    const double a = s[i - 1].*field;
    const double b = s[i].*field;
    const bool crossed = rising ? (a < level && b >= level) : (a > level && b <= level);
    if (crossed) {
      if (index) *index = i;
      return Lerp(s[i - 1].t_s, s[i].t_s, SegmentFraction(a, b, level));
    }
  }
  return CycleMetrics::kNaN;
}

namespace {

// Last crossing of `level` in direction `rising` within [begin, end).
double LastCrossingTime(const std::vector<CycleSample>& s, double CycleSample::*field, double level,
                        bool rising, std::size_t begin, std::size_t end, std::size_t* index) {
  double t = CycleMetrics::kNaN;
  std::size_t i = begin;
  std::size_t found = 0;
  while (true) {
    const double ti = CrossingTime(s, field, level, rising, i, end, &found);
    if (std::isnan(ti)) break;
    t = ti;
    if (index) *index = found;
    i = found + 1;
  }
  return t;
}

double ThetaAt(const std::vector<CycleSample>& s, double t) {
  // Constant speed within a cycle: interpolate theta linearly in time.
  const double t0 = s.front().t_s, t1 = s.back().t_s;
  if (t1 <= t0) return s.front().theta_deg;
  return Lerp(s.front().theta_deg, s.back().theta_deg, (t - t0) / (t1 - t0));
}

}  // namespace

CycleMetricsRecorder::CycleMetricsRecorder(const CycleMetricsOptions& options,
                                           std::size_t samples_per_cycle)
    : options_(options) {
  samples_.reserve(samples_per_cycle + 16);
}

void CycleMetricsRecorder::EndClosedPhase(double theta_deg, bool complete) {
  ClosedPhaseMetrics& p = seat_phase_;
  p.complete = complete;
  p.end_deg = WrapCrankAngleDeg(theta_deg);
  if (p.duration_s > 0.0) {
    p.unseated_fraction = p.unseated_s / p.duration_s;
  } else {
    p = ClosedPhaseMetrics{};  // began and ended at the same sample: nothing judged
  }
}

void CycleMetricsRecorder::ScanClosedPhase(int cycle, CycleMetrics* out, CycleMetrics* previous) {
  auto deliver = [&](int owner) {
    if (owner == cycle) {
      out->closed_phase = seat_phase_;
    } else if (previous != nullptr && previous->cycle == owner) {
      previous->closed_phase = seat_phase_;
    }
  };
  auto unseated = [this](const CycleSample& x) {
    return !x.valve_seated && x.valve_lift_m > options_.seated_lift_m;
  };
  const std::vector<CycleSample>& s = samples_;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const CycleSample& c = s[i];
    const CycleSample* prev = i > 0 ? &s[i - 1] : (has_last_ ? &last_ : nullptr);
    // [prev, c) counts with prev's state (the phase was being judged at prev).
    if (seat_state_ == SeatState::kJudging && prev != nullptr) {
      const double dt = c.t_s - prev->t_s;
      seat_phase_.duration_s += dt;
      if (unseated(*prev)) seat_phase_.unseated_s += dt;
    }
    if (c.target_m > 0.0) {
      if (seat_state_ == SeatState::kJudging) {
        EndClosedPhase(c.theta_deg, true);
        deliver(seat_owner_);
      } else if (seat_state_ == SeatState::kWaiting) {
        seat_phase_ = ClosedPhaseMetrics{};  // the next event came before the interval began
        deliver(seat_owner_);
      }
      seat_state_ = SeatState::kEvent;
      continue;
    }
    if (seat_state_ == SeatState::kEvent) {
      seat_state_ = SeatState::kWaiting;
      seat_owner_ = cycle;
      seat_judge_from_deg_ = c.theta_deg + options_.seated_delay_deg;
      seat_phase_ = ClosedPhaseMetrics{};
    }
    if (seat_state_ == SeatState::kWaiting && c.theta_deg >= seat_judge_from_deg_) {
      seat_state_ = SeatState::kJudging;
      seat_phase_.judged = true;
      seat_phase_.start_deg = WrapCrankAngleDeg(c.theta_deg);
      seat_phase_.max_valve_lift_m = c.valve_lift_m;
    }
    if (seat_state_ == SeatState::kJudging) {
      seat_phase_.max_valve_lift_m = std::max(seat_phase_.max_valve_lift_m, c.valve_lift_m);
    }
  }
  // A phase still open at the end of this cycle: judged so far (completed by the next Finish).
  if (seat_owner_ == cycle && !s.empty()) {
    if (seat_state_ == SeatState::kJudging) {
      const ClosedPhaseMetrics running = seat_phase_;
      EndClosedPhase(s.back().theta_deg, false);
      deliver(cycle);
      seat_phase_ = running;
    } else if (seat_state_ == SeatState::kWaiting) {
      out->closed_phase = ClosedPhaseMetrics{};
    }
  }
  if (!s.empty()) {
    last_ = s.back();
    has_last_ = true;
  }
}

void CycleMetricsRecorder::Finish(int cycle, double start_time_s, double start_theta_deg,
                                  CycleMetrics* out, CycleMetrics* previous) {
  *out = CycleMetrics{};
  out->cycle = cycle;
  out->start_time_s = start_time_s;
  ScanClosedPhase(cycle, out, previous);
  const std::vector<CycleSample>& s = samples_;
  if (s.size() < 2) {
    samples_.clear();
    return;
  }
  (void)start_theta_deg;

  // Tracking error over the cycle and the event window.
  double sum2_cycle = 0.0, sum2_event = 0.0, wsum_cycle = 0.0, wsum_event = 0.0;
  double max_cycle = 0.0, max_event = -1.0;
  std::size_t peak = 0, i_target_max = 0;
  double target_max = 0.0, meas_max = -1e9, min_clear = 1e9;
  bool in_loss = false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double e = s[i].target_m - s[i].position_m;
    const double dt = i + 1 < s.size() ? s[i + 1].t_s - s[i].t_s : 0.0;
    sum2_cycle += e * e * dt;
    wsum_cycle += dt;
    max_cycle = std::max(max_cycle, std::abs(e));
    if (s[i].target_m > options_.event_threshold_m) {
      sum2_event += e * e * dt;
      wsum_event += dt;
      if (std::abs(e) > max_event) {
        max_event = std::abs(e);
        peak = i;
      }
    }
    if (s[i].target_m > target_max) {
      target_max = s[i].target_m;
      i_target_max = i;
    }
    meas_max = std::max(meas_max, s[i].position_m);
    min_clear = std::min(min_clear, s[i].piston_curve_m - s[i].valve_lift_m);
    // Separation of the yoke from the actuator while the valve is off its seat.
    const bool separated = !s[i].yoke_contact && s[i].valve_lift_m > 5e-5;
    if (separated) {
      if (!in_loss) ++out->contact_loss_count;
      out->contact_loss_duration_s += dt;
    }
    in_loss = separated;
  }
  out->max_abs_tracking_error_cycle_m = max_cycle;
  out->rms_tracking_error_cycle_m = wsum_cycle > 0 ? std::sqrt(sum2_cycle / wsum_cycle) : 0.0;
  out->max_lift_m = meas_max;
  out->target_max_lift_m = target_max;
  out->min_piston_clearance_m = min_clear;
  if (max_event >= 0.0) {
    out->max_abs_tracking_error_m = max_event;
    out->rms_tracking_error_m = wsum_event > 0 ? std::sqrt(sum2_event / wsum_event) : 0.0;
    out->peak_error_time_s = s[peak].t_s - start_time_s;
    out->peak_error_crank_deg = WrapCrankAngleDeg(s[peak].theta_deg);
    out->peak_error_target_m = s[peak].target_m;
    out->peak_error_signed_m = s[peak].target_m - s[peak].position_m;
    out->peak_error_flow_limited = s[peak].flow_limited;
    const double hi = options_.duration_high_fraction * target_max;
    if (peak < i_target_max && s[peak].target_m < hi) {
      out->peak_error_phase = "opening";
    } else if (s[peak].target_m >= hi || peak == i_target_max) {
      out->peak_error_phase = "dwell";
    } else {
      out->peak_error_phase = "closing";
    }
  }
  if (target_max <= options_.event_threshold_m) {
    samples_.clear();
    return;
  }

  auto pos = &CycleSample::position_m;
  auto tgt = &CycleSample::target_m;
  const std::size_t n = s.size();
  // Target plateau end: last sample at the target's max (the closing flank starts after it).
  std::size_t i_target_plateau_end = i_target_max;
  while (i_target_plateau_end + 1 < n &&
         s[i_target_plateau_end + 1].target_m >= target_max * (1.0 - 1e-12)) {
    ++i_target_plateau_end;
  }

  // Timing at 10 %.
  const double lvl10 = options_.timing_fraction * target_max;
  const double t_open = CrossingTime(s, pos, lvl10, true, 0, n);
  const double t_open_target = CrossingTime(s, tgt, lvl10, true, 0, n);
  const double t_close = LastCrossingTime(s, pos, lvl10, false, 0, n, nullptr);
  const double t_close_target = LastCrossingTime(s, tgt, lvl10, false, 0, n, nullptr);
  out->opening_time_s = t_open - start_time_s;
  out->closing_time_s = t_close - start_time_s;
  if (!std::isnan(t_open)) out->opening_time_deg = WrapCrankAngleDeg(ThetaAt(s, t_open));
  if (!std::isnan(t_close)) out->closing_time_deg = WrapCrankAngleDeg(ThetaAt(s, t_close));
  out->opening_timing_error_deg = ThetaAt(s, t_open) - ThetaAt(s, t_open_target);
  out->closing_timing_error_deg = ThetaAt(s, t_close) - ThetaAt(s, t_close_target);
  if (std::isnan(t_open)) out->opening_timing_error_deg = CycleMetrics::kNaN;
  if (std::isnan(t_close)) out->closing_timing_error_deg = CycleMetrics::kNaN;

  // Durations: rising 2 % -> 98 %, falling 98 % -> 2 % (measured and target).
  const double lo = options_.duration_low_fraction * target_max;
  const double hi = options_.duration_high_fraction * target_max;
  auto durations = [&](double CycleSample::*f, double* open_d, double* close_d) {
    std::size_t i_lo = 0, i_hi = 0, i_lo_fall = 0;
    const double t_lo = CrossingTime(s, f, lo, true, 0, n, &i_lo);
    const double t_hi = std::isnan(t_lo) ? t_lo : CrossingTime(s, f, hi, true, i_lo, n, &i_hi);
    *open_d = t_hi - t_lo;
    // Falling: the last 2 % crossing, and the last 98 % crossing before it.
    const double t_lo_fall = LastCrossingTime(s, f, lo, false, 0, n, &i_lo_fall);
    if (std::isnan(t_lo_fall) || std::isnan(t_hi)) {
      *close_d = CycleMetrics::kNaN;
      return;
    }
    const double t_hi_fall = LastCrossingTime(s, f, hi, false, i_hi, i_lo_fall + 1, nullptr);
    *close_d = t_lo_fall - t_hi_fall;
  };
  durations(pos, &out->opening_duration_s, &out->closing_duration_s);
  durations(tgt, &out->target_opening_duration_s, &out->target_closing_duration_s);

  // Seating: first seat impact after the valve has lifted; velocity at y_v = 0.
  bool lifted = false;
  for (std::size_t i = 1; i < n; ++i) {
    if (s[i].valve_lift_m > lo) lifted = true;
    if (lifted && !s[i - 1].valve_seated && s[i].valve_seated) {
      ++out->seat_impacts;
      if (out->seat_impacts == 1) out->seating_velocity_m_s = ImpactSpeed(s, i);
    }
  }
  samples_.clear();
}

}  // namespace digihyd
