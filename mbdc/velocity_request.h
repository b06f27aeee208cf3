#pragma once
// Velocity request shared by MBC and MBDC (controllers.md §5, §6):
//
//   v_req = Kff_dir * v_ref + Kp_dir * (y_ref - y)        (+ start boost)
//
// with direction-dependent gains (mbdc/direction.h) taken from the adaptive table
// (mbdc/gain_schedule.h) keyed by the event's lift, the engine speed and the load.
//
// Start boost: from the start of the rise, while the measured lift is still below the
// threshold, the request is at least the table's start velocity (it overcomes the delay the
// cylinder pressure causes). It ends for the event once the lift has passed the threshold or
// the reference has left the rise, and re-arms when the reference falls or is closed.
// Default threshold 0 (off): in closed loop on the w20-exhaust plant (3+3 banks, MBDC, Kff 1,
// dp_evo 2 and 2.8 MPa, 400 and 900 rpm) every threshold tried (0.1, 0.3, 0.5, 1 mm) made the
// rise overshoot, e.g. max error 0.64 mm without and 0.87 .. 1.27 mm with a boost at 900 rpm.

#include <algorithm>
#include <vector>

#include "core/lift_profile.h"
#include "mbdc/controller.h"
#include "mbdc/direction.h"
#include "mbdc/gain_schedule.h"

namespace digihyd {

class StartBoost {
 public:
  explicit StartBoost(double threshold_lift_m);  // threshold >= 0 (0 disables the boost)
  void Reset();
  // Returns max(v_req, start_velocity) while the boost is active, else v_req.
  // (Inline: the controllers' step calls it every period.)
  double Apply(double v_req_m_s, double start_velocity_m_s, ProfilePhase phase,
               double measured_lift_m) {
    // Without branches on the phase (it changes every few steps in the benchmarks' inputs, and
    // a step of bounded time should not depend on predicting it):
    //   closed, closing: armed, not active; opening: active while armed and below a threshold
    //   > 0 (0 disables the boost, also when the seated actuator reads slightly below 0), and
    //   disarmed for the event once not; dwell: disarmed.
    const bool rearm = ReferenceFalling(phase);  // closed or closing
    const bool boost = (phase == ProfilePhase::kOpening) & armed_ & (threshold_m_ > 0.0) &
                       (measured_lift_m < threshold_m_);
    armed_ = rearm | boost;
    active_ = boost;
    return active_ ? std::max(v_req_m_s, start_velocity_m_s) : v_req_m_s;
  }
  bool active() const { return active_; }
  double threshold_lift_m() const { return threshold_m_; }

 private:
  double threshold_m_;
  bool armed_ = true;
  bool active_ = false;
};

// v_req without the boost, gains chosen by the reference's direction.
// (Inline: the controllers' step calls it every period.)
inline double VelocityRequest(const ModelBasedGains& g, const ReferenceSample& ref,
                              double measured_position_m) {
  const bool falling = ReferenceFalling(ref.phase);
  const double kff = falling ? g.kff_close : g.kff_open;
  const double kp = falling ? g.kp_close_per_s : g.kp_open_per_s;
  return kff * ref.velocity_m_s + kp * (ref.position_m - measured_position_m);
}

// VelocityRequest() for the position predicted as y + c * dq (the MBDC's dead-time
// compensation: c = tau / A_A, dq the net flow the issued commands pass), rearranged as
//   v_req = (Kff v_ref + Kp (y_ref - y)) - (Kp c) dq,
// equal up to rounding. dq enters last, through one multiply and one subtract: it waits for the
// orifice square roots and the valve prediction, the step's longest chain, on which the
// division by A_A and three more operations sat before (3+3 step 98 -> 94.5 ns).
inline double PredictedVelocityRequest(const ModelBasedGains& g, const ReferenceSample& ref,
                                       double measured_position_m, double position_per_flow,
                                       double net_flow) {
  const double kp = ReferenceFalling(ref.phase) ? g.kp_close_per_s : g.kp_open_per_s;
  return VelocityRequest(g, ref, measured_position_m) - (kp * position_per_flow) * net_flow;
}

}  // namespace digihyd
