#pragma once
// MBC: model-based control of the proportional valve (controllers.md §5).
//
//   v_req = Kff_dir * v_ref + Kp_dir * (y_ref - y)         (+ start boost)
//   Q(u)  = u * K_vPA * g(dp(u)),  dp = p_S - p_A for u > 0, p_A - p_T for u < 0
//   u*    = argmin over U of (v_req - Q(u)/A_A)^2
//
// g is the orifice law of core/orifice.h with the measured pressures. U is the discretized
// spool opening: `states` values that always contain -1, 0 and 1, uniformly spaced on each
// side: ceil((states-1)/2) openings on the P side (step 1/that) and floor((states-1)/2) on the
// T side. The default 101 states give 2 % steps; 100 states give 2 % on the P side and 1/49 on
// the T side. The search is a linear scan (bounded time, no allocation); ties go to the
// smaller |u| (the scan runs in order of increasing |u|, P side first). The scan is laid out
// as arrays of openings and evaluated two at a time without branches, then the first opening
// with the smallest J is taken (the same choice as a sequential scan with a strict "<").
// Gains from the adaptive table (mbdc/gain_schedule.h), keyed by the event lift, rpm and load.

#include <vector>

#include "core/orifice.h"
#include "core/units.h"
#include "mbdc/controller.h"
#include "mbdc/velocity_request.h"

namespace digihyd {

struct MbcParams {
  int states = 101;            // 3 .. 100001
  double area_a_m2 = 7.07e-4;  // A_A
  // K_vPA of one control edge: 100 L/min at 3.5 MPa (ehva-model.md §6).
  double k_vpa = FlowCoefficientFromRating(units::Lpm(100.0), units::MPa(3.5));
  double transition_dp_pa = units::MPa(0.05);  // dp_t of g
  std::vector<AdaptiveGainRow> gain_rows = AdaptiveGainTable::DefaultRows();
  // The load the table is read at (dp_evo key; the operating point's, set by MakeController).
  double dp_evo_pa = 0.0;
  // Boost while the measured lift is below this; 0 (default) disables it. On the w20-exhaust
  // plant any boost with the table's start velocities overshoots the rise (see
  // velocity_request.h), so it is off unless configured.
  double start_boost_lift_m = 0.0;
};

class MbcController final : public Controller {
 public:
  explicit MbcController(const MbcParams& params);  // throws InputError for bad params

  std::string_view Name() const override { return "mbc"; }
  void Reset() override;
  void Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) override;
  // The start boost re-arms (the next rise starts with it).
  void FollowCommand(const Measurements& m, const ReferenceSample& ref,
                     const ValveCommand& applied) override;

  const MbcParams& params() const { return params_; }
  // Openings searched, in scan order (increasing |u|).
  const std::vector<double>& openings() const { return openings_; }
  // Diagnostics of the last step.
  double last_velocity_request_m_s() const { return last_v_req_; }
  bool start_boost_active() const { return boost_.active(); }

  // The search alone (no gains, no boost): the opening whose predicted velocity is nearest
  // to v_req at these pressures.
  double BestOpening(double v_req_m_s, double p_supply_pa, double p_a_pa, double p_tank_pa) const;

 private:
  MbcParams params_;
  AdaptiveGainTable table_;
  std::vector<double> openings_;
  // Search layout: the openings padded to a multiple of 4, their side (-1: P side, u > 0) and
  // the J of each (scratch, sized at construction).
  std::vector<double> scan_u_;
  std::vector<long long> scan_positive_;
  mutable std::vector<double> j_buffer_;
  // Gains of the last (lift, rpm) looked up (the table is only read when they change).
  ModelBasedGains gains_;
  double gains_lift_m_ = -1.0, gains_rpm_ = -1.0;
  StartBoost boost_;
  double last_v_req_ = 0.0;
};

}  // namespace digihyd
