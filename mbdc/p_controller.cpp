#include "mbdc/p_controller.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/config.h"
#include "mbdc/direction.h"

namespace digihyd {

void ValidatePControllerParams(const PControllerParams& p) {
  if (!(p.kp_open_per_m > 0.0) || !std::isfinite(p.kp_open_per_m)) {
    throw InputError("P controller: kp_open must be a finite value > 0 per metre, got " +
                     std::to_string(p.kp_open_per_m));
  }
  if (!(p.close_factor > 0.0) || !std::isfinite(p.close_factor)) {
    throw InputError("P controller: close_factor must be a finite value > 0, got " +
                     std::to_string(p.close_factor));
  }
}

PController::PController(const PControllerParams& params) : params_(params) {
  ValidatePControllerParams(params_);
}

double PController::Gain(ProfilePhase phase) const {
  return ReferenceFalling(phase) ? params_.kp_open_per_m * params_.close_factor
                                 : params_.kp_open_per_m;
}

void PController::Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) {
  const double u = Gain(ref.phase) * (ref.position_m - m.position_m);
  out->spool_demand = std::clamp(u, -1.0, 1.0);
  out->supply_code = 0;
  out->tank_code = 0;
}

}  // namespace digihyd
