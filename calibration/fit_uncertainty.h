#pragma once
// What a fit's residuals say about its own trustworthiness (calibration/valve_fit.h):
//
// - Cluster-robust ("sandwich") covariance for time-correlated residuals. With the Jacobian J
//   of the (robustly weighted) residuals psi at the solution and clusters c of consecutive
//   samples taken as independent of each other,
//     Cov = G/(G-1) * (J'J)^+ [ sum_c (J_c' psi_c)(J_c' psi_c)' ] (J'J)^+ ,
//   which does not assume white residuals inside a cluster (Gauss-Newton's s^2 (J'J)^-1 does,
//   and is too small by about the square root of the residual's correlation length in samples
//   when the model does not match the rig). (J'J)^+ is the pseudo-inverse on the eigenvalues
//   above 1e-12 of the largest, as Ceres' DENSE_SVD covariance.
// - The windows of largest residual RMS (non-overlapping, fixed length, per log), for the
//   "model mismatch" report.

#include <cstddef>
#include <vector>

#include <ceres/crs_matrix.h>
#include <Eigen/Dense>

#include "calibration/valve_fit.h"

namespace digihyd {

// `cluster[i]` (>= 0) is the cluster of residual row i, or -1 to leave the row out. Returns the
// covariance in the Jacobian's column units; *clusters = the number of non-empty clusters.
Eigen::MatrixXd ClusterSandwichCovariance(const ceres::CRSMatrix& jacobian,
                                          const std::vector<double>& residuals,
                                          const std::vector<int>& cluster, std::size_t* clusters);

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
