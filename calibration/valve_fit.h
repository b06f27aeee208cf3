#pragma once
// Ceres fit of the valve banks and the chamber-A hydraulics from rig logs.
//
// Model (ehva-model.md §3, valve-banks.md §1), chamber-A continuity with the measured
// position y(t) and supply/tank pressures p_S(t), p_T(t) as inputs:
//
//   dp_A/dt = B / (V_A0 + A_A*y) * (Q_in - Q_out - A_A*v)                 plant/chamber.h
//   Q_in  = sum_i K_i x_i(t) g(p_S - p_A),  Q_out = sum_j K_j x_j(t) g(p_A - p_T)   core/orifice.h
//           (each edge in series with the actuator line, plus the closed valves' leakage,
//            exactly as the plant computes it)
//   K_i = Q_N,i / sqrt(dp_N),  x_i(t) = valve response to the command history
//                                (delay, transition; calibration/valve_response_model.h)
//
// Parameters: per valve the rating Q_N (reported at the configured dp_N) and the four
// switching times; the effective bulk modulus B; optionally V_A0 and dp_t.
//
// Code: calibration/log_conditioning.h (the log), fit_residual_model.h (the model, from the
// plant's and the valve bank's templated elements), fit_solve.h (solve and covariance),
// fit_report.h (table, JSON, YAML, folder).
//
// Stage 1, equation error (fast, well conditioned, linear in K_i and 1/B for fixed times): per
// sample, from smoothed signals (local-polynomial / Savitzky-Golay value and slope),
//   r_k = V(y_k)/B * dp_A/dt + A_A*v - Q_in + Q_out        [m^3/s]
// Stage 2, output error (refinement): p_A re-simulated from the measured inputs over short
// windows (RK4 with a fixed step, substeps where the chamber is stiff), started from the
// smoothed measured p_A, residual p_A,sim - p_A,meas at every sample.
//
// Robustness: the input signals (y, p_S, p_T, and p_A where it is a regressor in stage 1) are
// Hampel-cleaned (a glitch in a regressor cannot be handled by a loss); the measured output
// p_A of stage 2 is not cleaned: its glitches are handled by the robust loss (Huber or Cauchy,
// applied per sample to the residual normalised by its robust scale 1.4826*MAD). Discounted
// samples = unusable samples + input glitches + samples whose final residual is beyond the
// robust threshold (loss_scale robust scales).

#include <cstddef>
#include <string>
#include <vector>

#include "calibration/rig_log.h"
#include "plant/plant_params.h"
#include "valvebank/bank_config.h"

namespace digihyd {

// Initial values (and fixed values of what is not fitted) of one on/off valve.
struct FitValveInitial {
  double rating_lpm = 2.5;      // Q_N ...
  double rating_dp_pa = 0.5e6;  // ... at dp_N (fixed: the rating is reported at this dp)
  double delay_on_s = 0.5e-3;
  double transition_on_s = 0.5e-3;
  double delay_off_s = 0.5e-3;
  double transition_off_s = 0.5e-3;
  bool smooth_ramp = false;         // ramp shape of valvebank (linear or 3-4-5 smooth)
  double leakage_m3s_per_pa = 0.0;  // laminar leakage of the closed valve (fixed, as configured)
};

// Geometry and initial values, from the same YAML configuration the simulator uses.
struct FitModel {
  double area_a_m2 = 7.07e-4;        // A_A (fixed)
  double dead_volume_a_m3 = 4.7e-5;  // V_A0 (initial, or fixed)
  double bulk_modulus_pa = 1.2e9;    // B (initial)
  double transition_dp_pa = 0.05e6;  // dp_t (initial, or fixed)
  double vapour_pressure_pa = 1e3;   // cavitation floor of the simulated p_A
  // Lag of the p_A sensor (as a delay, see FitOptions::fit_sensor_lag), initial or fixed; 0: an
  // ideal sensor.
  double pressure_sensor_lag_s = 0.0;
  // Control-valve-to-actuator line in series with each edge, as in the plant
  // (plant/hydraulic_elements.h SolveSeriesOrificePipe). Off: pure orifices.
  bool model_actuator_line = true;
  PipeParams actuator_line{0.010, 0.2, 1e-5};
  double oil_density_kg_m3 = 850.0;
  double oil_viscosity_pa_s = 0.040;
  std::vector<FitValveInitial> supply_valves;  // P->A, bank order
  std::vector<FitValveInitial> tank_valves;    // A->T, bank order
  bool Validate(std::string* why) const;
};

// Geometry, oil, line and the banks (initial ratings and times) of a configuration.
FitModel FitModelFromConfig(const PlantParams& plant, const ValveBanksConfig& banks);
// The rig-log layout (bank sizes) the model expects.
RigLogLayout RigLogLayoutOf(const FitModel& model);

enum class FitLoss { kNone, kHuber, kCauchy };
const char* FitLossName(FitLoss loss);  // "none", "huber", "cauchy"

struct FitOptions {
  FitLoss loss = FitLoss::kHuber;
  // Robust threshold: residuals beyond loss_scale robust scales (1.4826*MAD) are downweighted
  // and counted as discounted.
  double loss_scale = 3.0;
  bool fit_timing = true;                // the four switching times of every valve
  bool fit_dead_volume = false;          // V_A0
  bool fit_transition_pressure = false;  // dp_t
  // The p_A sensor's lag (stage 2), as the delay it is for signals slow against it, bounded by
  // max_sensor_lag_s and one sample interval. A 30 us first-order lag the model lacked biased B
  // by -2.3 % on the independent rig.
  bool fit_sensor_lag = true;
  double max_sensor_lag_s = 1e-3;
  // Several logs: one effective bulk modulus per log (default: the oil's temperature and air
  // content differ between runs), or one shared by all (`--share bulk_modulus`). The valve
  // parameters are always shared.
  bool share_bulk_modulus = false;
  bool output_error = true;  // run stage 2 after stage 1
  // Valve opening shape between delay and full stroke (valvebank/valve_switching.h): as
  // configured, or both linear ramp and smooth 3-4-5 tried in stage 2 and the one with the
  // smaller residual kept (kSelect: the other shape, started from the first's estimates, is
  // screened by a 3-iteration solve and solved in full only if it is already better).
  enum class OpeningShape { kConfigured, kLinear, kSmooth, kSelect };
  OpeningShape opening_shape = OpeningShape::kSelect;
  // Stage 2 window start p_A: a fitted nuisance parameter per window (multiple shooting), or
  // the smoothed measurement (false). Fixed, the start's noise is an offset shared by the
  // window's residuals, a correlated error neither covariance sees.
  bool fit_window_start = true;
  // Stage 1 smoothing (local polynomial over 2*half_width+1 samples).
  int derivative_half_width = 6;
  int derivative_order = 3;
  // Input smoothing for stage 2 (local polynomial of input_order over 2*half_width+1 samples;
  // 0 = Hampel cleaning only). Position: smoothing rounds the kinks of seat and stop impacts,
  // which biases the volume and so B; pressures: supply and tank inputs, window start p_A.
  int position_half_width = 0;
  int input_half_width = 4;
  int input_order = 3;
  // Stage 2 position between samples: cubic Hermite through the neighbouring samples with its
  // slope as the velocity (true), or linear with a constant velocity per interval (false).
  // Linear leaves an O(h^2) error in the chamber volume path: on noise-free synthesized 2+2 logs
  // at 10 kHz it biased the largest tank valve by -0.15 % (cubic: +0.03 %).
  bool cubic_position = true;
  // Explicit outlier rejection on the regressors (detrended Hampel filter on y, p_S, p_T, and
  // on p_A where stage 1 differentiates it). Off: every sample as measured.
  bool reject_input_glitches = true;
  int hampel_half_width = 3;
  double hampel_threshold = 6.0;
  double window_s = 0.01;  // stage 2 window length
  // RK4 substeps per sample interval so that lambda*h <= this (stability limit 2.78; the
  // stiff intervals are the near-equilibrium ones through a wide-open edge).
  double max_stiffness_step = 2.0;
  int max_substeps = 16;
  // Upper bounds of the switching times (also how far back a window looks for edges).
  double max_delay_s = 3e-3;
  double max_transition_s = 3e-3;
  int max_iterations = 25;             // final stage, per pass
  int equation_error_iterations = 12;  // stage 1 when it only initialises stage 2 (one pass)
  double function_tolerance = 1e-7;    // Ceres: relative cost change
  int robust_passes = 2;               // re-estimate the residual scale and solve again
  int num_threads = 1;
  bool compute_covariance = true;
  int correlation_pairs = 5;  // strongest |correlation| pairs reported
  // HAC (Newey-West) sandwich covariance beside Gauss-Newton (calibration/fit_uncertainty.h):
  // Bartlett bandwidth in samples, 0 = automatic (Andrews' AR(1) plug-in).
  int hac_bandwidth = 0;
  // Model mismatch: flagged when the residual RMS exceeds mismatch_ratio x the noise floor
  // estimated from the log itself; the windows (residual_window_s) of largest residual RMS are
  // listed.
  double mismatch_ratio = 2.0;
  double residual_window_s = 0.02;
  int mismatch_windows = 3;
  bool keep_residual_trace = true;  // FitSummary::trace for plots
  // Returns false and says why for out-of-range values.
  bool IsValid(std::string* why) const;
};

// A fitted scalar, for the table.
struct FitParameter {
  std::string name;  // e.g. "rating_p1", "delay_on_t2", "bulk_modulus"
  std::string unit;  // display unit: "L/min", "ms", "MPa", "cm^3"
  double estimate = 0.0;
  double sigma = 0.0;  // 1 sigma (Gauss-Newton), NaN when not available
  double initial = 0.0;
  bool fitted = true;
  double sigma_sandwich = 0.0;  // 1 sigma (HAC sandwich), NaN when not available
};

struct FitValveEstimate {
  char edge = 'P';  // 'P' (P->A) or 'T' (A->T)
  int index = 1;    // 1-based bank position
  double rating_lpm = 0.0;
  double rating_lpm_sigma = 0.0;           // Gauss-Newton
  double rating_lpm_sigma_sandwich = 0.0;  // HAC sandwich
  double rating_dp_pa = 0.0;
  double delay_on_s = 0.0, transition_on_s = 0.0, delay_off_s = 0.0, transition_off_s = 0.0;
  double delay_on_s_sigma = 0.0, transition_on_s_sigma = 0.0;
  double delay_off_s_sigma = 0.0, transition_off_s_sigma = 0.0;
};

struct CorrelatedPair {
  std::string first, second;
  double correlation = 0.0;
};

// Residual trace of the final stage for plots (one log after another).
struct FitResidualTrace {
  std::vector<double> time_s;
  std::vector<double> measured_pa;
  std::vector<double> fitted_pa;  // simulated (stage 2) or NaN
  std::vector<double> residual;   // in the stage's unit (Pa, or m^3/s for stage 1)
  std::vector<int> log_index;
};

// A window of the final residual, for the mismatch report.
struct ResidualWindow {
  int log_index = 0;
  double t_begin_s = 0.0, t_end_s = 0.0;
  double rms = 0.0;
};

// Per-log statistics (several logs side by side).
struct FitLogStatistics {
  std::string file;  // RigLog::file
  std::size_t samples_used = 0;
  double residual_rms = 0.0;      // final stage, non-discounted samples
  double noise_floor_pa = 0.0;    // p_A sensor noise estimated from the log (quiet samples)
  std::size_t quiet_samples = 0;  // samples the noise floor was estimated on (0: all samples)
  // The log's bulk modulus (its own, or the shared one) with both sigmas.
  double bulk_modulus_pa = 0.0, bulk_modulus_pa_sigma = 0.0, bulk_modulus_pa_sigma_sandwich = 0.0;
};

struct FitSummary {
  std::vector<FitValveEstimate> valves;  // P valves then T valves, bank order
  // B of the first log (or the shared one); per log in `logs` when bulk_modulus_per_log.
  bool bulk_modulus_per_log = false;
  double bulk_modulus_pa = 0.0, bulk_modulus_pa_sigma = 0.0;
  double bulk_modulus_pa_sigma_sandwich = 0.0;
  double dead_volume_a_m3 = 0.0, dead_volume_a_m3_sigma = 0.0;
  double transition_dp_pa = 0.0, transition_dp_pa_sigma = 0.0;
  double pressure_sensor_lag_s = 0.0, pressure_sensor_lag_s_sigma = 0.0;
  // The opening shape of the result ("linear" or "smooth"; "mixed" when configured so), and with
  // kSelect the final stage's residual RMS [Pa] with each shape (NaN: not tried).
  std::string opening_shape;
  double residual_rms_linear = 0.0, residual_rms_smooth = 0.0;
  bool opening_shape_screened = false;   // the other shape lost after its 3-iteration screening
  std::vector<FitParameter> parameters;  // table rows
  std::vector<CorrelatedPair> correlations;
  std::string final_stage;              // "equation_error" or "output_error"
  std::string residual_unit;            // "Pa" or "m^3/s"
  double residual_rms = 0.0;            // RMS of the final stage's residual, non-discounted samples
  double robust_scale = 0.0;            // 1.4826*MAD of the final residual
  double equation_error_rms_m3s = 0.0;  // stage 1 residual RMS (non-discounted)
  // Noise floor: p_A sensor noise from the logs themselves (second differences over samples at
  // rest with every valve closed; median over logs). Mismatch: residual_rms / noise floor
  // above FitOptions::mismatch_ratio (output-error stage only).
  double noise_floor_pa = 0.0;
  double residual_to_noise = 0.0;
  bool model_mismatch = false;
  std::vector<ResidualWindow> largest_residual_windows;  // largest RMS first
  std::vector<FitLogStatistics> logs;
  int hac_bandwidth = 0;  // lags (samples) of the HAC covariance
  std::size_t samples_total = 0;
  std::size_t samples_used = 0;        // samples with a residual in the final stage
  std::size_t samples_discounted = 0;  // unusable + input glitches + beyond the threshold
  std::size_t samples_unusable = 0;
  std::size_t input_glitches = 0;
  std::size_t residual_outliers = 0;
  int iterations = 0;
  double solve_time_s = 0.0;
  bool converged = false;
  std::string solver_message;
  FitResidualTrace trace;
};

// Fits `logs` (one or more, sharing the valve parameters; B per log or shared, see
// FitOptions::share_bulk_modulus). Throws InputError for invalid options or
// model, a log whose layout does not match the model's banks, or too little usable data.
FitSummary FitValveBanks(const FitModel& model, const std::vector<RigLog>& logs,
                         const FitOptions& options);

}  // namespace digihyd
