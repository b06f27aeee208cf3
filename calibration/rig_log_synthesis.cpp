#include "calibration/rig_log_synthesis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include "core/config.h"
#include "core/cylinder_pressure.h"
#include "core/orifice.h"
#include "core/units.h"
#include "plant/actuator_plant.h"
#include "plant/integrator.h"
#include "valvebank/valve_bank.h"

namespace digihyd {
namespace {

std::string Format(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.9g", v);
  return buffer;
}

// One command interval of the program: codes held from t_s on.
struct CommandStep {
  double t_s;
  std::uint32_t supply_code;
  std::uint32_t tank_code;
  int pressure_level;
};

double SumK(const ValveBankParams& bank, std::uint32_t code) {
  double k = 0.0;
  for (std::size_t i = 0; i < bank.valves.size(); ++i) {
    if ((code >> i) & 1u) {
      k += FlowCoefficientFromRating(bank.valves[i].rating_m3s, bank.valves[i].rating_dp_pa);
    }
  }
  return k;
}

// The open-loop pulse program (header comment), on the sample grid, from the nominal banks.
std::vector<CommandStep> PulseProgram(const PlantParams& plant, const ValveBanksConfig& nominal,
                                      double t_begin, double t_end, double sample_s,
                                      int pressure_levels) {
  std::vector<CommandStep> program;
  const int n_s = static_cast<int>(nominal.supply_bank.valves.size());
  const int n_t = static_cast<int>(nominal.tank_bank.valves.size());
  const int codes_s = (1 << n_s) - 1;
  const int codes_t = (1 << n_t) - 1;
  auto snap = [&](double t) { return std::round(t / sample_s) * sample_s; };
  const double area = plant.geometry.area_a_m2;
  const double lift = 8e-3;
  double t = snap(t_begin);
  int cycle = 0;
  while (t < t_end) {
    const int level = pressure_levels > 0 ? cycle % pressure_levels : 0;
    const double p_supply = plant.supply.set_pressure_pa;
    // 1. short supply pulse of one valve
    const double widths[3] = {0.6e-3, 0.9e-3, 1.2e-3};
    const double w = snap(widths[cycle % 3]);
    const std::uint32_t short_s = 1u << (cycle % n_s);
    program.push_back({t, short_s, 0, level});
    t = snap(t + w);
    program.push_back({t, 0, 0, level});
    t = snap(t + 3e-3);
    // 2. lift with a supply code: flow at p_A ~ 7 MPa
    const std::uint32_t code_s = static_cast<std::uint32_t>(1 + cycle % codes_s);
    const double q_up =
        SumK(nominal.supply_bank, code_s) * std::sqrt(std::max(p_supply - 7e6, 1e6));
    const double t_up = std::clamp(lift * area / q_up + 1.5e-3, 2e-3, 25e-3);
    program.push_back({t, code_s, 0, level});
    t = snap(t + t_up);
    program.push_back({t, 0, 0, level});
    t = snap(t + 4e-3);
    // 3. short tank pulse of one valve (lifted, at rest)
    const std::uint32_t short_t = 1u << (cycle % n_t);
    program.push_back({t, 0, short_t, level});
    t = snap(t + widths[(cycle + 1) % 3]);
    program.push_back({t, 0, 0, level});
    t = snap(t + 3e-3);
    // 4. return with a tank code (a permutation of the codes), then rest
    const std::uint32_t code_t =
        static_cast<std::uint32_t>(1 + (cycle * 3 + cycle / std::max(codes_s, 1)) % codes_t);
    const double q_down = SumK(nominal.tank_bank, code_t) * std::sqrt(6e6);
    const double t_down = std::clamp(1.5 * lift * area / q_down + 3e-3, 4e-3, 35e-3);
    program.push_back({t, 0, code_t, level});
    t = snap(t + t_down);
    program.push_back({t, 0, 0, level});
    t = snap(t + 3e-3);
    ++cycle;
  }
  return program;
}

// Reference for the tracking excitation: lift events of 8.5, 12.5 and 17 mm, each a
// raised-cosine opening and closing (10 ms each) with a 6 ms dwell, then 15 ms closed.
void TrackingReference(double t, double* y_ref, double* v_ref) {
  const double lifts[3] = {8.5e-3, 12.5e-3, 17e-3};
  const double ramp = 10e-3, dwell = 6e-3, rest = 15e-3;
  const double period = 2 * ramp + dwell + rest;
  const int event = static_cast<int>(std::floor(t / period));
  const double lift = lifts[event % 3];
  const double tau = t - event * period;
  const double pi = units::kPi;
  if (tau < ramp) {
    *y_ref = 0.5 * lift * (1.0 - std::cos(pi * tau / ramp));
    *v_ref = 0.5 * lift * pi / ramp * std::sin(pi * tau / ramp);
  } else if (tau < ramp + dwell) {
    *y_ref = lift;
    *v_ref = 0.0;
  } else if (tau < 2 * ramp + dwell) {
    const double s = tau - ramp - dwell;
    *y_ref = 0.5 * lift * (1.0 + std::cos(pi * s / ramp));
    *v_ref = -0.5 * lift * pi / ramp * std::sin(pi * s / ramp);
  } else {
    *y_ref = 0.0;
    *v_ref = 0.0;
  }
}

// Code of `bank` whose K_sum is nearest to k_wanted.
std::uint32_t NearestCode(const ValveBankParams& bank, double k_wanted) {
  const std::uint32_t count = 1u << bank.valves.size();
  std::uint32_t best = 0;
  double best_error = std::abs(k_wanted);
  for (std::uint32_t c = 1; c < count; ++c) {
    const double e = std::abs(SumK(bank, c) - k_wanted);
    if (e < best_error) {
      best_error = e;
      best = c;
    }
  }
  return best;
}

PlantParams AtSupplyPressure(const PlantParams& base, double set_pressure_pa) {
  PlantParams p = base;
  // Keep the accumulator's gas precharge (a property of the hardware) while the rig's set
  // pressure changes.
  const double precharge = base.supply.PrechargePressurePa();
  p.supply.set_pressure_pa = set_pressure_pa;
  p.supply.accumulator_precharge_ratio = precharge / set_pressure_pa;
  return p;
}

}  // namespace

const char* RigExcitationName(RigExcitation e) {
  switch (e) {
    case RigExcitation::kPulses:
      return "pulses";
    case RigExcitation::kTracking:
      return "tracking";
    case RigExcitation::kBoth:
      return "both";
  }
  return "unknown";
}

bool RigLogSynthesisOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why != nullptr) *why = w;
    return false;
  };
  if (!(duration_s > 0.0) || !std::isfinite(duration_s) || duration_s > 3600.0) {
    return fail("duration_s must be in (0, 3600]");
  }
  if (!(sample_rate_hz >= 100.0) || sample_rate_hz > 1e6) {
    return fail("sample_rate_hz must be in [100, 1e6]");
  }
  if (!(plant_step_s > 0.0) || plant_step_s > 1.0 / sample_rate_hz) {
    return fail("plant_step_s must be > 0 and not longer than the sample interval");
  }
  if (supply_pressures_pa.empty()) return fail("supply_pressures_pa must not be empty");
  for (double p : supply_pressures_pa) {
    if (!(p > 1e6) || p > 60e6) return fail("supply pressures must be in (1, 60] MPa");
  }
  for (double r : {rating_perturbation, bulk_modulus_perturbation, timing_perturbation}) {
    if (!(r >= 0.0) || r >= 0.9) return fail("perturbations must be in [0, 0.9)");
  }
  if (noise.position_sigma_m < 0.0 || noise.pressure_sigma_pa < 0.0 || noise.position_lsb_m < 0.0 ||
      noise.pressure_lsb_pa < 0.0) {
    return fail("noise levels and quantization steps must be >= 0");
  }
  if (glitches.position_dropout_rate < 0.0 || glitches.position_dropout_rate > 0.5 ||
      glitches.pressure_spike_rate < 0.0 || glitches.pressure_spike_rate > 0.5) {
    return fail("glitch rates must be in [0, 0.5]");
  }
  if (!(glitches.pressure_spike_pa >= 0.0)) return fail("pressure_spike_pa must be >= 0");
  return true;
}

SynthesizedRigLog SynthesizeRigLog(const PlantParams& plant_params, const ValveBanksConfig& banks,
                                   const RigLogSynthesisOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("rig-log synthesis: " + why);
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);

  // True values.
  SynthesizedRigLog out;
  out.true_banks = banks;
  auto perturb = [&](double r) { return 1.0 + r * unit(rng); };
  for (ValveBankParams* bank : {&out.true_banks.supply_bank, &out.true_banks.tank_bank}) {
    for (OnOffValveParams& v : bank->valves) {
      v.rating_m3s *= perturb(o.rating_perturbation);
      v.delay_on_s *= perturb(o.timing_perturbation);
      v.transition_on_s *= perturb(o.timing_perturbation);
      v.delay_off_s *= perturb(o.timing_perturbation);
      v.transition_off_s *= perturb(o.timing_perturbation);
    }
  }
  PlantParams truth = plant_params;
  truth.valve_kind = ValveKind::kBanks;
  truth.oil.bulk_modulus_pa *= perturb(o.bulk_modulus_perturbation);
  out.true_bulk_modulus_pa = truth.oil.bulk_modulus_pa;
  if (!truth.Validate(&why)) throw InputError("rig-log synthesis: plant parameters: " + why);

  const ValveBank supply_bank(out.true_banks.supply_bank);
  const ValveBank tank_bank(out.true_banks.tank_bank);
  ValveBankState supply_state = supply_bank.InitialState();
  ValveBankState tank_state = tank_bank.InitialState();

  // One plant per supply set pressure (the rig operator steps the compensator).
  const CylinderPressureTable no_load = CylinderPressureTable::NoLoad(units::kAtmosphericPa);
  std::vector<std::unique_ptr<ActuatorPlant>> plants;
  std::vector<std::unique_ptr<Rk4Integrator>> integrators;
  for (double p : o.supply_pressures_pa) {
    plants.push_back(std::make_unique<ActuatorPlant>(AtSupplyPressure(truth, p), no_load));
    integrators.push_back(std::make_unique<Rk4Integrator>(*plants.back(), o.plant_step_s));
  }
  const int levels = static_cast<int>(plants.size());

  const double sample_s = 1.0 / o.sample_rate_hz;
  const std::size_t n_samples =
      static_cast<std::size_t>(std::floor(o.duration_s * o.sample_rate_hz)) + 1;
  const double t_end = (static_cast<double>(n_samples) - 1.0) * sample_s;
  const bool pulses = o.excitation != RigExcitation::kTracking;
  const bool tracking = o.excitation != RigExcitation::kPulses;
  const double pulse_end = !pulses ? 0.0 : (tracking ? 0.5 * t_end : t_end);
  std::vector<CommandStep> program;
  // The log starts at rest with every valve closed (5 ms), as a rig test would.
  const double rest_s = 5e-3;
  if (pulses) program = PulseProgram(truth, banks, rest_s, pulse_end, sample_s, levels);

  StateVector x = plants[0]->EquilibriumState();
  RigLog& log = out.log;
  log = RigLog::Empty(RigLogLayout{static_cast<int>(banks.supply_bank.valves.size()),
                                   static_cast<int>(banks.tank_bank.valves.size()), false});
  log.metadata["rig"] = o.rig_name;
  log.metadata["sample_rate_hz"] = Format(o.sample_rate_hz);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform01(0.0, 1.0);
  auto quantize = [](double v, double lsb) { return lsb > 0.0 ? lsb * std::round(v / lsb) : v; };
  auto measure_pressure = [&](double p) {
    double m = p;
    if (o.add_noise)
      m = quantize(p + o.noise.pressure_sigma_pa * gauss(rng), o.noise.pressure_lsb_pa);
    if (o.glitches.pressure_spike_rate > 0.0 && uniform01(rng) < o.glitches.pressure_spike_rate) {
      const double sign = uniform01(rng) < 0.5 ? -1.0 : 1.0;
      m += sign * o.glitches.pressure_spike_pa * (0.5 + 0.5 * uniform01(rng));
      ++out.pressure_spikes;
    }
    return m;
  };

  std::size_t next_step = 0;
  std::uint32_t code_s = 0, code_t = 0;
  int level = 0;
  const int control_every = std::max(1, static_cast<int>(std::lround(0.2e-3 / sample_s)));
  for (std::size_t k = 0; k < n_samples; ++k) {
    const double t = static_cast<double>(k) * sample_s;
    // Commands for [t, t + sample).
    if (!tracking || t < pulse_end) {
      while (next_step < program.size() && program[next_step].t_s <= t + 0.25 * sample_s) {
        code_s = program[next_step].supply_code;
        code_t = program[next_step].tank_code;
        level = program[next_step].pressure_level;
        ++next_step;
      }
      if (t >= pulse_end) code_s = code_t = 0;
    } else if (k % static_cast<std::size_t>(control_every) == 0) {
      // Tracking: Q_wanted = A_A (v_ref + (y_ref - y)/tau), the nearest edge code.
      double y_ref = 0.0, v_ref = 0.0;
      TrackingReference(t - pulse_end, &y_ref, &v_ref);
      const double tau = 2e-3;
      const double q = truth.geometry.area_a_m2 * (v_ref + (y_ref - x[kYa]) / tau);
      level = levels > 1 ? 1 % levels : 0;
      if (q >= 0.0) {
        const double g = OrificeG(x[kPrail] - x[kPa], truth.oil.orifice_transition_pa);
        code_s = g > 0.0 ? NearestCode(out.true_banks.supply_bank, q / g) : 0;
        code_t = 0;
      } else {
        const double g = OrificeG(x[kPa] - x[kPtank], truth.oil.orifice_transition_pa);
        code_t = g > 0.0 ? NearestCode(out.true_banks.tank_bank, -q / g) : 0;
        code_s = 0;
      }
    }
    // Faults of the configuration (valves.faults) act on the rig; the tracking controller above
    // does not know them.
    supply_bank.ApplyScheduledFaults(t, &supply_state);
    tank_bank.ApplyScheduledFaults(t, &tank_state);
    supply_bank.ApplyCode(code_s, t, &supply_state);
    tank_bank.ApplyCode(code_t, t, &tank_state);

    // Sample at t (the command column is the command in force from t on).
    double y_meas = x[kYa];
    if (o.add_noise)
      y_meas = quantize(y_meas + o.noise.position_sigma_m * gauss(rng), o.noise.position_lsb_m);
    if (o.glitches.position_dropout_rate > 0.0 &&
        uniform01(rng) < o.glitches.position_dropout_rate) {
      y_meas = 0.0;
      ++out.position_dropouts;
    }
    const double ps_meas = measure_pressure(x[kPrail]);
    const double pa_meas = measure_pressure(x[kPa]);
    const double pt_meas = measure_pressure(x[kPtank]);
    log.AppendBankSample(t, y_meas, ps_meas, pa_meas, pt_meas, code_s, code_t);
    if (k + 1 == n_samples) break;

    // Integrate to the next sample, steps split at valve-ramp kinks.
    const double t_next = static_cast<double>(k + 1) * sample_s;
    const Rk4Integrator& integrator = *integrators[static_cast<std::size_t>(level)];
    double tc = t;
    while (tc < t_next - 1e-15) {
      double te = std::min(t_next, tc + o.plant_step_s);
      const double kink = std::min(supply_bank.NextKinkTime(tc, supply_state),
                                   tank_bank.NextKinkTime(tc, tank_state));
      if (kink > tc + 1e-12 && kink < te) te = kink;
      BankEdgeValues es, et;
      supply_bank.Evaluate(tc, supply_state, &es);
      tank_bank.Evaluate(tc, tank_state, &et);
      PlantInput u;
      u.t0_s = tc;
      u.k_supply_edge = es.k_sum;
      u.dk_supply_edge_dt = es.dk_sum_dt;
      u.leak_supply_edge = es.leak_conductance;
      u.k_tank_edge = et.k_sum;
      u.dk_tank_edge_dt = et.dk_sum_dt;
      u.leak_tank_edge = et.leak_conductance;
      const IntegrationReport report = integrator.Step(tc, te - tc, u, &x);
      ++out.plant_steps;
      if (!report.ok()) {
        throw InputError(
            "rig-log synthesis: " +
            DescribeDivergence(report, 0.0, 2.0 * plants[0]->HighestSupplyPressurePa()));
      }
      tc = te;
    }
  }

  // Metadata: what was simulated.
  log.metadata["synthetic"] = "true";
  log.metadata["excitation"] = RigExcitationName(o.excitation);
  log.metadata["seed"] = std::to_string(o.seed);
  log.metadata["true_bulk_modulus_mpa"] = Format(units::ToMPa(out.true_bulk_modulus_pa));
  auto write_bank = [&](const ValveBankParams& bank, char edge) {
    for (std::size_t i = 0; i < bank.valves.size(); ++i) {
      const std::string id = std::string(1, edge) + std::to_string(i + 1);
      const OnOffValveParams& v = bank.valves[i];
      log.metadata["true_rating_" + id + "_lpm"] = Format(units::ToLpm(v.rating_m3s));
      log.metadata["true_rating_dp_" + id + "_mpa"] = Format(units::ToMPa(v.rating_dp_pa));
      log.metadata["true_delay_on_" + id + "_ms"] = Format(units::ToMs(v.delay_on_s));
      log.metadata["true_transition_on_" + id + "_ms"] = Format(units::ToMs(v.transition_on_s));
      log.metadata["true_delay_off_" + id + "_ms"] = Format(units::ToMs(v.delay_off_s));
      log.metadata["true_transition_off_" + id + "_ms"] = Format(units::ToMs(v.transition_off_s));
    }
  };
  write_bank(out.true_banks.supply_bank, 'p');
  write_bank(out.true_banks.tank_bank, 't');
  log.metadata["noise_position_sigma_m"] = Format(o.add_noise ? o.noise.position_sigma_m : 0.0);
  log.metadata["noise_pressure_sigma_pa"] = Format(o.add_noise ? o.noise.pressure_sigma_pa : 0.0);
  log.metadata["glitch_position_dropouts"] = std::to_string(out.position_dropouts);
  log.metadata["glitch_pressure_spikes"] = std::to_string(out.pressure_spikes);
  return out;
}

}  // namespace digihyd
