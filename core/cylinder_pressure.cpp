#include "core/cylinder_pressure.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/config.h"

namespace digihyd {

CylinderPressureTable::CylinderPressureTable(std::vector<double> theta_deg,
                                             std::vector<double> p_cyl_pa, double port_pressure_pa)
    : port_pa_(port_pressure_pa) {
  const std::string who = "cylinder pressure table";
  if (!(port_pressure_pa > 0.0) || !std::isfinite(port_pressure_pa)) {
    throw InputError(
        fmt::format("{}: port pressure must be > 0 Pa (absolute), got {}", who, port_pressure_pa));
  }
  if (theta_deg.size() != p_cyl_pa.size()) {
    throw InputError(
        fmt::format("{}: {} angles but {} pressures", who, theta_deg.size(), p_cyl_pa.size()));
  }
  if (theta_deg.empty()) throw InputError(who + ": no points");
  for (std::size_t i = 0; i < theta_deg.size(); ++i) {
    if (!std::isfinite(theta_deg[i]) || theta_deg[i] < 0.0 || theta_deg[i] > kDegPerCycle) {
      throw InputError(fmt::format("{}: point {}: crank angle must be in [0, 720] deg, got {}", who,
                                   i + 1, theta_deg[i]));
    }
    if (!(p_cyl_pa[i] > 0.0) || !std::isfinite(p_cyl_pa[i])) {
      throw InputError(
          fmt::format("{}: point {} (theta {} deg): pressure must be > 0 Pa (absolute), got {}",
                      who, i + 1, theta_deg[i], p_cyl_pa[i]));
    }
    if (i > 0 && !(theta_deg[i] > theta_deg[i - 1])) {
      throw InputError(
          fmt::format("{}: point {}: crank angle must be strictly increasing ({} deg after {} deg)",
                      who, i + 1, theta_deg[i], theta_deg[i - 1]));
    }
  }
  if (theta_deg.size() > 1 && theta_deg.back() - theta_deg.front() > kDegPerCycle) {
    throw InputError(who + ": must cover at most 720 deg");
  }
  // Close the period so that interpolation needs no special case.
  if (theta_deg.size() > 1 && theta_deg.back() < theta_deg.front() + kDegPerCycle) {
    theta_deg.push_back(theta_deg.front() + kDegPerCycle);
    p_cyl_pa.push_back(p_cyl_pa.front());
  }
  theta_deg_ = std::move(theta_deg);
  p_pa_ = std::move(p_cyl_pa);
  ComputeSlopes();
  if (theta_deg_.size() > 1) {
    // About one bucket per table interval, so that the lookup scans one or two points. Each
    // bucket starts a little below its edge, so rounding in the bucket index never skips the
    // right interval (the scan only moves forward).
    const std::size_t buckets = theta_deg_.size();
    buckets_per_deg_ = static_cast<double>(buckets) / kDegPerCycle;
    bucket_first_.resize(buckets);
    const double t0 = theta_deg_.front();
    for (std::size_t b = 0; b < buckets; ++b) {
      const double edge = t0 + static_cast<double>(b) / buckets_per_deg_ - 1e-9;
      auto it = std::upper_bound(theta_deg_.begin(), theta_deg_.end(), edge);
      bucket_first_[b] =
          it == theta_deg_.begin() ? 0 : static_cast<int>(it - theta_deg_.begin()) - 1;
    }
  }
}

void CylinderPressureTable::ComputeSlopes() {
  // Fritsch-Butland (monotone PCHIP) slopes, periodic: the closure point repeats the first.
  const std::size_t n = theta_deg_.size();
  slope_pa_per_deg_.assign(n, 0.0);
  if (n < 3) return;
  auto secant = [this](std::size_t k) {
    return (p_pa_[k + 1] - p_pa_[k]) / (theta_deg_[k + 1] - theta_deg_[k]);
  };
  auto width = [this](std::size_t k) { return theta_deg_[k + 1] - theta_deg_[k]; };
  auto blend = [](double h0, double d0, double h1, double d1) {
    if (d0 * d1 <= 0.0) return 0.0;  // extremum or flat: no overshoot
    return 3.0 * (h0 + h1) / ((2.0 * h1 + h0) / d0 + (h1 + 2.0 * h0) / d1);
  };
  for (std::size_t k = 1; k + 1 < n; ++k) {
    slope_pa_per_deg_[k] = blend(width(k - 1), secant(k - 1), width(k), secant(k));
  }
  // Node 0 and its periodic copy n-1: the intervals on either side of the wrap.
  slope_pa_per_deg_[0] = blend(width(n - 2), secant(n - 2), width(0), secant(0));
  slope_pa_per_deg_[n - 1] = slope_pa_per_deg_[0];
}

CylinderPressureTable CylinderPressureTable::NoLoad(double port_pressure_pa) {
  return CylinderPressureTable({0.0}, {port_pressure_pa}, port_pressure_pa);
}

CylinderPressureTable CylinderPressureTable::ConstantDifferential(double dp_pa,
                                                                  double port_pressure_pa) {
  if (!std::isfinite(dp_pa) || !(port_pressure_pa + dp_pa > 0.0)) {
    throw InputError(fmt::format(
        "constant cylinder pressure: p_port + dp must be > 0 Pa (absolute), got {} + {}",
        port_pressure_pa, dp_pa));
  }
  return CylinderPressureTable({0.0}, {port_pressure_pa + dp_pa}, port_pressure_pa);
}

double CylinderPressureTable::PressurePa(double theta_deg) const {
  if (theta_deg_.size() == 1) return p_pa_[0];
  const double t0 = theta_deg_.front();
  double a = theta_deg - t0;
  if (!(a >= 0.0 && a < kDegPerCycle)) a = WrapCrankAngleDeg(a);  // (no-op inside one period)
  const double x = t0 + a;
  // The interval [theta_k, theta_k+1) holding x, as upper_bound - 1 clamped to the last one.
  const std::size_t bucket =
      std::min(static_cast<std::size_t>(a * buckets_per_deg_), bucket_first_.size() - 1);
  std::size_t k = static_cast<std::size_t>(bucket_first_[bucket]);
  const std::size_t last = theta_deg_.size() - 2;
  while (k < last && theta_deg_[k + 1] <= x) ++k;
  // Cubic Hermite with monotone slopes: C1 in the crank angle, so the gas force the
  // integrator sees has no kink at every table point, and no overshoot between points.
  const double w = theta_deg_[k + 1] - theta_deg_[k];
  const double f = (x - theta_deg_[k]) / w;
  const double p0 = p_pa_[k], p1 = p_pa_[k + 1];
  const double m0 = slope_pa_per_deg_[k] * w, m1 = slope_pa_per_deg_[k + 1] * w;
  const double f2 = f * f, f3 = f2 * f;
  return (2.0 * f3 - 3.0 * f2 + 1.0) * p0 + (f3 - 2.0 * f2 + f) * m0 + (3.0 * f2 - 2.0 * f3) * p1 +
         (f3 - f2) * m1;
}

CylinderPressureTable CylinderPressureTable::Generate(const GeneratedCylinderPressureParams& p,
                                                      const EngineGeometry& geometry) {
  const std::string who = "generated cylinder pressure";
  ValidateEngineGeometry(geometry);
  auto finite = [](double v) { return std::isfinite(v); };
  if (!finite(p.dp_evo_pa) || !finite(p.evo_deg) || !finite(p.peak_deg) ||
      !finite(p.compression_start_deg)) {
    throw InputError(who + ": parameters must be finite numbers");
  }
  if (!(p.port_pressure_pa > 0.0) || !finite(p.port_pressure_pa)) {
    throw InputError(fmt::format("{}: port pressure must be > 0 Pa (absolute), got {}", who,
                                 p.port_pressure_pa));
  }
  const double p_evo = p.port_pressure_pa + p.dp_evo_pa;
  if (!(p_evo > 0.0)) {
    throw InputError(fmt::format(
        "{}: cylinder pressure at opening p_port + dp_evo = {} + {} Pa must be > 0 (absolute); "
        "raise the port pressure or the differential",
        who, p.port_pressure_pa, p.dp_evo_pa));
  }
  if (!(p.polytropic_exponent >= 1.0 && p.polytropic_exponent <= 2.0)) {
    throw InputError(fmt::format("{}: polytropic exponent must be in [1, 2], got {}", who,
                                 p.polytropic_exponent));
  }
  if (!(p.decay_constant_deg > 0.0) || !finite(p.decay_constant_deg)) {
    throw InputError(
        fmt::format("{}: decay constant must be > 0 deg, got {}", who, p.decay_constant_deg));
  }
  if (!(p.compression_ratio > 1.0) || !finite(p.compression_ratio)) {
    throw InputError(
        fmt::format("{}: compression ratio must be > 1, got {}", who, p.compression_ratio));
  }
  if (!(p.table_step_deg > 0.0 && p.table_step_deg <= 10.0)) {
    throw InputError(
        fmt::format("{}: table step must be in (0, 10] deg, got {}", who, p.table_step_deg));
  }
  if (!(p.combustion_duration_deg > 0.0 && p.combustion_duration_deg < 360.0)) {
    throw InputError(fmt::format("{}: combustion duration must be in (0, 360) deg, got {}", who,
                                 p.combustion_duration_deg));
  }
  // Angles relative to the peak, in [0, 720).
  const double a_evo = WrapCrankAngleDeg(p.evo_deg - p.peak_deg);
  const double a_cs = WrapCrankAngleDeg(p.compression_start_deg - p.peak_deg);
  const double a_soc = kDegPerCycle - p.combustion_duration_deg;
  if (!(a_evo > 0.0 && a_evo < a_cs && a_cs < a_soc)) {
    throw InputError(fmt::format(
        "{}: expected the order peak ({} deg) < opening ({} deg) < compression start ({} deg) < "
        "start of combustion ({} deg) within one cycle",
        who, p.peak_deg, p.evo_deg, p.compression_start_deg,
        p.peak_deg - p.combustion_duration_deg));
  }
  const double n = p.polytropic_exponent;
  const double cr = p.compression_ratio;
  const double v_evo = CylinderVolumeM3(geometry, cr, p.evo_deg);
  const double v_cs = CylinderVolumeM3(geometry, cr, p.compression_start_deg);
  const double p_peak = p_evo * std::pow(v_evo / CylinderVolumeM3(geometry, cr, p.peak_deg), n);
  const double p_cs =
      p.port_pressure_pa + p.dp_evo_pa * std::exp(-(a_cs - a_evo) / p.decay_constant_deg);

  auto pressure_at = [&](double theta) {
    const double a = WrapCrankAngleDeg(theta - p.peak_deg);
    if (a <= a_evo) return p_evo * std::pow(v_evo / CylinderVolumeM3(geometry, cr, theta), n);
    if (a <= a_cs) {
      return p.port_pressure_pa + p.dp_evo_pa * std::exp(-(a - a_evo) / p.decay_constant_deg);
    }
    const double p_comp = p_cs * std::pow(v_cs / CylinderVolumeM3(geometry, cr, theta), n);
    if (a < a_soc) return p_comp;
    const double tau = (a - a_soc) / p.combustion_duration_deg;
    const double s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    return p_comp + s * (p_peak - p_comp);
  };

  // Uniform grid plus the exact corner angles (EVO, CS, peak), so that linear interpolation
  // returns p_port + dp_evo exactly at EVO.
  const int count = std::max(2, static_cast<int>(std::lround(kDegPerCycle / p.table_step_deg)));
  const double step = kDegPerCycle / count;
  std::vector<double> theta;
  theta.reserve(static_cast<std::size_t>(count) + 4);
  for (int k = 0; k < count; ++k) theta.push_back(k * step);
  for (double corner :
       {p.evo_deg, p.compression_start_deg, p.peak_deg, p.peak_deg - p.combustion_duration_deg}) {
    theta.push_back(WrapCrankAngleDeg(corner));
  }
  std::sort(theta.begin(), theta.end());
  theta.erase(std::unique(theta.begin(), theta.end(),
                          [](double a, double b) { return std::abs(a - b) < 1e-9; }),
              theta.end());
  std::vector<double> pressure(theta.size());
  for (std::size_t i = 0; i < theta.size(); ++i) pressure[i] = pressure_at(theta[i]);
  return CylinderPressureTable(std::move(theta), std::move(pressure), p.port_pressure_pa);
}

}  // namespace digihyd
