#pragma once
// Valve-bank health check from a log of normal operation (closed-loop tracking or a rig log):
// `digihyd diagnose`. Three pieces of evidence per on/off valve:
//
// 1. The fit (calibration/valve_fit.h) of every rating and switching time, started from the
//    configured (nominal) bank: rating ratio r = Q_fit / Q_nominal with its HAC and
//    Gauss-Newton sigma, and the mid-stroke times delay + transition/2 against nominal.
// 2. The answer of the pressure at the valve's switching instants. From the smoothed log,
//    the measured net inflow into chamber A, Q_m = V(y)/B dp_A/dt + A_A v (B, V_A0 as fitted),
//    is compared over an edge: dQ_m = mean after (t_e + response .. + window) - mean before
//    (t_e - window .. t_e), against what the nominal valve predicts, dQ_p = +-K_nom g(dp) (sign
//    from opening or closing, dp across the valve's edge). Only edges with no other valve edge
//    within the two windows count ("isolated"); an edge did not answer when dQ_m/dQ_p < 0.3.
// 3. The flow with every valve commanded closed and settled (>= 2 ms after the last edge, the
//    actuator at rest or moving): Q_closed = mean Q_m. A valve stuck open shows as an inflow
//    (P->A) or outflow (A->T) of about K g(dp).
//
// 4. Stuck-open hypotheses: when the fit's residual is above FitOptions::mismatch_ratio x the
//    noise floor, the fit is repeated with the command of each valve whose fitted rating or
//    switching time is off (the thresholds below) held at 1 (screening fits: one robust pass,
//    10 iterations); the hypothesis that
//    brings the residual below half of the original is taken (its valve stuck open) and the
//    other valves are judged from its full refit.
//
// Verdict per valve (first that applies):
//   stuck_open:   the taken hypothesis of 4, or   most isolated edges unanswered (>= 60 %, at least
//   2) and Q_closed has the
//                 valve's sign and at least 30 % of the smallest nominal valve of that edge;
//   stuck_closed: the fitted rating below 15 % of nominal, or below 50 % with most isolated
//                 edges unanswered;
//   degraded:     |r - 1| > rating_threshold and beyond 2 HAC sigma, or a mid-stroke time
//                 more than delay_threshold_s above nominal;
//   healthy.

#include <string>
#include <vector>

#include "calibration/rig_log.h"
#include "calibration/valve_fit.h"

namespace digihyd {

struct DiagnosisOptions {
  double rating_threshold = 0.2;      // relative rating change that counts as degraded
  double delay_threshold_s = 0.5e-3;  // growth of delay + transition/2
  double answer_threshold = 0.3;      // dQ_m/dQ_p below this: the edge did not answer
  double unanswered_fraction = 0.6;
  double window_s = 0.6e-3;  // averaging window before and after an edge
  // The fit (timing fitted, HAC on) with the nominal valves' configured opening shape: a health
  // check judges the valves against their configuration, and the screening refits stay cheap.
  FitOptions fit = [] {
    FitOptions f;
    f.opening_shape = FitOptions::OpeningShape::kConfigured;
    return f;
  }();
  bool IsValid(std::string* why) const;
};

enum class ValveHealth { kHealthy, kDegraded, kStuckClosed, kStuckOpen };
const char* ValveHealthName(ValveHealth h);  // "healthy", "degraded", "stuck_closed", "stuck_open"

struct ValveDiagnosis {
  char edge = 'P';
  int index = 1;
  ValveHealth health = ValveHealth::kHealthy;
  std::string reason;
  double nominal_rating_lpm = 0.0;
  double fitted_rating_lpm = 0.0;
  double rating_sigma_hac_lpm = 0.0;
  double rating_sigma_gn_lpm = 0.0;
  double nominal_mid_stroke_on_s = 0.0, fitted_mid_stroke_on_s = 0.0;
  double nominal_mid_stroke_off_s = 0.0, fitted_mid_stroke_off_s = 0.0;
  int isolated_edges = 0;
  int unanswered_edges = 0;
  double median_answer = 0.0;              // median dQ_m/dQ_p over isolated edges
  std::vector<double> unanswered_times_s;  // switching instants where p_A did not answer
};

struct DiagnosisReport {
  std::vector<ValveDiagnosis> valves;  // P valves then T valves
  double closed_flow_m3s = 0.0;        // Q_closed (NaN when the log has no such samples)
  std::size_t closed_samples = 0;
  FitSummary fit;  // the fit the verdicts are judged from (with a stuck-open hypothesis taken)
  std::vector<double> hypotheses;  // residual/noise with valve i held open (NaN: not tried)
  double fit_without_hypothesis_residual_to_noise = 0.0;
  bool AnyFault() const;
};

// Throws InputError for invalid options or a log that does not match the model's banks.
DiagnosisReport DiagnoseValves(const FitModel& nominal, const RigLog& log,
                               const DiagnosisOptions& options);

std::string DiagnosisTable(const DiagnosisReport& report);
std::string DiagnosisJson(const DiagnosisReport& report, int indent = 2);

}  // namespace digihyd
