#pragma once
// Iterative learning control (controllers.md §4) as a layer over any controller: it learns a
// correction delta of the reference the inner controller tracks, over crank angle on a grid
// (default 2 deg CA, 360 points), so that it carries across engine speed:
//
//   ref'(theta) = ref(theta) + delta_i(theta)           (Catmull-Rom between grid points;
//                                                        velocity and acceleration follow)
//   delta_{i+1}(k) = clamp(delta_i(k) + Q[ q_s * e_i(k + m) ], +-max_correction)
//
// e_i(k) = target - measured position at grid angle k in cycle i (interpolated between control
// steps), q_s the learning gain of k's segment, m the lead in grid points, Q an optional
// zero-phase low-pass (first-order forward and backward over the update, cutoff in harmonics
// of the engine cycle). Points are learned inside the event window only (target above
// event_threshold at k or at k + m): the closed phase belongs to the closed-phase logic.
//
// Supervision (unsupervised learning diverges), per segment (segment mode: lift, dwell, close,
// closed dwell from the profile's event angles; otherwise the event window as one segment):
//   - per-point freeze: no update at k while |e(k + m)| <= tolerance;
//   - error-sum monitor: S_i = sum |e_i(k)| over the segment's learned points, S_min the least
//     so far. S_i > (1 + margin) S_min stops learning (it resumes when S falls back within the
//     margin); S rising in grow_cycles consecutive cycles while above the margin resets delta to
//     its initial value, clears S_min and scales the segment's gain by reset_gain_factor.
// No learning from a cycle in which the delay compensation moved the advance.
//
// Repeatable mode (repeatable_only): a discrete inner loop (the MBDC's switching decisions)
// leaves a cycle-to-cycle error that the next cycle does not repeat, and learning it injects it
// into the reference. The update then uses only the part of the error the last two cycles
// agree on: e_rep(k) = sign(e_i) min(|e_i(k)|, |e_{i-1}(k)|) where both have the same sign,
// else 0 (the first cycle after a start or a skipped cycle learns nothing).
//
// Step() interpolates and records (no allocation). EndCycle() (between cycles) updates, with
// buffers sized at construction (no allocation either).

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "mbdc/controller.h"

namespace digihyd {

struct IlcParams {
  double grid_deg = 2.0;
  // Defaults chosen in closed loop on the default P exhaust case (900 rpm, 30 cycles): q 0.1,
  // m 2, Q 10 harmonics: rms error 0.165 -> 0.093 mm without a supervision event; without the
  // Q-filter (q 0.1-0.3) the error falls for 8-10 cycles and then creeps up until stopped.
  double gain = 0.1;                       // q (the spec's typical 0.02 learns ~5x slower)
  int lead_points = 2;                     // m
  double q_filter_cutoff_harmonic = 10.0;  // 0: no Q-filter
  bool segments = false;
  bool supervision = true;
  double tolerance_m = 0.05e-3;  // per-point freeze
  double monitor_margin = 0.2;
  int grow_cycles = 3;
  double reset_gain_factor = 0.5;
  double max_correction_m = 3e-3;
  double event_threshold_m = 1e-4;
  // Also add the correction's velocity and acceleration to the reference's (false: position
  // only, the inner controller's feedforward stays that of the profile).
  bool correct_derivatives = true;
  bool repeatable_only = false;
  std::string store_file;  // "": none; else loaded at start (if it exists), saved by the runner
};

// Throws InputError naming the first bad field.
void ValidateIlcParams(const IlcParams& p);

// Where the operating point and the segments come from.
struct IlcPoint {
  double max_lift_m = 0.017;
  double rpm = 900.0;
  // Event angles of the profile (segment mode).
  double open_start_deg = 110.0, open_end_deg = 190.0;
  double close_start_deg = 290.0, close_end_deg = 370.0;
};

class IlcController final : public Controller {
 public:
  static constexpr int kSegments = 4;  // lift, dwell, close, closed dwell
  // `initial_correction` (grid points; empty: zeros) is the learned reference to start from.
  IlcController(const IlcParams& params, const IlcPoint& point, std::unique_ptr<Controller> inner,
                std::vector<double> initial_correction = {});

  std::string_view Name() const override { return inner_->Name(); }
  void Reset() override;  // back to the initial correction and gains
  void Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) override;
  void FollowCommand(const Measurements& m, const ReferenceSample& ref,
                     const ValveCommand& applied) override;
  CycleEndNote EndCycle(bool advance_moved) override;
  void OnValveFault(ValveEdge edge, int index, ValveFault fault, double factor) override {
    inner_->OnValveFault(edge, index, fault, factor);
  }

  Controller& inner() { return *inner_; }
  const IlcParams& params() const { return params_; }
  const IlcPoint& point() const { return point_; }
  const std::vector<double>& correction_m() const { return delta_; }
  const std::vector<double>& initial_correction_m() const { return initial_; }
  int points_per_cycle() const { return n_; }
  double error_sum_m() const { return last_sum_total_; }  // of the last finished cycle
  int updates() const { return updates_; }
  bool stopped(int segment = 0) const { return seg_[segment].stopped; }
  int resets() const { return resets_; }
  // Puts this point's learned correction into the store file at `path` (its other points kept;
  // created when absent). Throws InputError if it cannot be read or written.
  void SaveToStore(const std::string& path) const;
  // Correction and its first two derivatives per degree at crank angle theta (any value).
  void CorrectionAt(double theta_deg, double* d, double* dd_ddeg, double* d2d_ddeg2) const;

 private:
  struct Segment {
    double gain = 0.0;
    double min_sum = 0.0;
    double last_sum = 0.0;
    bool has_min = false;
    bool stopped = false;
    int grow = 0;
  };
  int SegmentOf(int k) const;
  void QFilter(std::vector<double>* u) const;

  IlcParams params_;
  IlcPoint point_;
  std::unique_ptr<Controller> inner_;
  int n_ = 0;
  std::vector<double> initial_, delta_;
  // This cycle's samples at the grid points.
  std::vector<double> error_, target_;
  std::vector<double> last_error_;  // the previous cycle's error (repeatable mode)
  bool has_last_error_ = false;
  std::vector<unsigned char> seen_;
  std::vector<double> update_;
  std::vector<unsigned char> segment_of_;
  std::array<Segment, kSegments> seg_{};
  bool has_prev_ = false;
  double prev_theta_ = 0.0, prev_error_ = 0.0, prev_target_ = 0.0;
  double last_sum_total_ = 0.0;
  int updates_ = 0, resets_ = 0;
};

}  // namespace digihyd
