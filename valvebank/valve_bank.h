#pragma once
// A digital flow control unit (DFCU, "valve bank"): N on/off valves in parallel on one
// control edge (valve-banks.md §2). Valve i is bit i of a code.
//
//   K_edge(t)    = sum_i K_eff_i * x_i(t)           -> PlantInput.k_*_edge
//   dK_edge/dt   = sum_i K_eff_i * dx_i/dt          -> PlantInput.dk_*_edge_dt
//   L_edge(t)    = sum_i L_i * (1 - x_i(t))         -> PlantInput.leak_*_edge
//
// so the edge flow is Q = K_edge * g(dp) + L_edge * dp (ehva-model.md §3). With linear ramps
// K_edge is piecewise linear in t; NextKinkTime() gives the next kink.
//
// The bank (params, valves, healthy flow-state table) is immutable after construction; the
// per-valve states live in ValveBankState (fixed capacity). ApplyCode, Evaluate, SetFault,
// ApplyScheduledFaults and BuildFlowTable allocate nothing.

#include <array>
#include <cstdint>
#include <vector>

#include "valvebank/coding.h"
#include "valvebank/flow_state_table.h"
#include "valvebank/on_off_valve.h"

namespace digihyd {

// A fault that takes effect at a given simulation time.
struct ScheduledValveFault {
  int valve = 0;  // 0-based index in the bank (config files use 1-based)
  ValveFault kind = ValveFault::kStuckClosed;
  double factor = 1.0;  // K multiplier, kDegraded only
  double at_s = 0.0;
};

struct ValveBankParams {
  BankCoding coding;                                  // how the ratings were chosen (description)
  std::vector<OnOffValveParams> valves;               // 1 .. 8; valve i = bit i
  std::vector<ScheduledValveFault> scheduled_faults;  // any order
  double merge_tolerance = kDefaultMergeTolerance;    // flow-state table merging
};

// Params for a bank whose ratings follow `coding`; every valve takes the timing, leakage,
// ramp and rated cycles of `valve_template` (its rating_m3s is replaced, rating_dp_pa kept).
// Throws InputError like CodingRatingsM3s.
ValveBankParams MakeValveBankParams(const BankCoding& coding,
                                    const OnOffValveParams& valve_template);

struct ValveBankState {
  std::array<OnOffValveState, kMaxBankValves> valves{};
  std::uint32_t code = 0;        // last applied code
  int next_scheduled_fault = 0;  // index into the bank's time-sorted fault schedule
};

// Edge values at one time, in SI units.
struct BankEdgeValues {
  double k_sum = 0.0;             // [m^3/s/sqrt(Pa)]
  double dk_sum_dt = 0.0;         // [m^3/s/sqrt(Pa)/s], right derivative
  double leak_conductance = 0.0;  // [m^3/s/Pa]
};

class ValveBank {
 public:
  // Validates (InputError): 1..8 valves, each valid (OnOffValve), faults on valid indices
  // with valid kinds/factors and finite times >= 0, merge tolerance >= 0.
  explicit ValveBank(ValveBankParams params);

  int valve_count() const { return static_cast<int>(valves_.size()); }
  std::uint32_t code_count() const { return 1u << valves_.size(); }
  const ValveBankParams& params() const { return params_; }
  const OnOffValve& valve(int i) const { return valves_[i]; }
  // Faults sorted by time (stable for equal times).
  const std::vector<ScheduledValveFault>& fault_schedule() const { return schedule_; }

  // All valves closed, at rest, healthy, switch counts 0.
  ValveBankState InitialState() const { return ValveBankState{}; }

  // Commands every valve at time t (bit i = valve i open). Returns the number of valves
  // switched. Throws std::out_of_range if code >= 2^N.
  int ApplyCode(std::uint32_t code, double t, ValveBankState* state) const;

  void Evaluate(double t, const ValveBankState& state, BankEdgeValues* out) const;
  // What the edge would look like at t_eval if `code` were applied at t_apply (<= t_eval) to a
  // copy of `state`: the prediction a model-based controller makes, valve delays included.
  void PredictEdge(std::uint32_t code, double t_apply, double t_eval, const ValveBankState& state,
                   BankEdgeValues* out) const;
  // Earliest kink of any valve after t (+infinity if none).
  double NextKinkTime(double t, const ValveBankState& state) const;

  // Sets or clears (kHealthy) the fault of valve i from time t. Throws std::out_of_range for
  // a bad index, std::invalid_argument for a negative factor.
  void SetFault(int valve, ValveFault fault, double factor, double t, ValveBankState* state) const;
  // Applies every scheduled fault with at_s <= t not yet applied. Returns true if any was
  // applied (a controller then rebuilds its faulty flow-state table).
  bool ApplyScheduledFaults(double t, ValveBankState* state) const;
  // Time of the next scheduled fault not yet applied (+infinity if none).
  double NextScheduledFaultTime(const ValveBankState& state) const;

  std::uint64_t TotalSwitchCount(const ValveBankState& state) const;
  // Bit i set for each valve stuck closed or stuck open in `state`: valves a command cannot
  // move.
  std::uint32_t StuckValves(const ValveBankState& state) const;

  // Table of the healthy bank (built at construction).
  const FlowStateTable& healthy_table() const { return healthy_table_; }
  // Table with the faults recorded in `state` (no allocation).
  void BuildFlowTable(const ValveBankState& state, FlowStateTable* table) const;
  // What valve i passes when commanded open / closed under its fault (see flow_state_table.h).
  void TableCoefficients(const ValveBankState& state, std::array<double, kMaxBankValves>* k_open,
                         std::array<double, kMaxBankValves>* k_closed) const;

  // Sum of the healthy K_i (all valves open).
  double FullFlowCoefficient() const { return healthy_table_.full_k(); }
  // The slowest valve's maximum switching frequency.
  double MaxSwitchingFrequencyHz() const;

 private:
  ValveBankParams params_;
  std::vector<OnOffValve> valves_;
  std::vector<ScheduledValveFault> schedule_;
  FlowStateTable healthy_table_;
};

}  // namespace digihyd
