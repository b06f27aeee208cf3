#include "mbdc/mbc_controller.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "core/config.h"

namespace digihyd {
namespace {

void Validate(const MbcParams& p) {
  auto bad = [](const std::string& what) { throw InputError("MBC controller: " + what); };
  if (p.states < 3 || p.states > 100001) {
    bad("states must be in 3 .. 100001, got " + std::to_string(p.states));
  }
  if (!(p.area_a_m2 > 0.0) || !std::isfinite(p.area_a_m2)) bad("A_A must be > 0 m^2");
  if (!(p.k_vpa > 0.0) || !std::isfinite(p.k_vpa)) bad("K_vPA must be > 0");
  if (!(p.transition_dp_pa > 0.0) || !std::isfinite(p.transition_dp_pa)) {
    bad("transition dp must be > 0 Pa");
  }
}

const MbcParams& Validated(const MbcParams& p) {
  Validate(p);
  return p;
}

}  // namespace

MbcController::MbcController(const MbcParams& params)
    : params_(Validated(params)), table_(params_.gain_rows), boost_(params_.start_boost_lift_m) {
  // 0, then +-k/n_side in order of increasing |u| (P side first on equal |u|).
  const int nonzero = params_.states - 1;
  const int n_pos = (nonzero + 1) / 2;
  const int n_neg = nonzero / 2;
  openings_.reserve(static_cast<std::size_t>(params_.states));
  openings_.push_back(0.0);
  // Merge the two sides by |u|.
  int i = 1, j = 1;
  while (i <= n_pos || j <= n_neg) {
    const double up = i <= n_pos ? static_cast<double>(i) / n_pos : 2.0;
    const double un = j <= n_neg ? static_cast<double>(j) / n_neg : 2.0;
    if (up <= un) {
      openings_.push_back(up);
      ++i;
    } else {
      openings_.push_back(-un);
      ++j;
    }
  }
  // The scan's arrays, padded to a multiple of 4 with u = 0 (the J of index 0, which comes
  // first, so padding never wins).
  scan_u_ = openings_;
  while (scan_u_.size() % 4 != 0) scan_u_.push_back(0.0);
  for (const double u : scan_u_) scan_positive_.push_back(u > 0.0 ? -1 : 0);
  j_buffer_.assign(scan_u_.size(), 0.0);
}

void MbcController::FollowCommand(const Measurements&, const ReferenceSample&,
                                  const ValveCommand&) {
  boost_.Reset();
  last_v_req_ = 0.0;
}

void MbcController::Reset() {
  boost_.Reset();
  last_v_req_ = 0.0;
}

double MbcController::BestOpening(double v_req, double p_s, double p_a, double p_t) const {
  const double dp_t = params_.transition_dp_pa;
  // Predicted velocity per unit opening on each side: K * g(dp) / A_A.
  double g_pos, g_neg;
  OrificeGPair(p_s - p_a, p_a - p_t, dp_t, &g_pos, &g_neg);
  const double c_pos = params_.k_vpa * g_pos / params_.area_a_m2;
  const double c_neg = params_.k_vpa * g_neg / params_.area_a_m2;
  // J = (v_req - u c(u))^2 of every opening, two at a time (structure of arrays, branch-free),
  // with the smallest J; then the first opening in scan order (increasing |u|) that has it.
  using V = double __attribute__((vector_size(16)));
  using M = long long __attribute__((vector_size(16)));
  const V vp = V{c_pos, c_pos}, vn = V{c_neg, c_neg}, vr = V{v_req, v_req};
  constexpr double kInf = std::numeric_limits<double>::infinity();
  V m0 = V{kInf, kInf}, m1 = m0;
  double* j = j_buffer_.data();
  const std::size_t n = scan_u_.size();  // a multiple of 4
  for (std::size_t i = 0; i < n; i += 4) {
    V u0, u1;
    M pos0, pos1;
    std::memcpy(&u0, scan_u_.data() + i, sizeof(V));
    std::memcpy(&u1, scan_u_.data() + i + 2, sizeof(V));
    std::memcpy(&pos0, scan_positive_.data() + i, sizeof(M));
    std::memcpy(&pos1, scan_positive_.data() + i + 2, sizeof(M));
    // c(u) by bit select (a vector ?: would become per-lane branches on SSE2).
    const V c0 =
        reinterpret_cast<V>((reinterpret_cast<M>(vp) & pos0) | (reinterpret_cast<M>(vn) & ~pos0));
    const V c1 =
        reinterpret_cast<V>((reinterpret_cast<M>(vp) & pos1) | (reinterpret_cast<M>(vn) & ~pos1));
    const V e0 = vr - u0 * c0, e1 = vr - u1 * c1;
    const V j0 = e0 * e0, j1 = e1 * e1;
    std::memcpy(j + i, &j0, sizeof(V));
    std::memcpy(j + i + 2, &j1, sizeof(V));
    m0 = j0 < m0 ? j0 : m0;
    m1 = j1 < m1 ? j1 : m1;
  }
  m0 = m1 < m0 ? m1 : m0;
  const double best_j = m0[1] < m0[0] ? m0[1] : m0[0];
  if (!(best_j < kInf)) return 0.0;  // nothing finite: stay closed
  std::size_t i = 0;
  while (!(j[i] == best_j)) ++i;
  return scan_u_[i];
}

void MbcController::Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) {
  if (ref.max_lift_m != gains_lift_m_ || m.rpm != gains_rpm_) {
    table_.Lookup(ref.max_lift_m, m.rpm, params_.dp_evo_pa, &gains_);
    gains_lift_m_ = ref.max_lift_m;
    gains_rpm_ = m.rpm;
  }
  const ModelBasedGains& g = gains_;
  double v_req = VelocityRequest(g, ref, m.position_m);
  v_req = boost_.Apply(v_req, g.start_velocity_m_s, ref.phase, m.position_m);
  last_v_req_ = v_req;
  out->spool_demand = BestOpening(v_req, m.p_supply_pa, m.p_a_pa, m.p_tank_pa);
  out->supply_code = 0;
  out->tank_code = 0;
}

}  // namespace digihyd
