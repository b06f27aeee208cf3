#include "sim/closed_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>

#include <fmt/format.h>

#include "core/crank_angle.h"
#include "core/units.h"
#include "mbdc/delay_compensation.h"
#include "mbdc/ilc.h"
#include "mbdc/mbdc_controller.h"
#include "mbdc/reference_generator.h"
#include "mbdc/safety_supervisor.h"
#include "plant/actuator_plant.h"
#include "plant/integrator.h"
#include "plant/rosenbrock_integrator.h"
#include "sim/cycle_metrics.h"
#include "sim/fault_injection.h"
#include "sim/variability.h"
#include "valvebank/valve_bank.h"

namespace digihyd {

namespace {

constexpr int kMaxLoggedContactLosses = 50;

class Runner final : public StepObserver {
 public:
  Runner(const RunConfig& cfg, const RunOptions& opt)
      : cfg_(cfg),
        opt_(opt),
        plant_(cfg.plant, cfg.cylinder_pressure),
        integrator_(MakePlantIntegrator(plant_, cfg.simulation.integrator)),
        refgen_(cfg.profile, {cfg.controller.advance.open_s, cfg.controller.advance.close_s}),
        delay_comp_(cfg.controller.advance),
        lag_meter_(cfg.profile.MaxLiftM(), cfg.controller.advance.lift_fraction),
        clock_{cfg.engine.rpm, 0.0},
        variability_(cfg.noise, cfg.plant, cfg.cylinder_pressure),
        event_meter_(plant_),
        split_deg_(EventSplitAngleDeg(cfg.profile.OpenEndDeg(), cfg.profile.CloseStartDeg())) {
    banks_ = cfg.plant.valve_kind == ValveKind::kBanks;
    if (banks_) {
      supply_.emplace(cfg.banks.supply_bank);
      tank_.emplace(cfg.banks.tank_bank);
      supply_state_ = supply_->InitialState();
      tank_state_ = tank_->InitialState();
    }
    controller_ = MakeController(
        cfg.controller,
        RunControllerContext(cfg, banks_ ? &*supply_ : nullptr, banks_ ? &*tank_ : nullptr));
    if (cfg.controller.supervisor.enabled) {
      SupervisorContext sc;
      sc.period_s = cfg.controller.period_s;
      sc.supply_pressure_pa = cfg.plant.supply.set_pressure_pa;
      sc.geometry = cfg.engine.geometry;
      sc.supply_valves = banks_ ? supply_->valve_count() : 0;
      sc.tank_valves = banks_ ? tank_->valve_count() : 0;
      sc.reference = &refgen_;
      if (banks_) {
        sc.supply_bank = &*supply_;
        sc.tank_bank = &*tank_;
      }
      sc.area_a_m2 = cfg.plant.geometry.area_a_m2;
      sc.dead_volume_a_m3 = cfg.plant.geometry.dead_volume_a_m3;
      sc.bulk_modulus_pa = cfg.plant.oil.bulk_modulus_pa;
      sc.orifice_transition_pa = cfg.plant.oil.orifice_transition_pa;
      auto s =
          std::make_unique<SafetySupervisor>(cfg.controller.supervisor, sc, std::move(controller_));
      supervisor_ = s.get();
      controller_ = std::move(s);
    }
    faults_.emplace(cfg.faults, cfg.engine.rpm);
    cycle_s_ = CycleDurationS(cfg.engine.rpm);
    const auto per_cycle = static_cast<std::size_t>(cycle_s_ / cfg.simulation.step_s) + 64;
    metrics_.emplace(cfg.simulation.metrics, per_cycle);
    SetUpTrace();
  }

  RunResult Run(int cycles) {
    const auto wall0 = std::chrono::steady_clock::now();
    RunResult r;
    r.controller = std::string(controller_->Name());
    r.valve_kind = banks_ ? "banks" : "proportional";
    if (banks_) {
      r.supply_valves = supply_->valve_count();
      r.tank_valves = tank_->valve_count();
    }
    r.trace.columns = trace_names_;
    const double rate = CrankRateDegPerS(cfg_.engine.rpm);
    const int traced_cycles =
        opt_.trace_last_cycles > 0 ? std::min(cycles, opt_.trace_last_cycles) : cycles;
    if (opt_.record_trace) {
      r.trace.values.reserve(static_cast<std::size_t>(
                                 traced_cycles * cycle_s_ / cfg_.simulation.trace_interval_s + 2) *
                             trace_names_.size());
    }

    if (opt_.controller_inputs != nullptr) {
      opt_.controller_inputs->reserve(
          opt_.controller_inputs->size() +
          static_cast<std::size_t>(cycles * cycle_s_ / cfg_.controller.period_s) + 2);
    }
    EquilibriumOptions eq;
    eq.theta_deg = 0.0;
    StateVector x = plant_.EquilibriumState(eq);
    PlantInput u;
    u.crank_rate_deg_s = rate;
    u.spool_powered = true;
    const double tc = cfg_.controller.period_s;
    long k_ctrl = 0;
    double t = 0.0;
    step_.result = &r;
    step_.cmd = &cmd_;
    step_.input = &u;
    step_.ke_prev = KineticEnergy(x);
    step_.t_prev = 0.0;
    step_.x_prev = x;
    step_.k_trace = 0;
    std::vector<std::uint64_t> sw_p0(r.supply_valves, 0), sw_t0(r.tank_valves, 0);
    for (int cycle = 0; cycle < cycles; ++cycle) {
      if (opt_.cancel != nullptr && opt_.cancel->load(std::memory_order_relaxed)) {
        throw RunCancelled(fmt::format("run cancelled before cycle {}", cycle + 1));
      }
      const double t_start = cycle * cycle_s_;
      const double t_end = (cycle + 1) * cycle_s_;
      if (cycle < cycles - traced_cycles + 1) r.trace.values.clear();  // keeps the capacity
      variability_.BeginCycle(&plant_);
      const StateVector x_start = x;
      step_.recoverable = 0.0;
      event_meter_.Start(t_start, t_start + split_deg_ / rate, x);
      step_.was_separated = false;
      lag_meter_.Restart(cfg_.profile.MaxLiftM());
      CycleReport rep;
      rep.advance_open_s = refgen_.advance().open_s;
      rep.advance_close_s = refgen_.advance().close_s;
      while (t < t_end - 1e-12) {
        // Controller step at its own period; commands are held in between.
        if (t >= static_cast<double>(k_ctrl) * tc - 1e-12) {
          ControlStep(t, x, &cmd_, &u);
          // The compensator's setting: an injected supply drop, and the ripple (a raise is a
          // negative drop).
          u.supply_set_pressure_drop_pa =
              faults_->supply_drop_pa() - variability_.SupplyRipplePa(t);
          ++k_ctrl;
        }
        // One smooth segment: up to the next control instant, valve-ramp kink or fault.
        double t_next = std::min(static_cast<double>(k_ctrl) * tc, t_end);
        if (banks_) {
          ApplyFaults(t, &r);
          t_next = std::min({t_next, BankNextKink(*supply_, supply_state_, t, &supply_rest_),
                             BankNextKink(*tank_, tank_state_, t, &tank_rest_),
                             supply_->NextScheduledFaultTime(supply_state_),
                             tank_->NextScheduledFaultTime(tank_state_)});
          if (t_next <= t) t_next = t + 1e-9;
          BankEdgeValues p, q;
          BankValues(*supply_, supply_state_, t, supply_rest_, &p);
          BankValues(*tank_, tank_state_, t, tank_rest_, &q);
          SetBankInput(p, q, &u);
        }
        u.t0_s = t;
        // Wrapped: the cylinder-pressure lookup then needs no wrap inside the segment (the
        // plant's crank angle only feeds that periodic table).
        u.theta0_deg = clock_.WrappedAngleDeg(t);
        next_control_s_ = static_cast<double>(k_ctrl) * tc;
        const IntegrationReport ir = integrator_->Advance(t, t_next, u, &x, this);
        if (!ir.ok()) {
          throw SimulationDiverged(DescribeDivergence(ir,
                                                      WrapCrankAngleDeg(clock_.AngleDeg(ir.t_s)),
                                                      2.0 * plant_.HighestSupplyPressurePa()));
        }
        t = t_next;
      }
      // End of cycle: metrics, energy, switches, delay compensation.
      min_clearance_so_far_ = std::numeric_limits<double>::infinity();
      metrics_->Finish(cycle, t_start, clock_.AngleDeg(t_start), &rep.metrics,
                       r.cycles.empty() ? nullptr : &r.cycles.back().metrics);
      const FlankLags lags = lag_meter_.Lags();
      rep.metrics.lag_open_s = lags.opening_valid ? lags.opening_lag_s : CycleMetrics::kNaN;
      rep.metrics.lag_close_s = lags.closing_valid ? lags.closing_lag_s : CycleMetrics::kNaN;
      FillEnergy(x_start, x, step_.recoverable, &rep.energy);
      event_meter_.Finish(t, x, &rep.events);
      if (banks_) {
        for (int i = 0; i < r.supply_valves; ++i) {
          const auto n = supply_state_.valves[i].switch_count;
          rep.switches_supply.push_back(n - sw_p0[i]);
          sw_p0[i] = n;
        }
        for (int i = 0; i < r.tank_valves; ++i) {
          const auto n = tank_state_.valves[i].switch_count;
          rep.switches_tank.push_back(n - sw_t0[i]);
          sw_t0[i] = n;
        }
      }
      // The outer loop learns the loop's lag only from strokes the supervisor left alone; so
      // does the ILC.
      const bool supervised = supervisor_ != nullptr && supervisor_->TakeReferenceModified();
      const bool advance_moved = !supervised && delay_comp_.Update(lags);
      const CycleEndNote note = controller_->EndCycle(advance_moved || supervised);
      if (!note.kind.empty()) {
        r.events.push_back({t, WrapCrankAngleDeg(clock_.AngleDeg(t)), std::string(note.kind),
                            fmt::format("cycle {}: error sum {:.3f} mm (segment {})", cycle + 1,
                                        note.value * 1e3, note.segment),
                            ""});
      }
      if (advance_moved) {
        r.events.push_back(
            {t, WrapCrankAngleDeg(clock_.AngleDeg(t)), "advance_update",
             fmt::format("open {:.3f} ms, close {:.3f} ms (lags {:.3f} / {:.3f} ms)",
                         delay_comp_.OpenAdvanceS() * 1e3, delay_comp_.CloseAdvanceS() * 1e3,
                         lags.opening_lag_s * 1e3, lags.closing_lag_s * 1e3),
             ""});
      }
      refgen_.SetAdvance(delay_comp_.Advance());
      reference_cache_t_ = std::numeric_limits<double>::quiet_NaN();
      r.cycles.push_back(std::move(rep));
    }
    if (const auto* ilc = dynamic_cast<const IlcController*>(controller_.get());
        ilc != nullptr && !ilc->params().store_file.empty()) {
      ilc->SaveToStore(ilc->params().store_file);
    }
    if (banks_) {
      r.total_switches_supply = sw_p0;
      r.total_switches_tank = sw_t0;
    }
    r.simulated_time_s = t;
    r.integrator = std::string(integrator_->Name());
    r.integrator_steps = integrator_->stats().steps;
    r.integrator_rejected_steps = integrator_->stats().rejected_steps;
    r.integrator_jacobians = integrator_->stats().jacobians;
    r.integrator_factorizations = integrator_->stats().factorizations;
    r.integrator_derivatives = integrator_->stats().derivative_calls;
    r.integrator_quiet_steps = integrator_->stats().quiet_steps;
    r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    return r;
  }

 private:
  // Per accepted plant step: metrics sample, lag meter, contact-loss events, recoverable kinetic
  // energy, trace row.
  void OnStep(double t, const StateVector& x) override {
    const double ke = KineticEnergy(x);
    if (ke < step_.ke_prev) step_.recoverable += step_.ke_prev - ke;
    event_meter_.Add(t, x);
    step_.ke_prev = ke;
    // The target only (the lift profile at the crank angle, as ReferenceGenerator::SampleAtTime
    // gives it), except on a control instant, whose control step takes the full sample.
    const double target_m =
        t == next_control_s_ ? ReferenceAt(t).target_m : refgen_.TargetAtTime(t, clock_);
    CycleSample s;
    s.t_s = t;
    s.theta_deg = clock_.AngleDeg(t);
    s.target_m = target_m;
    s.position_m = x[kYa];
    s.valve_lift_m = x[kYv];
    s.valve_velocity_m_s = x[kVv];
    s.piston_curve_m = PistonCurveForMetrics(s.theta_deg, s.valve_lift_m);
    s.valve_seated = x[kYv] <= 0.0;
    // Lumped: one rigid body, never separated.
    s.yoke_contact =
        cfg_.plant.mode == PlantMode::kLumped || x[kYa] - x[kYv] - cfg_.plant.geometry.lash_m > 0.0;
    s.flow_limited = flow_limited_;
    metrics_->Add(s);
    if (faults_->reference_delay_deg() > 0.0) {
      // The outer loop measures against the (late) demand the controller side has.
      ReferenceSample late;
      refgen_.Sample(s.theta_deg - faults_->reference_delay_deg(), cfg_.engine.rpm, &late);
      lag_meter_.Add(t, late.target_m, x[kYa]);
    } else {
      lag_meter_.Add(t, target_m, x[kYa]);
    }
    const bool separated = !s.yoke_contact && s.valve_lift_m > 5e-5;
    if (separated && !step_.was_separated && contact_losses_logged_ < kMaxLoggedContactLosses) {
      ++contact_losses_logged_;
      step_.result->events.push_back(
          {t, WrapCrankAngleDeg(s.theta_deg), "contact_loss",
           fmt::format("yoke lifted off the actuator at {:.3f} mm valve lift",
                       s.valve_lift_m * 1e3),
           ""});
    }
    step_.was_separated = separated;
    if (opt_.record_trace) {
      // Trace rows on the trace interval's grid, interpolated inside the step: cubic Hermite for
      // the positions (their velocities are states), linear for the rest.
      const double dt_trace = cfg_.simulation.trace_interval_s;
      for (;;) {
        const double tau = static_cast<double>(step_.k_trace) * dt_trace;
        if (tau > t + 1e-12) break;
        ++step_.k_trace;
        if (tau < step_.t_prev - 1e-12) continue;
        StateVector xi;
        InterpolateState(step_.t_prev, step_.x_prev, t, x, tau, &xi);
        ReferenceSample ref_i;
        refgen_.SampleAtTime(tau, clock_, &ref_i);
        AppendTrace(tau, xi, *step_.input, ref_i, *step_.cmd, &step_.result->trace);
      }
    }
    step_.t_prev = t;
    step_.x_prev = x;
  }

  // The reference at time t. A step that ends on a control instant and the control step there
  // ask for the same t: sampled once (the generator changes only at SetAdvance, which clears it).
  const ReferenceSample& ReferenceAt(double t) {
    if (!(t == reference_cache_t_)) {
      refgen_.SampleAtTime(t, clock_, &reference_cache_);
      reference_cache_t_ = t;
    }
    return reference_cache_;
  }

  // The metrics take only the cycle's minimum of curve - lift from the piston curve
  // (CycleMetricsRecorder::Finish). c(theta) >= c_TDC + r (phi^2/2 - phi^4/24), phi the angle
  // from the nearest TDC (1 - cos x >= x^2/2 - x^4/24 for every x; the rod term is >= 0): a
  // sample whose bound (less 1e-9 m for rounding) minus its lift lies above the lowest clearance
  // of the cycle so far cannot be the minimum and keeps the bound instead of c(theta).
  double PistonCurveForMetrics(double theta_deg, double lift_m) {
    const EngineGeometry& g = cfg_.engine.geometry;
    const double turns = std::floor(theta_deg / 360.0 + 0.5);
    const double phi = (theta_deg - 360.0 * turns) * (units::kPi / 180.0);
    const double phi2 = phi * phi;
    const double bound =
        g.valve_clearance_at_tdc_m + 0.5 * g.stroke_m * (0.5 * phi2 - phi2 * phi2 / 24.0) - 1e-9;
    if (bound - lift_m > min_clearance_so_far_) return bound;
    const double curve = PistonCurveM(g, theta_deg);
    min_clearance_so_far_ = std::min(min_clearance_so_far_, curve - lift_m);
    return curve;
  }

  static void InterpolateState(double t0, const StateVector& x0, double t1, const StateVector& x1,
                               double tau, StateVector* out) {
    const double h = t1 - t0;
    if (!(h > 0.0) || tau >= t1) {
      *out = x1;
      return;
    }
    const double s = std::clamp((tau - t0) / h, 0.0, 1.0);
    *out = x0 + s * (x1 - x0);
    const double h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s), h10 = s * (1.0 - s) * (1.0 - s);
    const double h01 = s * s * (3.0 - 2.0 * s), h11 = s * s * (s - 1.0);
    for (const auto& [y, v] : {std::pair{kYa, kVa}, std::pair{kYv, kVv}}) {
      (*out)[y] = h00 * x0[y] + h10 * h * x0[v] + h01 * x1[y] + h11 * h * x1[v];
    }
  }

  double KineticEnergy(const StateVector& x) const {
    const auto& b = cfg_.plant.bodies;
    return 0.5 * b.actuator_mass_kg * x[kVa] * x[kVa] +
           0.5 * b.valve_train_mass_kg * x[kVv] * x[kVv];
  }

  void ControlStep(double t, const StateVector& x, ValveCommand* cmd, PlantInput* u) {
    Measurements m;
    m.time_s = t;
    m.crank_deg = clock_.WrappedAngleDeg(t);
    m.rpm = cfg_.engine.rpm;
    m.position_m = x[kYa] + variability_.PositionNoiseM();
    m.p_supply_pa = x[kPrail] + variability_.PressureNoisePa();
    m.p_a_pa = x[kPa] + variability_.PressureNoisePa();
    m.p_tank_pa = x[kPtank] + variability_.PressureNoisePa();
    m.spool_position = x[kSpoolX];
    m.has_spool_position = !banks_;
    ReferenceSample ref;
    if (!faults_->empty()) {
      InjectFaults(t, &m, u);
      // A target builds its reference from the crank angle it measures.
      if (faults_->crank_lost() || faults_->reference_delay_deg() > 0.0) {
        refgen_.Sample(m.crank_deg - faults_->reference_delay_deg(), m.rpm, &ref);
      } else {
        ref = ReferenceAt(t);
      }
    } else {
      ref = ReferenceAt(t);
    }
    if (opt_.controller_inputs != nullptr) opt_.controller_inputs->push_back({m, ref});
    controller_->Step(m, ref, cmd);
    if (supervisor_ != nullptr) LogSupervisorEvents();
    if (banks_) {
      // A valve that switched ends the bank's rest (an unchanged code switches none).
      if (supply_->ApplyCode(cmd->supply_code, t, &supply_state_) > 0) {
        supply_rest_.at_rest = false;
      }
      if (tank_->ApplyCode(cmd->tank_code, t, &tank_state_) > 0) tank_rest_.at_rest = false;
      // Flow-limited: every valve of an edge that a command can move is commanded open (a
      // stuck valve passes what it passes whatever the command).
      const std::uint32_t full_p = supply_->code_count() - 1;
      const std::uint32_t full_t = tank_->code_count() - 1;
      flow_limited_ =
          (cmd->supply_code | supply_stuck_) == full_p || (cmd->tank_code | tank_stuck_) == full_t;
    } else {
      u->spool_demand = cmd->spool_demand;
      flow_limited_ = std::abs(cmd->spool_demand) >= 0.999;
    }
  }

  // Starts and ends injected faults at control time t, then applies the sensor faults to `m` and
  // the supply drop to the plant input.
  void InjectFaults(double t, Measurements* m, PlantInput* u) {
    faults_->Update(t);
    const double crank = WrapCrankAngleDeg(clock_.AngleDeg(t));
    for (const FaultTransition& tr : faults_->transitions()) {
      const InjectedFault& f = *tr.fault;
      std::string detail(InjectedFaultKindName(f.kind));
      if (f.kind == InjectedFaultKind::kValveStuckClosed ||
          f.kind == InjectedFaultKind::kValveStuckOpen) {
        const bool supply = f.edge == ValveEdge::kSupply;
        const ValveFault vf = !tr.starts ? ValveFault::kHealthy
                              : f.kind == InjectedFaultKind::kValveStuckOpen
                                  ? ValveFault::kStuckOpen
                                  : ValveFault::kStuckClosed;
        (supply ? *supply_ : *tank_)
            .SetFault(f.valve, vf, 1.0, t, supply ? &supply_state_ : &tank_state_);
        (supply ? supply_rest_ : tank_rest_).at_rest = false;
        RefreshStuckValves();
        if (f.told) controller_->OnValveFault(f.edge, f.valve, vf, 1.0);
        detail += fmt::format(": {} valve {} ({})", supply ? "supply" : "tank", f.valve + 1,
                              f.told ? "controller told" : "controller not told");
      } else if (f.kind == InjectedFaultKind::kPositionOffset) {
        detail += fmt::format(": {:+.3f} mm", f.offset_m * 1e3);
      } else if (f.kind == InjectedFaultKind::kSupplyDrop) {
        detail += fmt::format(": set pressure -{:.1f} MPa", f.supply_drop_pa * 1e-6);
      } else if (f.kind == InjectedFaultKind::kLatePiston) {
        detail += fmt::format(": lift demand {:.1f} deg late", f.delay_deg);
      }
      step_.result->events.push_back(
          {t, crank, tr.starts ? "fault_start" : "fault_end", std::move(detail), ""});
    }
    faults_->ApplyToMeasurements(m);
    u->supply_set_pressure_drop_pa = faults_->supply_drop_pa();
  }

  void LogSupervisorEvents() {
    for (int i = 0; i < supervisor_->event_count(); ++i) {
      const SupervisorEvent& e = supervisor_->event(i);
      step_.result->events.push_back(
          {e.time_s, e.crank_deg, std::string(SupervisorEventKindName(e.kind)),
           DescribeSupervisorEvent(e), std::string(SupervisorActionName(e.action))});
    }
    supervisor_->ClearEvents();
  }

  void RefreshStuckValves() {
    supply_stuck_ = supply_->StuckValves(supply_state_);
    tank_stuck_ = tank_->StuckValves(tank_state_);
  }

  void ApplyFaults(double t, RunResult* r) {
    auto apply = [&](const ValveBank& bank, ValveBankState* st, BankRest* rest, ValveEdge edge,
                     const char* nm) {
      const int before = st->next_scheduled_fault;
      if (!bank.ApplyScheduledFaults(t, st)) return;
      rest->at_rest = false;
      RefreshStuckValves();
      for (int i = before; i < st->next_scheduled_fault; ++i) {
        const ScheduledValveFault& f = bank.fault_schedule()[i];
        controller_->OnValveFault(edge, f.valve, f.kind, f.factor);
        r->events.push_back({t, WrapCrankAngleDeg(clock_.AngleDeg(t)), "valve_fault",
                             fmt::format("{} valve {} {}", nm, f.valve + 1, ValveFaultName(f.kind)),
                             ""});
      }
    };
    apply(*supply_, &supply_state_, &supply_rest_, ValveEdge::kSupply, "supply");
    apply(*tank_, &tank_state_, &tank_rest_, ValveEdge::kTank, "tank");
  }

  // A bank at rest: every valve at an end of its stroke with no edge pending (NextKinkTime
  // gave +infinity) and its state unchanged since (a command edge or a fault clears at_rest).
  // Its edge values are then constants, evaluated once.
  struct BankRest {
    bool at_rest = false;
    BankEdgeValues values;
  };

  // The bank's next kink after t (+infinity for a bank at rest, which *rest then records).
  static double BankNextKink(const ValveBank& bank, const ValveBankState& st, double t,
                             BankRest* rest) {
    if (rest->at_rest) return std::numeric_limits<double>::infinity();
    const double next = bank.NextKinkTime(t, st);
    if (next == std::numeric_limits<double>::infinity()) {
      bank.Evaluate(t, st, &rest->values);
      rest->at_rest = true;
    }
    return next;
  }

  static void BankValues(const ValveBank& bank, const ValveBankState& st, double t,
                         const BankRest& rest, BankEdgeValues* out) {
    if (rest.at_rest) {
      *out = rest.values;
    } else {
      bank.Evaluate(t, st, out);
    }
  }

  void FillBankInput(double t, PlantInput* u) const {
    BankEdgeValues p, q;
    supply_->Evaluate(t, supply_state_, &p);
    tank_->Evaluate(t, tank_state_, &q);
    SetBankInput(p, q, u);
  }

  static void SetBankInput(const BankEdgeValues& p, const BankEdgeValues& q, PlantInput* u) {
    u->k_supply_edge = p.k_sum;
    u->dk_supply_edge_dt = p.dk_sum_dt;
    u->leak_supply_edge = p.leak_conductance;
    u->k_tank_edge = q.k_sum;
    u->dk_tank_edge_dt = q.dk_sum_dt;
    u->leak_tank_edge = q.leak_conductance;
  }

  void FillEnergy(const StateVector& a, const StateVector& b, double recoverable,
                  CycleEnergy* e) const {
    e->balance = ComputeEnergyBalance(plant_, a, b);
    e->into_chamber_a_j = b[kEInA] - a[kEInA];
    e->out_of_chamber_a_j = b[kEOutA] - a[kEOutA];
    e->loss_supply_edge_j = b[kELossSupplyEdge] - a[kELossSupplyEdge];
    e->loss_tank_edge_j = b[kELossTankEdge] - a[kELossTankEdge];
    e->recoverable_j = recoverable;
  }

  void SetUpTrace() {
    trace_names_ = {"time_s",           "crank_deg",      "target_m",          "reference_m",
                    "y_actuator_m",     "v_actuator_m_s", "y_valve_m",         "v_valve_m_s",
                    "tracking_error_m", "p_a_pa",         "p_rail_pa",         "p_tank_pa",
                    "p_b_pa",           "p_cyl_pa",       "q_supply_edge_m3s", "q_tank_edge_m3s",
                    "q_pump_m3s",       "f_gas_n",        "f_contact_n",       "yoke_contact",
                    "valve_seated",     "control_mode"};
    if (banks_) {
      for (int i = 0; i < supply_->valve_count(); ++i) {
        trace_names_.push_back(fmt::format("cmd_p{}", i + 1));
        trace_names_.push_back(fmt::format("x_p{}", i + 1));
      }
      for (int i = 0; i < tank_->valve_count(); ++i) {
        trace_names_.push_back(fmt::format("cmd_t{}", i + 1));
        trace_names_.push_back(fmt::format("x_t{}", i + 1));
      }
    } else {
      trace_names_.push_back("spool_demand");
      trace_names_.push_back("spool_position");
    }
  }

  void AppendTrace(double t, const StateVector& x, const PlantInput& u, const ReferenceSample& ref,
                   const ValveCommand& cmd, RunTrace* tr) const {
    PlantOutputs o;
    PlantInput uu = u;
    if (banks_) FillBankInput(t, &uu);
    uu.t0_s = t;
    uu.theta0_deg = clock_.AngleDeg(t);
    plant_.Outputs(t, x, uu, &o);
    auto& v = tr->values;
    v.insert(v.end(), {t,
                       clock_.WrappedAngleDeg(t),
                       ref.target_m,
                       ref.position_m,
                       x[kYa],
                       x[kVa],
                       x[kYv],
                       x[kVv],
                       ref.target_m - x[kYa],
                       x[kPa],
                       x[kPrail],
                       x[kPtank],
                       x[kPb],
                       o.p_cyl_pa,
                       o.q_supply_edge_m3s,
                       o.q_tank_edge_m3s,
                       o.q_pump_m3s,
                       o.f_gas_n,
                       o.f_contact_n,
                       o.actuator_yoke_contact ? 1.0 : 0.0,
                       o.valve_seated ? 1.0 : 0.0,
                       static_cast<double>(cmd.mode)});
    if (banks_) {
      for (int i = 0; i < supply_->valve_count(); ++i) {
        v.push_back((cmd.supply_code >> i) & 1u);
        v.push_back(supply_->valve(i).Opening(t, supply_state_.valves[i]));
      }
      for (int i = 0; i < tank_->valve_count(); ++i) {
        v.push_back((cmd.tank_code >> i) & 1u);
        v.push_back(tank_->valve(i).Opening(t, tank_state_.valves[i]));
      }
    } else {
      v.push_back(cmd.spool_demand);
      v.push_back(x[kSpoolX]);
    }
  }

  const RunConfig& cfg_;
  RunOptions opt_;
  ActuatorPlant plant_;
  std::unique_ptr<PlantIntegrator> integrator_;
  // Bookkeeping shared by Run() and OnStep().
  struct StepBookkeeping {
    RunResult* result = nullptr;
    const ValveCommand* cmd = nullptr;
    const PlantInput* input = nullptr;
    double ke_prev = 0.0;
    double recoverable = 0.0;
    bool was_separated = false;
    long k_trace = 0;
    double t_prev = 0.0;
    StateVector x_prev = StateVector::Zero();
  } step_;
  ValveCommand cmd_;
  ReferenceGenerator refgen_;
  ReferenceSample reference_cache_;  // ReferenceAt's last sample, at reference_cache_t_
  double reference_cache_t_ = std::numeric_limits<double>::quiet_NaN();
  double next_control_s_ = 0.0;  // the control instant at or after the current segment's end
  DelayCompensation delay_comp_;
  FlankLagMeter lag_meter_;
  CrankClock clock_;
  std::unique_ptr<Controller> controller_;
  SafetySupervisor* supervisor_ = nullptr;  // the outermost wrapper of controller_, if enabled
  std::optional<FaultInjector> faults_;
  bool banks_ = false;
  std::optional<ValveBank> supply_, tank_;
  ValveBankState supply_state_{}, tank_state_{};
  BankRest supply_rest_, tank_rest_;
  double cycle_s_ = 0.0;
  // The lowest curve - lift of this cycle's samples so far (PistonCurveForMetrics).
  double min_clearance_so_far_ = std::numeric_limits<double>::infinity();
  std::optional<CycleMetricsRecorder> metrics_;
  std::vector<std::string> trace_names_;
  bool flow_limited_ = false;
  // The banks' stuck valves (ValveBank::StuckValves), refreshed where a fault starts or ends.
  std::uint32_t supply_stuck_ = 0, tank_stuck_ = 0;
  int contact_losses_logged_ = 0;
  RunVariability variability_;  // sensor noise, load and supply variation (sim/variability.h)
  EventEnergyMeter event_meter_;
  double split_deg_ = 0.0;  // crank angle splitting the cycle into opening and closing events
};

}  // namespace

ControllerContext RunControllerContext(const RunConfig& cfg, const ValveBank* supply_bank,
                                       const ValveBank* tank_bank) {
  ControllerContext ctx;
  ctx.area_a_m2 = cfg.plant.geometry.area_a_m2;
  ctx.transition_dp_pa = cfg.plant.oil.orifice_transition_pa;
  ctx.proportional_k = cfg.plant.proportional_valve.FlowCoefficient();
  ctx.open_start_deg = cfg.profile.OpenStartDeg();
  ctx.close_end_deg = cfg.profile.CloseEndDeg();
  ctx.open_end_deg = cfg.profile.OpenEndDeg();
  ctx.close_start_deg = cfg.profile.CloseStartDeg();
  ctx.max_lift_m = cfg.profile.MaxLiftM();
  ctx.rpm = cfg.engine.rpm;
  ctx.area_b_m2 = cfg.plant.geometry.area_b_m2;
  ctx.seated_compliance_m_per_n = 1.0 / cfg.plant.contact.stiffness_n_per_m;
  const ProportionalValveParams& pv = cfg.plant.proportional_valve;
  ctx.spool_lag_s = 2.0 * pv.damping_ratio / (2.0 * units::kPi * pv.natural_frequency_hz);
  ctx.dp_evo_pa = cfg.cylinder_pressure.DifferentialPa(cfg.profile.OpenStartDeg());
  ctx.supply_bank = supply_bank;
  ctx.tank_bank = tank_bank;
  return ctx;
}

RunResult RunClosedLoop(const RunConfig& config, const RunOptions& options) {
  Runner runner(config, options);
  const int cycles = options.cycles > 0 ? options.cycles : config.simulation.cycles;
  return runner.Run(cycles);
}

}  // namespace digihyd
