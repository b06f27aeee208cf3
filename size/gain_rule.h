#pragma once
// Controller gains for a candidate bank without tuning it (issue 9 §1, the documented rule):
// the MBDC's velocity request (controllers.md §5, mbdc/controller_config.h `controller.mbc`)
// scaled from the hand-tuned gains of the shipped binary 3+3 bank (configs/w20-exhaust-3p3.yaml:
// P->A 2.5/5/10, A->T 4.5/9/18 L/min) by the candidate's flow-state resolution.
//
//   s_P       = smallest flow step of the candidate's supply edge / that of the reference
//               (2.5 L/min): how much velocity the finest supply change makes
//   r         = resolution of the reference supply edge (1/7) / that of the candidate, <= 1
//
//   kp_open   = 650 1/s * s_P^-1.4     a coarser edge turns a position error into a larger
//                                      velocity step, and with the valves' 1 ms response a
//                                      high gain makes it chatter between neighbouring states
//                                      (the shipped 2+2, s_P = 2.32: 200 1/s by hand)
//   kp_close  = 300 1/s                the closing is driven by the springs and p_rail * A_B,
//                                      not by the bank: both shipped banks use 300
//   kff_open  = 1 - 0.10 * r           the feedforward trim for the chamber's compression
//   kff_close = 1 - 0.15 * r           volume acts through the finer states; a coarse bank
//                                      cannot place them, so its feedforward tends to 1
//   start velocity 0.6 m/s at 900 rpm and 0.15 m/s at 400 rpm (the opening boost, a property
//                                      of the plant's chamber fill, not of the bank)
//
// At the reference bank the rule gives the reference gains exactly. The size tests show that on
// the shipped 2+2 it lands within 0.1 mm (settled max error at the default point) of the hand-
// tuned gains there.

#include <vector>

#include "core/config_overrides.h"
#include "size/bank_candidate.h"

namespace digihyd {

struct RuleGains {
  double kp_open_per_s = 650.0;
  double kp_close_per_s = 300.0;
  double kff_open = 0.9;
  double kff_close = 0.85;
  double start_velocity_900_m_s = 0.6;
  double start_velocity_400_m_s = 0.15;
};

RuleGains GainsFromRule(const BankCandidate& candidate);

// controller.schedule with one row at 400 rpm and one at 900 rpm (17 mm lift, every load). The
// configuration's own gain table is taken out of the base first (size/sizing_study.cpp).
std::vector<ConfigOverride> RuleGainOverrides(const RuleGains& gains);

}  // namespace digihyd
