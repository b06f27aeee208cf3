#include "mbdc/valve_prediction.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace digihyd {
namespace {

// One motion segment: x0 until t0, then linearly to `target` over duration d, then target.
struct Segment {
  double t0, x0, target, d;
  double At(double t) const {
    if (t <= t0) return x0;
    if (d <= 0.0 || t >= t0 + d) return target;
    return x0 + (target - x0) * (t - t0) / d;
  }
  // Integral over [lo, hi] (lo <= hi): exact for the piecewise-linear path.
  double Integral(double lo, double hi) const {
    double sum = 0.0;
    const double t_end = t0 + std::max(d, 0.0);
    // Before the motion starts.
    const double h0 = std::min(hi, t0);
    if (h0 > lo) sum += x0 * (h0 - lo);
    // During the ramp.
    const double l1 = std::max(lo, t0), h1 = std::min(hi, t_end);
    if (h1 > l1) sum += 0.5 * (At(l1) + At(h1)) * (h1 - l1);
    // After it.
    const double l2 = std::max(lo, t_end);
    if (hi > l2) sum += target * (hi - l2);
    return sum;
  }
};

Segment MakeSegment(const OnOffValveParams& p, bool toward_open, double t0, double x0) {
  const double target = toward_open ? 1.0 : 0.0;
  const double transition = toward_open ? p.transition_on_s : p.transition_off_s;
  return {t0, x0, target, transition * std::abs(target - x0)};
}

double SimpsonMean(const OnOffValve& v, const OnOffValveState& s, double a, double b) {
  double sum = 0.0;
  double t0 = a;
  double x0 = v.Opening(t0, s);
  for (int k = 0; k < 8 && t0 < b; ++k) {
    double t1 = std::min(b, v.NextKinkTime(t0, s));
    if (!(t1 > t0)) t1 = b;
    // Composite Simpson with 8 subintervals per kink interval (smooth between kinks).
    constexpr int kSub = 8;
    const double h = (t1 - t0) / kSub;
    double acc = x0;
    double x4 = x0;
    for (int i = 1; i <= kSub; ++i) {
      x4 = v.Opening(i == kSub ? t1 : t0 + i * h, s);
      acc += (i == kSub ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0)) * x4;
    }
    sum += h / 3.0 * acc;
    t0 = t1;
    x0 = x4;
  }
  if (t0 < b) sum += (b - t0) * x0;
  return sum / (b - a);
}

}  // namespace

double MeanOpening(const OnOffValve& valve, const OnOffValveState& s, double a, double b) {
  switch (s.fault) {
    case ValveFault::kStuckClosed:
      return 0.0;
    case ValveFault::kStuckOpen:
      return 1.0;
    case ValveFault::kHealthy:
    case ValveFault::kDegraded:
      break;
  }
  const OnOffValveParams& p = valve.params();
  // At rest (the usual case): no edge pending and the motion in force has ended by a.
  if (!s.pending) {
    const double target = s.motion_toward_open ? 1.0 : 0.0;
    const double transition = s.motion_toward_open ? p.transition_on_s : p.transition_off_s;
    if (a >= s.motion_start_s + transition * std::abs(target - s.motion_start_x)) return target;
  }
  if (p.ramp != ValveRamp::kLinear) return SimpsonMean(valve, s, a, b);
  const Segment first = MakeSegment(p, s.motion_toward_open, s.motion_start_s, s.motion_start_x);
  double integral;
  if (s.pending && s.pending_effective_s < b) {
    // The pending edge takes over at t_p, from where the first motion is then.
    const double tp = s.pending_effective_s;
    const Segment second = MakeSegment(p, s.commanded_open, tp, first.At(tp));
    integral = (a < tp ? first.Integral(a, tp) : 0.0) + second.Integral(std::max(a, tp), b);
  } else {
    integral = first.Integral(a, b);
  }
  return std::clamp(integral / (b - a), 0.0, 1.0);
}

}  // namespace digihyd
