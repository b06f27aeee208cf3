#include "valvebank/valve_bank.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/config.h"

namespace digihyd {

ValveBankParams MakeValveBankParams(const BankCoding& coding,
                                    const OnOffValveParams& valve_template) {
  ValveBankParams p;
  p.coding = coding;
  for (double q : CodingRatingsM3s(coding)) {
    OnOffValveParams v = valve_template;
    v.rating_m3s = q;
    p.valves.push_back(v);
  }
  return p;
}

ValveBank::ValveBank(ValveBankParams params) : params_(std::move(params)) {
  const int n = static_cast<int>(params_.valves.size());
  if (n < 1 || n > kMaxBankValves) {
    throw InputError("valve bank: the number of valves must be in 1.." +
                     std::to_string(kMaxBankValves) + ", got " + std::to_string(n));
  }
  if (!std::isfinite(params_.merge_tolerance) || params_.merge_tolerance < 0.0) {
    throw InputError("valve bank: merge tolerance must be finite and >= 0");
  }
  valves_.reserve(params_.valves.size());
  for (const OnOffValveParams& v : params_.valves) valves_.emplace_back(v);

  schedule_ = params_.scheduled_faults;
  for (const ScheduledValveFault& f : schedule_) {
    if (f.valve < 0 || f.valve >= n) {
      throw InputError("valve bank: fault on valve index " + std::to_string(f.valve) +
                       " (0-based) of a bank of " + std::to_string(n) + " valves");
    }
    if (!std::isfinite(f.at_s) || f.at_s < 0.0) {
      throw InputError("valve bank: fault time must be finite and >= 0, got " +
                       std::to_string(f.at_s));
    }
    if (f.kind == ValveFault::kDegraded && (!std::isfinite(f.factor) || f.factor < 0.0)) {
      throw InputError("valve bank: degraded factor must be finite and >= 0, got " +
                       std::to_string(f.factor));
    }
  }
  std::stable_sort(
      schedule_.begin(), schedule_.end(),
      [](const ScheduledValveFault& a, const ScheduledValveFault& b) { return a.at_s < b.at_s; });

  std::array<double, kMaxBankValves> k{};
  for (int i = 0; i < n; ++i) k[i] = valves_[i].NominalFlowCoefficient();
  healthy_table_.Rebuild(std::span<const double>(k.data(), static_cast<std::size_t>(n)),
                         params_.merge_tolerance);
}

int ValveBank::ApplyCode(std::uint32_t code, double t, ValveBankState* state) const {
  if (code >= code_count()) {
    throw std::out_of_range("valve bank: code " + std::to_string(code) + " out of range 0.." +
                            std::to_string(code_count() - 1));
  }
  int switched = 0;
  for (int i = 0; i < valve_count(); ++i) {
    const bool open = ((code >> i) & 1u) != 0;
    // An unchanged command is no edge: Command would return false and leave the state as is.
    if (open == state->valves[i].commanded_open) continue;
    if (valves_[i].Command(open, t, &state->valves[i])) ++switched;
  }
  state->code = code;
  return switched;
}

void ValveBank::Evaluate(double t, const ValveBankState& state, BankEdgeValues* out) const {
  double k_sum = 0.0, dk = 0.0, leak = 0.0;
  for (int i = 0; i < valve_count(); ++i) {
    const OnOffValve& v = valves_[i];
    const OnOffValveState& s = state.valves[i];
    double x = 0.0, x_rate = 0.0;
    v.OpeningAndRate(t, s, &x, &x_rate);
    const double k_eff = v.FlowCoefficient(s);
    k_sum += k_eff * x;
    dk += k_eff * x_rate;
    leak += v.params().leakage_m3s_per_pa * (1.0 - x);
  }
  out->k_sum = k_sum;
  out->dk_sum_dt = dk;
  out->leak_conductance = leak;
}

void ValveBank::PredictEdge(std::uint32_t code, double t_apply, double t_eval,
                            const ValveBankState& state, BankEdgeValues* out) const {
  ValveBankState copy = state;
  ApplyCode(code, t_apply, &copy);
  Evaluate(t_eval, copy, out);
}

double ValveBank::NextKinkTime(double t, const ValveBankState& state) const {
  double next = std::numeric_limits<double>::infinity();
  for (int i = 0; i < valve_count(); ++i) {
    next = std::min(next, valves_[i].NextKinkTime(t, state.valves[i]));
  }
  return next;
}

void ValveBank::SetFault(int valve, ValveFault fault, double factor, double t,
                         ValveBankState* state) const {
  if (valve < 0 || valve >= valve_count()) {
    throw std::out_of_range("valve bank: valve index " + std::to_string(valve) +
                            " out of range 0.." + std::to_string(valve_count() - 1));
  }
  valves_[valve].SetFault(fault, factor, t, &state->valves[valve]);
}

bool ValveBank::ApplyScheduledFaults(double t, ValveBankState* state) const {
  bool applied = false;
  const int count = static_cast<int>(schedule_.size());
  while (state->next_scheduled_fault < count && schedule_[state->next_scheduled_fault].at_s <= t) {
    const ScheduledValveFault& f = schedule_[state->next_scheduled_fault];
    SetFault(f.valve, f.kind, f.factor, f.at_s, state);
    ++state->next_scheduled_fault;
    applied = true;
  }
  return applied;
}

double ValveBank::NextScheduledFaultTime(const ValveBankState& state) const {
  if (state.next_scheduled_fault >= static_cast<int>(schedule_.size())) {
    return std::numeric_limits<double>::infinity();
  }
  return schedule_[state.next_scheduled_fault].at_s;
}

std::uint64_t ValveBank::TotalSwitchCount(const ValveBankState& state) const {
  std::uint64_t total = 0;
  for (int i = 0; i < valve_count(); ++i) total += state.valves[i].switch_count;
  return total;
}

std::uint32_t ValveBank::StuckValves(const ValveBankState& state) const {
  std::uint32_t stuck = 0;
  for (int i = 0; i < valve_count(); ++i) {
    if (IsStuck(state.valves[i].fault)) stuck |= 1u << i;
  }
  return stuck;
}

void ValveBank::TableCoefficients(const ValveBankState& state,
                                  std::array<double, kMaxBankValves>* k_open,
                                  std::array<double, kMaxBankValves>* k_closed) const {
  k_open->fill(0.0);
  k_closed->fill(0.0);
  for (int i = 0; i < valve_count(); ++i) {
    const double k = valves_[i].FlowCoefficient(state.valves[i]);
    switch (state.valves[i].fault) {
      case ValveFault::kHealthy:
      case ValveFault::kDegraded:
        (*k_open)[i] = k;
        break;
      case ValveFault::kStuckClosed:
        break;
      case ValveFault::kStuckOpen:
        (*k_open)[i] = k;
        (*k_closed)[i] = k;
        break;
    }
  }
}

void ValveBank::BuildFlowTable(const ValveBankState& state, FlowStateTable* table) const {
  std::array<double, kMaxBankValves> k_open{}, k_closed{};
  TableCoefficients(state, &k_open, &k_closed);
  const auto n = static_cast<std::size_t>(valve_count());
  table->Rebuild(std::span<const double>(k_open.data(), n),
                 std::span<const double>(k_closed.data(), n), params_.merge_tolerance);
}

double ValveBank::MaxSwitchingFrequencyHz() const {
  double f = std::numeric_limits<double>::infinity();
  for (const OnOffValve& v : valves_) f = std::min(f, v.MaxSwitchingFrequencyHz());
  return f;
}

}  // namespace digihyd
