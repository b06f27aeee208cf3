#include "independent_rig.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace independent_rig {
namespace {

constexpr double kM3sPerLpm = 1e-3 / 60.0;

// Flow through one edge: piecewise orifice (conductance kx) in series with a laminar line R.
double EdgeFlow(double kx, double dp, double dp_tr, double r_line) {
  if (kx <= 0.0 || dp == 0.0) return 0.0;
  const double sign = dp > 0.0 ? 1.0 : -1.0;
  const double a = std::abs(dp);
  const double k2 = kx * kx;
  // Turbulent branch: q^2 = k^2 (a - R q).
  double q = 0.5 * (-k2 * r_line + std::sqrt(k2 * k2 * r_line * r_line + 4.0 * k2 * a));
  if (a - r_line * q < dp_tr) q = kx * a / (std::sqrt(dp_tr) + kx * r_line);  // laminar branch
  return sign * q;
}

// Return line: a = R_l q + R_q q|q|.
double ReturnFlow(double dp, double r_l, double r_q) {
  const double a = std::abs(dp);
  const double q = (-r_l + std::sqrt(r_l * r_l + 4.0 * r_q * a)) / (2.0 * r_q);
  return dp >= 0.0 ? q : -q;
}

struct ValveState {
  double k = 0.0;       // m^3/s/sqrt(Pa)
  double x = 0.0;       // opening 0..1
  double target = 0.0;  // effective (delayed) command
  bool command = false;
  std::vector<std::pair<double, double>> events;  // (effective time, target), time-ordered
};

// Opening after dt from x toward target (exact for both curves).
double Advance(double x, double target, double dt, double transition, OpeningCurve curve) {
  if (x == target) return x;
  if (curve == OpeningCurve::kFirstOrderLag) {
    const double tau = transition / 3.0;
    const double next = target + (x - target) * std::exp(-dt / tau);
    return std::abs(next - target) < 1e-9 ? target : next;
  }
  const double step = dt / transition;
  return target > x ? std::min(target, x + step) : std::max(target, x - step);
}

struct State {
  double y, v, p_a, p_r, p_t;
};

class Rig {
 public:
  Rig(const RigParams& p) : p_(p) {
    for (const auto* bank : {&p.supply_valves, &p.tank_valves}) {
      for (const RigValve& rv : *bank) {
        ValveState vs;
        vs.k = rv.rating_lpm * kM3sPerLpm / std::sqrt(rv.rating_dp_pa);
        if (rv.stuck_open) vs.x = vs.target = 1.0;
        valves_.push_back(vs);
        params_.push_back(&rv);
      }
    }
    n_supply_ = static_cast<int>(p.supply_valves.size());
  }

  int ValveCount() const { return static_cast<int>(valves_.size()); }

  void SetCommand(int v, bool open, double t) {
    ValveState& vs = valves_[static_cast<std::size_t>(v)];
    if (vs.command == open) return;
    vs.command = open;
    const RigValve& rv = *params_[static_cast<std::size_t>(v)];
    if (rv.stuck_closed || rv.stuck_open) return;
    const double t_eff = t + (open ? rv.delay_on_s : rv.delay_off_s);
    vs.events.emplace_back(t_eff, open ? 1.0 : 0.0);
    std::sort(vs.events.begin(), vs.events.end());
  }

  double set_pressure = 25e6;

  // Derivative of the continuous states with the openings given.
  State Rate(const State& s, const std::vector<double>& x) const {
    double q_in = 0.0, q_out = 0.0, leak_in = 0.0, leak_out = 0.0;
    const double dp_in = s.p_r - s.p_a, dp_out = s.p_a - s.p_t;
    for (int v = 0; v < ValveCount(); ++v) {
      const double kx = valves_[static_cast<std::size_t>(v)].k * x[static_cast<std::size_t>(v)];
      const double closed = 1.0 - x[static_cast<std::size_t>(v)];
      if (v < n_supply_) {
        q_in += EdgeFlow(kx, dp_in, p_.orifice_transition_pa, p_.line_resistance_pa_s_per_m3);
        leak_in += closed * p_.leak_per_valve_m3s_per_pa * dp_in;
      } else {
        q_out += EdgeFlow(kx, dp_out, p_.orifice_transition_pa, p_.line_resistance_pa_s_per_m3);
        leak_out += closed * p_.leak_per_valve_m3s_per_pa * dp_out;
      }
    }
    State d{};
    // Mechanics.
    double force = s.p_a * p_.area_a_m2 - s.p_r * p_.area_b_m2 - p_.preload_n -
                   p_.spring_n_per_m * s.y - p_.viscous_n_s_per_m * s.v -
                   p_.coulomb_n * std::tanh(s.v / 5e-3);
    if (s.y < 0.0) {
      force += std::max(0.0, -p_.stop_stiffness_n_per_m * s.y - p_.stop_damping_n_s_per_m * s.v);
    } else if (s.y > p_.stroke_m) {
      force -= std::max(
          0.0, p_.stop_stiffness_n_per_m * (s.y - p_.stroke_m) + p_.stop_damping_n_s_per_m * s.v);
    }
    d.y = s.v;
    d.v = force / p_.mass_kg;
    // Chamber A.
    const double volume = p_.dead_volume_a_m3 + p_.area_a_m2 * s.y;
    d.p_a = p_.bulk_modulus_pa / volume * (q_in + leak_in - q_out - leak_out - p_.area_a_m2 * s.v);
    if (s.p_a <= 1e3 && d.p_a < 0.0) d.p_a = 0.0;
    // Rail: regulator, accumulator, chamber B (at the rail) pushed out as the piston rises.
    const double q_reg = std::clamp(p_.regulator_gain_m3s_per_pa * (set_pressure - s.p_r),
                                    -p_.regulator_max_flow_m3s, p_.regulator_max_flow_m3s);
    double c_rail = p_.rail_oil_volume_m3 / p_.bulk_modulus_pa;
    if (s.p_r > p_.accumulator_precharge_pa) {
      const double gas =
          p_.accumulator_gas_volume_m3 *
          std::pow(p_.accumulator_precharge_pa / s.p_r, 1.0 / p_.accumulator_exponent);
      c_rail += gas / (p_.accumulator_exponent * s.p_r);
    }
    d.p_r = (q_reg - q_in - leak_in + p_.area_b_m2 * s.v) / c_rail;
    // Tank node.
    const double q_ret = ReturnFlow(s.p_t - p_.reservoir_pa, p_.return_laminar_pa_s_per_m3,
                                    p_.return_quadratic_pa_s2_per_m6);
    d.p_t = p_.bulk_modulus_pa / p_.tank_volume_m3 * (q_out + leak_out - q_ret);
    return d;
  }

  // One RK4 step of h from t; openings advance exactly (outside the ODE).
  void Step(double t, double h, State* s) {
    for (std::size_t v = 0; v < valves_.size(); ++v) {
      ValveState& vs = valves_[v];
      while (!vs.events.empty() && vs.events.front().first <= t) {
        vs.target = vs.events.front().second;
        vs.events.erase(vs.events.begin());
      }
    }
    const std::size_t n = valves_.size();
    x0_.resize(n);
    xm_.resize(n);
    x1_.resize(n);
    for (std::size_t v = 0; v < n; ++v) {
      const ValveState& vs = valves_[v];
      const RigValve& rv = *params_[v];
      const double tr = vs.target > vs.x ? rv.transition_on_s : rv.transition_off_s;
      x0_[v] = vs.x;
      xm_[v] = Advance(vs.x, vs.target, 0.5 * h, tr, p_.curve);
      x1_[v] = Advance(vs.x, vs.target, h, tr, p_.curve);
    }
    auto add = [](const State& a, const State& b, double f) {
      return State{a.y + f * b.y, a.v + f * b.v, a.p_a + f * b.p_a, a.p_r + f * b.p_r,
                   a.p_t + f * b.p_t};
    };
    const State k1 = Rate(*s, x0_);
    const State k2 = Rate(add(*s, k1, 0.5 * h), xm_);
    const State k3 = Rate(add(*s, k2, 0.5 * h), xm_);
    const State k4 = Rate(add(*s, k3, h), x1_);
    s->y += h / 6.0 * (k1.y + 2.0 * k2.y + 2.0 * k3.y + k4.y);
    s->v += h / 6.0 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v);
    s->p_a += h / 6.0 * (k1.p_a + 2.0 * k2.p_a + 2.0 * k3.p_a + k4.p_a);
    s->p_r += h / 6.0 * (k1.p_r + 2.0 * k2.p_r + 2.0 * k3.p_r + k4.p_r);
    s->p_t += h / 6.0 * (k1.p_t + 2.0 * k2.p_t + 2.0 * k3.p_t + k4.p_t);
    s->p_a = std::max(s->p_a, 1e3);
    for (std::size_t v = 0; v < n; ++v) valves_[v].x = x1_[v];
  }

 private:
  const RigParams& p_;
  std::vector<ValveState> valves_;
  std::vector<const RigValve*> params_;
  std::vector<double> x0_, xm_, x1_;
  int n_supply_ = 0;
};

// The pulse program (header comment), one decision per sample from the true position.
class Program {
 public:
  Program(int n_supply, int n_tank, std::uint64_t seed) : ns_(n_supply), nt_(n_tank), rng_(seed) {}

  // Codes for the sample at t; advances the phase machine.
  void Decide(double t, double y, std::uint32_t* supply, std::uint32_t* tank, int* level) {
    const double elapsed = t - phase_start_;
    auto next = [&](int phase) {
      phase_ = phase;
      phase_start_ = t;
    };
    switch (phase_) {
      case 0:  // rest
        if (elapsed >= rest_s_) {
          pulse_s_ = std::uniform_real_distribution<double>(0.6e-3, 1.4e-3)(rng_);
          next(1);
        }
        break;
      case 1:  // single P valve pulse
        if (elapsed >= pulse_s_) next(2);
        break;
      case 2:
        if (elapsed >= 3e-3) {
          lift_ = std::uniform_real_distribution<double>(5e-3, 12e-3)(rng_);
          next(3);
        }
        break;
      case 3:  // P code until lift or timeout
        if (y >= lift_ || elapsed >= 20e-3) next(4);
        break;
      case 4:
        if (elapsed >= 2.5e-3) {
          pulse_s_ = std::uniform_real_distribution<double>(0.6e-3, 1.2e-3)(rng_);
          next(5);
        }
        break;
      case 5:  // single T valve pulse
        if (elapsed >= pulse_s_) next(6);
        break;
      case 6:
        if (elapsed >= 2e-3) {
          tank_code_ = 1u + static_cast<std::uint32_t>(
                                std::uniform_int_distribution<int>(0, (1 << nt_) - 2)(rng_));
          seated_at_ = -1.0;
          next(7);
        }
        break;
      case 7:  // T code until seated (+2 ms) or timeout
        if (y < 0.2e-3 && seated_at_ < 0.0) seated_at_ = t;
        if ((seated_at_ >= 0.0 && t - seated_at_ >= 2e-3) || elapsed >= 35e-3) {
          ++cycle_;
          rest_s_ = std::uniform_real_distribution<double>(2e-3, 4e-3)(rng_);
          next(0);
        }
        break;
    }
    *supply = 0;
    *tank = 0;
    if (phase_ == 1) *supply = 1u << (cycle_ % ns_);
    if (phase_ == 3) *supply = 1u + static_cast<std::uint32_t>(cycle_ % ((1 << ns_) - 1));
    if (phase_ == 5) *tank = 1u << ((cycle_ + 1) % nt_);
    if (phase_ == 7) *tank = tank_code_;
    *level = cycle_;
  }

 private:
  int ns_, nt_;
  std::mt19937_64 rng_;
  int phase_ = 0;
  double phase_start_ = 0.0;
  double rest_s_ = 5e-3;
  double pulse_s_ = 1e-3;
  double lift_ = 8e-3;
  double seated_at_ = -1.0;
  std::uint32_t tank_code_ = 1;
  int cycle_ = 0;
};

std::string Format(double v) {
  char b[64];
  std::snprintf(b, sizeof(b), "%.9g", v);
  return b;
}

}  // namespace

RigParams NominalRig(int valves_per_bank, double perturbation, std::uint64_t seed) {
  RigParams p;
  std::vector<double> ps, pt;
  if (valves_per_bank == 2) {
    ps = {5.8, 11.7};
    pt = {10.5, 21.0};
  } else if (valves_per_bank == 3) {
    ps = {2.5, 5.0, 10.0};
    pt = {4.5, 9.0, 18.0};
  } else {
    throw std::invalid_argument("NominalRig: 2 or 3 valves per bank");
  }
  std::mt19937_64 rng(seed * 7919u + 17u);
  std::uniform_real_distribution<double> u(-perturbation, perturbation);
  std::uniform_real_distribution<double> times(-0.1, 0.1);
  for (auto [nominal, bank] : {std::pair{&ps, &p.supply_valves}, std::pair{&pt, &p.tank_valves}}) {
    for (double q : *nominal) {
      RigValve v;
      v.rating_lpm = q * (1.0 + u(rng));
      v.delay_on_s *= 1.0 + times(rng);
      v.delay_off_s *= 1.0 + times(rng);
      v.transition_on_s *= 1.0 + times(rng);
      v.transition_off_s *= 1.0 + times(rng);
      bank->push_back(v);
    }
  }
  return p;
}

RigSamples Simulate(const RigParams& p, const RigRun& run) {
  if (p.supply_valves.empty() || p.tank_valves.empty() || p.supply_valves.size() > 8 ||
      p.tank_valves.size() > 8 || !(run.step_s > 0.0) || !(run.sample_rate_hz > 0.0)) {
    throw std::invalid_argument("independent_rig::Simulate: bad parameters");
  }
  Rig rig(p);
  const int ns = static_cast<int>(p.supply_valves.size());
  const int nt = static_cast<int>(p.tank_valves.size());
  Program program(ns, nt, run.seed);
  std::mt19937_64 rng(run.seed * 104729u + 3u);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);

  const double sample_s = 1.0 / run.sample_rate_hz;
  const int steps_per_sample = std::max(1, static_cast<int>(std::lround(sample_s / run.step_s)));
  const double h = sample_s / steps_per_sample;
  const std::size_t samples = static_cast<std::size_t>(std::floor(run.duration_s / sample_s)) + 1;

  // Start at rest on the seat, rail at the first set pressure.
  rig.set_pressure = p.set_pressures_pa.front();
  State s{0.0, 0.0, 0.3e6, rig.set_pressure, p.reservoir_pa};
  // Settle 20 ms (not logged) so that the seat penetration and nodes are at equilibrium.
  for (int i = 0; i < static_cast<int>(20e-3 / h); ++i) rig.Step(-1.0, h, &s);
  double sensed_ps = s.p_r, sensed_pa = s.p_a, sensed_pt = s.p_t;
  const double lag =
      run.sensors.pressure_lag_s > 0.0 ? std::exp(-h / run.sensors.pressure_lag_s) : 0.0;

  RigSamples out;
  out.cmd_p.assign(static_cast<std::size_t>(ns), {});
  out.cmd_t.assign(static_cast<std::size_t>(nt), {});
  auto quantize = [](double v, double lsb) { return lsb > 0.0 ? lsb * std::round(v / lsb) : v; };
  const RigSensors& sn = run.sensors;
  double t = 0.0;
  for (std::size_t k = 0; k < samples; ++k) {
    t = static_cast<double>(k) * sample_s;
    std::uint32_t supply = 0, tank = 0;
    int level = 0;
    program.Decide(t, s.y, &supply, &tank, &level);
    rig.set_pressure =
        p.set_pressures_pa[static_cast<std::size_t>(level) % p.set_pressures_pa.size()];
    for (int v = 0; v < ns; ++v) rig.SetCommand(v, (supply >> v) & 1u, t);
    for (int v = 0; v < nt; ++v) rig.SetCommand(ns + v, (tank >> v) & 1u, t);
    // Record the sample (sensors read before the step from t).
    double ym = s.y, psm = sensed_ps, pam = sensed_pa, ptm = sensed_pt;
    if (sn.noise) {
      ym += sn.position_sigma_m * gauss(rng);
      psm += sn.pressure_sigma_pa * gauss(rng);
      pam += sn.pressure_sigma_pa * gauss(rng);
      ptm += sn.pressure_sigma_pa * gauss(rng);
    }
    ym = quantize(ym, sn.position_lsb_m);
    psm = quantize(psm, sn.pressure_lsb_pa);
    pam = quantize(pam, sn.pressure_lsb_pa);
    ptm = quantize(ptm, sn.pressure_lsb_pa);
    if (uniform(rng) < sn.position_dropout_rate) {
      ym = 0.0;
      ++out.dropouts;
    }
    for (double* ch : {&psm, &pam, &ptm}) {
      if (uniform(rng) < sn.pressure_spike_rate) {
        *ch +=
            (uniform(rng) < 0.5 ? -1.0 : 1.0) * sn.pressure_spike_pa * (0.5 + 0.5 * uniform(rng));
        ++out.spikes;
      }
    }
    out.t.push_back(t);
    out.y.push_back(ym);
    out.p_s.push_back(psm);
    out.p_a.push_back(pam);
    out.p_t.push_back(ptm);
    for (int v = 0; v < ns; ++v)
      out.cmd_p[static_cast<std::size_t>(v)].push_back((supply >> v) & 1u);
    for (int v = 0; v < nt; ++v) out.cmd_t[static_cast<std::size_t>(v)].push_back((tank >> v) & 1u);
    for (int i = 0; i < steps_per_sample; ++i) {
      rig.Step(t + i * h, h, &s);
      sensed_ps = s.p_r + (sensed_ps - s.p_r) * lag;
      sensed_pa = s.p_a + (sensed_pa - s.p_a) * lag;
      sensed_pt = s.p_t + (sensed_pt - s.p_t) * lag;
      if (!std::isfinite(s.p_a) || !std::isfinite(s.y)) {
        throw std::runtime_error("independent_rig::Simulate: diverged");
      }
    }
  }
  auto meta = [&](const std::string& k, double v) { out.metadata.emplace_back(k, Format(v)); };
  out.metadata.emplace_back("rig", "independent lumped rig (tests/calibration/independent_rig)");
  meta("sample_rate_hz", run.sample_rate_hz);
  for (int v = 0; v < ns; ++v)
    meta("true_rating_p" + std::to_string(v + 1) + "_lpm",
         p.supply_valves[static_cast<std::size_t>(v)].rating_lpm);
  for (int v = 0; v < nt; ++v)
    meta("true_rating_t" + std::to_string(v + 1) + "_lpm",
         p.tank_valves[static_cast<std::size_t>(v)].rating_lpm);
  meta("true_bulk_modulus_mpa", p.bulk_modulus_pa * 1e-6);
  meta("true_dead_volume_a_cm3", p.dead_volume_a_m3 * 1e6);
  meta("true_orifice_transition_mpa", p.orifice_transition_pa * 1e-6);
  out.metadata.emplace_back(
      "opening_curve", p.curve == OpeningCurve::kFirstOrderLag ? "first_order_lag" : "linear_ramp");
  meta("seed", static_cast<double>(run.seed));
  return out;
}

std::string ToCsv(const RigSamples& s) {
  std::ostringstream o;
  for (const auto& [k, v] : s.metadata) o << "# " << k << " = " << v << "\n";
  o << "time_s,position_m,p_supply_pa,p_a_pa,p_tank_pa";
  for (std::size_t v = 0; v < s.cmd_p.size(); ++v) o << ",cmd_p" << v + 1;
  for (std::size_t v = 0; v < s.cmd_t.size(); ++v) o << ",cmd_t" << v + 1;
  o << "\n";
  char b[160];
  for (std::size_t k = 0; k < s.t.size(); ++k) {
    std::snprintf(b, sizeof(b), "%.7f,%.8e,%.7e,%.7e,%.7e", s.t[k], s.y[k], s.p_s[k], s.p_a[k],
                  s.p_t[k]);
    o << b;
    for (const auto& c : s.cmd_p) o << ',' << int(c[k]);
    for (const auto& c : s.cmd_t) o << ',' << int(c[k]);
    o << "\n";
  }
  return o.str();
}

void WriteCsv(const std::string& path, const RigSamples& samples) {
  std::ofstream f(path);
  f << ToCsv(samples);
  if (!f) throw std::runtime_error("independent_rig: cannot write " + path);
}

}  // namespace independent_rig
