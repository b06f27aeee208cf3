#pragma once
// Solve and covariance of the valve-bank fit (calibration/valve_fit.h), internal to the fit:
//
// - one Ceres problem per stage over the segments of calibration/fit_residual_model.h, the
//   bounded parameters (B per log or shared, V_A0, dp_t, per valve rating and four times), the
//   ones not fitted held constant;
// - solved with the residual's robust scale (1.4826*MAD) re-estimated before each pass, the
//   loss (Huber/Cauchy) applied per sample;
// - at the solution: Gauss-Newton covariance s^2 (J'J)^-1 (Ceres DENSE_SVD, scaled by the
//   reduced chi-square of the robust objective), the strongest correlations, and the HAC
//   sandwich (calibration/fit_uncertainty.h) with the same robust weighting.

#include <memory>
#include <string>
#include <vector>

#include <ceres/ceres.h>

#include "calibration/fit_residual_model.h"
#include "calibration/valve_fit.h"

namespace digihyd::fit {

// One least-squares problem (stage 1: equation error, stage 2: output error) over `segments`,
// whose parameter blocks live in `store`.
class StageProblem {
 public:
  StageProblem(bool output_error, std::vector<Segment>* segments, const ModelConstants* mc,
               ParameterStore* store, const FitOptions& o, const FitModel& model);

  ceres::Problem& problem() { return *problem_; }
  ResidualContext& context() { return context_; }
  const std::vector<ceres::ResidualBlockId>& ids() const { return ids_; }
  bool output_error() const { return output_error_; }
  // Solver settings for this problem's structure: with free window starts (each in one residual
  // block) they are eliminated first (DENSE_SCHUR), else DENSE_QR.
  void ConfigureLinearSolver(ceres::Solver::Options* options) const;
  // Whether `block` is one of the free window starts (a nuisance local to its window).
  bool IsWindowStart(const double* block) const;

  // Raw residuals (stage unit) of every sample, in segment order.
  std::vector<double> RawResiduals();
  // Mask of residuals that exist (sample usable) in the same order as RawResiduals.
  std::vector<std::uint8_t> ResidualExists() const;

 private:
  template <typename Functor, int kWidth>
  ceres::CostFunction* MakeCostWithStride(const Segment& s, int residuals);
  template <typename Functor>
  ceres::CostFunction* MakeCost(int active, const Segment& s, int residuals);

  bool output_error_;
  std::vector<Segment>* segments_;
  const ModelConstants* mc_;
  ParameterStore* store_;
  ResidualContext context_;
  std::unique_ptr<ceres::Problem> problem_;
  std::vector<ceres::ResidualBlockId> ids_;
};

std::unique_ptr<ceres::LossFunction> MakeLoss(FitLoss loss, double scale);

// 1.4826 * median |r| over the residuals that exist.
double RobustScale(const std::vector<double>& r, const std::vector<std::uint8_t>& exists);

struct StageResult {
  int iterations = 0;
  bool converged = false;
  std::string message;
  double final_cost = 0.0;
};

// Solves with the robust scale re-estimated from the residuals before each pass.
StageResult SolveStage(StageProblem* stage, const FitOptions& o, int max_iterations, int passes);

// FitOptions::OpeningShape::kSelect after stage 2 was solved with the shape in `mc` (one for
// every valve): the other shape, started from `store`'s estimates, judged on the same clipped
// residual (each sample's square capped at loss_scale robust scales of the first, Huber-like).
// It is screened by a short solve (one robust pass, at most 3 iterations) and solved in full
// only when already better, which halves the usual cost. If it wins, mc, store, windows, stage
// and result are replaced by the other shape's.
struct OpeningShapeChoice {
  double rms_linear = 0.0, rms_smooth = 0.0;  // clipped residual rms, stage unit
  bool screened = false;                      // the other shape lost after its screening
  bool switched = false;                      // the other shape was kept
  int iterations = 0;                         // solver iterations spent on the other shape
};
OpeningShapeChoice SelectOpeningShape(const FitOptions& o, const FitModel& model,
                                      ModelConstants* mc, ParameterStore* store,
                                      std::vector<Segment>* windows,
                                      std::unique_ptr<StageProblem>* stage, StageResult* result);

// A reported parameter: one scalar of a parameter block (solver units).
struct ParameterEntry {
  std::string name, unit;
  double* block = nullptr;
  int index = 0;
  double initial = 0.0;
};

struct ParameterUncertainty {
  std::vector<double> sigma;                 // Gauss-Newton, per entry (NaN: not fitted / unknown)
  std::vector<double> sigma_sandwich;        // HAC sandwich, per entry
  std::vector<CorrelatedPair> correlations;  // strongest first
  int hac_bandwidth = 0;
};

// The Jacobian's first `reported` columns with every later (nuisance) column profiled out:
// each row may have at most one nonzero nuisance entry (a window start acts in its window
// only). The covariance of the reported parameters from the result equals the reported block of
// the full covariance (Frisch-Waugh-Lovell), for Gauss-Newton and the sandwich alike.
ceres::CRSMatrix ProfileOutNuisance(const ceres::CRSMatrix& jacobian, int reported);

// Both covariances of `entries` at the solution of `stage` with the robust objective at
// `scale`. `series` is the log index of every residual row (problem order), samples_used the
// rows with a residual (degrees of freedom).
ParameterUncertainty EstimateUncertainty(StageProblem* stage,
                                         const std::vector<ParameterEntry>& entries,
                                         const std::vector<int>& series, std::size_t samples_used,
                                         double scale, const FitOptions& o);

}  // namespace digihyd::fit
