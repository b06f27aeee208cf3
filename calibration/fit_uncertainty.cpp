#include "calibration/fit_uncertainty.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace digihyd {

Eigen::MatrixXd HacCovariance(const ceres::CRSMatrix& jacobian,
                              const std::vector<double>& residuals, const std::vector<int>& series,
                              int bandwidth, int* bandwidth_used, Eigen::MatrixXd* bread_out) {
  const int p = jacobian.num_cols;
  const int n = jacobian.num_rows;
  auto in = [&](int i) { return static_cast<std::size_t>(i) < series.size() && series[i] >= 0; };
  // Bandwidth from the lag-1 autocorrelation of the residual (within a log).
  int lag = bandwidth;
  if (lag <= 0) {
    double s0 = 0.0, s1 = 0.0;
    std::size_t count = 0;
    for (int i = 0; i < n; ++i) {
      if (!in(i)) continue;
      const double r = residuals[static_cast<std::size_t>(i)];
      s0 += r * r;
      ++count;
      if (i > 0 && in(i - 1) && series[i - 1] == series[i]) {
        s1 += r * residuals[static_cast<std::size_t>(i - 1)];
      }
    }
    const double rho = s0 > 0.0 ? std::clamp(s1 / s0, -0.97, 0.97) : 0.0;
    const double alpha = 4.0 * rho * rho / ((1 - rho) * (1 - rho) * (1 + rho) * (1 + rho));
    lag = static_cast<int>(std::ceil(1.1447 * std::cbrt(alpha * static_cast<double>(count))));
    lag = std::clamp(lag, 1, std::max(1, static_cast<int>(count / 4)));
  }
  *bandwidth_used = lag;
  // Dense score rows g_t (zero for rows left out).
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(n, p);
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(p, p);
  Eigen::VectorXd row(p);
  for (int i = 0; i < n; ++i) {
    if (!in(i)) continue;
    row.setZero();
    for (int k = jacobian.rows[i]; k < jacobian.rows[i + 1]; ++k) {
      row[jacobian.cols[k]] = jacobian.values[k];
    }
    jtj.selfadjointView<Eigen::Lower>().rankUpdate(row);
    g.row(i) = row.transpose() * residuals[static_cast<std::size_t>(i)];
  }
  jtj = jtj.selfadjointView<Eigen::Lower>();
  // Meat: G_0 + sum_l w_l (G_l + G_l') = G_0 + H + H', H = sum_t g_t h_t', h_t the Bartlett-
  // weighted sum of the earlier scores of the same log.
  Eigen::MatrixXd meat = g.transpose() * g;
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, p);
  for (int i = 0; i < n; ++i) {
    if (!in(i)) continue;
    for (int l = 1; l <= lag && i - l >= 0; ++l) {
      if (series[i - l] >= 0 && series[i - l] != series[i]) break;  // another log
      h.row(i) += (1.0 - static_cast<double>(l) / (lag + 1)) * g.row(i - l);
    }
  }
  const Eigen::MatrixXd cross = g.transpose() * h;
  meat += cross + cross.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(jtj);
  const Eigen::VectorXd& lambda = eig.eigenvalues();
  const double tol = 1e-12 * (p > 0 ? lambda.maxCoeff() : 0.0);
  Eigen::VectorXd inv(p);
  for (int k = 0; k < p; ++k) inv[k] = lambda[k] > tol ? 1.0 / lambda[k] : 0.0;
  const Eigen::MatrixXd bread =
      eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
  if (bread_out != nullptr) *bread_out = bread;
  return bread * meat * bread;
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
