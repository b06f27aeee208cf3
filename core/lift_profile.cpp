#include "core/lift_profile.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/config.h"
#include "core/crank_angle.h"

namespace digihyd {

namespace {

// 3-4-5 polynomial and its derivatives with respect to tau.
struct Ramp {
  double s, ds, dds;
};
Ramp Ramp345(double tau) {
  const double t2 = tau * tau;
  const double one_minus = 1.0 - tau;
  return {t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),    // 10 t^3 - 15 t^4 + 6 t^5
          30.0 * t2 * one_minus * one_minus,            // 30 t^2 (1 - t)^2
          60.0 * tau * one_minus * (1.0 - 2.0 * tau)};  // 60 t (1 - t)(1 - 2t)
}

bool Finite(double v) { return std::isfinite(v); }

// Phase of an event given by its four angles; u is theta - open_start wrapped into [0, 720).
ProfilePhase PhaseOf(double u, double open_len, double dwell_end, double close_end) {
  if (u < open_len) return ProfilePhase::kOpening;
  if (u < dwell_end) return ProfilePhase::kDwell;
  if (u < close_end) return ProfilePhase::kClosing;
  return ProfilePhase::kClosed;
}

}  // namespace

LiftProfile LiftProfile::Polynomial(const PolynomialProfileParams& p) {
  const std::string who = "polynomial lift profile";
  if (!Finite(p.open_start_deg) || !Finite(p.open_end_deg) || !Finite(p.close_start_deg) ||
      !Finite(p.close_end_deg) || !Finite(p.max_lift_m)) {
    throw InputError(who + ": angles and lift must be finite numbers");
  }
  if (!(p.max_lift_m > 0.0)) {
    throw InputError(fmt::format("{}: max lift must be > 0, got {} m", who, p.max_lift_m));
  }
  if (!(p.open_start_deg < p.open_end_deg && p.open_end_deg <= p.close_start_deg &&
        p.close_start_deg < p.close_end_deg)) {
    throw InputError(fmt::format(
        "{}: expected open_start < open_end <= close_start < close_end, got {}, {}, {}, {} deg",
        who, p.open_start_deg, p.open_end_deg, p.close_start_deg, p.close_end_deg));
  }
  if (!(p.close_end_deg - p.open_start_deg < kDegPerCycle)) {
    throw InputError(fmt::format("{}: the event ({} to {} deg) must last less than 720 deg", who,
                                 p.open_start_deg, p.close_end_deg));
  }
  LiftProfile prof;
  prof.is_table_ = false;
  prof.poly_ = p;
  prof.max_lift_m_ = p.max_lift_m;
  prof.open_start_deg_ = p.open_start_deg;
  prof.open_end_deg_ = p.open_end_deg;
  prof.close_start_deg_ = p.close_start_deg;
  prof.close_end_deg_ = p.close_end_deg;
  return prof;
}

LiftProfile LiftProfile::Table(std::vector<double> theta_deg, std::vector<double> lift_m,
                               TableInterpolation interpolation) {
  const std::string who = "lift table";
  if (theta_deg.size() != lift_m.size()) {
    throw InputError(
        fmt::format("{}: {} angles but {} lifts", who, theta_deg.size(), lift_m.size()));
  }
  if (theta_deg.size() < 3) {
    throw InputError(fmt::format("{}: needs at least 3 points, got {}", who, theta_deg.size()));
  }
  for (std::size_t i = 0; i < theta_deg.size(); ++i) {
    if (!Finite(theta_deg[i]) || !Finite(lift_m[i])) {
      throw InputError(fmt::format("{}: point {} is not a finite number", who, i + 1));
    }
    if (lift_m[i] < 0.0) {
      throw InputError(fmt::format("{}: point {} (theta {} deg): lift must be >= 0, got {} m", who,
                                   i + 1, theta_deg[i], lift_m[i]));
    }
    if (i > 0 && !(theta_deg[i] > theta_deg[i - 1])) {
      throw InputError(
          fmt::format("{}: point {}: crank angle must be strictly increasing ({} deg after {} deg)",
                      who, i + 1, theta_deg[i], theta_deg[i - 1]));
    }
  }
  // A closed table (last point = first + 720 deg with the same lift) is accepted: drop the copy.
  const double span = theta_deg.back() - theta_deg.front();
  if (std::abs(span - kDegPerCycle) < 1e-9 &&
      std::abs(lift_m.back() - lift_m.front()) <= 1e-12 + 1e-9 * lift_m.front()) {
    theta_deg.pop_back();
    lift_m.pop_back();
  } else if (!(span < kDegPerCycle)) {
    throw InputError(
        fmt::format("{}: must cover less than 720 deg (it wraps periodically), got {} to {} deg",
                    who, theta_deg.front(), theta_deg.back()));
  }

  LiftProfile prof;
  prof.is_table_ = true;
  prof.interpolation_ = interpolation;
  const std::size_t n = theta_deg.size();
  const auto max_it = std::max_element(lift_m.begin(), lift_m.end());
  prof.max_lift_m_ = *max_it;
  if (!(prof.max_lift_m_ > 0.0)) throw InputError(who + ": the lift is 0 everywhere");

  // Event angles: walk circularly from the peak to the last zero before it and the first zero
  // after it.
  const std::size_t peak = static_cast<std::size_t>(max_it - lift_m.begin());
  auto angle = [&](std::size_t i, long wraps) {
    return theta_deg[i] + kDegPerCycle * static_cast<double>(wraps);
  };
  long wraps_start = 0;
  std::size_t i_start = peak;
  for (std::size_t k = 0; k < n && lift_m[i_start] > 0.0; ++k) {
    if (i_start == 0) {
      i_start = n - 1;
      --wraps_start;
    } else {
      --i_start;
    }
  }
  if (lift_m[i_start] > 0.0) {
    throw InputError(who + ": the lift never returns to 0 (the valve must close once per cycle)");
  }
  long wraps_end = 0;
  std::size_t i_end = peak;
  while (lift_m[i_end] > 0.0) {
    if (++i_end == n) {
      i_end = 0;
      ++wraps_end;
    }
  }
  const double open_start = angle(i_start, wraps_start);
  const double close_end = angle(i_end, wraps_end);
  // Plateau limits at 98 % of the maximum, interpolated linearly between points.
  const double level = 0.98 * prof.max_lift_m_;
  double open_end = angle(peak, 0), close_start = angle(peak, 0);
  {
    std::size_t i = i_start;
    long w = wraps_start;
    while (true) {
      std::size_t j = i + 1;
      long wj = w;
      if (j == n) {
        j = 0;
        ++wj;
      }
      if (lift_m[j] >= level) {
        const double f = (level - lift_m[i]) / (lift_m[j] - lift_m[i]);
        open_end = angle(i, w) + f * (angle(j, wj) - angle(i, w));
        break;
      }
      i = j;
      w = wj;
    }
  }
  {
    std::size_t i = i_end;
    long w = wraps_end;
    while (true) {
      std::size_t j = i;
      long wj = w;
      if (j == 0) {
        j = n - 1;
        --wj;
      } else {
        --j;
      }
      if (lift_m[j] >= level) {
        const double f = (level - lift_m[i]) / (lift_m[j] - lift_m[i]);
        close_start = angle(i, w) + f * (angle(j, wj) - angle(i, w));
        break;
      }
      i = j;
      w = wj;
    }
  }
  // Report the event with open_start inside the table's own 720-deg window.
  const double shift = kDegPerCycle * std::floor((open_start - theta_deg.front()) / kDegPerCycle);
  prof.open_start_deg_ = open_start - shift;
  prof.open_end_deg_ = open_end - shift;
  prof.close_start_deg_ = close_start - shift;
  prof.close_end_deg_ = close_end - shift;

  // Periodic extension: one more point at theta0 + 720.
  theta_deg.push_back(theta_deg.front() + kDegPerCycle);
  lift_m.push_back(lift_m.front());
  const std::size_t m = theta_deg.size();  // n + 1 nodes, n intervals
  std::vector<double> secant(n);
  for (std::size_t k = 0; k < n; ++k) {
    secant[k] = (lift_m[k + 1] - lift_m[k]) / (theta_deg[k + 1] - theta_deg[k]);
  }
  std::vector<double> slope(m, 0.0);
  if (interpolation == TableInterpolation::kMonotoneCubic) {
    // Fritsch-Carlson (1980), periodic: node k sits between intervals k-1 and k.
    for (std::size_t k = 0; k < n; ++k) {
      const double d_prev = secant[(k + n - 1) % n];
      const double d_next = secant[k];
      slope[k] = (d_prev * d_next <= 0.0) ? 0.0 : 0.5 * (d_prev + d_next);
    }
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t k1 = (k + 1) % n;
      if (secant[k] == 0.0) {
        slope[k] = 0.0;
        slope[k1] = 0.0;
        continue;
      }
      const double a = slope[k] / secant[k];
      const double b = slope[k1] / secant[k];
      const double r2 = a * a + b * b;
      if (r2 > 9.0) {
        const double t = 3.0 / std::sqrt(r2);
        slope[k] = t * a * secant[k];
        slope[k1] = t * b * secant[k];
      }
    }
    slope[n] = slope[0];
  } else {
    for (std::size_t k = 0; k < n; ++k) slope[k] = secant[k];  // per-interval slope
    slope[n] = secant[0];
  }
  prof.theta_deg_ = std::move(theta_deg);
  prof.lift_m_ = std::move(lift_m);
  prof.slope_ = std::move(slope);
  return prof;
}

ProfileSample LiftProfile::Sample(double theta_deg) const {
  ProfileSample out;
  const double u = WrapCrankAngleDeg(WrapCrankAngleDeg(theta_deg) - open_start_deg_);
  out.phase = PhaseOf(u, open_end_deg_ - open_start_deg_, close_start_deg_ - open_start_deg_,
                      close_end_deg_ - open_start_deg_);
  if (!is_table_) {
    const PolynomialProfileParams& p = poly_;
    const double h = p.max_lift_m;
    switch (out.phase) {
      case ProfilePhase::kClosed:
        break;
      case ProfilePhase::kDwell:
        out.lift_m = h;
        break;
      case ProfilePhase::kOpening: {
        const double d = p.open_end_deg - p.open_start_deg;
        const Ramp r = Ramp345(u / d);
        out.lift_m = h * r.s;
        out.rate_m_per_deg = h * r.ds / d;
        out.accel_m_per_deg2 = h * r.dds / (d * d);
        break;
      }
      case ProfilePhase::kClosing: {
        const double d = p.close_end_deg - p.close_start_deg;
        const double tau = (u - (p.close_start_deg - p.open_start_deg)) / d;
        const Ramp r = Ramp345(tau);
        out.lift_m = h * (1.0 - r.s);
        out.rate_m_per_deg = -h * r.ds / d;
        out.accel_m_per_deg2 = -h * r.dds / (d * d);
        break;
      }
    }
    return out;
  }

  // Table: wrap into [theta0, theta0 + 720) and find the interval.
  const double t0 = theta_deg_.front();
  const double x = t0 + WrapCrankAngleDeg(theta_deg - t0);
  const auto it = std::upper_bound(theta_deg_.begin(), theta_deg_.end(), x);
  std::size_t k = static_cast<std::size_t>(it - theta_deg_.begin());
  k = (k == 0) ? 0 : std::min(k - 1, theta_deg_.size() - 2);
  const double h = theta_deg_[k + 1] - theta_deg_[k];
  const double y0 = lift_m_[k], y1 = lift_m_[k + 1];
  if (interpolation_ == TableInterpolation::kLinear) {
    const double f = (x - theta_deg_[k]) / h;
    out.lift_m = y0 + f * (y1 - y0);
    out.rate_m_per_deg = (y1 - y0) / h;
    out.accel_m_per_deg2 = 0.0;
  } else {
    // Cubic Hermite with tangents m0, m1.
    const double m0 = slope_[k], m1 = slope_[k + 1];
    const double t = (x - theta_deg_[k]) / h;
    const double t2 = t * t, t3 = t2 * t;
    const double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + t, h01 = -2 * t3 + 3 * t2,
                 h11 = t3 - t2;
    const double d00 = 6 * t2 - 6 * t, d10 = 3 * t2 - 4 * t + 1, d01 = -6 * t2 + 6 * t,
                 d11 = 3 * t2 - 2 * t;
    const double e00 = 12 * t - 6, e10 = 6 * t - 4, e01 = -12 * t + 6, e11 = 6 * t - 2;
    out.lift_m = h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1;
    out.rate_m_per_deg = (d00 * y0 + d10 * h * m0 + d01 * y1 + d11 * h * m1) / h;
    out.accel_m_per_deg2 = (e00 * y0 + e10 * h * m0 + e01 * y1 + e11 * h * m1) / (h * h);
  }
  if (out.lift_m < 0.0) out.lift_m = 0.0;  // rounding only: the interpolants stay in [y0, y1]
  return out;
}

}  // namespace digihyd
