#include "mbdc/ilc.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "core/config.h"
#include "core/units.h"
#include "mbdc/ilc_store.h"

namespace digihyd {

void ValidateIlcParams(const IlcParams& p) {
  auto fail = [](const char* field, const std::string& what) {
    throw InputError(fmt::format("ILC parameter {}: {}", field, what));
  };
  const double n = 720.0 / p.grid_deg;
  if (!(p.grid_deg > 0.0) || std::abs(n - std::round(n)) > 1e-9 || n < 8) {
    fail("grid_deg", "a spacing that divides 720 deg into at least 8 points");
  }
  if (!(p.gain > 0.0) || !std::isfinite(p.gain)) fail("gain", "a learning gain > 0");
  if (p.lead_points < 0 || p.lead_points >= n / 4) fail("lead_points", "0 .. a quarter cycle");
  if (!(p.q_filter_cutoff_harmonic >= 0.0)) fail("q_filter_cutoff_harmonic", "0 (off) or > 0");
  if (!(p.tolerance_m >= 0.0)) fail("tolerance_mm", ">= 0");
  if (!(p.monitor_margin > 0.0)) fail("monitor_margin", "a fraction > 0");
  if (p.grow_cycles < 1) fail("grow_cycles", ">= 1");
  if (!(p.reset_gain_factor > 0.0 && p.reset_gain_factor <= 1.0)) {
    fail("reset_gain_factor", "a factor in (0, 1]");
  }
  if (!(p.max_correction_m > 0.0)) fail("max_correction_mm", "> 0");
  if (!(p.event_threshold_m >= 0.0)) fail("event_threshold_mm", ">= 0");
}

IlcController::IlcController(const IlcParams& params, const IlcPoint& point,
                             std::unique_ptr<Controller> inner,
                             std::vector<double> initial_correction)
    : params_(params), point_(point), inner_(std::move(inner)) {
  ValidateIlcParams(params_);
  n_ = static_cast<int>(std::round(720.0 / params_.grid_deg));
  if (initial_correction.empty()) initial_correction.assign(n_, 0.0);
  if (static_cast<int>(initial_correction.size()) != n_) {
    throw InputError(fmt::format("ILC initial correction of {} points: expected {}",
                                 initial_correction.size(), n_));
  }
  initial_ = std::move(initial_correction);
  delta_ = initial_;
  error_.assign(n_, 0.0);
  last_error_.assign(n_, 0.0);
  target_.assign(n_, 0.0);
  seen_.assign(n_, 0);
  update_.assign(n_, 0.0);
  segment_of_.assign(n_, 0);
  const double lift = point_.open_end_deg - point_.open_start_deg;
  const double dwell = point_.close_start_deg - point_.open_start_deg;
  const double close = point_.close_end_deg - point_.open_start_deg;
  for (int k = 0; k < n_; ++k) {
    if (!params_.segments) continue;  // one segment
    // By the angle of the error that drives point k's update.
    const double phi = std::fmod(
        std::fmod((k + params_.lead_points) * params_.grid_deg - point_.open_start_deg, 720.0) +
            720.0,
        720.0);
    segment_of_[k] = phi < lift ? 0 : phi < dwell ? 1 : phi < close ? 2 : 3;
  }
  Reset();
}

void IlcController::Reset() {
  delta_ = initial_;  // same size: no allocation
  std::fill(seen_.begin(), seen_.end(), 0);
  for (Segment& s : seg_) s = Segment{params_.gain};
  has_prev_ = false;
  has_last_error_ = false;
  last_sum_total_ = 0.0;
  updates_ = resets_ = 0;
  inner_->Reset();
}

int IlcController::SegmentOf(int k) const { return segment_of_[k]; }

void IlcController::CorrectionAt(double theta_deg, double* d, double* dd_ddeg,
                                 double* d2d_ddeg2) const {
  const double g = params_.grid_deg;
  double x = std::fmod(theta_deg, 720.0);
  if (x < 0.0) x += 720.0;
  const double pos = x / g;
  int i = static_cast<int>(pos);
  if (i >= n_) i = n_ - 1;
  const double u = pos - i;
  auto at = [this](int j) { return delta_[((j % n_) + n_) % n_]; };
  const double p0 = at(i - 1), p1 = at(i), p2 = at(i + 1), p3 = at(i + 2);
  // Catmull-Rom: C1 through the grid values.
  const double c1 = -p0 + p2, c2 = 2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3;
  const double c3 = -p0 + 3.0 * p1 - 3.0 * p2 + p3;
  *d = 0.5 * (2.0 * p1 + u * (c1 + u * (c2 + u * c3)));
  *dd_ddeg = 0.5 * (c1 + u * (2.0 * c2 + 3.0 * u * c3)) / g;
  *d2d_ddeg2 = 0.5 * (2.0 * c2 + 6.0 * u * c3) / (g * g);
}

void IlcController::Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) {
  double theta = std::fmod(m.crank_deg, 720.0);
  if (theta < 0.0) theta += 720.0;
  const double e = ref.target_m - m.position_m;
  const double g = params_.grid_deg;
  if (!has_prev_) {
    const double j = std::round(theta / g);
    if (std::abs(theta - j * g) < 1e-9) {
      const int k = static_cast<int>(j) % n_;
      error_[k] = e;
      target_[k] = ref.target_m;
      seen_[k] = 1;
    }
  } else {
    double th0 = prev_theta_, th1 = theta;
    if (th1 < th0) th0 -= 720.0;  // wrapped into the next cycle
    const double span = th1 - th0;
    if (span > 0.0 && span < 360.0) {
      for (double j = std::floor(th0 / g) + 1.0; j * g <= th1 + 1e-12; j += 1.0) {
        const double f = (j * g - th0) / span;
        const int k = ((static_cast<int>(j) % n_) + n_) % n_;
        error_[k] = prev_error_ + f * (e - prev_error_);
        target_[k] = prev_target_ + f * (ref.target_m - prev_target_);
        seen_[k] = 1;
      }
    }
  }
  has_prev_ = true;
  prev_theta_ = theta;
  prev_error_ = e;
  prev_target_ = ref.target_m;

  double d = 0.0, dd = 0.0, d2d = 0.0;
  CorrectionAt(theta, &d, &dd, &d2d);
  const double rate = 6.0 * m.rpm;  // deg/s
  ReferenceSample r = ref;
  r.position_m += d;
  if (params_.correct_derivatives) {
    r.velocity_m_s += dd * rate;
    r.accel_m_s2 += d2d * rate * rate;
  }
  inner_->Step(m, r, out);
}

void IlcController::FollowCommand(const Measurements& m, const ReferenceSample& ref,
                                  const ValveCommand& applied) {
  inner_->FollowCommand(m, ref, applied);
}

void IlcController::SaveToStore(const std::string& path) const {
  IlcStore store(params_.grid_deg);
  if (std::filesystem::exists(path)) store.Load(path);
  store.Put(point_.max_lift_m, point_.rpm, delta_);
  store.Save(path);
}

void IlcController::QFilter(std::vector<double>* u) const {
  if (!(params_.q_filter_cutoff_harmonic > 0.0)) return;
  // First order forward, then backward (zero phase); one warm-up lap each way (periodic).
  const double a = 1.0 - std::exp(-2.0 * units::kPi * params_.q_filter_cutoff_harmonic / n_);
  std::vector<double>& v = *u;
  double y = 0.0;
  for (int lap = 0; lap < 2; ++lap) {
    for (int k = 0; k < n_; ++k) {
      y += a * (v[k] - y);
      if (lap == 1) v[k] = y;
    }
  }
  for (int lap = 0; lap < 2; ++lap) {
    for (int k = n_ - 1; k >= 0; --k) {
      y += a * (v[k] - y);
      if (lap == 1) v[k] = y;
    }
  }
}

CycleEndNote IlcController::EndCycle(bool advance_moved) {
  CycleEndNote note;
  int seen = 0;
  for (unsigned char s : seen_) seen += s;
  if (seen < n_) {  // a partial cycle (the run started mid-cycle): nothing to learn from
    std::fill(seen_.begin(), seen_.end(), 0);
    has_last_error_ = false;
    return note;
  }
  const int m = params_.lead_points;
  const double thr = params_.event_threshold_m;
  std::array<double, kSegments> sum{};
  std::array<int, kSegments> count{};
  auto learned = [&](int k) { return target_[k] > thr || target_[(k + m) % n_] > thr; };
  for (int k = 0; k < n_; ++k) {
    if (!learned(k)) continue;
    sum[SegmentOf(k)] += std::abs(error_[(k + m) % n_]);
    ++count[SegmentOf(k)];
  }
  last_sum_total_ = 0.0;
  for (double s : sum) last_sum_total_ += s;

  auto rank = [](std::string_view kind) {
    return kind == "ilc_reset" ? 3 : kind == "ilc_stopped" ? 2 : kind == "ilc_resumed" ? 1 : 0;
  };
  auto report = [&](std::string_view kind, int s) {
    if (rank(kind) > rank(note.kind)) note = {kind, sum[s], s};
  };
  if (params_.supervision) {
    for (int s = 0; s < kSegments; ++s) {
      if (count[s] == 0) continue;
      Segment& g = seg_[s];
      const double level = (1.0 + params_.monitor_margin) * g.min_sum;
      const bool above = g.has_min && sum[s] > level;
      g.grow = (g.has_min && sum[s] > g.last_sum && above) ? g.grow + 1 : 0;
      if (!g.has_min || sum[s] < g.min_sum) {
        g.min_sum = sum[s];
        g.has_min = true;
      }
      if (above && g.grow >= params_.grow_cycles) {
        for (int k = 0; k < n_; ++k) {
          if (SegmentOf(k) == s) delta_[k] = initial_[k];
        }
        g.gain *= params_.reset_gain_factor;
        g.has_min = false;
        g.stopped = false;
        g.grow = 0;
        ++resets_;
        report("ilc_reset", s);
      } else if (above && !g.stopped) {
        g.stopped = true;
        report("ilc_stopped", s);
      } else if (!above && g.stopped) {
        g.stopped = false;
        report("ilc_resumed", s);
      }
      g.last_sum = sum[s];
    }
  }
  // The error learned from: this cycle's, or the part of it the last cycle repeated.
  auto learn_error = [&](int j) {
    const double e = error_[j];
    if (!params_.repeatable_only) return e;
    if (!has_last_error_) return 0.0;
    const double p = last_error_[j];
    if ((e > 0.0) != (p > 0.0) || e == 0.0 || p == 0.0) return 0.0;
    return e > 0.0 ? std::min(e, p) : std::max(e, p);
  };
  if (!advance_moved) {
    for (int k = 0; k < n_; ++k) {
      const double e = learn_error((k + m) % n_);
      const Segment& g = seg_[SegmentOf(k)];
      update_[k] = learned(k) && !g.stopped && std::abs(e) > params_.tolerance_m ? g.gain * e : 0.0;
    }
    QFilter(&update_);
    const double lim = params_.max_correction_m;
    for (int k = 0; k < n_; ++k) {
      // The filter's tails stay out of the closed phase.
      if (learned(k)) delta_[k] = std::clamp(delta_[k] + update_[k], -lim, lim);
    }
    ++updates_;
  }
  // Kept for the repeatable mode (a cycle that moved the advance is still a measured cycle).
  std::copy(error_.begin(), error_.end(), last_error_.begin());
  has_last_error_ = true;
  std::fill(seen_.begin(), seen_.end(), 0);
  return note;
}

}  // namespace digihyd
