#include "mbdc/pressure_damping.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/config.h"

namespace digihyd {

void ValidatePressureDampingParams(const PressureDampingParams& p) {
  if (!std::isfinite(p.gain_m_s_per_pa) || p.gain_m_s_per_pa < 0.0) {
    throw InputError("pressure damping: gain must be a finite value >= 0, got " +
                     std::to_string(p.gain_m_s_per_pa));
  }
  if (!std::isfinite(p.time_constant_s) || p.time_constant_s <= 0.0) {
    throw InputError("pressure damping: time constant must be a finite value > 0 s, got " +
                     std::to_string(p.time_constant_s));
  }
}

PressureDamping::PressureDamping(const PressureDampingParams& p) : params_(p) {
  ValidatePressureDampingParams(p);
}

double PressureDamping::Update(double time_s, double p_a_pa) {
  if (!initialized_) {
    initialized_ = true;
    last_time_s_ = time_s;
    p_lp_ = p_a_pa;
    return 0.0;
  }
  const double dt = std::max(0.0, time_s - last_time_s_);
  last_time_s_ = time_s;
  p_lp_ += std::min(1.0, dt / params_.time_constant_s) * (p_a_pa - p_lp_);
  return params_.gain_m_s_per_pa * (p_a_pa - p_lp_);
}

}  // namespace digihyd
