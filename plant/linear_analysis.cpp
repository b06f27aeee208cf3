#include "plant/linear_analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include "core/config.h"
#include "core/csv.h"
#include "core/cylinder_pressure.h"
#include "plant/actuator_plant.h"
#include "plant/plant_state.h"

namespace digihyd {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 180.0 / units::kPi;
constexpr int kBisectionSteps = 80;  // on log frequency: far below double resolution

double HzToRadS(double f_hz) { return 2.0 * units::kPi * f_hz; }

void RequirePositive(double value, const char* name) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw InputError(std::string("linear model: ") + name + " must be > 0, got " +
                     std::to_string(value));
  }
}
void RequireNonNegative(double value, const char* name) {
  if (!(value >= 0.0) || !std::isfinite(value)) {
    throw InputError(std::string("linear model: ") + name + " must be >= 0, got " +
                     std::to_string(value));
  }
}

void ValidateOptions(const LinearAnalysisOptions& o) {
  if (!(o.min_frequency_hz > 0.0) || !(o.max_frequency_hz > o.min_frequency_hz)) {
    throw InputError("linear analysis: need 0 < min_frequency_hz < max_frequency_hz");
  }
  if (o.points_per_decade < 10) {
    throw InputError("linear analysis: points_per_decade must be >= 10");
  }
  if (!(o.evaluation_frequency_hz >= o.min_frequency_hz &&
        o.evaluation_frequency_hz <= o.max_frequency_hz)) {
    throw InputError("linear analysis: evaluation_frequency_hz must lie in [min, max] frequency");
  }
  if (!(o.target_gain_margin_db > 0.0)) {
    throw InputError("linear analysis: target_gain_margin_db must be > 0");
  }
}

std::vector<double> LogGridHz(const LinearAnalysisOptions& o) {
  const double decades = std::log10(o.max_frequency_hz / o.min_frequency_hz);
  const int n = static_cast<int>(std::ceil(decades * o.points_per_decade)) + 1;
  std::vector<double> f(n);
  for (int i = 0; i < n; ++i) {
    f[i] = o.min_frequency_hz * std::pow(10.0, decades * i / (n - 1));
  }
  f.back() = o.max_frequency_hz;
  return f;
}

// The branch of `raw_deg` (+k*360) closest to `reference_deg`: continuous phase along a grid
// fine enough that neighbouring points differ by less than 180 deg.
double UnwrapNear(double raw_deg, double reference_deg) {
  return raw_deg + 360.0 * std::round((reference_deg - raw_deg) / 360.0);
}

struct Sample {
  double f_hz;
  std::complex<double> g;
  double phase_deg;  // unwrapped
  double log_mag;    // log10 |g|
};

class ResponseSampler {
 public:
  ResponseSampler(const SisoStateSpace& system, double gain) : system_(system), gain_(gain) {}
  Sample At(double f_hz, double reference_phase_deg) const {
    const std::complex<double> g = gain_ * system_.Response(HzToRadS(f_hz));
    return {f_hz, g, UnwrapNear(std::arg(g) * kRadToDeg, reference_phase_deg),
            std::log10(std::abs(g))};
  }
  // Samples on the grid with the phase unwrapped from the first point (raw branch there).
  std::vector<Sample> OnGrid(const std::vector<double>& grid_hz) const {
    std::vector<Sample> s;
    s.reserve(grid_hz.size());
    double reference = std::arg(gain_ * system_.Response(HzToRadS(grid_hz.front()))) * kRadToDeg;
    for (double f : grid_hz) {
      s.push_back(At(f, reference));
      reference = s.back().phase_deg;
    }
    return s;
  }

 private:
  const SisoStateSpace& system_;
  double gain_;
};

// Bisection on log frequency between two samples whose `value` has opposite signs; the phase
// of each midpoint is unwrapped against the lower end.
template <typename ValueFn>
Sample Bisect(const ResponseSampler& sampler, Sample lo, Sample hi, ValueFn value) {
  const double v_lo = value(lo);
  for (int k = 0; k < kBisectionSteps; ++k) {
    const double f_mid = std::sqrt(lo.f_hz * hi.f_hz);
    if (f_mid <= lo.f_hz || f_mid >= hi.f_hz) break;
    const Sample mid = sampler.At(f_mid, lo.phase_deg);
    if ((value(mid) < 0.0) == (v_lo < 0.0)) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return std::abs(value(lo)) <= std::abs(value(hi)) ? lo : hi;
}

// Phase of gain*G at f_hz, unwrapped along the log grid from min_frequency_hz.
double UnwrappedPhaseAt(const ResponseSampler& sampler, const std::vector<Sample>& grid,
                        double f_hz) {
  std::size_t i = 0;
  while (i + 1 < grid.size() && grid[i + 1].f_hz <= f_hz) ++i;
  return sampler.At(f_hz, grid[i].phase_deg).phase_deg;
}

}  // namespace

std::complex<double> SisoStateSpace::Response(double omega_rad_s) const {
  Eigen::MatrixXcd m = -a.cast<std::complex<double>>();
  m.diagonal().array() += std::complex<double>(0.0, omega_rad_s);
  const Eigen::VectorXcd x = m.partialPivLu().solve(b.cast<std::complex<double>>());
  return (c.cast<std::complex<double>>() * x)(0) + d;
}

LinearActuatorModel BuildStateSpace(const LinearModelParams& p) {
  RequirePositive(p.flow_coefficient_m3s_per_sqrt_pa, "flow coefficient K_vPA");
  RequirePositive(p.mass_kg, "mass m_vt");
  RequirePositive(p.bulk_modulus_pa, "bulk modulus B_eff");
  RequireNonNegative(p.spring_rate_n_per_m, "spring rate k_s");
  RequirePositive(p.dead_volume_a_m3, "dead volume V_A0");
  RequireNonNegative(p.viscous_damping_n_per_m_s, "viscous damping r_vt");
  RequirePositive(p.area_a_m2, "area A_A");
  RequireNonNegative(p.spring_preload_n, "spring preload F_pre");
  RequireNonNegative(p.area_b_m2, "area A_B");
  RequirePositive(p.supply_pressure_pa, "supply pressure p_P");
  RequirePositive(p.spool_natural_frequency_rad_s, "spool natural frequency");
  RequirePositive(p.spool_damping_ratio, "spool damping ratio");
  if (!std::isfinite(p.equilibrium_position_m)) {
    throw InputError("linear model: equilibrium position must be finite");
  }

  LinearActuatorModel model;
  const double m = p.mass_kg;
  const double area = p.area_a_m2;
  const double volume = p.dead_volume_a_m3 + area * p.equilibrium_position_m;
  if (!(volume > 0.0)) {
    throw InputError("linear model: chamber A volume V_A0 + A_A*y_e must be > 0");
  }
  // Force balance on the lumped body at rest: p_Ae*A_A = F_pre + k_s*y_e + p_B*A_B, p_B = p_P.
  const double p_ae = (p.spring_preload_n + p.spring_rate_n_per_m * p.equilibrium_position_m +
                       p.supply_pressure_pa * p.area_b_m2) /
                      area;
  if (!(p_ae > 0.0 && p_ae < p.supply_pressure_pa)) {
    throw InputError(
        "linear model: equilibrium chamber pressure p_Ae = " + std::to_string(units::ToMPa(p_ae)) +
        " MPa is not between 0 and the supply pressure: no equilibrium with flow "
        "from P to A");
  }
  model.equilibrium_pressure_a_pa = p_ae;
  model.equilibrium_volume_a_m3 = volume;

  SisoStateSpace& act = model.actuator;
  act.a = Eigen::MatrixXd::Zero(3, 3);
  act.a(0, 1) = 1.0;
  act.a(1, 0) = -p.spring_rate_n_per_m / m;
  act.a(1, 1) = -p.viscous_damping_n_per_m_s / m;
  act.a(1, 2) = area / m;
  act.a(2, 1) = -area * p.bulk_modulus_pa / volume;
  act.b = Eigen::VectorXd::Zero(3);
  // dQ/dx_v of the P->A edge at the equilibrium: K_vPA*sqrt(p_P - p_Ae).
  act.b(2) = p.bulk_modulus_pa * p.flow_coefficient_m3s_per_sqrt_pa *
             std::sqrt(p.supply_pressure_pa - p_ae) / volume;
  act.c = Eigen::RowVectorXd::Zero(3);
  act.c(0) = 1.0;

  // Series connection: spool [x_v, x_v'] driven by the demand u, feeding the actuator input.
  const double wv = p.spool_natural_frequency_rad_s;
  SisoStateSpace& ol = model.open_loop;
  ol.a = Eigen::MatrixXd::Zero(5, 5);
  ol.a.topLeftCorner(3, 3) = act.a;
  ol.a.block(0, 3, 3, 1) = act.b;
  ol.a(3, 4) = 1.0;
  ol.a(4, 3) = -wv * wv;
  ol.a(4, 4) = -2.0 * p.spool_damping_ratio * wv;
  ol.b = Eigen::VectorXd::Zero(5);
  ol.b(4) = wv * wv;
  ol.c = Eigen::RowVectorXd::Zero(5);
  ol.c.head(3) = act.c;
  return model;
}

SisoStateSpace CloseLoop(const SisoStateSpace& open_loop, double gain) {
  if (open_loop.d != 0.0) {
    throw InputError("CloseLoop: open loop with direct feedthrough is not supported");
  }
  SisoStateSpace cl;
  cl.a = open_loop.a - gain * open_loop.b * open_loop.c;
  cl.b = gain * open_loop.b;
  cl.c = open_loop.c;
  return cl;
}

LoopMargins ComputeLoopMargins(const SisoStateSpace& open_loop, double gain,
                               const LinearAnalysisOptions& options) {
  ValidateOptions(options);
  const ResponseSampler sampler(open_loop, gain);
  const std::vector<Sample> grid = sampler.OnGrid(LogGridHz(options));

  LoopMargins out;
  out.phase_crossover_hz = kNaN;
  out.gain_margin_db = std::numeric_limits<double>::infinity();
  auto phase_value = [](const Sample& s) { return s.phase_deg + 180.0; };
  for (std::size_t i = 0; i + 1 < grid.size(); ++i) {
    if ((phase_value(grid[i]) > 0.0) != (phase_value(grid[i + 1]) > 0.0)) {
      const Sample x = Bisect(sampler, grid[i], grid[i + 1], phase_value);
      out.phase_crossover_hz = x.f_hz;
      out.gain_margin_db = -20.0 * x.log_mag;
      break;
    }
  }

  auto magnitude_value = [](const Sample& s) { return s.log_mag; };
  out.gain_crossover_hz = kNaN;
  out.phase_margin_deg = kNaN;
  for (std::size_t i = 0; i + 1 < grid.size(); ++i) {
    if ((grid[i].log_mag > 0.0) != (grid[i + 1].log_mag > 0.0)) {
      const Sample x = Bisect(sampler, grid[i], grid[i + 1], magnitude_value);
      GainCrossover gc;
      gc.frequency_hz = x.f_hz;
      gc.phase_deg = x.phase_deg;
      gc.phase_margin_deg = 180.0 + x.phase_deg;
      gc.falling = grid[i].log_mag > 0.0;
      out.gain_crossovers.push_back(gc);
      if (gc.falling && std::isnan(out.gain_crossover_hz)) {
        out.gain_crossover_hz = gc.frequency_hz;
        out.phase_margin_deg = gc.phase_margin_deg;
      }
    }
  }
  return out;
}

BodeData ComputeBode(const SisoStateSpace& system, double gain,
                     const LinearAnalysisOptions& options) {
  ValidateOptions(options);
  const ResponseSampler sampler(system, gain);
  BodeData bode;
  for (const Sample& s : sampler.OnGrid(LogGridHz(options))) {
    bode.frequency_hz.push_back(s.f_hz);
    bode.magnitude_db.push_back(20.0 * s.log_mag);
    bode.phase_deg.push_back(s.phase_deg);
  }
  return bode;
}

void WriteBodeCsv(const std::string& path, const BodeData& bode,
                  const std::vector<std::string>& comment_lines) {
  CsvWriter writer(path, {"frequency_hz", "magnitude_db", "phase_deg"}, comment_lines);
  for (std::size_t i = 0; i < bode.frequency_hz.size(); ++i) {
    const double row[3] = {bode.frequency_hz[i], bode.magnitude_db[i], bode.phase_deg[i]};
    writer.WriteRow(row);
  }
  writer.Close();
}

LinearAnalysisResult AnalyzeLinearModel(const LinearModelParams& params,
                                        const LinearAnalysisOptions& options) {
  ValidateOptions(options);
  LinearAnalysisResult r;
  r.params = params;
  r.options = options;
  r.model = BuildStateSpace(params);
  const SisoStateSpace& act = r.model.actuator;
  const SisoStateSpace& ol = r.model.open_loop;

  // Hydraulic natural frequency from the eigenvalues: det(sI - A) = s (s^2 + 2 z w s + w^2),
  // so the two eigenvalues other than the integrator (smallest magnitude) give w^2 = l1*l2 and
  // 2 z w = -(l1 + l2), whether the pair is complex or real.
  Eigen::EigenSolver<Eigen::MatrixXd> act_eig(act.a);
  r.actuator_eigenvalues = act_eig.eigenvalues();
  {
    std::vector<std::complex<double>> ev(r.actuator_eigenvalues.data(),
                                         r.actuator_eigenvalues.data() + 3);
    std::sort(ev.begin(), ev.end(),
              [](const std::complex<double>& x, const std::complex<double>& y) {
                return std::abs(x) < std::abs(y);
              });
    const double w = std::sqrt(std::abs(ev[1] * ev[2]));
    r.natural_frequency_hz = w / (2.0 * units::kPi);
    r.hydraulic_damping_ratio = -(ev[1] + ev[2]).real() / (2.0 * w);
  }
  const double v_ae = r.model.equilibrium_volume_a_m3;
  r.natural_frequency_closed_form_hz = std::sqrt(params.bulk_modulus_pa * params.area_a_m2 *
                                                     params.area_a_m2 / (v_ae * params.mass_kg) +
                                                 params.spring_rate_n_per_m / params.mass_kg) /
                                       (2.0 * units::kPi);
  {
    // lim_{w->0} |jw G(jw)|, evaluated far below the resonance (relative error ~ (w/w_n)^2).
    const double w = 1e-5 * HzToRadS(r.natural_frequency_hz);
    r.velocity_gain_m_s = w * std::abs(act.Response(w));
  }

  r.unit_gain_margins = ComputeLoopMargins(ol, 1.0, options);
  if (std::isnan(r.unit_gain_margins.phase_crossover_hz)) {
    throw InputError("linear analysis: the open loop has no -180 deg phase crossover below " +
                     std::to_string(options.max_frequency_hz) +
                     " Hz, so the gain margin is unbounded and the P gain is undefined");
  }
  r.phase_crossover_hz = r.unit_gain_margins.phase_crossover_hz;
  r.gain_margin_unit_kp_db = r.unit_gain_margins.gain_margin_db;
  // Gain scales |L| and leaves the phase: GM(kp) = GM(1) - 20 log10(kp).
  r.kp = std::pow(10.0, (r.gain_margin_unit_kp_db - options.target_gain_margin_db) / 20.0);
  r.kp_margins = ComputeLoopMargins(ol, r.kp, options);

  const SisoStateSpace cl = CloseLoop(ol, r.kp);
  Eigen::EigenSolver<Eigen::MatrixXd> cl_eig(cl.a);
  r.closed_loop_eigenvalues = cl_eig.eigenvalues();
  r.closed_loop_stable = (r.closed_loop_eigenvalues.real().array() < 0.0).all();

  const ResponseSampler sampler(cl, 1.0);
  const std::vector<Sample> grid = sampler.OnGrid(LogGridHz(options));
  // At s = 0 exactly: T(0) = -C A_cl^-1 B_cl (A_cl is invertible for a stable loop).
  r.closed_loop_dc_gain_db = 20.0 * std::log10(std::abs(cl.Response(0.0)));
  const double threshold = -3.0 / 20.0;  // log10 of the -3 dB magnitude
  auto below = [threshold](const Sample& s) { return s.log_mag - threshold; };
  r.closed_loop_bandwidth_hz = kNaN;
  for (std::size_t i = 0; i + 1 < grid.size(); ++i) {
    if (below(grid[i]) >= 0.0 && below(grid[i + 1]) < 0.0) {
      r.closed_loop_bandwidth_hz = Bisect(sampler, grid[i], grid[i + 1], below).f_hz;
      break;
    }
  }
  const auto peak =
      std::max_element(grid.begin(), grid.end(),
                       [](const Sample& x, const Sample& y) { return x.log_mag < y.log_mag; });
  r.closed_loop_peak_db = 20.0 * peak->log_mag;
  r.closed_loop_peak_hz = peak->f_hz;

  const double fe = options.evaluation_frequency_hz;
  const Sample at_eval = sampler.At(fe, UnwrappedPhaseAt(sampler, grid, fe));
  r.closed_loop_gain_db_at_eval = 20.0 * at_eval.log_mag;
  r.closed_loop_phase_deg_at_eval = at_eval.phase_deg;
  r.closed_loop_delay_s_at_eval = -at_eval.phase_deg / (360.0 * fe);
  return r;
}

PlantParams LumpedPlantParamsFromLinear(const LinearModelParams& p) {
  PlantParams n;
  n.mode = PlantMode::kLumped;
  n.valve_kind = ValveKind::kProportional;
  // Any split of m_vt gives the same lumped body; keep the §6 ratio (0.5 : 2.2).
  n.bodies.actuator_mass_kg = p.mass_kg * (0.5 / 2.7);
  n.bodies.valve_train_mass_kg = p.mass_kg - n.bodies.actuator_mass_kg;
  // Purely viscous: the Karnopp law reduces to b*v with F_s = F_c = 0 (mechanical_elements.h).
  n.bodies.actuator_friction = FrictionParams{0.0, 0.0, p.viscous_damping_n_per_m_s,
                                              n.bodies.actuator_friction.stick_velocity_m_s};
  n.bodies.valve_train_friction =
      FrictionParams{0.0, 0.0, 0.0, n.bodies.valve_train_friction.stick_velocity_m_s};
  n.geometry.area_a_m2 = p.area_a_m2;
  n.geometry.area_b_m2 = p.area_b_m2;
  n.geometry.dead_volume_a_m3 = p.dead_volume_a_m3;
  n.geometry.lash_m = 0.0;
  n.springs.stiffness_n_per_m = p.spring_rate_n_per_m;
  n.springs.preload_n = p.spring_preload_n;
  n.oil.bulk_modulus_pa = p.bulk_modulus_pa;
  n.supply.set_pressure_pa = p.supply_pressure_pa;
  n.chamber_b.mode = ChamberBMode::kRail;
  // Rating "K_vPA*sqrt(3.5 MPa) at 3.5 MPa" reproduces K_vPA.
  n.proportional_valve.rating_dp_pa = 3.5e6;
  n.proportional_valve.rating_flow_m3s =
      p.flow_coefficient_m3s_per_sqrt_pa * std::sqrt(n.proportional_valve.rating_dp_pa);
  n.proportional_valve.natural_frequency_hz = p.spool_natural_frequency_rad_s / (2.0 * units::kPi);
  n.proportional_valve.damping_ratio = p.spool_damping_ratio;
  n.proportional_valve.zero_offset = 0.0;
  return n;
}

NumericalLinearization LinearizeLumpedPlant(const LinearModelParams& params) {
  constexpr double kMinLiftM = 1e-4;
  if (!(params.equilibrium_position_m >= kMinLiftM)) {
    throw InputError(
        "LinearizeLumpedPlant: the equilibrium lift must be >= 0.1 mm so that the seat and the "
        "inner stop (at y = 0) stay out of the differences");
  }
  const LinearActuatorModel model = BuildStateSpace(params);
  const ActuatorPlant plant(LumpedPlantParamsFromLinear(params),
                            CylinderPressureTable::NoLoad(units::kAtmosphericPa));
  if (!(params.equilibrium_position_m + kMinLiftM < plant.params().geometry.stroke_max_m)) {
    throw InputError("LinearizeLumpedPlant: the equilibrium lift must be below the outer stop");
  }

  StateVector x0 = StateVector::Zero();
  x0[kYa] = params.equilibrium_position_m;
  x0[kYv] = params.equilibrium_position_m;  // lash 0, rigid pair
  x0[kPa] = model.equilibrium_pressure_a_pa;
  x0[kPb] = params.supply_pressure_pa;
  x0[kPrail] = params.supply_pressure_pa;
  x0[kPtank] = units::kAtmosphericPa;
  PlantInput u0;
  u0.spool_demand = 0.0;
  u0.spool_powered = true;

  // Rows of the 5-state model in the plant's state vector.
  const int rows[5] = {kYa, kVa, kPa, kSpoolX, kSpoolV};
  auto derivative_rows = [&](const StateVector& x, const PlantInput& u) {
    StateVector xdot;
    plant.Derivative(0.0, x, u, &xdot);
    Eigen::Matrix<double, 5, 1> out;
    for (int i = 0; i < 5; ++i) out[i] = xdot[rows[i]];
    return out;
  };
  // Perturbation of column j of [y, v, p_A, x_spool, v_spool]; y and v move the rigid pair.
  auto perturbed = [&](int j, double delta) {
    StateVector x = x0;
    switch (j) {
      case 0:
        x[kYa] += delta;
        x[kYv] += delta;
        break;
      case 1:
        x[kVa] += delta;
        x[kVv] += delta;
        break;
      case 2:
        x[kPa] += delta;
        break;
      case 3:
        x[kSpoolX] += delta;
        break;
      default:
        x[kSpoolV] += delta;
        break;
    }
    return x;
  };
  // Steps: small against the scale of each state, large against round-off. The velocity step
  // stays inside the Karnopp band, where F_s = F_c = 0 leaves the same viscous law.
  const double steps[5] = {1e-6, 1e-4, 1e3, 1e-6, 1e-2};

  NumericalLinearization lin;
  lin.residual = derivative_rows(x0, u0);
  for (int j = 0; j < 5; ++j) {
    const double h = steps[j];
    if (j == 3) {
      // One-sided (opening side), second order: (-3 f0 + 4 f(h) - f(2h)) / (2h).
      lin.a.col(j) = (-3.0 * lin.residual + 4.0 * derivative_rows(perturbed(j, h), u0) -
                      derivative_rows(perturbed(j, 2.0 * h), u0)) /
                     (2.0 * h);
    } else {
      lin.a.col(j) =
          (derivative_rows(perturbed(j, h), u0) - derivative_rows(perturbed(j, -h), u0)) /
          (2.0 * h);
    }
  }
  const double hu = 1e-6;
  PlantInput up = u0, um = u0;
  up.spool_demand += hu;
  um.spool_demand -= hu;
  lin.b = (derivative_rows(x0, up) - derivative_rows(x0, um)) / (2.0 * hu);
  return lin;
}

LinearModelParams LoadLinearModelParams(const ConfigNode& s) {
  LinearModelParams p;
  const Range pos = Range::Positive();
  const Range nonneg = Range::NonNegative();
  // K_vPA from a rating "Q_N at dp_N" of the P->A edge.
  // Default 1.67e-3 m^3/s = 100.2 L/min at 3.5 MPa (§7).
  const double rating_lpm = s.Number("rating_lpm", 100.2, pos);
  const double rating_dp_mpa = s.Number("rating_dp_mpa", 3.5, pos);
  p.flow_coefficient_m3s_per_sqrt_pa =
      units::Lpm(rating_lpm) / std::sqrt(units::MPa(rating_dp_mpa));
  p.mass_kg = s.Number("mass_kg", p.mass_kg, pos);
  p.bulk_modulus_pa =
      units::MPa(s.Number("bulk_modulus_mpa", units::ToMPa(p.bulk_modulus_pa), pos));
  p.spring_rate_n_per_m =
      s.Number("spring_stiffness_n_per_mm", p.spring_rate_n_per_m * 1e-3, nonneg) * 1e3;
  // Litres, as in the plant section (plant/plant_config.h).
  p.dead_volume_a_m3 = 1e-3 * s.Number("dead_volume_a_l", 1e3 * p.dead_volume_a_m3, pos);
  p.viscous_damping_n_per_m_s =
      s.Number("viscous_damping_n_s_per_m", p.viscous_damping_n_per_m_s, nonneg);
  p.area_a_m2 = s.Number("area_a_m2", p.area_a_m2, pos);
  p.spring_preload_n = s.Number("spring_preload_n", p.spring_preload_n, nonneg);
  p.area_b_m2 = s.Number("area_b_m2", p.area_b_m2, nonneg);
  p.supply_pressure_pa =
      units::MPa(s.Number("supply_pressure_mpa", units::ToMPa(p.supply_pressure_pa), pos));
  p.spool_natural_frequency_rad_s =
      2.0 * units::kPi *
      s.Number("spool_natural_frequency_hz", p.spool_natural_frequency_rad_s / (2.0 * units::kPi),
               pos);
  p.spool_damping_ratio = s.Number("spool_damping_ratio", p.spool_damping_ratio, pos);
  p.equilibrium_position_m =
      units::Mm(s.Number("equilibrium_lift_mm", units::ToMm(p.equilibrium_position_m), nonneg));
  // The operating point must exist: the P->A edge can only hold the body if p_Ae < p_P.
  const double p_ae = (p.spring_preload_n + p.spring_rate_n_per_m * p.equilibrium_position_m +
                       p.supply_pressure_pa * p.area_b_m2) /
                      p.area_a_m2;
  if (!(p_ae < p.supply_pressure_pa)) {
    s.Fail("spring_preload_n",
           "forces with an equilibrium below the supply pressure: p_Ae = (F_pre + k_s*y_e + "
           "p_P*A_B)/A_A = " +
               std::to_string(units::ToMPa(p_ae)) + " MPa is not below p_P = " +
               std::to_string(units::ToMPa(p.supply_pressure_pa)) + " MPa");
  }
  return p;
}

LinearAnalysisOptions LoadLinearAnalysisOptions(const ConfigNode& linear_section) {
  LinearAnalysisOptions o;
  const ConfigNode s = linear_section.Section("analysis");
  o.target_gain_margin_db =
      s.Number("target_gain_margin_db", o.target_gain_margin_db, Range::Positive());
  o.evaluation_frequency_hz =
      s.Number("evaluation_frequency_hz", o.evaluation_frequency_hz, Range::Positive());
  o.min_frequency_hz = s.Number("min_frequency_hz", o.min_frequency_hz, Range::Positive());
  o.max_frequency_hz = s.Number("max_frequency_hz", o.max_frequency_hz, Range::Positive());
  o.points_per_decade = s.Integer("points_per_decade", o.points_per_decade, 10, 100000);
  if (!(o.max_frequency_hz > o.min_frequency_hz)) {
    s.Fail("max_frequency_hz", "a frequency above min_frequency_hz");
  }
  if (o.evaluation_frequency_hz < o.min_frequency_hz ||
      o.evaluation_frequency_hz > o.max_frequency_hz) {
    s.Fail("evaluation_frequency_hz", "a frequency between min_frequency_hz and max_frequency_hz");
  }
  return o;
}

}  // namespace digihyd
