#include "mbdc/mbdc_controller.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <span>
#include <string>

#include "core/config.h"
#include "core/orifice.h"
#include "mbdc/valve_prediction.h"

namespace digihyd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Time at which SetSettledCode() puts its commands: far enough back for every valve to rest.
constexpr double kSettledCommandTimeS = -1.0e3;

[[noreturn]] void Bad(const std::string& what) { throw InputError("MBDC controller: " + what); }

void CheckFiniteAtLeast(double v, double min, bool exclusive, const std::string& name) {
  if (!std::isfinite(v) || v < min || (exclusive && v == min)) {
    Bad(name + " must be a finite value " + (exclusive ? "> " : ">= ") + std::to_string(min) +
        ", got " + std::to_string(v));
  }
}

const MbdcParams& Validated(const MbdcParams& p) {
  CheckFiniteAtLeast(p.weights.velocity, 0.0, false, "weights.velocity");
  CheckFiniteAtLeast(p.weights.cross_flow, 0.0, false, "weights.cross_flow");
  CheckFiniteAtLeast(p.weights.switching, 0.0, false, "weights.switching");
  CheckFiniteAtLeast(p.weights.pressure, 0.0, false, "weights.pressure");
  if (p.weights.velocity + p.weights.cross_flow + p.weights.switching + p.weights.pressure == 0.0) {
    Bad("at least one cost weight must be > 0");
  }
  CheckFiniteAtLeast(p.velocity_scale_m_s, 0.0, true, "velocity scale");
  CheckFiniteAtLeast(p.pressure_scale_pa, 0.0, true, "pressure scale");
  CheckFiniteAtLeast(p.area_a_m2, 0.0, true, "A_A");
  CheckFiniteAtLeast(p.transition_dp_pa, 0.0, true, "transition dp");
  CheckFiniteAtLeast(p.period_s, 0.0, true, "control period");
  CheckFiniteAtLeast(p.command_latency_s, 0.0, false, "command latency");
  CheckFiniteAtLeast(p.min_on_s, 0.0, false, "minimum on time");
  CheckFiniteAtLeast(p.min_off_s, 0.0, false, "minimum off time");
  CheckFiniteAtLeast(p.pressure_ref_pa, 0.0, false, "pressure reference");
  CheckFiniteAtLeast(p.chamber_capacitance_m3_per_pa, 0.0, true, "chamber capacitance");
  if (!std::isfinite(p.prediction_lead_s)) Bad("prediction lead must be finite");
  if (!std::isfinite(p.request_lead_s)) Bad("request lead must be finite");
  ValidatePressureDampingParams(p.pressure_damping);
  if (p.search == MbdcSearch::kSorted && (p.weights.switching > 0.0 || p.weights.pressure > 0.0)) {
    Bad("search 'sorted' uses the velocity term only: set the switching and pressure weights "
        "to 0, or use exhaustive, crossfree or neighbourhood");
  }
  return p;
}

}  // namespace

std::string_view MbdcSearchName(MbdcSearch search) {
  switch (search) {
    case MbdcSearch::kExhaustive:
      return "exhaustive";
    case MbdcSearch::kCrossFree:
      return "crossfree";
    case MbdcSearch::kSorted:
      return "sorted";
    case MbdcSearch::kNeighbourhood:
      return "neighbourhood";
  }
  return "?";
}

MbdcController::MbdcController(const MbdcParams& params, const ValveBank& supply_bank,
                               const ValveBank& tank_bank)
    : params_(Validated(params)),
      bank_p_(supply_bank),
      bank_t_(tank_bank),
      n_p_(supply_bank.valve_count()),
      n_t_(tank_bank.valve_count()),
      table_gains_(params_.gain_rows),
      boost_(params_.start_boost_lift_m),
      damping_(params_.pressure_damping) {
  const int n = n_p_ + n_t_;
  if (params_.hamming_distance < 1 || params_.hamming_distance > n) {
    Bad("hamming_distance must be in 1 .. nP+nT = " + std::to_string(n) + ", got " +
        std::to_string(params_.hamming_distance));
  }
  double longest_response = 0.0;
  for (const ValveBank* b : {&bank_p_, &bank_t_}) {
    for (int i = 0; i < b->valve_count(); ++i) {
      longest_response = std::max(
          {longest_response, b->valve(i).ResponseTimeOnS(), b->valve(i).ResponseTimeOffS()});
    }
  }
  lead_s_ = params_.prediction_lead_s < 0.0 ? longest_response : params_.prediction_lead_s;
  settled_prediction_ = lead_s_ >= longest_response;
  // Effective dead time of a command: it reaches the valve after the latency, and the valve is
  // half way through its stroke after its delay plus half its transition (mean over valves
  // and directions).
  double dead_time = 0.0;
  int valves = 0;
  for (const ValveBank* b : {&bank_p_, &bank_t_}) {
    for (int i = 0; i < b->valve_count(); ++i) {
      const OnOffValveParams& v = b->valve(i).params();
      dead_time +=
          0.5 * (v.delay_on_s + 0.5 * v.transition_on_s + v.delay_off_s + 0.5 * v.transition_off_s);
      ++valves;
    }
  }
  dead_time /= valves;
  request_lead_s_ =
      params_.request_lead_s < 0.0 ? params_.command_latency_s + dead_time : params_.request_lead_s;
  lead_per_area_ = request_lead_s_ / params_.area_a_m2;

  // sqrt of the scaled weights w_v / v_s^2, w_x / (A_A v_s)^2, w_p / p_s^2 (mbdc/mbdc_cost.h).
  const double vs = params_.velocity_scale_m_s;
  sqrt_wv_ = std::sqrt(params_.weights.velocity) / vs;
  sqrt_wx_ = std::sqrt(params_.weights.cross_flow) / (params_.area_a_m2 * vs);
  ws_ = params_.weights.switching;
  sqrt_wp_ = std::sqrt(params_.weights.pressure) / params_.pressure_scale_pa;
  has_pressure_ = params_.weights.pressure > 0.0;
  p_per_q_ = params_.period_s / params_.chamber_capacitance_m3_per_pa;
  velocity_per_flow_ = sqrt_wv_ / params_.area_a_m2;
  exhaustive_kernel_ = SelectExhaustiveKernel(has_pressure_, 1 << n_p_);
  fill_kernel_ = SelectFillKernel();
  if (params_.search == MbdcSearch::kExhaustive && settled_prediction_ &&
      !(params_.min_on_s > 0.0 || params_.min_off_s > 0.0) && !has_pressure_) {
    fused_kernel_ = SelectFusedExhaustiveKernel(1 << n_p_, 1 << n_t_);
  }

  // Neighbourhood: every XOR mask of weight 1 .. d over the nP + nT bits.
  const std::uint32_t all = (1u << n) - 1u;
  for (int w = 1; w <= params_.hamming_distance; ++w) {
    for (std::uint32_t mask = 1; mask <= all; ++mask) {
      if (std::popcount(mask) == w) flips_.push_back(mask);
    }
  }

  for (std::uint32_t c = 0; c < kMaxBankCodes; ++c) {
    open_count_[c] = static_cast<std::uint8_t>(std::popcount(c));
  }
  has_min_times_ = params_.min_on_s > 0.0 || params_.min_off_s > 0.0;
  PadEdgeCostTerms(1 << n_p_, &s_.terms_p);
  PadEdgeCostTerms(1 << n_t_, &s_.terms_t);
  Reset();
}

void MbdcController::Reset() {
  state_p_ = bank_p_.InitialState();
  state_t_ = bank_t_.InitialState();
  prev_p_ = prev_t_ = 0;
  last_time_s_ = 0.0;
  boost_.Reset();
  damping_.Reset();
  last_v_req_ = 0.0;
  last_evaluated_ = 0;
  RefreshFaultData();
}

void MbdcController::RefreshFaultData() {
  bank_p_.TableCoefficients(state_p_, &k_open_p_, &k_closed_p_);
  bank_t_.TableCoefficients(state_t_, &k_open_t_, &k_closed_t_);
  // Merge only exactly equal flows, so that the sorted search sees what exhaustive sees.
  table_p_.Rebuild(std::span<const double>(k_open_p_.data(), n_p_),
                   std::span<const double>(k_closed_p_.data(), n_p_), 0.0);
  table_t_.Rebuild(std::span<const double>(k_open_t_.data(), n_t_),
                   std::span<const double>(k_closed_t_.data(), n_t_), 0.0);
  for (std::uint32_t c = 0; c < (1u << n_p_); ++c) k_sum_p_[c] = table_p_.KSum(c);
  for (std::uint32_t c = 0; c < (1u << n_t_); ++c) k_sum_t_[c] = table_t_.KSum(c);
  k_sum_nonnegative_ = true;
  for (std::uint32_t c = 0; c < (1u << n_p_); ++c) {
    k_sum_nonnegative_ = k_sum_nonnegative_ && std::isfinite(k_sum_p_[c]) && k_sum_p_[c] >= 0.0;
  }
  for (std::uint32_t c = 0; c < (1u << n_t_); ++c) {
    k_sum_nonnegative_ = k_sum_nonnegative_ && std::isfinite(k_sum_t_[c]) && k_sum_t_[c] >= 0.0;
  }
  stuck_p_ = bank_p_.StuckValves(state_p_);
  stuck_t_ = bank_t_.StuckValves(state_t_);
  paths_p_.Rebuild(bank_p_, state_p_);
  paths_t_.Rebuild(bank_t_, state_t_);
}

void MbdcController::SetValveFault(ValveEdge edge, int index, ValveFault fault, double factor) {
  if (edge == ValveEdge::kSupply) {
    bank_p_.SetFault(index, fault, factor, last_time_s_, &state_p_);
  } else {
    bank_t_.SetFault(index, fault, factor, last_time_s_, &state_t_);
  }
  RefreshFaultData();
}

void MbdcController::SetSettledCode(std::uint32_t supply_code, std::uint32_t tank_code) {
  auto settle = [](const ValveBank& bank, std::uint32_t code, ValveBankState* state) {
    const ValveBankState old = *state;
    *state = bank.InitialState();
    bank.ApplyCode(code, kSettledCommandTimeS, state);
    for (int i = 0; i < bank.valve_count(); ++i) {
      const OnOffValveState& v = old.valves[i];
      if (v.fault != ValveFault::kHealthy) {
        bank.SetFault(i, v.fault, v.degrade_factor, kSettledCommandTimeS, state);
      }
    }
  };
  settle(bank_p_, supply_code, &state_p_);
  settle(bank_t_, tank_code, &state_t_);
  paths_p_.Rebuild(bank_p_, state_p_);
  paths_t_.Rebuild(bank_t_, state_t_);
  prev_p_ = supply_code;
  prev_t_ = tank_code;
}

void MbdcController::ApplyToModel(std::uint32_t cp, std::uint32_t ct, double t_apply) {
  // ValveBank::ApplyCode for the valves whose command changes (the others ignore an unchanged
  // command), and their issued-flow paths.
  BankOpeningPaths::ApplyCodes(bank_p_, cp, &state_p_, &paths_p_, bank_t_, ct, &state_t_, &paths_t_,
                               t_apply);
}

double MbdcController::IssuedMeanConductance(ValveEdge edge, double a, double b) const {
  return edge == ValveEdge::kSupply ? paths_p_.Mean(bank_p_, state_p_, a, b)
                                    : paths_t_.Mean(bank_t_, state_t_, a, b);
}

void MbdcController::Prepare(const MbdcSearchInput& in) const {
  Scratch& s = s_;
  const double t_apply = in.time_s + params_.command_latency_s;
  s.v_req = in.v_req_m_s;
  if (!s.g_valid) {  // (Step() may have computed them for the same pressures)
    OrificeGPair(in.p_supply_pa - in.p_a_pa, in.p_a_pa - in.p_tank_pa, params_.transition_dp_pa,
                 &s.g_p, &s.g_t);
  }
  s.g_valid = false;

  bool any_held = false;
  auto edge = [&](const ValveBank& bank, const ValveBankState& st, std::uint32_t stuck, int n,
                  std::array<double, kMaxBankValves>* k_on,
                  std::array<double, kMaxBankValves>* k_off, std::uint32_t* base,
                  std::uint32_t* free_bits) {
    std::uint32_t fixed_mask = 0, fixed_value = 0;
    for (int i = 0; i < n && has_min_times_; ++i) {
      const std::uint32_t bit = 1u << i;
      if (stuck & bit) continue;
      const OnOffValveState& v = st.valves[i];
      const double since = t_apply - v.last_edge_s;
      const bool held = v.commanded_open ? (params_.min_on_s > 0.0 && since < params_.min_on_s)
                                         : (params_.min_off_s > 0.0 && since < params_.min_off_s);
      if (held) {
        fixed_mask |= bit;
        if (v.commanded_open) fixed_value |= bit;
      }
    }
    any_held = any_held || fixed_mask != 0;
    *base = fixed_value;
    *free_bits = ((1u << n) - 1u) & ~stuck & ~fixed_mask;
    if (settled_prediction_) return;  // flows come from the tables' K_sum
    const double a = t_apply + lead_s_;
    const double b = a + params_.period_s;
    for (int i = 0; i < n; ++i) {
      const OnOffValve& valve = bank.valve(i);
      OnOffValveState on = st.valves[i];
      OnOffValveState off = st.valves[i];
      valve.Command(true, t_apply, &on);
      valve.Command(false, t_apply, &off);
      (*k_on)[i] = MeanConductance(valve, on, a, b);
      (*k_off)[i] = MeanConductance(valve, off, a, b);
    }
  };
  edge(bank_p_, state_p_, stuck_p_, n_p_, &s.k_on_p, &s.k_off_p, &s.base_p, &s.free_p);
  edge(bank_t_, state_t_, stuck_t_, n_t_, &s.k_on_t, &s.k_off_t, &s.base_t, &s.free_t);
  s.tables_valid = settled_prediction_ && !any_held;

  // Conductance of every code: the table's own K_sum when every valve has settled in the
  // prediction window (the sorted search and exhaustive then see identical numbers), else
  // built from each valve's on/off mean conductance.
  auto code_k = [&](const std::array<double, kMaxBankValves>& k_on,
                    const std::array<double, kMaxBankValves>& k_off, int n,
                    const std::array<double, kMaxBankCodes>& k_sum,
                    std::array<double, kMaxBankCodes>* transient) -> const double* {
    if (settled_prediction_) return k_sum.data();
    double k0 = 0.0;
    for (int i = 0; i < n; ++i) k0 += k_off[i];
    (*transient)[0] = k0;
    for (std::uint32_t c = 1; c < (1u << n); ++c) {
      const int i = std::countr_zero(c);
      (*transient)[c] = (*transient)[c & (c - 1)] + (k_on[i] - k_off[i]);
    }
    return transient->data();
  };
  CostScales k;
  k.velocity_per_flow = velocity_per_flow_;
  k.velocity_offset = sqrt_wv_ * in.v_req_m_s;
  k.cross_per_flow = sqrt_wx_;
  if (has_pressure_) {
    k.pressure_per_flow = sqrt_wp_ * p_per_q_;
    k.pressure_offset = sqrt_wp_ * (in.p_a_pa - params_.pressure_ref_pa -
                                    p_per_q_ * params_.area_a_m2 * in.v_ref_m_s);
  }
  k.switching = ws_;
  k.with_pressure = has_pressure_;
  fill_kernel_(k, true, code_k(s.k_on_p, s.k_off_p, n_p_, k_sum_p_, &s.transient_k_p), s.g_p,
               1 << n_p_, prev_p_, s.q_p.data(), &s.terms_p);
  fill_kernel_(k, false, code_k(s.k_on_t, s.k_off_t, n_t_, k_sum_t_, &s.transient_k_t), s.g_t,
               1 << n_t_, prev_t_, s.q_t.data(), &s.terms_t);
  s.evaluated = 0;
}

double MbdcController::CostOf(std::uint32_t cp, std::uint32_t ct) const {
  return has_pressure_ ? CodeCostOf<true>(s_.terms_p, cp, s_.terms_t, ct)
                       : CodeCostOf<false>(s_.terms_p, cp, s_.terms_t, ct);
}

namespace {

// Best-so-far with the common tie-break: lower J, then fewer open valves, then lower
// combined code.
struct Best {
  double j = kInf;
  std::uint32_t cp = 0, ct = 0;
  int open = 1 << 20;
  std::uint32_t combined = ~0u;
  void Offer(double jj, std::uint32_t p, std::uint32_t t, int open_valves, int n_p) {
    if (jj > j) return;
    const std::uint32_t comb = p | (t << n_p);
    if (jj == j && (open_valves > open || (open_valves == open && comb >= combined))) return;
    j = jj;
    cp = p;
    ct = t;
    open = open_valves;
    combined = comb;
  }
};

}  // namespace

void MbdcController::Exhaustive(std::uint32_t* cp, std::uint32_t* ct) const {
  const Scratch& s = s_;
  const std::uint32_t all_p = (1u << n_p_) - 1u, all_t = (1u << n_t_) - 1u;
  if ((s.base_p | s.base_t) == 0 && s.free_p == all_p && s.free_t == all_t) {
    const int np = 1 << n_p_, nt = 1 << n_t_;
    DecodeSearchKey(exhaustive_kernel_(s.terms_p, np, s.terms_t, nt, s_.j_buffer.data()), np, cp,
                    ct);
    s_.evaluated += np * nt;
    return;
  }
  // Some bits fixed (stuck valves, minimum on/off times): enumerate the allowed submasks.
  Best best;
  int evaluated = 0;
  for (std::uint32_t subt = s.free_t;; subt = (subt - 1) & s.free_t) {
    const std::uint32_t t = s.base_t | subt;
    for (std::uint32_t subp = s.free_p;; subp = (subp - 1) & s.free_p) {
      const std::uint32_t p = s.base_p | subp;
      const double j = CostOf(p, t);
      ++evaluated;
      if (j <= best.j) best.Offer(j, p, t, open_count_[p] + open_count_[t], n_p_);
      if (subp == 0) break;
    }
    if (subt == 0) break;
  }
  s_.evaluated += evaluated;
  *cp = best.cp;
  *ct = best.ct;
}

void MbdcController::CrossFree(std::uint32_t* cp, std::uint32_t* ct) const {
  const Scratch& s = s_;
  const std::uint32_t all_p = (1u << n_p_) - 1u, all_t = (1u << n_t_) - 1u;
  if (s.base_p == 0 && s.free_p == all_p && s.base_t == 0 && s.free_t == all_t) {
    const int np = 1 << n_p_, nt = 1 << n_t_;
    if (has_pressure_) {
      CrossFreeSearch<true>(s.terms_p, np, s.terms_t, nt, cp, ct);
    } else {
      CrossFreeSearch<false>(s.terms_p, np, s.terms_t, nt, cp, ct);
    }
    s_.evaluated += np + nt - 1;
    return;
  }
  // Some bits fixed (stuck valves, minimum on/off times): the allowed submasks one by one.
  Best best;
  int evaluated = 0;
  for (std::uint32_t subp = s.free_p;; subp = (subp - 1) & s.free_p) {
    const std::uint32_t p = s.base_p | subp;
    best.Offer(CostOf(p, s.base_t), p, s.base_t, open_count_[p] + open_count_[s.base_t], n_p_);
    ++evaluated;
    if (subp == 0) break;
  }
  for (std::uint32_t subt = s.free_t; subt != 0; subt = (subt - 1) & s.free_t) {
    const std::uint32_t t = s.base_t | subt;
    best.Offer(CostOf(s.base_p, t), s.base_p, t, open_count_[s.base_p] + open_count_[t], n_p_);
    ++evaluated;
  }
  s_.evaluated += evaluated;
  *cp = best.cp;
  *ct = best.ct;
}

void MbdcController::Sorted(std::uint32_t* cp, std::uint32_t* ct) const {
  const Scratch& s = s_;
  if (!s.tables_valid) {
    if (sqrt_wx_ > 0.0) {
      CrossFree(cp, ct);
    } else {
      Exhaustive(cp, ct);
    }
    return;
  }
  Best best;
  int evaluated = 0;
  const double area = params_.area_a_m2;
  // The best codes of one edge for a target K: the entries around floor and ceil (two more
  // than strictly needed, so that rounding in the last bit cannot hide the optimum).
  auto offer_edge = [&](const FlowStateTable& table, double k_target, bool supply_side,
                        std::uint32_t other) {
    const auto entries = table.entries();
    const int last = static_cast<int>(entries.size()) - 1;
    const int lo = std::max(0, table.FloorIndex(k_target) - 1);
    const int hi = std::min(last, table.CeilIndex(k_target) + 1);
    for (int k = lo; k <= hi; ++k) {
      const std::uint32_t code = entries[k].code;
      if (supply_side) {
        if (code & ~s.free_p) continue;
        best.Offer(CostOf(code, other), code, other, open_count_[code] + open_count_[other], n_p_);
      } else {
        if (code & ~s.free_t) continue;
        best.Offer(CostOf(other, code), other, code, open_count_[other] + open_count_[code], n_p_);
      }
      ++evaluated;
    }
  };
  // Edge flow K * g must equal A v + (other edge's flow): K* = target / g (g = 0: code 0).
  auto k_target = [](double flow, double g) { return g != 0.0 ? flow / g : 0.0; };
  if (sqrt_wx_ > 0.0) {
    // Cross-flow-free codes: P with T closed, T with P closed.
    offer_edge(table_p_, k_target(area * s.v_req + s.q_t[0], s.g_p), true, 0u);
    offer_edge(table_t_, k_target(s.q_p[0] - area * s.v_req, s.g_t), false, 0u);
  } else {
    for (std::uint32_t t = s.free_t;; t = (t - 1) & s.free_t) {
      offer_edge(table_p_, k_target(area * s.v_req + s.q_t[t], s.g_p), true, t);
      if (t == 0) break;
    }
  }
  s_.evaluated += evaluated;
  *cp = best.cp;
  *ct = best.ct;
}

void MbdcController::Neighbourhood(std::uint32_t* cp, std::uint32_t* ct) const {
  const Scratch& s = s_;
  const std::uint32_t mask_p = (1u << n_p_) - 1u;
  const std::uint32_t free_comb = s.free_p | (s.free_t << n_p_);
  const std::uint32_t prev = (prev_p_ & ~stuck_p_) | ((prev_t_ & ~stuck_t_) << n_p_);
  Best best;
  int evaluated = 1;
  {
    const std::uint32_t p = prev & mask_p, t = prev >> n_p_;
    best.Offer(CostOf(p, t), p, t, open_count_[p] + open_count_[t], n_p_);
  }
  for (const std::uint32_t flip : flips_) {
    if (flip & ~free_comb) continue;
    const std::uint32_t c = prev ^ flip;
    const std::uint32_t p = c & mask_p, t = c >> n_p_;
    const double j = CostOf(p, t);
    ++evaluated;
    if (j <= best.j) best.Offer(j, p, t, open_count_[p] + open_count_[t], n_p_);
  }
  s_.evaluated += evaluated;
  *cp = best.cp;
  *ct = best.ct;
}

void MbdcController::RunSearch(MbdcSearch mode, std::uint32_t* cp, std::uint32_t* ct) const {
  switch (mode) {
    case MbdcSearch::kExhaustive:
      Exhaustive(cp, ct);
      break;
    case MbdcSearch::kCrossFree:
      CrossFree(cp, ct);
      break;
    case MbdcSearch::kSorted:
      Sorted(cp, ct);
      break;
    case MbdcSearch::kNeighbourhood:
      Neighbourhood(cp, ct);
      break;
  }
  last_evaluated_ = s_.evaluated;
}

void MbdcController::Search(const MbdcSearchInput& in, MbdcSearch mode, std::uint32_t* supply_code,
                            std::uint32_t* tank_code) const {
  Prepare(in);
  RunSearch(mode, supply_code, tank_code);
}

MbdcCost MbdcController::Cost(const MbdcSearchInput& in, std::uint32_t cp, std::uint32_t ct) const {
  if (cp >= (1u << n_p_) || ct >= (1u << n_t_)) {
    throw std::out_of_range("MBDC controller: code out of range");
  }
  Prepare(in);
  CodeCostParts<double> parts;
  MbdcCost c;
  c.total = has_pressure_ ? CodeCostOf<true>(s_.terms_p, cp, s_.terms_t, ct, &parts)
                          : CodeCostOf<false>(s_.terms_p, cp, s_.terms_t, ct, &parts);
  c.velocity = parts.velocity;
  c.cross_flow = parts.cross_flow;
  c.pressure = parts.pressure;
  c.switching = parts.switching;
  return c;
}

double MbdcController::PredictedFlow(const MbdcSearchInput& in, std::uint32_t cp,
                                     std::uint32_t ct) const {
  if (cp >= (1u << n_p_) || ct >= (1u << n_t_)) {
    throw std::out_of_range("MBDC controller: code out of range");
  }
  Prepare(in);
  return s_.q_p[cp] - s_.q_t[ct];
}

void MbdcController::FollowCommand(const Measurements& m, const ReferenceSample&,
                                   const ValveCommand& applied) {
  const double t_apply = m.time_s + params_.command_latency_s;
  ApplyToModel(applied.supply_code, applied.tank_code, t_apply);  // the states and their paths
  prev_p_ = applied.supply_code;
  prev_t_ = applied.tank_code;
  last_time_s_ = t_apply;
  boost_.Reset();
  if (damping_.enabled()) damping_.Update(m.time_s, m.p_a_pa);  // the filter keeps up
  last_v_req_ = 0.0;
}

double MbdcController::LandingLiftM(double rpm) const {
  const double full = params_.landing_full_rpm, off = params_.landing_off_rpm;
  if (!(off > full)) return params_.landing_lift_m;
  return params_.landing_lift_m * std::clamp((off - rpm) / (off - full), 0.0, 1.0);
}

[[gnu::always_inline]] inline void MbdcController::FusedExhaustive(double v_req, double g_p,
                                                                   double g_t, std::uint32_t* cp,
                                                                   std::uint32_t* ct) {
  // Prepare() and Exhaustive() for the settled prediction with every bit free: the same terms
  // (the tables' K_sum times g), the same J and the same code.
  Scratch& s = s_;
  s.v_req = v_req;
  s.g_p = g_p;
  s.g_t = g_t;
  s.g_valid = false;
  CostScales k;
  k.velocity_per_flow = velocity_per_flow_;
  k.velocity_offset = sqrt_wv_ * v_req;
  k.cross_per_flow = sqrt_wx_;
  k.switching = ws_;
  k.with_pressure = false;
  FusedExhaustiveArgs a;
  a.scales = &k;
  a.code_k_p = k_sum_p_.data();
  a.code_k_t = k_sum_t_.data();
  a.g_p = g_p;
  a.g_t = g_t;
  a.previous_p = prev_p_;
  a.previous_t = prev_t_;
  a.q_p = s.q_p.data();
  a.q_t = s.q_t.data();
  a.terms_p = &s.terms_p;
  a.terms_t = &s.terms_t;
  a.j_buffer = s.j_buffer.data();
  // (sqrt_wv_, sqrt_wx_, ws_ are finite and >= 0 by the validated weights and scales.)
  a.flows_nonnegative = k_sum_nonnegative_ && g_p >= 0.0 && g_t >= 0.0;
  const int np = 1 << n_p_;
  DecodeSearchKey(fused_kernel_(a), np, cp, ct);
  s.evaluated = np << n_t_;
  last_evaluated_ = s.evaluated;
}

void MbdcController::Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) {
  if (ref.max_lift_m != gains_lift_m_ || m.rpm != gains_rpm_) {
    table_gains_.Lookup(ref.max_lift_m, m.rpm, params_.dp_evo_pa, &gains_);
    gains_lift_m_ = ref.max_lift_m;
    gains_rpm_ = m.rpm;
  }
  const ModelBasedGains& g = gains_;
  double v_req;
  const double tau = request_lead_s_;
  // g of both edges: every path below needs it (the prediction, the search's flows).
  double g_p, g_t;
  OrificeGPair(m.p_supply_pa - m.p_a_pa, m.p_a_pa - m.p_tank_pa, params_.transition_dp_pa, &g_p,
               &g_t);
  if (tau > 0.0) {
    // Dead-time compensation: the code chosen now acts from about t + tau. Request for that
    // time: the reference extrapolated with its analytic derivatives, the position predicted
    // from the flow the commands already issued will pass until then (own valve model).
    ReferenceSample ahead = ref;
    ahead.position_m = ref.position_m + tau * (ref.velocity_m_s + 0.5 * tau * ref.accel_m_s2);
    ahead.velocity_m_s = ref.velocity_m_s + tau * ref.accel_m_s2;
    const double t0 = m.time_s, t1 = m.time_s + tau;
    const double k_p = paths_p_.Mean(bank_p_, state_p_, t0, t1);
    const double k_t = paths_t_.Mean(bank_t_, state_t_, t0, t1);
    // y_ahead = y + (k_p g_p - k_t g_t) tau / A_A, folded into the request.
    v_req = PredictedVelocityRequest(g, ahead, m.position_m, lead_per_area_, k_p * g_p - k_t * g_t);
  } else {
    v_req = VelocityRequest(g, ref, m.position_m);
  }
  if (damping_.enabled()) v_req -= damping_.Update(m.time_s, m.p_a_pa);
  v_req = boost_.Apply(v_req, g.start_velocity_m_s, ref.phase, m.position_m);
  last_v_req_ = v_req;

  std::uint32_t cp = 0, ct = 0;
  if (fused_kernel_ != nullptr && (stuck_p_ | stuck_t_) == 0) {
    FusedExhaustive(v_req, g_p, g_t, &cp, &ct);
  } else {
    s_.g_p = g_p;
    s_.g_t = g_t;
    s_.g_valid = true;  // (Prepare() need not compute them again)
    MbdcSearchInput in;
    in.time_s = m.time_s;
    in.v_req_m_s = v_req;
    in.v_ref_m_s = ref.velocity_m_s;
    in.p_supply_pa = m.p_supply_pa;
    in.p_a_pa = m.p_a_pa;
    in.p_tank_pa = m.p_tank_pa;
    Search(in, params_.search, &cp, &ct);
  }
  if (params_.seat_drain_lift_m > 0.0 && ref.phase == ProfilePhase::kClosed && cp == 0 && ct == 0 &&
      m.position_m > params_.seat_drain_lift_m && table_t_.entries().size() > 1) {
    ct = table_t_.entries()[1].code & ~stuck_t_;  // smallest flow state above "all closed"
  }
  if (params_.landing_lift_m > 0.0 && ref.phase == ProfilePhase::kClosing && cp == 0 && ct == 0 &&
      ref.position_m < LandingLiftM(m.rpm) && table_t_.entries().size() > 1) {
    ct = table_t_.entries()[1].code & ~stuck_t_;
  }

  const double t_apply = m.time_s + params_.command_latency_s;
  ApplyToModel(cp, ct, t_apply);
  prev_p_ = cp;
  prev_t_ = ct;
  last_time_s_ = t_apply;
  out->spool_demand = 0.0;
  out->supply_code = cp;
  out->tank_code = ct;
}

}  // namespace digihyd
