#pragma once
// Reference generation (controllers.md §1).
//
// The target is the lift profile itself, y_t(theta). The reference fed to the controller is
// the profile advanced by t_adv to compensate the loop's delay, with one advance for the
// opening flank and one for the closing flank:
//
//   y_ref(theta) = (1 - w(theta)) * y(theta + a_open) + w(theta) * y(theta + a_close),
//   a_dir = t_adv_dir * 6 * rpm   [deg]
//
// w = 0 on the first half of the event (closed period -> rise -> first part of the dwell) and
// w = 1 on the second half (rest of the dwell -> fall -> first part of the closed period). It
// moves between 0 and 1 with the 3-4-5 polynomial over the windows in which *both* advanced
// samples are on the dwell plateau (resp. both in the closed period), so y_ref equals the
// advanced profile exactly on each flank and stays C2-continuous in theta. If a dwell or
// closed period is too short for both advances, the window is centred there with a minimum
// width (the reference then is a blend of the two, still continuous).
//
// Velocity and acceleration are analytic (chain rule through w and the profile's own
// derivatives): v = dy_ref/dtheta * 6 rpm, a = d2y_ref/dtheta2 * (6 rpm)^2. Never numerically
// differentiated.

#include "core/crank_angle.h"
#include "core/lift_profile.h"
#include "mbdc/controller.h"

namespace digihyd {

struct ReferenceAdvance {
  double open_s = 0.0;   // advance of the opening flank [s]
  double close_s = 0.0;  // advance of the closing flank [s]
};

class ReferenceGenerator {
 public:
  // Copies the profile. Throws InputError for a non-finite advance.
  explicit ReferenceGenerator(LiftProfile profile, ReferenceAdvance advance = {});

  const LiftProfile& profile() const { return profile_; }
  const ReferenceAdvance& advance() const { return advance_; }
  // Change the advances (e.g. once per cycle from DelayCompensation). Call it while the
  // reference is in its closed period (the blend windows move with the advances). Throws
  // InputError for a non-finite value.
  void SetAdvance(const ReferenceAdvance& advance);

  // Reference at crank angle theta (any value; wrapped) and engine speed rpm (> 0).
  void Sample(double theta_deg, double rpm, ReferenceSample* out) const;
  // Same at time t of a constant-speed crank clock.
  void SampleAtTime(double t_s, const CrankClock& clock, ReferenceSample* out) const;
  // The tracking target alone at time t (SampleAtTime's target_m: the lift profile at the
  // clock's angle, without the advanced reference, its derivatives and the blend).
  double TargetAtTime(double t_s, const CrankClock& clock) const {
    return profile_.Sample(AngleAtTime(t_s, clock)).lift_m;
  }

  // Blend weight w(theta) of the closing advance and its derivatives per degree (exposed for
  // tests and traces).
  void BlendWeight(double theta_deg, double rpm, double* w, double* dw_ddeg,
                   double* d2w_ddeg2) const;

 private:
  static double AngleAtTime(double t_s, const CrankClock& clock) {
    return clock.theta0_deg + CrankRateDegPerS(clock.rpm) * t_s;
  }

  LiftProfile profile_;
  ReferenceAdvance advance_;
  // Event angles made increasing from open_start (unwrapped, degrees).
  double open_start_deg_ = 0.0, open_end_deg_ = 0.0, close_start_deg_ = 0.0, close_end_deg_ = 0.0;
};

}  // namespace digihyd
