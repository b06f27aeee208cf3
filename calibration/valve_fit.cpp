#include "calibration/valve_fit.h"

// The fit's stages in order (calibration/log_conditioning.h, fit_residual_model.h, fit_solve.h):
// condition every log, stage 1 (equation error) over 5 ms chunks, stage 2 (output error) over
// windows, then the residual statistics, noise floor, mismatch and both covariances.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

#include "calibration/fit_residual_model.h"
#include "calibration/fit_solve.h"
#include "calibration/fit_uncertainty.h"
#include "calibration/log_conditioning.h"
#include "core/config.h"
#include "core/units.h"

namespace digihyd {

using fit::AssignSubsteps;
using fit::EstimateUncertainty;
using fit::kM3PerSolverVolume;
using fit::kPaPerSolverBulk;
using fit::kPaPerSolverDpt;
using fit::kSPerSolverTime;
using fit::MakeConstants;
using fit::MakeSegments;
using fit::MedianSampleInterval;
using fit::ModelConstants;
using fit::OpeningShapeChoice;
using fit::ParameterEntry;
using fit::ParameterStore;
using fit::ParameterUncertainty;
using fit::PreparedLog;
using fit::PrepareLog;
using fit::RobustScale;
using fit::Segment;
using fit::SelectOpeningShape;
using fit::SolveStage;
using fit::StageProblem;
using fit::StageResult;
using fit::ValveName;

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

const char* FitLossName(FitLoss loss) {
  switch (loss) {
    case FitLoss::kNone:
      return "none";
    case FitLoss::kHuber:
      return "huber";
    case FitLoss::kCauchy:
      return "cauchy";
  }
  return "unknown";
}

bool FitModel::Validate(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why != nullptr) *why = w;
    return false;
  };
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(area_a_m2)) return fail("area_a_m2 must be > 0");
  if (!positive(dead_volume_a_m3)) return fail("dead_volume_a_m3 must be > 0");
  if (!positive(bulk_modulus_pa)) return fail("bulk_modulus_pa must be > 0");
  if (!positive(transition_dp_pa)) return fail("transition_dp_pa must be > 0");
  if (!std::isfinite(vapour_pressure_pa) || vapour_pressure_pa < 0.0) {
    return fail("vapour_pressure_pa must be >= 0");
  }
  if (!std::isfinite(pressure_sensor_lag_s) || pressure_sensor_lag_s < 0.0) {
    return fail("pressure_sensor_lag_s must be >= 0");
  }
  if (supply_valves.empty() || tank_valves.empty()) return fail("both banks need valves");
  if (supply_valves.size() > 8 || tank_valves.size() > 8) return fail("at most 8 valves per bank");
  for (const auto* bank : {&supply_valves, &tank_valves}) {
    for (const FitValveInitial& v : *bank) {
      if (!positive(v.rating_lpm) || !positive(v.rating_dp_pa)) {
        return fail("valve ratings and rating dp must be > 0");
      }
      for (double t : {v.delay_on_s, v.transition_on_s, v.delay_off_s, v.transition_off_s}) {
        if (!std::isfinite(t) || t < 0.0) return fail("valve times must be >= 0");
      }
      if (!std::isfinite(v.leakage_m3s_per_pa) || v.leakage_m3s_per_pa < 0.0) {
        return fail("valve leakage must be >= 0");
      }
    }
  }
  if (model_actuator_line &&
      (!positive(actuator_line.diameter_m) || !positive(actuator_line.length_m) ||
       !positive(oil_density_kg_m3) || !positive(oil_viscosity_pa_s))) {
    return fail("actuator line and oil properties must be > 0");
  }
  return true;
}

bool FitOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why != nullptr) *why = w;
    return false;
  };
  if (!(loss_scale > 0.0) || !std::isfinite(loss_scale)) return fail("loss_scale must be > 0");
  if (derivative_order < 1 || derivative_order > 4 || derivative_half_width < derivative_order) {
    return fail("derivative_order must be 1..4 and derivative_half_width >= derivative_order");
  }
  if (input_order < 1 || input_order > 4 ||
      (input_half_width != 0 && input_half_width < input_order) ||
      (position_half_width != 0 && position_half_width < input_order) || input_half_width < 0 ||
      position_half_width < 0) {
    return fail(
        "input_order must be 1..4 and input_half_width, position_half_width 0 (no smoothing) or "
        ">= input_order");
  }
  if (hampel_half_width < 1 || hampel_half_width > 50)
    return fail("hampel_half_width must be 1..50");
  if (!(hampel_threshold > 0.0)) return fail("hampel_threshold must be > 0");
  if (!(window_s > 0.0) || !std::isfinite(window_s)) return fail("window_s must be > 0");
  if (!(max_stiffness_step > 0.0) || max_stiffness_step > 2.5) {
    return fail("max_stiffness_step must be in (0, 2.5] (RK4 stability)");
  }
  if (max_substeps < 1 || max_substeps > 255) return fail("max_substeps must be 1..255");
  if (!(max_sensor_lag_s > 0.0) || !std::isfinite(max_sensor_lag_s)) {
    return fail("max_sensor_lag_s must be > 0");
  }
  if (!(max_delay_s > 0.0) || !(max_transition_s > 0.0) || !std::isfinite(max_delay_s) ||
      !std::isfinite(max_transition_s)) {
    return fail("max_delay_s and max_transition_s must be > 0");
  }
  if (max_iterations < 1 || equation_error_iterations < 1) {
    return fail("max_iterations and equation_error_iterations must be >= 1");
  }
  if (!(function_tolerance > 0.0) || function_tolerance >= 1.0) {
    return fail("function_tolerance must be in (0, 1)");
  }
  if (robust_passes < 1 || robust_passes > 10) return fail("robust_passes must be 1..10");
  if (num_threads < 1) return fail("num_threads must be >= 1");
  if (correlation_pairs < 0) return fail("correlation_pairs must be >= 0");
  return true;
}

FitModel FitModelFromConfig(const PlantParams& plant, const ValveBanksConfig& banks) {
  FitModel m;
  m.area_a_m2 = plant.geometry.area_a_m2;
  m.dead_volume_a_m3 = plant.geometry.dead_volume_a_m3;
  m.bulk_modulus_pa = plant.oil.bulk_modulus_pa;
  m.transition_dp_pa = plant.oil.orifice_transition_pa;
  m.vapour_pressure_pa = plant.oil.vapour_pressure_pa;
  m.model_actuator_line = true;
  m.actuator_line = plant.pipes.actuator_line;
  m.oil_density_kg_m3 = plant.oil.density_kg_m3;
  m.oil_viscosity_pa_s = plant.oil.viscosity_pa_s;
  auto convert = [](const ValveBankParams& bank, std::vector<FitValveInitial>* out) {
    for (const OnOffValveParams& v : bank.valves) {
      FitValveInitial f;
      f.rating_lpm = units::ToLpm(v.rating_m3s);
      f.rating_dp_pa = v.rating_dp_pa;
      f.delay_on_s = v.delay_on_s;
      f.transition_on_s = v.transition_on_s;
      f.delay_off_s = v.delay_off_s;
      f.transition_off_s = v.transition_off_s;
      f.smooth_ramp = v.ramp == ValveRamp::kSmooth;
      f.leakage_m3s_per_pa = v.leakage_m3s_per_pa;
      out->push_back(f);
    }
  };
  convert(banks.supply_bank, &m.supply_valves);
  convert(banks.tank_bank, &m.tank_valves);
  return m;
}

RigLogLayout RigLogLayoutOf(const FitModel& model) {
  return RigLogLayout{static_cast<int>(model.supply_valves.size()),
                      static_cast<int>(model.tank_valves.size()), false};
}

FitSummary FitValveBanks(const FitModel& model, const std::vector<RigLog>& logs,
                         const FitOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw InputError("fit options: " + why);
  if (!model.Validate(&why)) throw InputError("fit model: " + why);
  if (logs.empty()) throw InputError("fit: no rig log given");
  const RigLogLayout layout = RigLogLayoutOf(model);
  for (const RigLog& log : logs) {
    if (log.layout.proportional || log.cmd_supply.size() != model.supply_valves.size() ||
        log.cmd_tank.size() != model.tank_valves.size()) {
      throw InputError(log.file + ": rig log has " + std::to_string(log.cmd_supply.size()) + "+" +
                       std::to_string(log.cmd_tank.size()) +
                       " valve command columns, the configuration has a " +
                       std::to_string(layout.supply_valves) + "+" +
                       std::to_string(layout.tank_valves) + " bank");
    }
  }
  ModelConstants mc = MakeConstants(model);
  using Shape = FitOptions::OpeningShape;
  if (options.opening_shape == Shape::kLinear || options.opening_shape == Shape::kSmooth) {
    mc.smooth_ramp.assign(mc.smooth_ramp.size(), options.opening_shape == Shape::kSmooth);
  } else if (options.opening_shape == Shape::kSelect) {
    // Both shapes from one start: the first valve's configured one for every valve.
    mc.smooth_ramp.assign(mc.smooth_ramp.size(), !mc.smooth_ramp.empty() && mc.smooth_ramp[0]);
  }
  const int n_valves = mc.valve_count;
  // One B per log (the oil's temperature and air content differ between runs) unless shared.
  const bool per_log_bulk = !options.share_bulk_modulus && logs.size() > 1;

  ParameterStore store;
  store.bulk.assign(per_log_bulk ? logs.size() : 1, model.bulk_modulus_pa / kPaPerSolverBulk);
  store.dead_volume = model.dead_volume_a_m3 / kM3PerSolverVolume;
  store.dpt = model.transition_dp_pa / kPaPerSolverDpt;
  store.sensor_lag = model.pressure_sensor_lag_s / kSPerSolverTime;
  for (int v = 0; v < n_valves; ++v) {
    const FitValveInitial& iv =
        v < mc.supply_count ? model.supply_valves[static_cast<std::size_t>(v)]
                            : model.tank_valves[static_cast<std::size_t>(v - mc.supply_count)];
    store.rating.push_back({iv.rating_lpm});
    store.timing.push_back({iv.delay_on_s / kSPerSolverTime, iv.transition_on_s / kSPerSolverTime,
                            iv.delay_off_s / kSPerSolverTime,
                            iv.transition_off_s / kSPerSolverTime});
  }
  const ParameterStore initial = store;

  std::vector<PreparedLog> prepared;
  prepared.reserve(logs.size());
  FitSummary summary;
  summary.residual_rms_linear = summary.residual_rms_smooth = kNaN;
  for (const RigLog& log : logs) {
    prepared.push_back(PrepareLog(log, model, options));
    summary.samples_total += log.size();
  }
  const double settle_s = options.max_delay_s + options.max_transition_s + 1e-9;

  auto make_segments = [&](std::size_t length, std::size_t min_length) {
    return MakeSegments(prepared, length, min_length, settle_s, per_log_bulk);
  };

  // ---- Stage 1: equation error ----
  // Chunks of 5 ms: few valves act in each, so the Jets stay narrow.
  const std::vector<Segment>::size_type chunk_samples = 50;
  std::vector<Segment> chunks = make_segments(chunk_samples, 4);
  if (chunks.empty()) throw InputError("fit: the rig logs have no usable samples");
  StageResult stage_result;
  {
    StageProblem stage1(false, &chunks, &mc, &store, options, model);
    stage_result = SolveStage(
        &stage1, options,
        options.output_error ? options.equation_error_iterations : options.max_iterations,
        options.output_error ? 1 : options.robust_passes);
    const std::vector<double> r = stage1.RawResiduals();
    const std::vector<std::uint8_t> exists = stage1.ResidualExists();
    const double scale = RobustScale(r, exists);
    double sum = 0.0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (exists[i] && std::abs(r[i]) <= options.loss_scale * scale) {
        sum += r[i] * r[i];
        ++count;
      }
    }
    summary.equation_error_rms_m3s = count > 0 ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
  }

  // ---- Stage 2: output error ----
  std::vector<Segment> windows;
  std::unique_ptr<StageProblem> final_stage;
  std::vector<Segment>* final_segments = &chunks;
  if (options.output_error) {
    // Window length in samples from the median sample interval of the first log.
    const double dt = MedianSampleInterval(prepared.front());
    const std::size_t length = std::max<std::size_t>(
        8, static_cast<std::size_t>(std::llround(options.window_s / std::max(dt, 1e-12))));
    windows = make_segments(length, std::min<std::size_t>(8, length));
    AssignSubsteps(mc, model, store, options, &windows);
    final_stage = std::make_unique<StageProblem>(true, &windows, &mc, &store, options, model);
    final_segments = &windows;
    StageResult r2 =
        SolveStage(final_stage.get(), options, options.max_iterations, options.robust_passes);
    stage_result.iterations += r2.iterations;
    if (options.opening_shape == Shape::kSelect) {
      const OpeningShapeChoice choice =
          SelectOpeningShape(options, model, &mc, &store, &windows, &final_stage, &r2);
      stage_result.iterations += choice.iterations;
      summary.residual_rms_linear = choice.rms_linear;
      summary.residual_rms_smooth = choice.rms_smooth;
      summary.opening_shape_screened = choice.screened;
    }
    stage_result.converged = r2.converged;
    stage_result.message = r2.message;
    summary.final_stage = "output_error";
    summary.residual_unit = "Pa";
  } else {
    final_stage = std::make_unique<StageProblem>(false, &chunks, &mc, &store, options, model);
    summary.final_stage = "equation_error";
    summary.residual_unit = "m^3/s";
  }

  // ---- Residual statistics, discounted samples ----
  const bool output_error = options.output_error;
  const std::vector<double> raw = final_stage->RawResiduals();
  const std::vector<std::uint8_t> exists = final_stage->ResidualExists();
  const double scale = RobustScale(raw, exists);
  summary.robust_scale = scale;
  std::vector<std::vector<std::uint8_t>> discounted(prepared.size());
  for (std::size_t li = 0; li < prepared.size(); ++li) {
    const PreparedLog& log = prepared[li];
    discounted[li].assign(log.t.size(), 0);
    for (std::size_t k = 0; k < log.t.size(); ++k) {
      if (!log.usable[k]) {
        discounted[li][k] = 1;
        ++summary.samples_unusable;
      } else if (log.input_glitch[k] || (!output_error && log.pa_glitch[k])) {
        discounted[li][k] = 1;
        ++summary.input_glitches;
      }
    }
  }
  double sum_sq = 0.0;
  std::size_t rms_count = 0;
  ResidualSamples rows;  // every residual row, in problem order
  std::vector<double> log_sum_sq(prepared.size(), 0.0);
  std::vector<std::size_t> log_count(prepared.size(), 0);
  summary.logs.resize(prepared.size());
  {
    std::size_t idx = 0;
    for (const Segment& s : *final_segments) {
      const std::size_t first = output_error ? s.begin + 1 : s.begin;
      for (std::size_t i = first; i < s.end; ++i, ++idx) {
        rows.log_index.push_back(s.log_index);
        rows.time_s.push_back(s.log->t[i]);
        rows.residual.push_back(raw[idx]);
        rows.counted.push_back(0);
        if (!exists[idx]) continue;
        ++summary.samples_used;
        ++summary.logs[static_cast<std::size_t>(s.log_index)].samples_used;
        const double r = raw[idx];
        std::uint8_t& d = discounted[static_cast<std::size_t>(s.log_index)][i];
        if (std::abs(r) > options.loss_scale * scale) {
          if (!d) ++summary.residual_outliers;
          d = 1;
        } else if (!d) {
          sum_sq += r * r;
          ++rms_count;
          rows.counted.back() = 1;
          log_sum_sq[static_cast<std::size_t>(s.log_index)] += r * r;
          ++log_count[static_cast<std::size_t>(s.log_index)];
        }
        if (options.keep_residual_trace) {
          const PreparedLog& log = *s.log;
          summary.trace.time_s.push_back(log.t[i]);
          summary.trace.log_index.push_back(s.log_index);
          if (output_error) {
            summary.trace.measured_pa.push_back(log.pa_meas[i]);
            summary.trace.fitted_pa.push_back(log.pa_meas[i] + r);
          } else {
            summary.trace.measured_pa.push_back(log.pa1[i]);
            summary.trace.fitted_pa.push_back(kNaN);
          }
          summary.trace.residual.push_back(r);
        }
      }
    }
  }
  for (const auto& d : discounted) {
    for (std::uint8_t x : d) summary.samples_discounted += x;
  }
  summary.residual_rms = rms_count > 0 ? std::sqrt(sum_sq / static_cast<double>(rms_count)) : 0.0;

  // ---- Noise floor, model mismatch ----
  {
    std::vector<double> floors;
    for (std::size_t li = 0; li < prepared.size(); ++li) {
      FitLogStatistics& ls = summary.logs[li];
      ls.file = logs[li].file;
      ls.residual_rms =
          log_count[li] > 0 ? std::sqrt(log_sum_sq[li] / static_cast<double>(log_count[li])) : 0.0;
      ls.noise_floor_pa = prepared[li].noise_floor_pa;
      ls.quiet_samples = prepared[li].quiet_samples;
      floors.push_back(ls.noise_floor_pa);
    }
    std::nth_element(floors.begin(),
                     floors.begin() + static_cast<std::ptrdiff_t>(floors.size() / 2), floors.end());
    summary.noise_floor_pa = floors[floors.size() / 2];
    if (output_error && summary.noise_floor_pa > 0.0) {
      summary.residual_to_noise = summary.residual_rms / summary.noise_floor_pa;
      summary.model_mismatch = summary.residual_to_noise > options.mismatch_ratio;
    }
    summary.largest_residual_windows =
        LargestResidualWindows(rows, options.residual_window_s, options.mismatch_windows);
  }

  // ---- Covariance of the fitted parameters (robust objective at the solution) ----
  std::vector<ParameterEntry> entries;
  ceres::Problem& problem = final_stage->problem();
  auto fitted = [&](double* block) {
    return problem.HasParameterBlock(block) && !problem.IsParameterBlockConstant(block);
  };
  for (int v = 0; v < n_valves; ++v) {
    const std::string name = ValveName(mc, v);
    entries.push_back({"rating_" + name, "L/min", store.rating[v].data(), 0, initial.rating[v][0]});
    static const char* kTimeNames[4] = {"delay_on_", "transition_on_", "delay_off_",
                                        "transition_off_"};
    for (int q = 0; q < 4; ++q) {
      entries.push_back(
          {kTimeNames[q] + name, "ms", store.timing[v].data(), q, initial.timing[v][q]});
    }
  }
  const std::size_t bulk_entry = entries.size();
  for (std::size_t b = 0; b < store.bulk.size(); ++b) {
    entries.push_back({per_log_bulk ? "bulk_modulus_log" + std::to_string(b + 1) : "bulk_modulus",
                       "MPa", &store.bulk[b], 0, initial.bulk[b]});
  }
  entries.push_back({"dead_volume_a", "cm^3", &store.dead_volume, 0, initial.dead_volume});
  entries.push_back({"transition_dp", "MPa", &store.dpt, 0, initial.dpt});
  entries.push_back({"sensor_lag", "ms", &store.sensor_lag, 0, initial.sensor_lag});
  ParameterUncertainty uncertainty;
  uncertainty.sigma.assign(entries.size(), kNaN);
  uncertainty.sigma_sandwich.assign(entries.size(), kNaN);
  if (options.compute_covariance && scale > 0.0) {
    uncertainty = EstimateUncertainty(final_stage.get(), entries, rows.log_index,
                                      summary.samples_used, scale, options);
  }
  const std::vector<double>& sigma = uncertainty.sigma;
  const std::vector<double>& sigma_sandwich = uncertainty.sigma_sandwich;
  summary.correlations = uncertainty.correlations;
  summary.hac_bandwidth = uncertainty.hac_bandwidth;

  // ---- Summary ----
  for (std::size_t e = 0; e < entries.size(); ++e) {
    FitParameter p;
    p.name = entries[e].name;
    p.unit = entries[e].unit;
    p.estimate = entries[e].block[entries[e].index];
    p.sigma = sigma[e];
    p.sigma_sandwich = sigma_sandwich[e];
    p.initial = entries[e].initial;
    p.fitted = fitted(entries[e].block);
    summary.parameters.push_back(p);
  }
  for (int v = 0; v < n_valves; ++v) {
    FitValveEstimate ve;
    ve.edge = mc.IsSupply(v) ? 'P' : 'T';
    ve.index = mc.IsSupply(v) ? v + 1 : v - mc.supply_count + 1;
    ve.rating_lpm = store.rating[v][0];
    const std::size_t base = static_cast<std::size_t>(v) * 5;
    ve.rating_lpm_sigma = sigma[base];
    ve.rating_lpm_sigma_sandwich = sigma_sandwich[base];
    ve.rating_dp_pa =
        v < mc.supply_count
            ? model.supply_valves[static_cast<std::size_t>(v)].rating_dp_pa
            : model.tank_valves[static_cast<std::size_t>(v - mc.supply_count)].rating_dp_pa;
    ve.delay_on_s = store.timing[v][0] * kSPerSolverTime;
    ve.transition_on_s = store.timing[v][1] * kSPerSolverTime;
    ve.delay_off_s = store.timing[v][2] * kSPerSolverTime;
    ve.transition_off_s = store.timing[v][3] * kSPerSolverTime;
    ve.delay_on_s_sigma = sigma[base + 1] * kSPerSolverTime;
    ve.transition_on_s_sigma = sigma[base + 2] * kSPerSolverTime;
    ve.delay_off_s_sigma = sigma[base + 3] * kSPerSolverTime;
    ve.transition_off_s_sigma = sigma[base + 4] * kSPerSolverTime;
    summary.valves.push_back(ve);
  }
  const std::size_t g = bulk_entry + store.bulk.size();  // dead volume, then dp_t
  summary.bulk_modulus_per_log = per_log_bulk;
  for (std::size_t li = 0; li < prepared.size(); ++li) {
    const std::size_t b = per_log_bulk ? li : 0;
    FitLogStatistics& ls = summary.logs[li];
    ls.bulk_modulus_pa = store.bulk[b] * kPaPerSolverBulk;
    ls.bulk_modulus_pa_sigma = sigma[bulk_entry + b] * kPaPerSolverBulk;
    ls.bulk_modulus_pa_sigma_sandwich = sigma_sandwich[bulk_entry + b] * kPaPerSolverBulk;
  }
  summary.bulk_modulus_pa = summary.logs.front().bulk_modulus_pa;
  summary.bulk_modulus_pa_sigma = summary.logs.front().bulk_modulus_pa_sigma;
  summary.bulk_modulus_pa_sigma_sandwich = summary.logs.front().bulk_modulus_pa_sigma_sandwich;
  summary.dead_volume_a_m3 = store.dead_volume * kM3PerSolverVolume;
  summary.dead_volume_a_m3_sigma = sigma[g] * kM3PerSolverVolume;
  summary.transition_dp_pa = store.dpt * kPaPerSolverDpt;
  summary.transition_dp_pa_sigma = sigma[g + 1] * kPaPerSolverDpt;
  summary.pressure_sensor_lag_s = store.sensor_lag * kSPerSolverTime;
  summary.pressure_sensor_lag_s_sigma = sigma[g + 2] * kSPerSolverTime;
  {
    const bool all_smooth =
        std::all_of(mc.smooth_ramp.begin(), mc.smooth_ramp.end(), [](bool b) { return b; });
    const bool any_smooth =
        std::any_of(mc.smooth_ramp.begin(), mc.smooth_ramp.end(), [](bool b) { return b; });
    summary.opening_shape = all_smooth ? "smooth" : any_smooth ? "mixed" : "linear";
  }
  summary.iterations = stage_result.iterations;
  summary.converged = stage_result.converged;
  summary.solver_message = stage_result.message;
  summary.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return summary;
}

}  // namespace digihyd
