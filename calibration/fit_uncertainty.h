#pragma once
// What a fit's residuals say about its own trustworthiness (calibration/valve_fit.h):
//
// - HAC (heteroskedasticity and autocorrelation consistent, Newey-West) covariance for
//   time-correlated residuals. With the Jacobian rows J_t of the (robustly weighted) residuals
//   psi_t at the solution, in time order, and g_t = J_t' psi_t,
//     Cov = (J'J)^+ [ G_0 + sum_{l=1..L} w_l (G_l + G_l') ] (J'J)^+ ,
//     G_l = sum_t g_t g_{t-l}',  w_l = 1 - l/(L+1) (Bartlett),
//   lags not crossing from one log into the next. Gauss-Newton's s^2 (J'J)^-1 assumes white
//   residuals and is too small when the residual is correlated over many samples (input
//   smoothing, window starts, and above all a model that does not match the rig).
//   Bandwidth L: Andrews' AR(1) plug-in, L = 1.1447 (alpha n)^(1/3),
//   alpha = 4 rho^2 / ((1 - rho)^2 (1 + rho)^2), rho = lag-1 autocorrelation of psi.
//   (J'J)^+ is the pseudo-inverse on the eigenvalues above 1e-12 of the largest, as Ceres'
//   DENSE_SVD covariance.
// - The windows of largest residual RMS (non-overlapping, fixed length, per log), for the
//   "model mismatch" report.

#include <cstddef>
#include <vector>

#include <ceres/crs_matrix.h>
#include <Eigen/Dense>

#include "calibration/valve_fit.h"

namespace digihyd {

// `series[i]` (>= 0) is the log of residual row i (rows in time order within a log), or -1 to
// leave the row out. bandwidth <= 0: automatic; *bandwidth_used gets the L used. Returns the
// covariance in the Jacobian's column units; `bread` (if not null) gets (J'J)^+ of the rows
// used, from which the Gauss-Newton covariance is s^2 (J'J)^+.
Eigen::MatrixXd HacCovariance(const ceres::CRSMatrix& jacobian,
                              const std::vector<double>& residuals, const std::vector<int>& series,
                              int bandwidth, int* bandwidth_used, Eigen::MatrixXd* bread = nullptr);

// Residual samples of one or more logs: log index, time, residual, and whether it counts
// (used and not discounted).
struct ResidualSamples {
  std::vector<int> log_index;
  std::vector<double> time_s;
  std::vector<double> residual;
  std::vector<std::uint8_t> counted;
};

// The `count` windows of `window_s` (aligned to each log's first residual time) with the
// largest residual RMS over counted samples, at least half a window of them, largest first.
std::vector<ResidualWindow> LargestResidualWindows(const ResidualSamples& samples, double window_s,
                                                   int count);

}  // namespace digihyd
