#include "size/gain_rule.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace digihyd {

namespace {

// The shipped binary 3+3 (configs/w20-exhaust-3p3.yaml).
const BankCandidate& ReferenceBank() {
  static const BankCandidate kReference{{2.5, 5, 10}, {4.5, 9, 18}};
  return kReference;
}

constexpr double kKpOpenExponent = 1.4;

}  // namespace

RuleGains GainsFromRule(const BankCandidate& c) {
  const EdgeFlowStates ref = FlowStatesOfEdge(ReferenceBank().supply_lpm);
  const EdgeFlowStates sup = FlowStatesOfEdge(c.supply_lpm);
  RuleGains g;
  const double s = sup.smallest_step_lpm / ref.smallest_step_lpm;
  g.kp_open_per_s = 650.0 * std::pow(s, -kKpOpenExponent);
  const double r = std::min(1.0, ref.resolution / sup.resolution);
  g.kff_open = 1.0 - 0.10 * r;
  g.kff_close = 1.0 - 0.15 * r;
  return g;
}

std::vector<ConfigOverride> RuleGainOverrides(const RuleGains& g) {
  // controller.schedule rows [lift_mm, rpm, dp_evo_mpa, kp_open, kp_close, kff_open, kff_close,
  // start_velocity_m_s]: one lift and one load, so the gains are constant along those keys.
  auto row = [&](double rpm, double start) {
    return fmt::format("[17, {}, 0, {:.4g}, {:.4g}, {:.4g}, {:.4g}, {}]", rpm, g.kp_open_per_s,
                       g.kp_close_per_s, g.kff_open, g.kff_close, start);
  };
  return {{"controller.schedule", fmt::format("[{}, {}]", row(400, g.start_velocity_400_m_s),
                                              row(900, g.start_velocity_900_m_s))}};
}

}  // namespace digihyd
