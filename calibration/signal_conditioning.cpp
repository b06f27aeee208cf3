#include "calibration/signal_conditioning.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace digihyd {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMadToSigma = 1.4826;  // 1 / Phi^-1(3/4): MAD -> sigma for Gaussian noise

double MedianInPlace(std::vector<double>* v) {
  const std::size_t n = v->size();
  auto mid = v->begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(v->begin(), mid, v->end());
  const double upper = *mid;
  if (n % 2 == 1) return upper;
  const double lower = *std::max_element(v->begin(), mid);
  return 0.5 * (lower + upper);
}

}  // namespace

double RobustNoiseSigma(const std::vector<double>& x) {
  std::vector<double> d2;
  d2.reserve(x.size());
  for (std::size_t k = 1; k + 1 < x.size(); ++k) {
    const double v = x[k + 1] - 2.0 * x[k] + x[k - 1];
    if (std::isfinite(v)) d2.push_back(std::abs(v));
  }
  if (d2.empty()) return 0.0;
  // Var(x[k+1] - 2x[k] + x[k-1]) = 6 sigma^2 for white noise.
  return kMadToSigma * MedianInPlace(&d2) / std::sqrt(6.0);
}

std::size_t HampelFilter(const std::vector<double>& x, int half_width, double n_sigma,
                         double sigma_floor, std::vector<double>* cleaned,
                         std::vector<std::uint8_t>* flagged) {
  if (half_width < 1) throw std::invalid_argument("HampelFilter: half_width must be >= 1");
  const std::size_t n = x.size();
  cleaned->assign(x.begin(), x.end());
  flagged->assign(n, 0);
  const std::size_t width = static_cast<std::size_t>(2 * half_width + 1);
  std::vector<double> slopes, detrended, deviation;
  slopes.reserve(width);
  detrended.reserve(width);
  deviation.reserve(width);
  std::size_t count = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(x[k])) continue;
    const std::size_t lo = k >= static_cast<std::size_t>(half_width) ? k - half_width : 0;
    const std::size_t hi = std::min(n - 1, k + static_cast<std::size_t>(half_width));
    // Local trend: median of the first differences that do not involve sample k.
    slopes.clear();
    for (std::size_t j = lo; j < hi; ++j) {
      if (j == k || j + 1 == k) continue;
      if (std::isfinite(x[j]) && std::isfinite(x[j + 1])) slopes.push_back(x[j + 1] - x[j]);
    }
    const double slope = slopes.size() >= 2 ? MedianInPlace(&slopes) : 0.0;
    detrended.clear();
    for (std::size_t j = lo; j <= hi; ++j) {
      if (std::isfinite(x[j])) {
        detrended.push_back(x[j] - slope * (static_cast<double>(j) - static_cast<double>(k)));
      }
    }
    if (detrended.size() < 3) continue;
    deviation = detrended;
    const double median = MedianInPlace(&deviation);
    for (std::size_t j = 0; j < detrended.size(); ++j) {
      deviation[j] = std::abs(detrended[j] - median);
    }
    const double scale = std::max(kMadToSigma * MedianInPlace(&deviation), sigma_floor);
    if (std::abs(x[k] - median) > n_sigma * scale) {
      (*cleaned)[k] = median;
      (*flagged)[k] = 1;
      ++count;
    }
  }
  return count;
}

void LocalPolynomialFit(const std::vector<double>& t_s, const std::vector<double>& x,
                        int half_width, int order, std::vector<double>* value,
                        std::vector<double>* slope) {
  if (order < 1 || order > 4 || half_width < order) {
    throw std::invalid_argument("LocalPolynomialFit: need 1 <= order <= 4 and half_width >= order");
  }
  if (t_s.size() != x.size()) throw std::invalid_argument("LocalPolynomialFit: size mismatch");
  const std::size_t n = x.size();
  if (value != nullptr) value->assign(n, kNaN);
  if (slope != nullptr) slope->assign(n, kNaN);
  const std::size_t width = static_cast<std::size_t>(2 * half_width + 1);
  using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 5, 5>;
  using SmallVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 5, 1>;
  const int m = order + 1;
  Small normal(m, m);
  SmallVector rhs(m);
  double powers[5];
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(t_s[k])) continue;
    // Window of `width` samples around k, shifted to stay inside the record.
    std::size_t lo = k >= static_cast<std::size_t>(half_width) ? k - half_width : 0;
    if (lo + width > n) lo = n > width ? n - width : 0;
    const std::size_t hi = std::min(n, lo + width);
    // Scale time by the window span for conditioning.
    double t_first = kNaN, t_last = kNaN;
    for (std::size_t j = lo; j < hi; ++j) {
      if (!std::isfinite(t_s[j])) continue;
      if (std::isnan(t_first)) t_first = t_s[j];
      t_last = t_s[j];
    }
    const double span = std::max(std::abs(t_last - t_first), 1e-300);
    normal.setZero();
    rhs.setZero();
    int used = 0;
    for (std::size_t j = lo; j < hi; ++j) {
      if (!std::isfinite(x[j]) || !std::isfinite(t_s[j])) continue;
      const double u = (t_s[j] - t_s[k]) / span;
      powers[0] = 1.0;
      for (int p = 1; p < m; ++p) powers[p] = powers[p - 1] * u;
      for (int a = 0; a < m; ++a) {
        rhs(a) += powers[a] * x[j];
        for (int b = 0; b < m; ++b) normal(a, b) += powers[a] * powers[b];
      }
      ++used;
    }
    if (used < order + 2) continue;
    const SmallVector c = normal.ldlt().solve(rhs);
    if (value != nullptr) (*value)[k] = c(0);
    if (slope != nullptr) (*slope)[k] = c(1) / span;
  }
}

}  // namespace digihyd
