#pragma once
// Per-cycle metrics of one actuator (metrics.md): tracking error over the event window and the
// whole cycle, timing at 10 % lift, opening/closing durations (2 % -> 98 % -> 2 %), seating
// velocity, contact loss, piston clearance, where the error peaks, and whether the valve stays
// seated between events.
//
// The recorder keeps one sample per plant step in storage reserved at construction; Finish()
// computes the metrics from the samples and clears them for the next cycle.
//
// Seated between events (metrics.md): the closed phase after an event runs from the target's
// close end (the target back at 0) + seated_delay_deg until the next opening starts (the target
// above 0 again). The valve counts as seated where it touches its seat or its (GEV) lift is at
// most seated_lift_m. That interval runs into the next cycle (exhaust: 380 -> 830 deg), so it
// belongs to the cycle whose event it follows and is completed by the next Finish(): pass that
// cycle's metrics as `previous`. The last cycle of a run is judged up to the end of the run
// (closed_phase.complete = false, the shorter interval in duration_s); the first cycle's
// interval before its own event follows no event and is not judged.

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace digihyd {

struct CycleSample {
  double t_s = 0.0;
  double theta_deg = 0.0;     // unwrapped crank angle
  double target_m = 0.0;      // the profile itself
  double position_m = 0.0;    // actuator position (LVDT)
  double valve_lift_m = 0.0;  // GEV (valve-train) position
  double valve_velocity_m_s = 0.0;
  // Piston in valve-lift coordinates. Only the minimum clearance (piston_curve_m - valve_lift_m)
  // is taken from it: the closed loop stores a lower bound of the curve for a sample that
  // cannot set that minimum.
  double piston_curve_m = 0.0;
  bool valve_seated = true;
  bool yoke_contact = true;
  bool flow_limited = false;  // every valve of the active edge open or stuck / spool saturated
};

// The closed phase after one event (metrics.md "Seated between events").
struct ClosedPhaseMetrics {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool judged = false;    // an interval was seen (false: no event, or it ended before it began)
  bool complete = false;  // it reached the next opening (false: judged up to the end of the run)
  double start_deg = kNaN, end_deg = kNaN;  // crank angle, wrapped to 0..720
  double duration_s = 0.0;
  double unseated_s = 0.0;          // time with the valve off its seat (> seated lift)
  double unseated_fraction = kNaN;  // unseated_s / duration_s
  double max_valve_lift_m = kNaN;   // largest GEV lift in the interval
  // Judged, and the valve never left its seat in the interval.
  bool seated() const { return judged && unseated_s == 0.0; }
};

struct CycleMetrics {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  int cycle = 0;
  double start_time_s = 0.0;
  // Tracking error e = target - measured, over the event window (target > 0.1 mm).
  double max_abs_tracking_error_m = kNaN;
  double rms_tracking_error_m = kNaN;
  double max_abs_tracking_error_cycle_m = kNaN;
  double rms_tracking_error_cycle_m = kNaN;
  // Where the peak error of the event window lies.
  double peak_error_time_s = kNaN;  // from cycle start
  double peak_error_crank_deg = kNaN;
  double peak_error_target_m = kNaN;
  double peak_error_signed_m = kNaN;
  bool peak_error_flow_limited = false;
  std::string peak_error_phase;  // opening, dwell, closing
  // Timing at 10 % of the target's maximum lift (crank angle wrapped to 0..720).
  double opening_time_deg = kNaN, opening_time_s = kNaN, opening_timing_error_deg = kNaN;
  double closing_time_deg = kNaN, closing_time_s = kNaN, closing_timing_error_deg = kNaN;
  // Durations 2 % -> 98 % (rising) and 98 % -> 2 % (falling).
  double opening_duration_s = kNaN, closing_duration_s = kNaN;
  double target_opening_duration_s = kNaN, target_closing_duration_s = kNaN;
  double max_lift_m = kNaN;  // measured
  double target_max_lift_m = kNaN;
  // Lag of the measured lift behind the target at the delay-compensation lift level on each
  // flank (filled by the runner from mbdc's FlankLagMeter), s; NaN when not crossed.
  double lag_open_s = kNaN, lag_close_s = kNaN;
  // Seating: valve-train velocity at the first seat impact after the event, m/s (positive).
  double seating_velocity_m_s = kNaN;
  int seat_impacts = 0;
  int contact_loss_count = 0;
  double contact_loss_duration_s = 0.0;
  double min_piston_clearance_m = kNaN;
  ClosedPhaseMetrics closed_phase;  // after this cycle's event
};

struct CycleMetricsOptions {
  double event_threshold_m = 1e-4;  // event window: target above 0.1 mm
  double timing_fraction = 0.10;
  double duration_low_fraction = 0.02;
  double duration_high_fraction = 0.98;
  double seated_delay_deg = 10.0;  // the closed phase is judged from close end + this
  double seated_lift_m = 20e-6;    // GEV lift up to which the valve counts as seated
};

class CycleMetricsRecorder {
 public:
  CycleMetricsRecorder(const CycleMetricsOptions& options, std::size_t samples_per_cycle);
  void Add(const CycleSample& s) { samples_.push_back(s); }
  std::size_t size() const { return samples_.size(); }
  const std::vector<CycleSample>& samples() const { return samples_; }
  // Computes the metrics of the samples since the last call and clears them. `previous` (the
  // metrics Finish() gave for the cycle before, or null) receives its closed phase once that
  // has reached this cycle's opening.
  void Finish(int cycle, double start_time_s, double start_theta_deg, CycleMetrics* out,
              CycleMetrics* previous = nullptr);

 private:
  // Closed-phase state carried across cycles.
  enum class SeatState { kNoEvent, kEvent, kWaiting, kJudging };
  void ScanClosedPhase(int cycle, CycleMetrics* out, CycleMetrics* previous);
  void EndClosedPhase(double theta_deg, bool complete);

  CycleMetricsOptions options_;
  std::vector<CycleSample> samples_;
  SeatState seat_state_ = SeatState::kNoEvent;
  int seat_owner_ = -1;  // cycle whose event the current closed phase follows
  double seat_judge_from_deg_ = 0.0;
  ClosedPhaseMetrics seat_phase_;
  bool has_last_ = false;
  CycleSample last_;  // last sample of the previous cycle (the interval across the boundary)
};

// Time at which `values` crosses `level` in the given direction, linearly interpolated,
// searching indices [begin, end). Returns NaN if it does not.
double CrossingTime(const std::vector<CycleSample>& s, double CycleSample::*field, double level,
                    bool rising, std::size_t begin, std::size_t end, std::size_t* index = nullptr);

}  // namespace digihyd
