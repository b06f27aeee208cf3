#include "cli/simulate_command.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <fmt/format.h>

#include "sim/closed_loop.h"
#include "sim/repeatability.h"
#include "sim/requirements.h"
#include "sim/run_config.h"
#include "sim/run_output.h"

namespace digihyd {

namespace {

std::string Mm(double m) { return std::isfinite(m) ? fmt::format("{:.3f} mm", m * 1e3) : "n/a"; }
std::string Ms(double s) { return std::isfinite(s) ? fmt::format("{:.2f} ms", s * 1e3) : "n/a"; }
std::string Mps(double v) { return std::isfinite(v) ? fmt::format("{:.3f} m/s", v) : "n/a"; }

// trace.csv and the plots show the last this many cycles (summary.json has every cycle).
constexpr int kTracedCycles = 50;

// The configuration with --noise / --seed as overrides of noise.level / noise.seed.
RunConfig LoadSimulateConfig(const SimulateOptions& o) {
  RunConfig base = LoadRunConfig(o.config_path);
  std::vector<ConfigOverride> overrides;
  if (!o.noise.empty()) overrides.push_back({"noise.level", o.noise});
  if (o.seed >= 0) overrides.push_back({"noise.seed", std::to_string(o.seed)});
  if (overrides.empty()) return base;
  return ParseRunConfig(base.yaml_text, o.config_path, overrides);
}

}  // namespace

int RunSimulate(const SimulateOptions& o) {
  const RunConfig cfg = LoadSimulateConfig(o);
  RunOptions ro;
  ro.cycles = o.cycles;
  ro.trace_last_cycles = kTracedCycles;
  const RunResult r = RunClosedLoop(cfg, ro);
  const nlohmann::json summary = SummaryJson(r, cfg.yaml_text, cfg.simulation.settled_cycles);
  const OutputReport rep = WriteRunOutputs(r, o.out_dir, summary);
  if (o.json) {
    std::puts(summary.dump(2).c_str());
  } else {
    const CycleReport& c = r.cycles.back();
    const CycleMetrics& m = c.metrics;
    std::string ctl = r.controller;
    if (r.valve_kind == "banks")
      ctl += fmt::format(", {}+{} banks", r.supply_valves, r.tank_valves);
    else
      ctl += ", proportional valve";
    fmt::print("digihyd simulate: {} ({}), {} cycles at {:.0f} rpm\n", cfg.source, ctl,
               r.cycles.size(), cfg.engine.rpm);
    fmt::print("last cycle:\n");
    fmt::print("  max |tracking error|  {}   (at {:.1f} deg CA, {}, {})\n",
               Mm(m.max_abs_tracking_error_m), m.peak_error_crank_deg, m.peak_error_phase,
               m.peak_error_flow_limited ? "flow-limited" : "controller-limited");
    fmt::print("  rms tracking error    {}\n", Mm(m.rms_tracking_error_m));
    fmt::print("  opening / closing     {} / {}   (target {} / {})\n", Ms(m.opening_duration_s),
               Ms(m.closing_duration_s), Ms(m.target_opening_duration_s),
               Ms(m.target_closing_duration_s));
    fmt::print("  seating velocity      {}\n", Mps(m.seating_velocity_m_s));
    const ClosedPhaseMetrics& cp = m.closed_phase;
    if (cp.judged) {
      fmt::print(
          "  seated between events {}   (unseated {:.1f} % of {:.0f}..{:.0f} deg CA{}, max GEV "
          "lift {})\n",
          cp.seated() ? "yes" : "NO", 100.0 * cp.unseated_fraction, cp.start_deg,
          cp.end_deg == 0.0 ? 720.0 : cp.end_deg,
          cp.complete ? "" : ", judged up to the end of the run",
          Mm(std::max(0.0, cp.max_valve_lift_m)));  // below 0: pressed into the seat
    } else {
      fmt::print("  seated between events n/a (no closed phase after an event)\n");
    }
    fmt::print("  contact losses        {} ({})\n", m.contact_loss_count,
               Ms(m.contact_loss_duration_s));
    const EnergyBalance& balance = c.energy.balance;
    if (std::abs(balance.pump_j) >= 1.0) {
      fmt::print("  pump energy           {:.1f} J   (balance residual {:.3f} %)\n", balance.pump_j,
                 100.0 * balance.relative_residual);
    } else {
      // A cycle without pump work (the valve held shut after a shutdown): a share of ~0 J
      // says nothing, the residual itself does.
      fmt::print("  pump energy           {:.1f} J   (balance residual {:.4f} J)\n", balance.pump_j,
                 balance.residual_j);
    }
    for (const EventEnergy* e : {&c.events.opening, &c.events.closing}) {
      const bool open = e == &c.events.opening;
      const std::string b_edges =
          cfg.plant.circuit.kind == CircuitKind::k4Way
              ? fmt::format(" P->B {:.0f} % B->T {:.0f} %", 100.0 * e->share_supply_edge_b,
                            100.0 * e->share_tank_edge_b)
              : "";
      fmt::print(
          "  {}  pump {:.1f} J, into {} {:.1f} J (eta {:.0f} %), edges P->A {:.0f} % A->T "
          "{:.0f} %{}, relief {:.1f} J, lines {:.2f} J, E_acc {:.1f} J, E_rec {:.1f} J\n",
          open ? "opening event" : "closing event", e->balance.pump_j, open ? "A" : "B",
          e->hydraulic_j, 100.0 * e->efficiency, 100.0 * e->share_supply_edge,
          100.0 * e->share_tank_edge, b_edges, e->balance.relief_loss_j,
          e->line_loss_actuator_j + e->line_loss_pump_j + e->line_loss_tank_j + e->line_loss_b_j,
          e->mechanical_accel_j, e->recoverable_decel_j);
    }
    fmt::print("  advances open/close   {} / {}\n", Ms(c.advance_open_s), Ms(c.advance_close_s));
    const CycleVerdict verdict = JudgeCycle(m);
    fmt::print("  requirements          {}\n",
               verdict.met() ? "met" : "missed: " + verdict.MissedNames());
    const int n = static_cast<int>(r.cycles.size());
    const int k = std::max(1, std::min(cfg.simulation.settled_cycles, n));
    int met = 0, unseated = 0;
    for (int i = n - k; i < n; ++i) {
      const CycleMetrics& mi = r.cycles[i].metrics;
      met += JudgeCycle(mi).met() ? 1 : 0;
      unseated += mi.closed_phase.judged && !mi.closed_phase.seated() ? 1 : 0;
    }
    fmt::print(
        "last {} cycles: {} met the requirements, {} left the valve unseated between events\n", k,
        met, unseated);
    if (n > 1) {
      const TimingRepeatability t = ComputeTimingRepeatability(r.cycles);
      auto deg = [](double v) { return std::isfinite(v) ? fmt::format("{:.3f}", v) : "n/a"; };
      fmt::print(
          "repeatability, cycles {}..{}{}: opening {} deg CA (std {}, spread {}), closing {} deg "
          "CA (std {}, spread {}); {} of {} cycles ({:.1f} %) met every requirement\n",
          t.first_cycle + 1, n,
          cfg.noise.VariesPlant() || cfg.noise.position_noise_m > 0.0
              ? fmt::format(" (noise, seed {})", cfg.noise.seed)
              : "",
          deg(t.opening.mean_deg), deg(t.opening.std_deg), deg(t.opening.spread_deg),
          deg(t.closing.mean_deg), deg(t.closing.std_deg), deg(t.closing.spread_deg),
          t.requirements_met, t.cycles, 100.0 * t.requirements_met_share);
    }
    // Injected faults and the supervisor's triggers and actions.
    int shown = 0, safety = 0;
    for (const RunEvent& e : r.events) {
      if (e.action.empty() && e.kind.rfind("fault_", 0) != 0) continue;
      if (++safety > 30) continue;
      if (shown++ == 0) fmt::print("safety events:\n");
      fmt::print("  {:8.2f} ms {:6.1f} deg  {:<22} {:<20} {}\n", e.time_s * 1e3, e.crank_deg,
                 e.kind, e.action.empty() ? "-" : e.action, e.detail);
    }
    if (safety > shown) fmt::print("  ... {} more in summary.json\n", safety - shown);
    fmt::print("simulated {:.3f} s in {:.3f} s wall ({:.1f}x real time)\n", r.simulated_time_s,
               r.wall_time_s, r.simulated_time_s / std::max(r.wall_time_s, 1e-9));
    fmt::print("outputs in {}:", o.out_dir);
    for (const auto& w : rep.written) fmt::print(" {}", w);
    fmt::print("\n");
  }
  if (rep.plots_skipped) std::fprintf(stderr, "digihyd: %s\n", rep.plots_note.c_str());
  return 0;
}

}  // namespace digihyd
