#pragma once
// Velocity request shared by MBC and MBDC (controllers.md §5, §6):
//
//   v_req = Kff_dir * v_ref + Kp_dir * (y_ref - y)        (+ start boost)
//
// with direction-dependent gains (mbdc/direction.h) taken from an adaptive table keyed by the
// event's lift and the engine speed, bilinearly interpolated between the grid points and
// clamped at its edges (no extrapolation).
//
// Start boost: from the start of the rise, while the measured lift is still below the
// threshold, the request is at least the table's start velocity (it overcomes the delay the
// cylinder pressure causes). It ends for the event once the lift has passed the threshold or
// the reference has left the rise, and re-arms when the reference falls or is closed.
// Default threshold 0 (off): in closed loop on the w20-exhaust plant (3+3 banks, MBDC, Kff 1,
// dp_evo 2 and 2.8 MPa, 400 and 900 rpm) every threshold tried (0.1, 0.3, 0.5, 1 mm) made the
// rise overshoot, e.g. max error 0.64 mm without and 0.87 .. 1.27 mm with a boost at 900 rpm.

#include <vector>

#include "core/lift_profile.h"
#include "mbdc/controller.h"

namespace digihyd {

struct ModelBasedGains {
  double kp_open_per_s = 130.0;  // (m/s) of velocity request per m of position error
  double kp_close_per_s = 95.0;
  double kff_open = 0.86;  // feedforward of the reference velocity
  double kff_close = 1.2;
  double start_velocity_m_s = 1.2;
};

struct AdaptiveGainRow {
  double lift_m = 0.017;
  double rpm = 820.0;
  ModelBasedGains gains;
};

// The rows must form a complete grid over their distinct lifts and rpms (each pair exactly
// once, any order); one lift or one rpm is allowed (interpolation along the other key only).
class AdaptiveGainTable {
 public:
  // Throws InputError for an empty or incomplete grid, a duplicate pair, non-positive lift or
  // rpm, negative or non-finite gains.
  explicit AdaptiveGainTable(const std::vector<AdaptiveGainRow>& rows);
  // The default table of controllers.md §5 (lifts 8.5, 12.5, 17 mm at 400 and 820 rpm).
  static AdaptiveGainTable Default();
  static std::vector<AdaptiveGainRow> DefaultRows();

  // Bilinear interpolation; lift and rpm are clamped into the table's range. No allocation.
  void Lookup(double lift_m, double rpm, ModelBasedGains* out) const;

  const std::vector<double>& lifts_m() const { return lifts_m_; }
  const std::vector<double>& rpms() const { return rpms_; }

 private:
  std::vector<double> lifts_m_, rpms_;  // sorted, distinct
  std::vector<ModelBasedGains> grid_;   // grid_[i_lift * rpms_.size() + i_rpm]
};

class StartBoost {
 public:
  explicit StartBoost(double threshold_lift_m);  // threshold >= 0 (0 disables the boost)
  void Reset();
  // Returns max(v_req, start_velocity) while the boost is active, else v_req.
  double Apply(double v_req_m_s, double start_velocity_m_s, ProfilePhase phase,
               double measured_lift_m);
  bool active() const { return active_; }
  double threshold_lift_m() const { return threshold_m_; }

 private:
  double threshold_m_;
  bool armed_ = true;
  bool active_ = false;
};

// v_req without the boost, gains chosen by the reference's direction.
double VelocityRequest(const ModelBasedGains& gains, const ReferenceSample& ref,
                       double measured_position_m);

}  // namespace digihyd
