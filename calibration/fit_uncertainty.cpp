#include "calibration/fit_uncertainty.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace digihyd {

Eigen::MatrixXd ClusterSandwichCovariance(const ceres::CRSMatrix& jacobian,
                                          const std::vector<double>& residuals,
                                          const std::vector<int>& cluster, std::size_t* clusters) {
  const int p = jacobian.num_cols;
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(p, p);
  std::map<int, Eigen::VectorXd> score;  // J_c' psi_c per cluster
  Eigen::VectorXd row(p);
  for (int i = 0; i < jacobian.num_rows; ++i) {
    if (static_cast<std::size_t>(i) >= cluster.size() || cluster[i] < 0) continue;
    row.setZero();
    for (int k = jacobian.rows[i]; k < jacobian.rows[i + 1]; ++k) {
      row[jacobian.cols[k]] = jacobian.values[k];
    }
    jtj.selfadjointView<Eigen::Lower>().rankUpdate(row);
    auto [it, inserted] = score.try_emplace(cluster[i], Eigen::VectorXd::Zero(p));
    it->second += row * residuals[static_cast<std::size_t>(i)];
  }
  jtj = jtj.selfadjointView<Eigen::Lower>();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(jtj);
  const Eigen::VectorXd& lambda = eig.eigenvalues();
  const double tol = 1e-12 * (p > 0 ? lambda.maxCoeff() : 0.0);
  Eigen::VectorXd inv(p);
  for (int k = 0; k < p; ++k) inv[k] = lambda[k] > tol ? 1.0 / lambda[k] : 0.0;
  const Eigen::MatrixXd bread =
      eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
  Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(p, p);
  for (const auto& [c, g] : score) meat.selfadjointView<Eigen::Lower>().rankUpdate(g);
  meat = meat.selfadjointView<Eigen::Lower>();
  const double g_count = static_cast<double>(score.size());
  *clusters = score.size();
  const double correction = g_count > 1.0 ? g_count / (g_count - 1.0) : 1.0;
  return correction * bread * meat * bread;
}

std::vector<ResidualWindow> LargestResidualWindows(const ResidualSamples& s, double window_s,
                                                   int count) {
  struct Bin {
    double sum_sq = 0.0;
    std::size_t n = 0;
    std::size_t expected = 0;
  };
  std::map<std::pair<int, long>, Bin> bins;
  std::map<int, double> start;
  for (std::size_t i = 0; i < s.time_s.size(); ++i) {
    const int log = s.log_index[i];
    auto [it, inserted] = start.try_emplace(log, s.time_s[i]);
    const long w = static_cast<long>(std::floor((s.time_s[i] - it->second) / window_s));
    Bin& b = bins[{log, w}];
    ++b.expected;
    if (s.counted[i]) {
      b.sum_sq += s.residual[i] * s.residual[i];
      ++b.n;
    }
  }
  std::vector<ResidualWindow> windows;
  for (const auto& [key, b] : bins) {
    if (b.n == 0 || 2 * b.n < b.expected) continue;
    ResidualWindow w;
    w.log_index = key.first;
    w.t_begin_s = start[key.first] + static_cast<double>(key.second) * window_s;
    w.t_end_s = w.t_begin_s + window_s;
    w.rms = std::sqrt(b.sum_sq / static_cast<double>(b.n));
    windows.push_back(w);
  }
  std::sort(windows.begin(), windows.end(),
            [](const ResidualWindow& a, const ResidualWindow& b) { return a.rms > b.rms; });
  if (windows.size() > static_cast<std::size_t>(std::max(count, 0))) {
    windows.resize(static_cast<std::size_t>(std::max(count, 0)));
  }
  return windows;
}

}  // namespace digihyd
