#include "sim/fault_injection.h"

#include <algorithm>
#include <climits>
#include <string>

#include "core/crank_angle.h"
#include "core/units.h"

namespace digihyd {

namespace {

constexpr InjectedFaultKind kKinds[] = {
    InjectedFaultKind::kValveStuckClosed, InjectedFaultKind::kValveStuckOpen,
    InjectedFaultKind::kPositionFrozen,   InjectedFaultKind::kPositionOffset,
    InjectedFaultKind::kPositionDropout,  InjectedFaultKind::kCrankLoss,
    InjectedFaultKind::kSupplyDrop,       InjectedFaultKind::kLatePiston};

bool IsValveFault(InjectedFaultKind k) {
  return k == InjectedFaultKind::kValveStuckClosed || k == InjectedFaultKind::kValveStuckOpen;
}

// Rejects a key that does not belong to this kind (read first, so the error names it).
void Forbid(const ConfigNode& f, std::string_view key, const std::string& kind) {
  if (!f.Has(key)) return;
  f.Fail(key, "no " + std::string(key) + " with kind: " + kind);
}

}  // namespace

std::string_view InjectedFaultKindName(InjectedFaultKind kind) {
  switch (kind) {
    case InjectedFaultKind::kValveStuckClosed:
      return "valve_stuck_closed";
    case InjectedFaultKind::kValveStuckOpen:
      return "valve_stuck_open";
    case InjectedFaultKind::kPositionFrozen:
      return "position_frozen";
    case InjectedFaultKind::kPositionOffset:
      return "position_offset";
    case InjectedFaultKind::kPositionDropout:
      return "position_dropout";
    case InjectedFaultKind::kCrankLoss:
      return "crank_loss";
    case InjectedFaultKind::kSupplyDrop:
      return "supply_drop";
    case InjectedFaultKind::kLatePiston:
      return "late_piston";
  }
  return "unknown";
}

FaultsConfig LoadFaultsSection(const ConfigNode& root, int supply_valves, int tank_valves) {
  FaultsConfig c;
  if (!root.Has("faults")) return c;
  std::string expected;
  for (InjectedFaultKind k : kKinds) {
    expected += (expected.empty() ? "" : ", ") + std::string(InjectedFaultKindName(k));
  }
  for (const ConfigNode& f : root.SectionList("faults")) {
    if (!f.Has("kind")) f.Fail("kind", "the fault kind: one of " + expected);
    const std::string kind =
        f.Choice("kind", "valve_stuck_closed",
                 {"valve_stuck_closed", "valve_stuck_open", "position_frozen", "position_offset",
                  "position_dropout", "crank_loss", "supply_drop", "late_piston"});
    InjectedFault x;
    for (InjectedFaultKind k : kKinds) {
      if (InjectedFaultKindName(k) == kind) x.kind = k;
    }
    x.cycle = f.Integer("cycle", 0, 0, 1000000);
    x.crank_deg = f.Number("crank_deg", 0.0, {0.0, 720.0});
    if (f.Has("duration_deg")) x.duration_deg = f.Number("duration_deg", 0.0, Range::Positive());
    if (IsValveFault(x.kind)) {
      if (supply_valves == 0) {
        f.Fail("kind",
               "a fault of the configuration's valves (" + kind + " needs valves.kind: banks)");
      }
      if (!f.Has("edge")) f.Fail("edge", "the edge of the stuck valve: supply or tank");
      x.edge = f.Choice("edge", "supply", {"supply", "tank"}) == "supply" ? ValveEdge::kSupply
                                                                          : ValveEdge::kTank;
      const int n = x.edge == ValveEdge::kSupply ? supply_valves : tank_valves;
      const std::string range = "a 1-based valve index of the " +
                                std::string(x.edge == ValveEdge::kSupply ? "supply" : "tank") +
                                " bank (1.." + std::to_string(n) + ")";
      if (!f.Has("valve")) f.Fail("valve", range);
      const int valve = f.Integer("valve", 1, INT_MIN, INT_MAX);
      if (valve < 1 || valve > n) f.Fail("valve", range);
      x.valve = valve - 1;
      x.told = f.Boolean("told", true);
    } else {
      for (std::string_view k : {"edge", "valve", "told"}) Forbid(f, k, kind);
    }
    switch (x.kind) {
      case InjectedFaultKind::kPositionOffset:
        if (!f.Has("offset_mm")) f.Fail("offset_mm", "the sensor offset in mm (non-zero)");
        x.offset_m = units::Mm(f.Number("offset_mm", 0.0, {-100.0, 100.0}));
        if (x.offset_m == 0.0) f.Fail("offset_mm", "a non-zero offset in mm");
        break;
      case InjectedFaultKind::kPositionDropout:
        x.dropout_value_m = units::Mm(f.Number("value_mm", -10.0, {-1000.0, 1000.0}));
        break;
      case InjectedFaultKind::kSupplyDrop:
        if (!f.Has("drop_mpa")) f.Fail("drop_mpa", "the fall of the supply set pressure in MPa");
        x.supply_drop_pa = units::MPa(f.Number("drop_mpa", 0.0, Range::Positive()));
        break;
      case InjectedFaultKind::kLatePiston:
        if (!f.Has("delay_deg")) f.Fail("delay_deg", "the delay of the lift demand in deg CA");
        x.delay_deg = f.Number("delay_deg", 0.0, {0.0, 180.0});
        if (x.delay_deg == 0.0) f.Fail("delay_deg", "a delay above 0 deg CA");
        break;
      default:
        break;
    }
    if (x.kind != InjectedFaultKind::kPositionOffset) Forbid(f, "offset_mm", kind);
    if (x.kind != InjectedFaultKind::kPositionDropout) Forbid(f, "value_mm", kind);
    if (x.kind != InjectedFaultKind::kSupplyDrop) Forbid(f, "drop_mpa", kind);
    if (x.kind != InjectedFaultKind::kLatePiston) Forbid(f, "delay_deg", kind);
    c.faults.push_back(x);
  }
  return c;
}

FaultInjector::FaultInjector(const FaultsConfig& config, double rpm) : faults_(config.faults) {
  const double rate = CrankRateDegPerS(rpm);
  for (const InjectedFault& f : faults_) {
    const double on = (720.0 * f.cycle + f.crank_deg) / rate;
    on_s_.push_back(on);
    off_s_.push_back(on + f.duration_deg / rate);  // +inf without a duration
  }
  active_.assign(faults_.size(), 0);
  transitions_.reserve(2 * faults_.size());
}

void FaultInjector::Update(double t_s) {
  transitions_.clear();
  const double eps = 1e-12;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const bool now = t_s >= on_s_[i] - eps && t_s < off_s_[i] - eps;
    if (now != (active_[i] != 0)) {
      active_[i] = now ? 1 : 0;
      transitions_.push_back({&faults_[i], now});
    }
  }
  if (transitions_.empty()) return;
  frozen_ = crank_lost_ = dropout_ = false;
  offset_m_ = delay_deg_ = supply_drop_pa_ = 0.0;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    if (active_[i] == 0) continue;
    const InjectedFault& f = faults_[i];
    switch (f.kind) {
      case InjectedFaultKind::kPositionFrozen:
        frozen_ = true;
        break;
      case InjectedFaultKind::kPositionOffset:
        offset_m_ += f.offset_m;
        break;
      case InjectedFaultKind::kPositionDropout:
        dropout_ = true;
        dropout_value_m_ = f.dropout_value_m;
        break;
      case InjectedFaultKind::kCrankLoss:
        crank_lost_ = true;
        break;
      case InjectedFaultKind::kSupplyDrop:
        supply_drop_pa_ += f.supply_drop_pa;
        break;
      case InjectedFaultKind::kLatePiston:
        delay_deg_ = std::max(delay_deg_, f.delay_deg);
        break;
      default:
        break;
    }
  }
}

void FaultInjector::ApplyToMeasurements(Measurements* m) {
  if (frozen_ && have_position_) {
    m->position_m = held_position_m_;
  } else {
    m->position_m += offset_m_;
    held_position_m_ = m->position_m;
    have_position_ = true;
  }
  if (dropout_) m->position_m = dropout_value_m_;
  if (crank_lost_ && have_crank_) {
    m->crank_deg = held_crank_deg_;
  } else {
    held_crank_deg_ = m->crank_deg;
    have_crank_ = true;
  }
}

}  // namespace digihyd
