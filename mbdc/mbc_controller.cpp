#include "mbdc/mbc_controller.h"

#include <cmath>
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
  const double c_pos = params_.k_vpa * OrificeG(p_s - p_a, dp_t) / params_.area_a_m2;
  const double c_neg = params_.k_vpa * OrificeG(p_a - p_t, dp_t) / params_.area_a_m2;
  double best_u = 0.0;
  double best_j = std::numeric_limits<double>::infinity();
  for (const double u : openings_) {
    const double v = u * (u > 0.0 ? c_pos : c_neg);
    const double e = v_req - v;
    const double j = e * e;
    if (j < best_j) {
      best_j = j;
      best_u = u;
    }
  }
  return best_u;
}

void MbcController::Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) {
  ModelBasedGains g;
  table_.Lookup(ref.max_lift_m, m.rpm, &g);
  double v_req = VelocityRequest(g, ref, m.position_m);
  v_req = boost_.Apply(v_req, g.start_velocity_m_s, ref.phase, m.position_m);
  last_v_req_ = v_req;
  out->spool_demand = BestOpening(v_req, m.p_supply_pa, m.p_a_pa, m.p_tank_pa);
  out->supply_code = 0;
  out->tank_code = 0;
}

}  // namespace digihyd
