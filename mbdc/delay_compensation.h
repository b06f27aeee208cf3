#pragma once
// Slow outer loop of the delay compensation (controllers.md §1).
//
// Once per cycle, the lag of each flank is measured at a chosen lift level
// (lift_fraction * max target lift, default 50 %):
//
//   lag = t(measured crosses the level) - t(target crosses the level)     [s]
//
// (positive: the actuator is late). Each advance is then corrected
//
//   t_adv <- clamp(t_adv + gain * lag, 0, max)      if |lag| > deadband, else unchanged,
//
// which, for a loop whose lag falls one-for-one with the advance, converges geometrically for
// 0 < gain < 2 to within the deadband. The loop is kept separate from learning: when an
// advance moved by more than `tolerance_s` in an update, AdvanceMoved() is true for that cycle
// and the ILC must not learn from it.

#include <cstddef>
#include <span>

#include "mbdc/reference_generator.h"

namespace digihyd {

struct DelayCompensationParams {
  double open_s = 0.0;   // initial advance of the opening flank
  double close_s = 0.0;  // initial advance of the closing flank
  bool adapt = true;     // false: the advances stay at their initial values
  double gain = 0.5;     // fraction of the measured lag applied per cycle, in (0, 2)
  double deadband_s = 0.05e-3;
  double lift_fraction = 0.5;    // crossing level as a fraction of the max target lift, (0, 1)
  double max_s = 5e-3;           // advances are clamped to [0, max_s]
  double tolerance_s = 0.02e-3;  // "advance moved" threshold (ILC freeze)
};

// Throws InputError naming the first bad field (gain outside (0, 2), negative deadband,
// fraction outside (0, 1), negative max or tolerance, initial advance outside [0, max]).
void ValidateDelayCompensationParams(const DelayCompensationParams& p);

// Lags of one cycle. A flank is valid when both the target and the measurement cross the
// level on it.
struct FlankLags {
  bool opening_valid = false;
  bool closing_valid = false;
  double opening_lag_s = 0.0;
  double closing_lag_s = 0.0;
};

// Lags from one cycle's samples (time strictly increasing; equal lengths >= 2). The level is
// lift_fraction * max(target). Opening: first upward crossing of the target, first upward
// crossing of the measurement; closing: last downward crossing of each. Crossing times are
// interpolated linearly between samples. Throws InputError for mismatched lengths or a
// fraction outside (0, 1).
FlankLags MeasureFlankLags(std::span<const double> time_s, std::span<const double> target_m,
                           std::span<const double> measured_m, double lift_fraction);

// The same measurement, streamed sample by sample (allocation-free, for the runner's step
// loop). The level is fixed from the event's max lift at construction / Restart.
class FlankLagMeter {
 public:
  FlankLagMeter(double max_lift_m, double lift_fraction);
  void Restart();  // start of a cycle
  void Restart(double max_lift_m);
  void Add(double t_s, double target_m, double measured_m);
  FlankLags Lags() const;

 private:
  double level_m_ = 0.0;
  double fraction_ = 0.5;
  bool has_prev_ = false;
  double prev_t_ = 0.0, prev_target_ = 0.0, prev_measured_ = 0.0;
  bool target_up_found_ = false, measured_up_found_ = false;
  bool target_down_found_ = false, measured_down_found_ = false;
  double target_up_s_ = 0.0, measured_up_s_ = 0.0, target_down_s_ = 0.0, measured_down_s_ = 0.0;
};

class DelayCompensation {
 public:
  explicit DelayCompensation(const DelayCompensationParams& params);  // validates

  const DelayCompensationParams& params() const { return params_; }
  ReferenceAdvance Advance() const { return advance_; }
  double OpenAdvanceS() const { return advance_.open_s; }
  double CloseAdvanceS() const { return advance_.close_s; }

  // Once per cycle. Invalid flanks leave their advance unchanged. Returns AdvanceMoved().
  bool Update(const FlankLags& lags);
  // True when the last Update moved either advance by more than tolerance_s.
  bool AdvanceMoved() const { return moved_; }
  void Reset();  // back to the initial advances

 private:
  DelayCompensationParams params_;
  ReferenceAdvance advance_;
  bool moved_ = false;
};

}  // namespace digihyd
