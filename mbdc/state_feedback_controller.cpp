#include "mbdc/state_feedback_controller.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/config.h"
#include "core/units.h"

namespace digihyd {

void ValidateStateFeedbackParams(const StateFeedbackParams& p) {
  auto fail = [](const char* field, const char* what) {
    throw InputError(fmt::format("state feedback parameter {}: expected {}", field, what));
  };
  auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!(p.period_s > 0.0)) fail("period_s", "a period > 0");
  if (!(p.kp_open_per_m > 0.0) || !std::isfinite(p.kp_open_per_m)) fail("kp_open_per_m", "> 0");
  if (!(p.kp_close_per_m > 0.0) || !std::isfinite(p.kp_close_per_m)) {
    fail("kp_close_per_m", "> 0");
  }
  for (double v :
       {p.kv_open_s_per_m, p.kv_close_s_per_m, p.ka_open_s2_per_m, p.ka_close_s2_per_m}) {
    if (!finite_nonneg(v)) fail("kv/ka", "finite gains >= 0");
  }
  if (!(p.section_upper_m[0] > 0.0 && p.section_upper_m[1] > p.section_upper_m[0])) {
    fail("sections_mm", "two increasing section bounds > 0");
  }
  for (int s = 0; s < StateFeedbackParams::kSections; ++s) {
    if (!finite_nonneg(p.ref_kv_s_per_m[s]) || !finite_nonneg(p.ref_ka_s2_per_m[s])) {
      fail("ref_kv_s_per_m / ref_ka_s2_per_m", "finite feedforward gains >= 0");
    }
  }
  if (!(p.estimator_bandwidth_hz > 0.0) || !std::isfinite(p.estimator_bandwidth_hz)) {
    fail("estimator_bandwidth_hz", "a bandwidth > 0");
  }
}

StateFeedbackController::StateFeedbackController(const StateFeedbackParams& params)
    : params_(params) {
  ValidateStateFeedbackParams(params_);
  const double theta =
      std::exp(-2.0 * units::kPi * params_.estimator_bandwidth_hz * params_.period_s);
  alpha_ = 1.0 - theta * theta * theta;
  beta_ = 1.5 * (1.0 - theta) * (1.0 - theta) * (1.0 + theta);
  gamma_ = 0.5 * (1.0 - theta) * (1.0 - theta) * (1.0 - theta);
}

void StateFeedbackController::Reset() {
  started_ = false;
  y_ = v_ = a_ = 0.0;
}

int StateFeedbackController::SectionOf(double reference_m) const {
  if (reference_m < params_.section_upper_m[0]) return 0;
  if (reference_m < params_.section_upper_m[1]) return 1;
  return 2;
}

void StateFeedbackController::Estimate(double measured_m) {
  if (!started_) {
    started_ = true;
    y_ = measured_m;
    v_ = a_ = 0.0;
    return;
  }
  const double t = params_.period_s;
  const double y_pred = y_ + v_ * t + 0.5 * a_ * t * t;
  const double v_pred = v_ + a_ * t;
  const double r = measured_m - y_pred;
  y_ = y_pred + alpha_ * r;
  v_ = v_pred + beta_ * r / t;
  a_ = a_ + 2.0 * gamma_ * r / (t * t);
}

void StateFeedbackController::Step(const Measurements& m, const ReferenceSample& ref,
                                   ValveCommand* out) {
  Estimate(m.position_m);
  const bool closing = ref.phase == ProfilePhase::kClosing;
  const StateFeedbackParams& p = params_;
  const double kp = closing ? p.kp_close_per_m : p.kp_open_per_m;
  const double kv = closing ? p.kv_close_s_per_m : p.kv_open_s_per_m;
  const double ka = closing ? p.ka_close_s2_per_m : p.ka_open_s2_per_m;
  const int s = SectionOf(ref.position_m);
  const double u = kp * (ref.position_m - m.position_m) + kv * (ref.velocity_m_s - v_) +
                   ka * (ref.accel_m_s2 - a_) + p.ref_kv_s_per_m[s] * ref.velocity_m_s +
                   p.ref_ka_s2_per_m[s] * ref.accel_m_s2;
  *out = {};
  out->spool_demand = std::clamp(u, -1.0, 1.0);
}

void StateFeedbackController::FollowCommand(const Measurements& m, const ReferenceSample&,
                                            const ValveCommand&) {
  Estimate(m.position_m);
}

}  // namespace digihyd
