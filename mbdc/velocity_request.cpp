#include "mbdc/velocity_request.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/config.h"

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

}  // namespace digihyd
