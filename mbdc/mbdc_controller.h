#pragma once
// MBDC: model-based digital control of two valve banks, P->A and A->T (controllers.md §6).
//
//   v_req = Kff_dir * v_ref + Kp_dir * (y_ref - y)   (+ start boost; made for t + tau, below)
//   Q(c)  = K_P(c_P) * g(p_S - p_A) - K_T(c_T) * g(p_A - p_T)       c = (c_P, c_T)
//   J(c)  = w_v * ((v_req - Q(c)/A_A) / v_s)^2                      velocity
//         + w_x * (Q_x(c) / (A_A * v_s))^2                          cross-flow
//         + w_s * switches(c, c_prev)                               switching
//         + w_p * ((p_A_pred(c) - p_A_ref) / p_s)^2                 pressure level (optional)
//   c*    = argmin J(c) over the allowed codes
//
// Scalings (so that weights of order 1 are comparable): v_s = velocity_scale_m_s (0.1 m/s:
// the velocity error that costs as much as one switch with w_s = 1), the cross-flow is
// measured as the velocity error it would cause, A_A * v_s, and the pressure in units of
// p_s = pressure_scale_pa (1 MPa). Defaults: w_v = 1, w_x = 1000 (a cross-flow of one smallest
// valve at 1 MPa costs ~700, more than any velocity error inside the banks' range: cross-flow
// is excluded in effect), w_s = 0.02 (a switch is worth a velocity error of 0.014 m/s: a
// tie-breaker against chatter), w_p = 0.
//   Q_x(c)      = max(0, min(Q_P(c_P), Q_T(c_T)))  the flow that passes straight from P to T
//   p_A_pred(c) = p_A + (Q(c) - A_A * v_ref) * T / C_A   one control period T ahead, with the
//                 chamber capacitance C_A = V_A / B_eff (default 4.7e-5 m^3 / 1200 MPa)
// J is written once, in per-code terms of each edge (mbdc/mbdc_cost.h), and every search mode
// evaluates it there: the exhaustive search as a vector loop over the supply codes of each
// tank code, the other modes code by code with the same operations.
//
// Timing and the controller's own valve model. The controller never sees the plant: it keeps
// a ValveBankState per edge driven by its own commands (applied at t + command_latency_s, the
// optional computation delay of one period). The prediction of a code is the mean conductance
// K_eff_i * x_i over the window [t_apply + lead, t_apply + lead + T] of every valve, with the
// candidate command applied at t_apply (valve delays, partial strokes and reversals included,
// valvebank/on_off_valve.h). The default lead is the bank's longest full response (delay +
// transition): a code is judged by the flow it gives once it has fully acted, which keeps the
// decision consistent from one step to the next (a shorter lead credits a freshly switched
// valve with only part of its flow, so the search over-actuates and then backs off: chatter).
// The dead time itself is compensated by the request lead below and the reference advance
// (ReferenceGenerator, separate advances for opening and closing). With the default lead every
// valve has settled in the window and Q(c) is the K_sum of the flow-state table; a shorter lead
// (prediction_lead_s) uses the transient model.
//
// Dead-time compensation of the request (request_lead_s = tau, default: command latency +
// the valves' mean delay + half transition, 0.75 ms for the default valves): the code chosen
// now acts from about t + tau, so the request is made for that time, Smith-predictor style:
//   v_req = Kff_dir * (v_ref + tau a_ref) + Kp_dir * (y_ref + tau v_ref + tau^2/2 a_ref - y_hat)
//   y_hat = y + tau / A_A * (mean over [t, t + tau] of the flow the commands already issued
//           pass at the measured pressures; own valve model, kept incrementally as opening
//           paths per valve: mbdc/valve_paths.h)
// (the reference extrapolated with its analytic derivatives). In closed loop on the w20-exhaust
// plant with the 3+3 banks this cut the seating velocity from ~0.56 to ~0.12 m/s and the rms
// error from ~1.1 to ~0.5 mm (Kff = 1); the reference advance then only has to cover the
// hydraulic lag.
//
// Pressure damping (optional, pressure_damping): the request less K_d times the high-passed
// p_A, the dynamic pressure feedback that damps the oil-column resonance (mbdc/pressure_damping.h).
//
// Minimum on/off time: a valve commanded open (closed) less than min_on_s (min_off_s) ago
// keeps its command; those bits are fixed for the step.
//
// Faults (fault-tolerant control): SetValveFault() records the fault in the controller's bank
// model and rebuilds its flow-state tables in place. A stuck valve (closed or open) is never
// commanded (its bit is held 0) and the search uses the faulty table, so the other valves
// produce the requested flow. Degraded valves stay in use with factor * K.
//
// Search modes (all bounded in time, allocation-free; precomputation in the constructor):
//   exhaustive     all allowed (c_P, c_T), 2^(nP+nT) codes: the reference.
//   crossfree      codes with c_P or c_T at its minimum: 2^nP + 2^nT - 1 codes. Equals
//                  exhaustive when w_x is large and the minimum codes carry no flow (no valve
//                  stuck open, no held valve).
//   sorted         velocity term only (w_s = w_p = 0 required): binary search on the sorted
//                  flow-state table of each edge. With w_x > 0 the cross-flow-free codes only
//                  (one search per edge, O(nP + nT)); with w_x = 0 one search of the P table
//                  for every T code (O(2^nT * nP)). Equals exhaustive under those weights. In
//                  a step where the tables do not describe the prediction (valves held by a
//                  minimum on/off time, or transient prediction with a short lead) it falls
//                  back to crossfree (w_x > 0) or exhaustive (w_x = 0).
//   neighbourhood  codes within Hamming distance d of the previous code (stuck bits cleared)
//                  over all nP + nT bits: sum_{k<=d} C(nP+nT, k) codes; d = nP+nT is
//                  exhaustive.
// Every mode breaks exact ties of J the same way: fewer open valves, then the lower combined
// code c_P | c_T << nP (equal codes have bit-equal J in every mode).

#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include "core/units.h"
#include "mbdc/controller.h"
#include "mbdc/mbdc_cost.h"
#include "mbdc/pressure_damping.h"
#include "mbdc/valve_paths.h"
#include "mbdc/velocity_request.h"
#include "valvebank/flow_state_table.h"
#include "valvebank/valve_bank.h"

namespace digihyd {

enum class MbdcSearch { kExhaustive, kCrossFree, kSorted, kNeighbourhood };
std::string_view MbdcSearchName(MbdcSearch search);  // "exhaustive", "crossfree", ...

struct MbdcWeights {
  double velocity = 1.0;
  double cross_flow = 1000.0;
  double switching = 0.02;
  double pressure = 0.0;
};

struct MbdcParams {
  MbdcSearch search = MbdcSearch::kExhaustive;
  int hamming_distance = 2;  // neighbourhood mode, 1 .. nP+nT
  MbdcWeights weights;       // all >= 0
  double velocity_scale_m_s = 0.1;
  double pressure_scale_pa = units::MPa(1.0);
  double area_a_m2 = 7.07e-4;                  // A_A
  double transition_dp_pa = units::MPa(0.05);  // dp_t of g
  double period_s = 0.2e-3;                    // control period T
  double command_latency_s = 0.0;              // computation delay: commands act this much later
  double prediction_lead_s = -1.0;             // < 0: the banks' longest full response
  double request_lead_s = -1.0;  // dead-time compensation of v_req; < 0: automatic, 0: off
  double min_on_s = 0.0;
  double min_off_s = 0.0;
  double pressure_ref_pa = units::MPa(8.0);               // p_A_ref of the pressure term
  double chamber_capacitance_m3_per_pa = 4.7e-5 / 1.2e9;  // C_A = V_A / B_eff
  std::vector<AdaptiveGainRow> gain_rows = AdaptiveGainTable::DefaultRows();
  double dp_evo_pa = 0.0;           // the load the table is read at (see MbcParams)
  double start_boost_lift_m = 0.0;  // 0: no start boost (see MbcParams)
  // Seat drain: in the closed period of the reference, when the search commands nothing while
  // the measured lift is above this value, the smallest tank-edge flow state is opened so the
  // springs seat the valve (with the flow-limited approach velocity of that state) instead of
  // leaving it hovering inside the controller's dead band. 0 disables.
  double seat_drain_lift_m = 0.0;
  // Landing: in the reference's closing tail (closing phase, reference below this lift), when
  // the search commands nothing, the smallest tank-edge flow state is opened instead. With one
  // tank step (~0.4 m/s at 6 MPa) against a request of 0.1-0.3 m/s, the search otherwise
  // locks chamber A late in a slow closing; the valve then stops on the locked oil, rebounds
  // (0.2-0.4 mm at 400 rpm) and falls onto the seat through the vent at 0.55-0.75 m/s. Kept
  // draining, it lands at the flow-limited approach velocity K_T1 g(p_A - p_T) / A_A. 0: off.
  double landing_lift_m = 0.0;
  // The landing lift tapers with the speed: in full up to landing_full_rpm, linearly to 0 at
  // landing_off_rpm (a fast closing, 820-900 rpm on the W20 grid, needs the locked chamber to
  // brake its tail: there the landing cost 0.1-0.3 mm of tracking). off <= full: no taper.
  double landing_full_rpm = 0.0;
  double landing_off_rpm = 0.0;
  // High-passed p_A feedback on the request (mbdc/pressure_damping.h); gain 0: off.
  PressureDampingParams pressure_damping;
};

// Terms of J for one code (already weighted and scaled).
struct MbdcCost {
  double total = 0.0;
  double velocity = 0.0;
  double cross_flow = 0.0;
  double switching = 0.0;
  double pressure = 0.0;
};

// What one search sees.
struct MbdcSearchInput {
  double time_s = 0.0;     // now; the command applies at time_s + command_latency_s
  double v_req_m_s = 0.0;  // velocity request
  double v_ref_m_s = 0.0;  // reference velocity (pressure prediction)
  double p_supply_pa = 25e6;
  double p_a_pa = 8e6;
  double p_tank_pa = 0.3e6;
};

class MbdcController final : public Controller {
 public:
  // Copies the banks (the controller's own valve models). Throws InputError for bad params:
  // negative or non-finite weights, hamming_distance out of 1..nP+nT, non-positive scales,
  // area, period or capacitance, negative latency or min on/off times, sorted mode with
  // w_s or w_p > 0.
  MbdcController(const MbdcParams& params, const ValveBank& supply_bank,
                 const ValveBank& tank_bank);

  std::string_view Name() const override { return "mbdc"; }
  // Valves closed and healthy, previous code 0, boost re-armed.
  void Reset() override;
  void Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) override;
  // Applies `applied` to the own valve model (at t + latency) as the previous code; the
  // minimum on/off timers then run from those edges, and the start boost re-arms.
  void FollowCommand(const Measurements& m, const ReferenceSample& ref,
                     const ValveCommand& applied) override;

  // Tells the bank model that valve `index` (0-based, bank order) of `edge` has `fault`
  // (kHealthy clears it; factor for kDegraded). No allocation. Throws std::out_of_range for
  // a bad index, std::invalid_argument for a negative factor.
  void SetValveFault(ValveEdge edge, int index, ValveFault fault, double factor = 1.0);
  void OnValveFault(ValveEdge edge, int index, ValveFault fault, double factor) override {
    SetValveFault(edge, index, fault, factor);
  }

  // The search alone, from the controller's current model state and previous code, with
  // `mode` instead of the configured one. Changes nothing observable (scratch buffers only).
  void Search(const MbdcSearchInput& in, MbdcSearch mode, std::uint32_t* supply_code,
              std::uint32_t* tank_code) const;
  // J of one code under the same prediction.
  MbdcCost Cost(const MbdcSearchInput& in, std::uint32_t supply_code,
                std::uint32_t tank_code) const;
  // Mean conductance over [a, b] of the commands already issued to an edge's valves (own
  // model; what the dead-time compensation predicts with) [m^3/s/sqrt(Pa)].
  double IssuedMeanConductance(ValveEdge edge, double a, double b) const;
  // Predicted flow into A of a code [m^3/s].
  double PredictedFlow(const MbdcSearchInput& in, std::uint32_t supply_code,
                       std::uint32_t tank_code) const;
  // Puts the model at rest at `code` as if it had been commanded at time -infinity (tests,
  // benchmarks).
  void SetSettledCode(std::uint32_t supply_code, std::uint32_t tank_code);

  const MbdcParams& params() const { return params_; }
  int supply_valve_count() const { return n_p_; }
  int tank_valve_count() const { return n_t_; }
  std::uint32_t previous_supply_code() const { return prev_p_; }
  std::uint32_t previous_tank_code() const { return prev_t_; }
  const ValveBankState& model_state(ValveEdge edge) const {
    return edge == ValveEdge::kSupply ? state_p_ : state_t_;
  }
  // Flow-state table the search uses for an edge (faults included).
  const FlowStateTable& table(ValveEdge edge) const {
    return edge == ValveEdge::kSupply ? table_p_ : table_t_;
  }
  double prediction_lead_s() const { return lead_s_; }
  double request_lead_s() const { return request_lead_s_; }
  // Codes evaluated by the last search (diagnostics, benchmarks).
  int last_evaluated_codes() const { return last_evaluated_; }
  double last_velocity_request_m_s() const { return last_v_req_; }
  bool start_boost_active() const { return boost_.active(); }
  // Landing lift at this speed (landing_lift_m with its taper over rpm).
  double LandingLiftM(double rpm) const;

 private:
  void RefreshFaultData();
  void Prepare(const MbdcSearchInput& in) const;
  void RunSearch(MbdcSearch mode, std::uint32_t* cp, std::uint32_t* ct) const;
  // Step()'s search through fused_kernel_ (every bit free), from the orifice functions.
  // (Inline: defined in mbdc_controller.cpp, its only user.)
  inline void FusedExhaustive(double v_req, double g_p, double g_t, std::uint32_t* cp,
                              std::uint32_t* ct);
  double CostOf(std::uint32_t cp, std::uint32_t ct) const;
  void Exhaustive(std::uint32_t* cp, std::uint32_t* ct) const;
  void CrossFree(std::uint32_t* cp, std::uint32_t* ct) const;
  void Sorted(std::uint32_t* cp, std::uint32_t* ct) const;
  void Neighbourhood(std::uint32_t* cp, std::uint32_t* ct) const;
  // Commands the controller's own bank model and keeps the issued-flow paths in step.
  void ApplyToModel(std::uint32_t cp, std::uint32_t ct, double t_apply);

  MbdcParams params_;
  ValveBank bank_p_, bank_t_;
  int n_p_, n_t_;
  AdaptiveGainTable table_gains_;
  StartBoost boost_;
  PressureDamping damping_;
  double lead_s_ = 0.0;
  double request_lead_s_ = 0.0;
  double lead_per_area_ = 0.0;      // request_lead_s_ / A_A [s/m^2]
  bool settled_prediction_ = true;  // lead covers every valve's full response
  // Scales of the cost terms (mbdc/mbdc_cost.h): square roots of the scaled weights.
  double sqrt_wv_ = 0.0, sqrt_wx_ = 0.0, ws_ = 0.0, sqrt_wp_ = 0.0;
  bool has_pressure_ = false;         // w_p > 0
  double p_per_q_ = 0.0;              // T / C_A: pressure change per unit net flow over one period
  std::vector<std::uint32_t> flips_;  // neighbourhood: XOR masks of weight 1..d
  SearchKeyFn exhaustive_kernel_ = nullptr;  // the exhaustive search's kernel for this CPU
  FillFn fill_kernel_ = nullptr;             // FillEdgeCostTerms' kernel for this CPU
  // Fill and exhaustive search in one kernel (mbdc_cost.h), where the configuration allows it
  // (exhaustive, settled prediction, no minimum on/off times, w_p = 0) and the CPU has one.
  FusedSearchFn fused_kernel_ = nullptr;
  double velocity_per_flow_ = 0.0;  // sqrt(w_v) / A_A

  // Model state.
  ValveBankState state_p_, state_t_;
  BankOpeningPaths paths_p_, paths_t_;  // of the commands issued (dead-time compensation)
  std::uint32_t prev_p_ = 0, prev_t_ = 0;
  double last_time_s_ = 0.0;
  FlowStateTable table_p_, table_t_;
  std::array<double, kMaxBankValves> k_open_p_{}, k_closed_p_{}, k_open_t_{}, k_closed_t_{};
  std::uint32_t stuck_p_ = 0, stuck_t_ = 0;  // bits held 0
  bool k_sum_nonnegative_ = false;           // every K_sum finite and >= 0 (FusedExhaustiveArgs)
  std::array<double, kMaxBankCodes> k_sum_p_{}, k_sum_t_{};  // K_sum of every code (faults in)
  std::array<std::uint8_t, kMaxBankCodes> open_count_{};     // commanded-open valves of a code
  bool has_min_times_ = false;

  // Per-step scratch (fixed capacity, nothing allocated per step).
  struct Scratch {
    alignas(16) std::array<double, kMaxBankCodes> q_p{}, q_t{};  // predicted edge flow [m^3/s]
    std::array<double, kMaxBankCodes> transient_k_p{}, transient_k_t{};  // short-lead K(c)
    EdgeCostTerms terms_p, terms_t;                                      // J's terms of every code
    alignas(16) std::array<double, kMaxBankCodes> j_buffer{};            // row minima (exhaustive)
    std::array<double, kMaxBankValves> k_on_p{}, k_off_p{}, k_on_t{}, k_off_t{};
    std::uint32_t base_p = 0, free_p = 0, base_t = 0, free_t = 0;
    bool tables_valid = true;  // prediction == table K_sum and nothing held
    double g_p = 0.0, g_t = 0.0;
    bool g_valid = false;  // g_p, g_t already computed for this step's pressures
    double v_req = 0.0;
    int evaluated = 0;
  };
  mutable Scratch s_;
  mutable int last_evaluated_ = 0;
  double last_v_req_ = 0.0;
  // Gains of the last (lift, rpm) looked up (the table is only read when they change).
  ModelBasedGains gains_;
  double gains_lift_m_ = -1.0, gains_rpm_ = -1.0;
};

}  // namespace digihyd
