#pragma once
// Valve lift profiles over crank angle (ehva-model.md §9).
//
// Polynomial: each ramp uses the 3-4-5 polynomial s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, so
// lift, velocity and acceleration are continuous and zero at the ramp ends.
// Table: crank angle against lift (engine lift tables: 360 points at 2 deg CA), interpolated
// linearly or with a monotone cubic (Fritsch-Carlson); periodic over 720 deg.
//
// Derivatives are analytic (polynomial) or from the interpolant (table), never differentiated
// online from measurements. Rates are per degree; multiply by 6*rpm for per second.
// Ramp of duration D and height h: lift = h s(tau), rate = h s'(tau) / D, accel = h s''(tau) / D^2,
// tau = (theta - start) / D; the peak rate is 1.875 h / D (17 mm over 80 deg: 0.398 mm/deg =
// 2.15 m/s at 900 rpm), the peak acceleration 5.774 h / D^2 (447 m/s^2 at 900 rpm).
// Event angles may run past 720 (close_end 370, or an event through 0: 650..910); the phase is
// found from theta - open_start wrapped into [0, 720). A table's phase uses the event angles
// found from its points. Linear tables report the chord slope as rate and 0 as acceleration.
// Monotone cubic tables never leave [min, max] of the two neighbouring points (no overshoot).

#include <string>
#include <vector>

namespace digihyd {

struct PolynomialProfileParams {
  double open_start_deg = 110.0;
  double open_end_deg = 190.0;
  double close_start_deg = 290.0;
  double close_end_deg = 370.0;
  double max_lift_m = 0.017;
};

enum class TableInterpolation { kLinear, kMonotoneCubic };

// Which part of the event a crank angle falls in.
enum class ProfilePhase { kClosed, kOpening, kDwell, kClosing };

struct ProfileSample {
  double lift_m = 0.0;
  double rate_m_per_deg = 0.0;
  double accel_m_per_deg2 = 0.0;
  ProfilePhase phase = ProfilePhase::kClosed;
};

class LiftProfile {
 public:
  static LiftProfile Polynomial(const PolynomialProfileParams& p);  // throws InputError if bad
  // theta must be strictly increasing, cover less than 720 deg; lift >= 0.
  static LiftProfile Table(std::vector<double> theta_deg, std::vector<double> lift_m,
                           TableInterpolation interpolation);

  // theta is wrapped into [0, 720) first.
  ProfileSample Sample(double theta_deg) const;
  double LiftM(double theta_deg) const { return Sample(theta_deg).lift_m; }
  double MaxLiftM() const { return max_lift_m_; }
  // Angles of the event (for a table: first/last angle above 0 and the plateau limits at
  // 98 % of max lift).
  double OpenStartDeg() const { return open_start_deg_; }
  double OpenEndDeg() const { return open_end_deg_; }
  double CloseStartDeg() const { return close_start_deg_; }
  double CloseEndDeg() const { return close_end_deg_; }

 private:
  LiftProfile() = default;
  bool is_table_ = false;
  PolynomialProfileParams poly_{};
  TableInterpolation interpolation_ = TableInterpolation::kLinear;
  std::vector<double> theta_deg_, lift_m_, slope_;  // slope_: cubic Hermite tangents
  double max_lift_m_ = 0.0;
  double open_start_deg_ = 0.0, open_end_deg_ = 0.0, close_start_deg_ = 0.0, close_end_deg_ = 0.0;
};

}  // namespace digihyd
