#pragma once
// Signal conditioning for fitting measured rig signals.
//
// - RobustNoiseSigma: white-noise level from second differences,
//     sigma = 1.4826 * median|x[k+1] - 2 x[k] + x[k-1]| / sqrt(6),
//   insensitive to the smooth signal (at 10 kHz its second difference is far below the noise)
//   and to isolated glitches (median).
// - HampelFilter (detrended): over the window w = k-h..k+h, remove the local trend s = median of
//   the first differences not involving sample k, d_j = x_j - s (j - k); a sample is a glitch
//   when |x_k - median(d)| > n_sigma * max(1.4826*MAD(d), sigma_floor), and is replaced by
//   median(d). The detrending keeps a glitch on a fast ramp (a position dropout while the
//   actuator moves) from hiding in the ramp's own spread; ramps and their corners are not
//   flagged.
// - LocalPolynomialFit: Savitzky-Golay generalised to the actual sample times: a least-squares
//   polynomial of degree `order` in (t - t_k) over the samples k-h..k+h that are finite (the
//   window is shifted inside the record at the ends); value and slope at t_k. Non-uniform
//   sampling and missing samples are handled; NaN where fewer than order+2 samples remain.
// NaN samples are ignored everywhere (they stay NaN in the outputs of the filters).

#include <cstddef>
#include <cstdint>
#include <vector>

namespace digihyd {

double RobustNoiseSigma(const std::vector<double>& x);

// Returns the number of samples flagged; `cleaned` and `flagged` get x.size() entries.
std::size_t HampelFilter(const std::vector<double>& x, int half_width, double n_sigma,
                         double sigma_floor, std::vector<double>* cleaned,
                         std::vector<std::uint8_t>* flagged);

// `value` and/or `slope` (d/dt) may be null. Requires 1 <= order <= 4, half_width >= order.
void LocalPolynomialFit(const std::vector<double>& t_s, const std::vector<double>& x,
                        int half_width, int order, std::vector<double>* value,
                        std::vector<double>* slope);

}  // namespace digihyd
