#pragma once
// Dynamic pressure feedback of the MBDC velocity request (issue 7): the classic damping of a
// hydraulic servo's oil-column resonance, with the high-passed chamber pressure
//
//   p_lp  <- p_lp + min(1, dt / tau) * (p_A - p_lp)        first-order low-pass, tau > 0
//   v_req <- v_req - K_d * (p_A - p_lp)
//
// Why: the request is a velocity, but the banks set a flow, Q = A_A v + C_A dp_A/dt; the
// actuator mass on the chamber's oil column (k_h = A_A^2 / C_A, ~200 Hz on the W20 plant) is
// lightly damped, so with the feedback gains the flanks need (Kp 600-900 /s at 400 rpm) the
// loop rings and limit-cycles through the dwell (2.5 mm with contact losses at 17 mm /
// 400 rpm / dp_evo 1.4 / 28 MPa). A pressure above its recent level accelerates the mass
// beyond the requested velocity: asking for less flow then is the leakage-like term
// C_A dp/dt = A_A (v_req - v) - A_A K_d p~, which adds 2 zeta omega_h = A_A K_d / C_A of
// damping (zeta 0.5 at omega_h = 2 pi 200 Hz: K_d ~ 0.07 m/s per MPa), while the low-pass
// removes the static pressure that holds the load (no loss of stiffness).
// K_d = 0 (the default) disables it. No allocation.

namespace digihyd {

struct PressureDampingParams {
  double gain_m_s_per_pa = 0.0;     // K_d, >= 0 (0: off)
  double time_constant_s = 3.0e-3;  // tau of the low-pass, > 0
};

// Throws InputError for a negative or non-finite gain, a non-positive or non-finite tau.
void ValidatePressureDampingParams(const PressureDampingParams& p);

class PressureDamping {
 public:
  explicit PressureDamping(const PressureDampingParams& p);
  bool enabled() const { return params_.gain_m_s_per_pa > 0.0; }
  // Forget the filter (the next sample initialises it).
  void Reset() { initialized_ = false; }
  // Feeds one sample of p_A at time t (non-decreasing) and returns K_d * (p_A - p_lp) [m/s],
  // the amount to take off the request (0 at the first sample).
  double Update(double time_s, double p_a_pa);
  double low_pass_pa() const { return p_lp_; }

 private:
  PressureDampingParams params_;
  bool initialized_ = false;
  double last_time_s_ = 0.0;
  double p_lp_ = 0.0;
};

}  // namespace digihyd
