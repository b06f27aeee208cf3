#pragma once
// State feedback with feedforward for the proportional valve (controllers.md §3):
//
//   u = clamp(KP_d e + KV_d (v_ref - v) + KA_d (a_ref - a) + RefKV_s v_ref + RefKA_s a_ref, -1, 1)
//
// e = y_ref - y. d is the direction: open while the reference rises or dwells, close while it
// falls (as the P controller). s is the lift section of the reference position (default
// 0-4, 4-15, 15-17 mm and above). v and a come from the position signal through a
// fading-memory alpha-beta-gamma filter (never raw differences), run every step:
//
//   predict  y- = y + v T + a T^2 / 2,  v- = v + a T,  a- = a;   r = y_meas - y-
//   correct  y = y- + alpha r,  v = v- + beta r / T,  a = a- + 2 gamma r / T^2
//   theta = exp(-2 pi f_est T), alpha = 1 - theta^3, beta = 1.5 (1 - theta)^2 (1 + theta),
//   gamma = 0.5 (1 - theta)^3
//
// Gains in spool fraction per m, per m/s and per m/s^2. Step() allocates nothing.

#include <array>

#include "mbdc/controller.h"

namespace digihyd {

struct StateFeedbackParams {
  static constexpr int kSections = 3;
  double period_s = 0.2e-3;  // estimator step (the control period)
  double kp_open_per_m = 76.3, kp_close_per_m = 122.0;
  double kv_open_s_per_m = 0.0, kv_close_s_per_m = 0.0;
  double ka_open_s2_per_m = 0.0, ka_close_s2_per_m = 0.0;
  // Upper bounds of the first two lift sections (the last one is open-ended).
  std::array<double, kSections - 1> section_upper_m{4e-3, 15e-3};
  std::array<double, kSections> ref_kv_s_per_m{0.2, 0.2, 0.2};
  std::array<double, kSections> ref_ka_s2_per_m{0.0, 0.0, 0.0};
  double estimator_bandwidth_hz = 200.0;
};

// Throws InputError naming the first bad field.
void ValidateStateFeedbackParams(const StateFeedbackParams& p);

class StateFeedbackController final : public Controller {
 public:
  explicit StateFeedbackController(const StateFeedbackParams& params);  // validates

  std::string_view Name() const override { return "state"; }
  void Reset() override;
  void Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) override;
  // The estimator keeps running while another part of the controller commands.
  void FollowCommand(const Measurements& m, const ReferenceSample& ref,
                     const ValveCommand& applied) override;

  const StateFeedbackParams& params() const { return params_; }
  int SectionOf(double reference_m) const;
  double position_estimate_m() const { return y_; }
  double velocity_estimate_m_s() const { return v_; }
  double accel_estimate_m_s2() const { return a_; }

 private:
  void Estimate(double measured_m);

  StateFeedbackParams params_;
  double alpha_ = 0.0, beta_ = 0.0, gamma_ = 0.0;
  bool started_ = false;
  double y_ = 0.0, v_ = 0.0, a_ = 0.0;
};

}  // namespace digihyd
