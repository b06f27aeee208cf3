#include "mbdc/controller_config.h"

#include <string>
#include <vector>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "mbdc/computation_delay.h"
#include "mbdc/gain_schedule.h"
#include "mbdc/ilc_store.h"

namespace digihyd {
namespace {

using units::kSPerMs;

std::vector<std::vector<double>> RowsOf(const std::vector<AdaptiveGainRow>& rows) {
  std::vector<std::vector<double>> out;
  for (const AdaptiveGainRow& r : rows) {
    out.push_back({r.lift_m, r.rpm, r.gains.kp_open_per_s, r.gains.kp_close_per_s, r.gains.kff_open,
                   r.gains.kff_close, r.gains.start_velocity_m_s});
  }
  return out;
}

DelayCompensationParams LoadAdvance(const ConfigNode& a) {
  DelayCompensationParams p;
  const DelayCompensationParams d;
  p.max_s = a.Number("max_ms", d.max_s / kSPerMs, Range::NonNegative()) * kSPerMs;
  const Range adv{0.0, p.max_s / kSPerMs};
  p.open_s = a.Number("open_ms", d.open_s / kSPerMs, adv) * kSPerMs;
  p.close_s = a.Number("close_ms", d.close_s / kSPerMs, adv) * kSPerMs;
  p.adapt = a.Boolean("adapt", d.adapt);
  const double gain = a.Number("gain", d.gain, {0.0, 2.0});
  if (!(gain > 0.0 && gain < 2.0)) {
    a.Fail("gain", "a gain in (0, 2) (the outer loop diverges at 2 or more)");
  }
  p.gain = gain;
  p.deadband_s = a.Number("deadband_ms", d.deadband_s / kSPerMs, Range::NonNegative()) * kSPerMs;
  const double frac = a.Number("lift_fraction", d.lift_fraction, Range::Fraction());
  if (!(frac > 0.0 && frac < 1.0)) a.Fail("lift_fraction", "a fraction of the max lift in (0, 1)");
  p.lift_fraction = frac;
  p.tolerance_s = a.Number("tolerance_ms", d.tolerance_s / kSPerMs, Range::NonNegative()) * kSPerMs;
  return p;
}

std::vector<AdaptiveGainRow> LoadGainTable(const ConfigNode& mbc) {
  const std::vector<AdaptiveGainRow> defaults = AdaptiveGainTable::DefaultRows();
  const std::vector<std::vector<double>> rows = mbc.NumberTable("table", RowsOf(defaults), 7);
  std::vector<AdaptiveGainRow> out;
  for (const std::vector<double>& r : rows) {
    out.push_back({r[0], r[1], {r[2], r[3], r[4], r[5], r[6]}});
  }
  try {
    AdaptiveGainTable check(out);
  } catch (const InputError& e) {
    mbc.Fail("table",
             "rows [lift_m, rpm, kp_open, kp_close, kff_open, kff_close, start_velocity_m_s] "
             "forming a complete lift x rpm grid with lift, rpm > 0 and gains >= 0 (" +
                 std::string(e.what()) + ")");
  }
  return out;
}

ClosedPhaseParams LoadClosedPhase(const ConfigNode& c) {
  ClosedPhaseParams p;
  p.enabled = c.Boolean("enabled", p.enabled);
  p.vent_after_close_deg = c.Number("vent_after_close_deg", p.vent_after_close_deg, {-90.0, 360.0});
  p.prefill_before_open_deg =
      c.Number("prefill_before_open_deg", p.prefill_before_open_deg, {0.0, 360.0});
  p.prefill_fraction = c.Number("prefill_fraction", p.prefill_fraction, Range::Fraction());
  p.prefill_margin_pa =
      c.Number("prefill_margin_mpa", units::ToMPa(p.prefill_margin_pa), {0.0, 100.0}) *
      units::kPaPerMPa;
  p.crack_lift_m =
      c.Number("crack_lift_mm", p.crack_lift_m / units::kMPerMm, {0.001, 5.0}) * units::kMPerMm;
  const double gain = c.Number("crack_learning_gain", p.crack_learning_gain, Range::Fraction());
  if (!(gain > 0.0)) c.Fail("crack_learning_gain", "a gain in (0, 1]");
  p.crack_learning_gain = gain;
  p.initial_crack_pressure_pa =
      c.Number("initial_crack_pressure_mpa", 0.0, Range::NonNegative()) * units::kPaPerMPa;
  p.vent_tank_valves = c.Choice("vent_tank_valves", "smallest", {"smallest", "all"}) == "all"
                           ? VentTankValves::kAll
                           : VentTankValves::kSmallest;
  auto opening = [&c](const char* key, double def) {
    const double v = c.Number(key, def, Range::Fraction());
    if (!(v > 0.0)) c.Fail(key, "a spool opening in (0, 1]");
    return v;
  };
  p.vent_spool_opening = opening("vent_spool_opening", p.vent_spool_opening);
  p.prefill_spool_opening = opening("prefill_spool_opening", p.prefill_spool_opening);
  p.prefill_time_constant_s =
      c.Number("prefill_time_constant_ms", p.prefill_time_constant_s / kSPerMs, {0.01, 100.0}) *
      kSPerMs;
  return p;
}

StateFeedbackParams LoadStateFeedback(const ConfigNode& c) {
  StateFeedbackParams p;
  const Range nn = Range::NonNegative();
  p.kp_open_per_m = c.Number("kp_open_per_m", p.kp_open_per_m, Range::Positive());
  p.kp_close_per_m = c.Number("kp_close_per_m", p.kp_close_per_m, Range::Positive());
  p.kv_open_s_per_m = c.Number("kv_open_s_per_m", p.kv_open_s_per_m, nn);
  p.kv_close_s_per_m = c.Number("kv_close_s_per_m", p.kv_close_s_per_m, nn);
  p.ka_open_s2_per_m = c.Number("ka_open_s2_per_m", p.ka_open_s2_per_m, nn);
  p.ka_close_s2_per_m = c.Number("ka_close_s2_per_m", p.ka_close_s2_per_m, nn);
  const std::vector<double> bounds =
      c.NumberList("sections_mm", {p.section_upper_m[0] * 1e3, p.section_upper_m[1] * 1e3},
                   Range::Positive(), 2);
  if (!(bounds[1] > bounds[0])) c.Fail("sections_mm", "two increasing lift bounds [mm]");
  p.section_upper_m = {bounds[0] * units::kMPerMm, bounds[1] * units::kMPerMm};
  const std::vector<double> kv =
      c.NumberList("ref_kv_s_per_m", {p.ref_kv_s_per_m.begin(), p.ref_kv_s_per_m.end()}, nn, 3);
  const std::vector<double> ka =
      c.NumberList("ref_ka_s2_per_m", {p.ref_ka_s2_per_m.begin(), p.ref_ka_s2_per_m.end()}, nn, 3);
  std::copy(kv.begin(), kv.end(), p.ref_kv_s_per_m.begin());
  std::copy(ka.begin(), ka.end(), p.ref_ka_s2_per_m.begin());
  p.estimator_bandwidth_hz =
      c.Number("estimator_bandwidth_hz", p.estimator_bandwidth_hz, Range::Positive());
  return p;
}

IlcParams LoadIlc(const ConfigNode& c) {
  IlcParams p;
  const double mm = units::kMPerMm;
  p.grid_deg = c.Number("grid_deg", p.grid_deg, Range::Positive());
  const double n = 720.0 / p.grid_deg;
  if (std::abs(n - std::round(n)) > 1e-9 || n < 8) {
    c.Fail("grid_deg", "a spacing that divides 720 deg into at least 8 points");
  }
  p.gain = c.Number("gain", p.gain, Range::Positive());
  p.lead_points = c.Integer("lead_points", p.lead_points, 0, static_cast<int>(n / 4) - 1);
  p.q_filter_cutoff_harmonic =
      c.Number("q_filter_cutoff_harmonic", p.q_filter_cutoff_harmonic, Range::NonNegative());
  p.segments = c.Boolean("segments", p.segments);
  p.supervision = c.Boolean("supervision", p.supervision);
  p.tolerance_m = c.Number("tolerance_mm", p.tolerance_m / mm, Range::NonNegative()) * mm;
  p.monitor_margin = c.Number("monitor_margin", p.monitor_margin, Range::Positive());
  p.grow_cycles = c.Integer("grow_cycles", p.grow_cycles, 1, 1000);
  p.reset_gain_factor = c.Number("reset_gain_factor", p.reset_gain_factor, {0.0, 1.0, true});
  p.max_correction_m =
      c.Number("max_correction_mm", p.max_correction_m / mm, Range::Positive()) * mm;
  p.event_threshold_m =
      c.Number("event_threshold_mm", p.event_threshold_m / mm, Range::NonNegative()) * mm;
  p.correct_derivatives = c.Boolean("correct_derivatives", p.correct_derivatives);
  p.repeatable_only = c.Boolean("repeatable_only", p.repeatable_only);
  p.store_file = c.String("store_file", "");
  if (!p.store_file.empty() && std::filesystem::path(p.store_file).is_relative() &&
      !c.File().empty() && c.File().front() != '<') {
    // Relative to the configuration file, like its other files.
    const std::filesystem::path base = std::filesystem::path(c.File()).parent_path();
    if (!base.empty()) p.store_file = (base / p.store_file).string();
  }
  return p;
}

MbdcSearch SearchFromName(const std::string& s) {
  if (s == "crossfree") return MbdcSearch::kCrossFree;
  if (s == "sorted") return MbdcSearch::kSorted;
  if (s == "neighbourhood") return MbdcSearch::kNeighbourhood;
  return MbdcSearch::kExhaustive;
}

}  // namespace

std::string_view ControllerKindName(ControllerKind kind) {
  switch (kind) {
    case ControllerKind::kP:
      return "p";
    case ControllerKind::kMbc:
      return "mbc";
    case ControllerKind::kMbdc:
      return "mbdc";
    case ControllerKind::kState:
      return "state";
  }
  return "?";
}

ControllerConfig LoadControllerSection(const ConfigNode& c) {
  ControllerConfig cfg;
  const std::string kind = c.Choice("kind", "p", {"p", "state", "mbc", "mbdc"});
  cfg.kind = kind == "mbc"     ? ControllerKind::kMbc
             : kind == "mbdc"  ? ControllerKind::kMbdc
             : kind == "state" ? ControllerKind::kState
                               : ControllerKind::kP;
  cfg.period_s = c.Number("period_ms", cfg.period_s / kSPerMs, Range::Positive()) * kSPerMs;
  cfg.computation_delay = c.Boolean("computation_delay", false);

  cfg.advance = LoadAdvance(c.Section("advance"));

  const ConfigNode p = c.Section("p");
  cfg.kp_open_given = p.Has("kp_open_per_m");
  cfg.p.kp_open_per_m = p.Number("kp_open_per_m", cfg.p.kp_open_per_m, Range::Positive());
  cfg.p.close_factor = p.Number("close_factor", cfg.p.close_factor, Range::Positive());

  cfg.state = LoadStateFeedback(c.Section("state"));

  const ConfigNode mbc = c.Section("mbc");
  cfg.mbc.states = mbc.Integer("states", cfg.mbc.states, 3, 100001);
  cfg.mbc.start_boost_lift_m =
      mbc.Number("start_boost_lift_mm", cfg.mbc.start_boost_lift_m / units::kMPerMm,
                 Range::NonNegative()) *
      units::kMPerMm;
  if (c.Has("schedule")) {
    if (mbc.Has("table")) {
      mbc.Fail("table", "no mbc.table next to controller.schedule (the schedule replaces it)");
    }
    cfg.mbc.gain_rows = LoadGainSchedule(c, "schedule");
  } else {
    cfg.mbc.gain_rows = LoadGainTable(mbc);
  }

  const ConfigNode d = c.Section("mbdc");
  MbdcParams& m = cfg.mbdc;
  m.search = SearchFromName(
      d.Choice("search", "exhaustive", {"exhaustive", "crossfree", "sorted", "neighbourhood"}));
  m.hamming_distance = d.Integer("hamming_distance", m.hamming_distance, 1, 2 * kMaxBankValves);
  const ConfigNode w = d.Section("weights");
  m.weights.velocity = w.Number("velocity", m.weights.velocity, Range::NonNegative());
  m.weights.cross_flow = w.Number("cross_flow", m.weights.cross_flow, Range::NonNegative());
  m.weights.switching = w.Number("switching", m.weights.switching, Range::NonNegative());
  m.weights.pressure = w.Number("pressure", m.weights.pressure, Range::NonNegative());
  m.velocity_scale_m_s = d.Number("velocity_scale_m_s", m.velocity_scale_m_s, Range::Positive());
  m.pressure_scale_pa =
      d.Number("pressure_scale_mpa", units::ToMPa(m.pressure_scale_pa), Range::Positive()) *
      units::kPaPerMPa;
  m.pressure_ref_pa =
      d.Number("pressure_ref_mpa", units::ToMPa(m.pressure_ref_pa), Range::NonNegative()) *
      units::kPaPerMPa;
  const double volume_l = d.Number("chamber_volume_l", 0.047, Range::Positive());
  const double bulk_mpa = d.Number("bulk_modulus_mpa", 1200.0, Range::Positive());
  m.chamber_capacitance_m3_per_pa = (volume_l * 1e-3) / (bulk_mpa * units::kPaPerMPa);
  m.min_on_s = d.Number("min_on_ms", 0.0, Range::NonNegative()) * kSPerMs;
  m.min_off_s = d.Number("min_off_ms", 0.0, Range::NonNegative()) * kSPerMs;
  m.seat_drain_lift_m =
      d.Number("seat_drain_lift_mm", m.seat_drain_lift_m / units::kMPerMm, {0.0, 5.0}) *
      units::kMPerMm;
  m.landing_lift_m =
      d.Number("landing_lift_mm", m.landing_lift_m / units::kMPerMm, {0.0, 5.0}) * units::kMPerMm;
  m.landing_full_rpm = d.Number("landing_full_rpm", m.landing_full_rpm, Range::NonNegative());
  m.landing_off_rpm = d.Number("landing_off_rpm", m.landing_off_rpm, Range::NonNegative());
  if (m.landing_off_rpm > 0.0 && !(m.landing_off_rpm > m.landing_full_rpm)) {
    d.Fail("landing_off_rpm", "a speed above landing_full_rpm (or 0: no taper)");
  }
  m.pressure_damping.gain_m_s_per_pa =
      d.Number("pressure_damping_m_s_per_mpa", m.pressure_damping.gain_m_s_per_pa * 1e6,
               Range::NonNegative()) *
      1e-6;
  m.pressure_damping.time_constant_s =
      d.Number("pressure_damping_time_ms", m.pressure_damping.time_constant_s / kSPerMs,
               Range::Positive()) *
      kSPerMs;
  if (const auto lead = d.OptionalNumber("request_lead_ms", Range::NonNegative())) {
    m.request_lead_s = *lead * kSPerMs;
  }
  if (const auto lead = d.OptionalNumber("prediction_lead_ms", Range::NonNegative())) {
    m.prediction_lead_s = *lead * kSPerMs;
  }
  if (m.search == MbdcSearch::kSorted && (m.weights.switching > 0.0 || m.weights.pressure > 0.0)) {
    d.Fail("search",
           "a search mode that handles the switching and pressure terms (exhaustive, crossfree "
           "or neighbourhood), or weights.switching: 0 and weights.pressure: 0 (sorted uses the "
           "velocity term only)");
  }
  if (m.weights.velocity == 0.0 && m.weights.cross_flow == 0.0 && m.weights.switching == 0.0 &&
      m.weights.pressure == 0.0) {
    w.Fail("", "at least one cost weight > 0");
  }
  cfg.closed_phase = LoadClosedPhase(c.Section("closed_phase"));
  cfg.supervisor = LoadSupervisorSection(c.Section("supervisor"));
  cfg.closed_phase.chamber_capacitance_m3_per_pa = m.chamber_capacitance_m3_per_pa;
  m.gain_rows = cfg.mbc.gain_rows;
  m.start_boost_lift_m = cfg.mbc.start_boost_lift_m;
  const bool ilc_given = c.Has("ilc");
  const ConfigNode ilc = c.Section("ilc");
  cfg.ilc_enabled = ilc.Boolean("enabled", ilc_given);
  cfg.ilc = LoadIlc(ilc);
  return cfg;
}

ControllerConfig LoadControllerConfig(const ConfigNode& root) {
  return LoadControllerSection(root.Section("controller"));
}

std::unique_ptr<Controller> MakeController(const ControllerConfig& config,
                                           const ControllerContext& context) {
  std::unique_ptr<Controller> c;
  switch (config.kind) {
    case ControllerKind::kP:
      c = std::make_unique<PController>(config.p);
      break;
    case ControllerKind::kState: {
      StateFeedbackParams p = config.state;
      p.period_s = config.period_s;
      c = std::make_unique<StateFeedbackController>(p);
      break;
    }
    case ControllerKind::kMbc: {
      MbcParams p = config.mbc;
      p.area_a_m2 = context.area_a_m2;
      p.k_vpa = context.proportional_k;
      p.transition_dp_pa = context.transition_dp_pa;
      p.dp_evo_pa = context.dp_evo_pa;
      c = std::make_unique<MbcController>(p);
      break;
    }
    case ControllerKind::kMbdc: {
      if (context.supply_bank == nullptr || context.tank_bank == nullptr) {
        throw InputError(
            "controller.kind: mbdc needs valve banks (valves.kind: banks with supply_bank and "
            "tank_bank)");
      }
      MbdcParams p = config.mbdc;
      p.area_a_m2 = context.area_a_m2;
      p.transition_dp_pa = context.transition_dp_pa;
      p.period_s = config.period_s;
      p.command_latency_s = config.computation_delay ? config.period_s : 0.0;
      p.dp_evo_pa = context.dp_evo_pa;
      if (p.hamming_distance >
          context.supply_bank->valve_count() + context.tank_bank->valve_count()) {
        p.hamming_distance = context.supply_bank->valve_count() + context.tank_bank->valve_count();
      }
      c = std::make_unique<MbdcController>(p, *context.supply_bank, *context.tank_bank);
      break;
    }
  }
  if (config.closed_phase.enabled) {
    ClosedPhaseParams cp = config.closed_phase;
    cp.open_start_deg = context.open_start_deg;
    cp.close_end_deg = context.close_end_deg;
    cp.transition_dp_pa = context.transition_dp_pa;
    cp.proportional_k = context.proportional_k;
    cp.command_latency_s = config.computation_delay ? config.period_s : 0.0;
    cp.period_s = config.period_s;
    cp.area_a_m2 = context.area_a_m2;
    cp.area_b_m2 = context.area_b_m2;
    cp.seated_compliance_m_per_n = context.seated_compliance_m_per_n;
    cp.spool_lag_s = context.spool_lag_s;
    if (config.kind == ControllerKind::kMbdc) {
      c = std::make_unique<ClosedPhaseController>(cp, std::move(c), *context.supply_bank,
                                                  *context.tank_bank);
    } else {
      c = std::make_unique<ClosedPhaseController>(cp, std::move(c));
    }
  }
  if (config.computation_delay) {
    c = std::make_unique<ComputationDelayController>(std::move(c));
  }
  if (config.ilc_enabled) {
    IlcStore store(config.ilc.grid_deg);
    if (!config.ilc.store_file.empty() && std::filesystem::exists(config.ilc.store_file)) {
      store.Load(config.ilc.store_file);
    }
    const IlcPoint point{context.max_lift_m,      context.rpm,
                         context.open_start_deg,  context.open_end_deg,
                         context.close_start_deg, context.close_end_deg};
    c = std::make_unique<IlcController>(config.ilc, point, std::move(c),
                                        store.Start(context.max_lift_m, context.rpm));
  }
  return c;
}

}  // namespace digihyd
