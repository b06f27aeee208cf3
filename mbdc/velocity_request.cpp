#include "mbdc/velocity_request.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/config.h"
#include "mbdc/direction.h"

namespace digihyd {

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
