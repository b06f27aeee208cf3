#include "calibration/fit_solve.h"

#include <ceres/dynamic_autodiff_cost_function.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>

#include "calibration/fit_uncertainty.h"
#include "calibration/log_conditioning.h"

namespace digihyd::fit {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

ceres::CRSMatrix ProfileOutNuisance(const ceres::CRSMatrix& j, int reported) {
  // Each nuisance column n: c_n = (sum_t J_tn J_t,:) / (sum_t J_tn^2) over its rows, then
  // J~_t = J_t,: - J_tn c_n (least-squares residual of the reported columns on it).
  const int p = reported;
  std::vector<double> dd(static_cast<std::size_t>(std::max(j.num_cols - p, 0)), 0.0);
  Eigen::MatrixXd cross = Eigen::MatrixXd::Zero(p, std::max(j.num_cols - p, 0));
  std::vector<int> nuisance_of_row(static_cast<std::size_t>(j.num_rows), -1);
  for (int i = 0; i < j.num_rows; ++i) {
    int n = -1;
    double jn = 0.0;
    for (int k = j.rows[i]; k < j.rows[i + 1]; ++k) {
      if (j.cols[k] < p || j.values[k] == 0.0) continue;
      if (n >= 0) throw std::logic_error("ProfileOutNuisance: two nuisance columns in one row");
      n = j.cols[k] - p;
      jn = j.values[k];
    }
    if (n < 0) continue;
    nuisance_of_row[static_cast<std::size_t>(i)] = n;
    dd[static_cast<std::size_t>(n)] += jn * jn;
    for (int k = j.rows[i]; k < j.rows[i + 1]; ++k) {
      if (j.cols[k] < p) cross(j.cols[k], n) += jn * j.values[k];
    }
  }
  for (std::size_t n = 0; n < dd.size(); ++n) {
    if (dd[n] > 0.0) cross.col(static_cast<Eigen::Index>(n)) /= dd[n];
  }
  ceres::CRSMatrix out;
  out.num_rows = j.num_rows;
  out.num_cols = p;
  out.rows.push_back(0);
  std::vector<double> dense(static_cast<std::size_t>(p));
  std::vector<std::uint8_t> present(static_cast<std::size_t>(p));
  for (int i = 0; i < j.num_rows; ++i) {
    std::fill(dense.begin(), dense.end(), 0.0);
    std::fill(present.begin(), present.end(), 0);
    double jn = 0.0;
    for (int k = j.rows[i]; k < j.rows[i + 1]; ++k) {
      if (j.cols[k] < p) {
        dense[static_cast<std::size_t>(j.cols[k])] = j.values[k];
        present[static_cast<std::size_t>(j.cols[k])] = 1;
      } else if (j.values[k] != 0.0) {
        jn = j.values[k];
      }
    }
    const int n = nuisance_of_row[static_cast<std::size_t>(i)];
    for (int c = 0; c < p; ++c) {
      double v = dense[static_cast<std::size_t>(c)];
      if (n >= 0) v -= jn * cross(c, n);
      if (present[static_cast<std::size_t>(c)] || v != 0.0) {
        out.cols.push_back(c);
        out.values.push_back(v);
      }
    }
    out.rows.push_back(static_cast<int>(out.cols.size()));
  }
  return out;
}

template <typename Functor, int kWidth>
ceres::CostFunction* StageProblem::MakeCostWithStride(const Segment& s, int residuals) {
  auto* c =
      new ceres::DynamicAutoDiffCostFunction<Functor, kWidth>(new Functor{&s, mc_, &context_});
  for (int g = 0; g < kGlobalBlocks; ++g) c->AddParameterBlock(1);
  for (std::size_t j = 0; j < s.tracks.size(); ++j) {
    c->AddParameterBlock(1);
    if (s.timing_block[j] >= 0) c->AddParameterBlock(4);
  }
  if (s.start_block >= 0) c->AddParameterBlock(1);
  c->SetNumResiduals(residuals);
  return c;
}
template <typename Functor>
ceres::CostFunction* StageProblem::MakeCost(int active, const Segment& s, int residuals) {
  if (active <= 4) return MakeCostWithStride<Functor, 4>(s, residuals);
  if (active <= 8) return MakeCostWithStride<Functor, 8>(s, residuals);
  if (active <= 16) return MakeCostWithStride<Functor, 16>(s, residuals);
  // 17..24: a 3+3 window with three valves switching, B, its start and the sensor lag (a Jet of
  // 32 doubled the stage-2 time against 24).
  if (active <= 24) return MakeCostWithStride<Functor, 24>(s, residuals);
  return MakeCostWithStride<Functor, 32>(s, residuals);
}

StageProblem::StageProblem(bool output_error, std::vector<Segment>* segments,
                           const ModelConstants* mc, ParameterStore* store, const FitOptions& o,
                           const FitModel& model)
    : output_error_(output_error), segments_(segments), mc_(mc), store_(store) {
  context_.cubic_position = o.cubic_position;
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_ = std::make_unique<ceres::Problem>(po);
  const bool free_start = output_error_ && o.fit_window_start;
  if (free_start && store_->window_start.size() != segments_->size()) {
    // Fresh: from the smoothed measurement (a store carried over keeps its solved starts).
    store_->window_start.resize(segments_->size());
    for (std::size_t w = 0; w < segments_->size(); ++w) {
      store_->window_start[w] = std::max((*segments_)[w].p_a0, mc_->p_min_pa) / kPaPerSolverBulk;
    }
  }
  for (std::size_t w = 0; w < segments_->size(); ++w) {
    Segment& s = (*segments_)[w];
    std::vector<double*> blocks = {&store_->bulk[s.bulk_index], &store_->dead_volume, &store_->dpt,
                                   &store_->sensor_lag};
    s.rating_block.clear();
    s.timing_block.clear();
    for (const ValveTrack& tr : s.tracks) {
      s.rating_block.push_back(static_cast<int>(blocks.size()));
      blocks.push_back(store_->rating[static_cast<std::size_t>(tr.valve)].data());
      if (tr.count > 0) {
        s.timing_block.push_back(static_cast<int>(blocks.size()));
        blocks.push_back(store_->timing[static_cast<std::size_t>(tr.valve)].data());
      } else {
        s.timing_block.push_back(-1);
      }
    }
    s.start_block = -1;
    if (free_start) {
      s.start_block = static_cast<int>(blocks.size());
      blocks.push_back(&store_->window_start[w]);
    }
    const int residuals = static_cast<int>(output_error_ ? s.end - s.begin - 1 : s.end - s.begin);
    // Jet width from the number of parameters that get derivatives in this segment.
    int active = 1 + (o.fit_dead_volume ? 1 : 0) + (o.fit_transition_pressure ? 1 : 0) +
                 (output_error_ && o.fit_sensor_lag ? 1 : 0);
    for (std::size_t j = 0; j < s.tracks.size(); ++j) {
      active += 1 + (s.timing_block[j] >= 0 && o.fit_timing ? 4 : 0);
    }
    if (free_start) ++active;
    ceres::CostFunction* cost = output_error_ ? MakeCost<OutputErrorCost>(active, s, residuals)
                                              : MakeCost<EquationErrorCost>(active, s, residuals);
    ids_.push_back(problem_->AddResidualBlock(cost, nullptr, blocks));
  }
  // Constant and bounded parameters.
  auto bound = [&](double* block, int index, double lo, double hi) {
    if (!problem_->HasParameterBlock(block)) return;
    problem_->SetParameterLowerBound(block, index, lo);
    problem_->SetParameterUpperBound(block, index, hi);
  };
  for (double& b : store_->bulk) bound(&b, 0, 50.0, 20000.0);
  if (free_start) {
    for (double& p0 : store_->window_start) {
      bound(&p0, 0, mc_->p_min_pa / kPaPerSolverBulk, 200.0);
    }
  }
  if (problem_->HasParameterBlock(&store_->dead_volume)) {
    if (o.fit_dead_volume) {
      bound(&store_->dead_volume, 0, 0.2 * model.dead_volume_a_m3 / kM3PerSolverVolume,
            5.0 * model.dead_volume_a_m3 / kM3PerSolverVolume);
    } else {
      problem_->SetParameterBlockConstant(&store_->dead_volume);
    }
  }
  if (problem_->HasParameterBlock(&store_->sensor_lag)) {
    if (output_error_ && o.fit_sensor_lag) {
      // Within a sample interval either way (the delay interpolates between two samples); a
      // negative lag is not physical but keeps an ideal sensor an interior point.
      double interval = o.max_sensor_lag_s;
      const PreparedLog* last = nullptr;
      for (const Segment& seg : *segments_) {
        if (seg.log == last) continue;
        last = seg.log;
        interval = std::min(interval, MedianSampleInterval(*seg.log));
      }
      const double limit = interval / kSPerSolverTime;
      store_->sensor_lag = std::clamp(store_->sensor_lag, -0.5 * limit, limit);
      bound(&store_->sensor_lag, 0, -0.5 * limit, limit);
    } else {
      problem_->SetParameterBlockConstant(&store_->sensor_lag);
    }
  }
  if (problem_->HasParameterBlock(&store_->dpt)) {
    if (o.fit_transition_pressure) {
      bound(&store_->dpt, 0, 0.002, 2.0);
    } else {
      problem_->SetParameterBlockConstant(&store_->dpt);
    }
  }
  for (std::size_t v = 0; v < store_->rating.size(); ++v) {
    const double initial = store_->rating[v][0];
    bound(store_->rating[v].data(), 0, 0.05 * initial, 20.0 * initial);
    double* tb = store_->timing[v].data();
    if (!problem_->HasParameterBlock(tb)) continue;
    if (!o.fit_timing) {
      problem_->SetParameterBlockConstant(tb);
      continue;
    }
    const double max_delay = o.max_delay_s / kSPerSolverTime;
    const double max_transition = o.max_transition_s / kSPerSolverTime;
    bound(tb, 0, 0.0, max_delay);
    bound(tb, 1, 0.01, max_transition);
    bound(tb, 2, 0.0, max_delay);
    bound(tb, 3, 0.01, max_transition);
  }
}

void StageProblem::ConfigureLinearSolver(ceres::Solver::Options* options) const {
  options->linear_solver_type = ceres::DENSE_QR;
  if (store_->window_start.empty() || segments_->empty() || segments_->front().start_block < 0) {
    return;
  }
  // A few hundred window starts beside ~30 shared parameters: DENSE_QR on every column cost
  // 10x the solve time; the Schur complement leaves a system of the shared ones only.
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  std::vector<double*> blocks;
  problem_->GetParameterBlocks(&blocks);
  for (double* b : blocks) ordering->AddElementToGroup(b, 1);
  for (double& p0 : store_->window_start) {
    if (problem_->HasParameterBlock(&p0)) ordering->AddElementToGroup(&p0, 0);
  }
  options->linear_solver_type = ceres::DENSE_SCHUR;
  options->linear_solver_ordering = ordering;
}

bool StageProblem::IsWindowStart(const double* block) const {
  const std::vector<double>& w = store_->window_start;
  return !w.empty() && block >= w.data() && block < w.data() + w.size();
}

std::vector<double> StageProblem::RawResiduals() {
  const ResidualContext saved = context_;
  context_.scale = 1.0;
  context_.loss = nullptr;
  ceres::Problem::EvaluateOptions eo;
  eo.residual_blocks = ids_;
  double cost = 0.0;
  std::vector<double> r;
  problem_->Evaluate(eo, &cost, &r, nullptr, nullptr);
  context_ = saved;
  return r;
}

std::vector<std::uint8_t> StageProblem::ResidualExists() const {
  std::vector<std::uint8_t> m;
  for (const Segment& s : *segments_) {
    const PreparedLog& log = *s.log;
    const std::size_t first = output_error_ ? s.begin + 1 : s.begin;
    for (std::size_t i = first; i < s.end; ++i) {
      bool ok = log.usable[i] != 0;
      if (output_error_) {
        ok = ok && std::isfinite(log.pa_meas[i]);
      } else {
        ok = ok && std::isfinite(log.dpa1[i]) && std::isfinite(log.v1[i]) &&
             std::isfinite(log.pa1[i]) && std::isfinite(log.y1[i]);
      }
      m.push_back(ok ? 1 : 0);
    }
  }
  return m;
}

std::unique_ptr<ceres::LossFunction> MakeLoss(FitLoss loss, double scale) {
  switch (loss) {
    case FitLoss::kNone:
      return nullptr;
    case FitLoss::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case FitLoss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
  }
  return nullptr;
}

double RobustScale(const std::vector<double>& r, const std::vector<std::uint8_t>& exists) {
  std::vector<double> v;
  v.reserve(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (exists[i]) v.push_back(r[i]);
  }
  return kMadToSigma * MedianAbs(std::move(v));
}

StageResult SolveStage(StageProblem* stage, const FitOptions& o, int max_iterations, int passes) {
  StageResult result;
  const std::vector<std::uint8_t> exists = stage->ResidualExists();
  std::unique_ptr<ceres::LossFunction> loss;
  for (int pass = 0; pass < std::max(1, passes); ++pass) {
    const double scale = RobustScale(stage->RawResiduals(), exists);
    if (!(scale > 0.0) || !std::isfinite(scale)) break;  // an exact fit: nothing to do
    loss = MakeLoss(o.loss, o.loss_scale);
    stage->context().scale = scale;
    stage->context().loss = loss.get();
    ceres::Solver::Options so;
    stage->ConfigureLinearSolver(&so);
    so.max_num_iterations = max_iterations;
    so.num_threads = o.num_threads;
    so.function_tolerance = o.function_tolerance;
    so.parameter_tolerance = 1e-8;
    so.gradient_tolerance = 1e-10;
    so.logging_type = ceres::SILENT;
    if (std::getenv("DIGIHYD_FIT_TRACE") != nullptr) {
      so.logging_type = ceres::PER_MINIMIZER_ITERATION;
      so.minimizer_progress_to_stdout = true;
    }
    ceres::Solver::Summary summary;
    ceres::Solve(so, &stage->problem(), &summary);
    result.iterations += static_cast<int>(summary.iterations.size());
    result.converged = summary.termination_type == ceres::CONVERGENCE;
    result.message = summary.message;
    result.final_cost = summary.final_cost;
  }
  stage->context().loss = nullptr;  // `loss` dies here; callers install their own
  return result;
}

namespace {

// Rms of the residuals that exist, each square capped at cap^2.
double ClippedRms(StageProblem* stage, const std::vector<std::uint8_t>& exists, double cap) {
  const std::vector<double> r = stage->RawResiduals();
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (!exists[i]) continue;
    sum += std::min(r[i] * r[i], cap * cap);
    ++n;
  }
  return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

}  // namespace

OpeningShapeChoice SelectOpeningShape(const FitOptions& o, const FitModel& model,
                                      ModelConstants* mc, ParameterStore* store,
                                      std::vector<Segment>* windows,
                                      std::unique_ptr<StageProblem>* stage, StageResult* result) {
  OpeningShapeChoice choice;
  const std::vector<std::uint8_t> exists = (*stage)->ResidualExists();
  const double cap = o.loss_scale * RobustScale((*stage)->RawResiduals(), exists);
  const bool first_smooth = !mc->smooth_ramp.empty() && mc->smooth_ramp[0];
  ModelConstants other_mc = *mc;
  other_mc.smooth_ramp.assign(mc->smooth_ramp.size(), !first_smooth);
  ParameterStore other_store = *store;
  std::vector<Segment> other_windows = *windows;
  StageProblem other(true, &other_windows, &other_mc, &other_store, o, model);
  StageResult r_other = SolveStage(&other, o, std::min(o.max_iterations, 3), 1);
  choice.iterations += r_other.iterations;
  const double rms_first = ClippedRms(stage->get(), exists, cap);
  double rms_other = ClippedRms(&other, exists, cap);
  choice.screened = rms_other >= rms_first;
  if (rms_other < rms_first) {
    r_other = SolveStage(&other, o, o.max_iterations, o.robust_passes);
    choice.iterations += r_other.iterations;
    rms_other = ClippedRms(&other, exists, cap);
  }
  (first_smooth ? choice.rms_smooth : choice.rms_linear) = rms_first;
  (first_smooth ? choice.rms_linear : choice.rms_smooth) = rms_other;
  choice.switched = rms_other < rms_first;
  if (choice.switched) {
    *mc = other_mc;
    *store = other_store;
    *windows = other_windows;
    *stage = std::make_unique<StageProblem>(true, windows, mc, store, o, model);
    *result = r_other;
  }
  return choice;
}

ParameterUncertainty EstimateUncertainty(StageProblem* final_stage,
                                         const std::vector<ParameterEntry>& entries,
                                         const std::vector<int>& series, std::size_t samples_used,
                                         double scale, const FitOptions& options) {
  ParameterUncertainty out;
  ceres::Problem& problem = final_stage->problem();
  auto fitted = [&](double* block) {
    return problem.HasParameterBlock(block) && !problem.IsParameterBlockConstant(block);
  };
  std::vector<double*> cov_blocks;
  for (const ParameterEntry& e : entries) {
    if (fitted(e.block) &&
        std::find(cov_blocks.begin(), cov_blocks.end(), e.block) == cov_blocks.end()) {
      cov_blocks.push_back(e.block);
    }
  }
  std::vector<double> sigma(entries.size(), kNaN);
  std::vector<double> sigma_sandwich(entries.size(), kNaN);
  if (options.compute_covariance && !cov_blocks.empty() && scale > 0.0) {
    std::unique_ptr<ceres::LossFunction> loss = MakeLoss(options.loss, options.loss_scale);
    final_stage->context().scale = scale;
    final_stage->context().loss = loss.get();
    // The Jacobian of the robust residual psi over the reported blocks, every other fitted block
    // but the window starts, and last the window starts (nuisance, profiled out below). Leaving a
    // fitted block out would give the covariance conditional on it, too small.
    std::vector<double*> columns = cov_blocks;
    std::vector<double*> all_blocks, starts;
    problem.GetParameterBlocks(&all_blocks);
    for (double* b : all_blocks) {
      if (!fitted(b) || std::find(columns.begin(), columns.end(), b) != columns.end()) continue;
      (final_stage->IsWindowStart(b) ? starts : columns).push_back(b);
    }
    int reported = 0;
    for (double* b : columns) reported += problem.ParameterBlockSize(b);
    columns.insert(columns.end(), starts.begin(), starts.end());
    std::vector<int> offset(columns.size());
    int total = 0;
    for (std::size_t a = 0; a < columns.size(); ++a) {
      offset[a] = total;
      total += problem.ParameterBlockSize(columns[a]);
    }
    ceres::Problem::EvaluateOptions eo;
    eo.residual_blocks = final_stage->ids();
    eo.parameter_blocks = columns;
    double cost = 0.0;
    std::vector<double> psi;
    ceres::CRSMatrix jacobian;
    problem.Evaluate(eo, &cost, &psi, nullptr, &jacobian);
    const ceres::CRSMatrix profiled = ProfileOutNuisance(jacobian, reported);
    // Gauss-Newton: s^2 (J'J)^+ with s^2 the reduced chi-square of the robust objective (dof over
    // every fitted scalar, nuisance included); HAC: the Newey-West sandwich on the same rows.
    // Columns left out by profiling give the marginal covariance of the reported ones
    // (Frisch-Waugh-Lovell), for both.
    Eigen::MatrixXd bread;
    const Eigen::MatrixXd sandwich =
        HacCovariance(profiled, psi, series, options.hac_bandwidth, &out.hac_bandwidth, &bread);
    const double dof = static_cast<double>(samples_used) - total;
    const double s2 = dof > 0 ? 2.0 * cost / dof : 1.0;
    std::vector<int> position(entries.size(), -1);
    for (std::size_t e = 0; e < entries.size(); ++e) {
      auto it = std::find(cov_blocks.begin(), cov_blocks.end(), entries[e].block);
      if (it == cov_blocks.end()) continue;
      const int pos = offset[static_cast<std::size_t>(it - cov_blocks.begin())] + entries[e].index;
      position[e] = pos;
      const double var = bread(pos, pos) * s2;
      sigma[e] = var > 0.0 ? std::sqrt(var) : kNaN;
      const double var_hac = sandwich(pos, pos);
      sigma_sandwich[e] = var_hac > 0.0 ? std::sqrt(var_hac) : kNaN;
    }
    for (std::size_t a = 0; a < entries.size(); ++a) {
      for (std::size_t b = a + 1; b < entries.size(); ++b) {
        if (position[a] < 0 || position[b] < 0) continue;
        const double caa = bread(position[a], position[a]);
        const double cbb = bread(position[b], position[b]);
        const double cab = bread(position[a], position[b]);
        if (caa > 0.0 && cbb > 0.0) {
          out.correlations.push_back(
              {entries[a].name, entries[b].name, cab / std::sqrt(caa * cbb)});
        }
      }
    }
    std::sort(out.correlations.begin(), out.correlations.end(),
              [](const CorrelatedPair& x, const CorrelatedPair& y) {
                return std::abs(x.correlation) > std::abs(y.correlation);
              });
    if (out.correlations.size() > static_cast<std::size_t>(options.correlation_pairs)) {
      out.correlations.resize(static_cast<std::size_t>(options.correlation_pairs));
    }
    final_stage->context().loss = nullptr;
  }

  out.sigma = std::move(sigma);
  out.sigma_sandwich = std::move(sigma_sandwich);
  return out;
}

}  // namespace digihyd::fit
