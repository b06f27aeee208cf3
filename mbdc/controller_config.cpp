#include "mbdc/controller_config.h"

#include <string>
#include <vector>

#include "mbdc/computation_delay.h"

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
  }
  return "?";
}

ControllerConfig LoadControllerSection(const ConfigNode& c) {
  ControllerConfig cfg;
  const std::string kind = c.Choice("kind", "p", {"p", "mbc", "mbdc"});
  cfg.kind = kind == "mbc"    ? ControllerKind::kMbc
             : kind == "mbdc" ? ControllerKind::kMbdc
                              : ControllerKind::kP;
  cfg.period_s = c.Number("period_ms", cfg.period_s / kSPerMs, Range::Positive()) * kSPerMs;
  cfg.computation_delay = c.Boolean("computation_delay", false);

  cfg.advance = LoadAdvance(c.Section("advance"));

  const ConfigNode p = c.Section("p");
  cfg.kp_open_given = p.Has("kp_open_per_m");
  cfg.p.kp_open_per_m = p.Number("kp_open_per_m", cfg.p.kp_open_per_m, Range::Positive());
  cfg.p.close_factor = p.Number("close_factor", cfg.p.close_factor, Range::Positive());

  const ConfigNode mbc = c.Section("mbc");
  cfg.mbc.states = mbc.Integer("states", cfg.mbc.states, 3, 100001);
  cfg.mbc.start_boost_lift_m =
      mbc.Number("start_boost_lift_mm", cfg.mbc.start_boost_lift_m / units::kMPerMm,
                 Range::NonNegative()) *
      units::kMPerMm;
  cfg.mbc.gain_rows = LoadGainTable(mbc);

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
    case ControllerKind::kMbc: {
      MbcParams p = config.mbc;
      p.area_a_m2 = context.area_a_m2;
      p.k_vpa = context.proportional_k;
      p.transition_dp_pa = context.transition_dp_pa;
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
  return c;
}

}  // namespace digihyd
