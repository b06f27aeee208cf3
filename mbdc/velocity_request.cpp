#include "mbdc/velocity_request.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/config.h"
#include "mbdc/direction.h"

namespace digihyd {
namespace {

[[noreturn]] void Bad(const std::string& what) { throw InputError("adaptive gain table: " + what); }

// Index i of the interval [x_i, x_{i+1}] holding x (clamped) and the weight of x_{i+1}.
void Bracket(const std::vector<double>& xs, double x, std::size_t* i, double* f) {
  const std::size_t n = xs.size();
  if (n == 1 || x <= xs.front()) {
    *i = 0;
    *f = 0.0;
    return;
  }
  if (x >= xs.back()) {
    *i = n - 2;
    *f = 1.0;
    return;
  }
  std::size_t k = 0;
  while (k + 2 < n && x > xs[k + 1]) ++k;
  *i = k;
  *f = (x - xs[k]) / (xs[k + 1] - xs[k]);
}

ModelBasedGains Lerp(const ModelBasedGains& a, const ModelBasedGains& b, double f) {
  auto l = [f](double x, double y) { return x + f * (y - x); };
  return {l(a.kp_open_per_s, b.kp_open_per_s), l(a.kp_close_per_s, b.kp_close_per_s),
          l(a.kff_open, b.kff_open), l(a.kff_close, b.kff_close),
          l(a.start_velocity_m_s, b.start_velocity_m_s)};
}

}  // namespace

AdaptiveGainTable::AdaptiveGainTable(const std::vector<AdaptiveGainRow>& rows) {
  if (rows.empty()) Bad("needs at least one row");
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const AdaptiveGainRow& row = rows[r];
    const ModelBasedGains& g = row.gains;
    const std::string where = "row " + std::to_string(r + 1) + ": ";
    if (!(row.lift_m > 0.0) || !std::isfinite(row.lift_m)) Bad(where + "lift must be > 0 m");
    if (!(row.rpm > 0.0) || !std::isfinite(row.rpm)) Bad(where + "rpm must be > 0");
    for (double v :
         {g.kp_open_per_s, g.kp_close_per_s, g.kff_open, g.kff_close, g.start_velocity_m_s}) {
      if (!(v >= 0.0) || !std::isfinite(v)) Bad(where + "gains and start velocity must be >= 0");
    }
    if (std::find(lifts_m_.begin(), lifts_m_.end(), row.lift_m) == lifts_m_.end()) {
      lifts_m_.push_back(row.lift_m);
    }
    if (std::find(rpms_.begin(), rpms_.end(), row.rpm) == rpms_.end()) rpms_.push_back(row.rpm);
  }
  std::sort(lifts_m_.begin(), lifts_m_.end());
  std::sort(rpms_.begin(), rpms_.end());
  const std::size_t nl = lifts_m_.size(), nr = rpms_.size();
  grid_.assign(nl * nr, ModelBasedGains{});
  std::vector<bool> seen(nl * nr, false);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::size_t il =
        std::lower_bound(lifts_m_.begin(), lifts_m_.end(), rows[r].lift_m) - lifts_m_.begin();
    const std::size_t ir =
        std::lower_bound(rpms_.begin(), rpms_.end(), rows[r].rpm) - rpms_.begin();
    if (seen[il * nr + ir]) {
      Bad("row " + std::to_string(r + 1) + " repeats lift " + std::to_string(rows[r].lift_m) +
          " m at " + std::to_string(rows[r].rpm) + " rpm");
    }
    seen[il * nr + ir] = true;
    grid_[il * nr + ir] = rows[r].gains;
  }
  for (std::size_t il = 0; il < nl; ++il) {
    for (std::size_t ir = 0; ir < nr; ++ir) {
      if (!seen[il * nr + ir]) {
        Bad("rows must form a complete lift x rpm grid; missing lift " +
            std::to_string(lifts_m_[il]) + " m at " + std::to_string(rpms_[ir]) + " rpm");
      }
    }
  }
}

std::vector<AdaptiveGainRow> AdaptiveGainTable::DefaultRows() {
  // controllers.md §5: lift, rpm, Kp open, Kp close, Kff open, Kff close, start velocity.
  return {
      {0.017, 820, {130, 95, 0.86, 1.2, 1.2}},  {0.0125, 820, {135, 95, 0.86, 1.15, 0.9}},
      {0.0085, 820, {125, 95, 0.86, 1.1, 0.7}}, {0.017, 400, {130, 95, 0.86, 1.1, 0.4}},
      {0.0125, 400, {135, 95, 0.86, 1.0, 0.4}}, {0.0085, 400, {125, 95, 0.86, 1.0, 0.36}},
  };
}

AdaptiveGainTable AdaptiveGainTable::Default() { return AdaptiveGainTable(DefaultRows()); }

void AdaptiveGainTable::Lookup(double lift_m, double rpm, ModelBasedGains* out) const {
  std::size_t il, ir;
  double fl, fr;
  Bracket(lifts_m_, lift_m, &il, &fl);
  Bracket(rpms_, rpm, &ir, &fr);
  const std::size_t nr = rpms_.size();
  const std::size_t il1 = lifts_m_.size() > 1 ? il + 1 : il;
  const std::size_t ir1 = nr > 1 ? ir + 1 : ir;
  const ModelBasedGains lo = Lerp(grid_[il * nr + ir], grid_[il * nr + ir1], fr);
  const ModelBasedGains hi = Lerp(grid_[il1 * nr + ir], grid_[il1 * nr + ir1], fr);
  *out = Lerp(lo, hi, fl);
}

StartBoost::StartBoost(double threshold_lift_m) : threshold_m_(threshold_lift_m) {
  if (!(threshold_lift_m >= 0.0) || !std::isfinite(threshold_lift_m)) {
    throw InputError("start boost: threshold lift must be >= 0 m, got " +
                     std::to_string(threshold_lift_m));
  }
}

void StartBoost::Reset() {
  armed_ = true;
  active_ = false;
}

double StartBoost::Apply(double v_req, double v_start, ProfilePhase phase, double y) {
  switch (phase) {
    case ProfilePhase::kClosed:
    case ProfilePhase::kClosing:
      armed_ = true;
      active_ = false;
      break;
    case ProfilePhase::kOpening:
      // threshold_m_ > 0: a threshold of 0 disables the boost, also when the seated actuator
      // reads a lift slightly below 0 (seat-contact penetration).
      if (armed_ && threshold_m_ > 0.0 && y < threshold_m_) {
        active_ = true;
      } else {
        armed_ = false;
        active_ = false;
      }
      break;
    case ProfilePhase::kDwell:
      armed_ = false;
      active_ = false;
      break;
  }
  return active_ ? std::max(v_req, v_start) : v_req;
}

double VelocityRequest(const ModelBasedGains& g, const ReferenceSample& ref, double y) {
  const bool falling = ReferenceFalling(ref.phase);
  const double kff = falling ? g.kff_close : g.kff_open;
  const double kp = falling ? g.kp_close_per_s : g.kp_open_per_s;
  return kff * ref.velocity_m_s + kp * (ref.position_m - y);
}

}  // namespace digihyd
