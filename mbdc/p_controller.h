#pragma once
// P control of the proportional valve (controllers.md §2):
//
//   u = clamp(Kp_dir * (y_ref - y), -1, 1),   Kp_open while the reference rises or dwells,
//                                              Kp_close = close_factor * Kp_open while it falls
//
// Gains in spool fraction per metre of position error. The product's default gain is the one
// that leaves 6 dB gain margin on the thesis-linear model (plant/linear_analysis computes it);
// kp_open_per_m here is only a placeholder default, set it from the configuration.

#include "mbdc/controller.h"

namespace digihyd {

struct PControllerParams {
  double kp_open_per_m = 50.0;  // placeholder; use the 6 dB-gain-margin gain
  double close_factor = 1.0;    // typical 0.8 .. 1.4
};

// Throws InputError for a non-positive or non-finite gain or factor.
void ValidatePControllerParams(const PControllerParams& p);

class PController final : public Controller {
 public:
  explicit PController(const PControllerParams& params);  // validates

  std::string_view Name() const override { return "p"; }
  void Reset() override {}
  void Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) override;
  // Stateless: nothing to follow.
  void FollowCommand(const Measurements&, const ReferenceSample&, const ValveCommand&) override {}

  const PControllerParams& params() const { return params_; }
  // The gain used for a reference in `phase` [1/m].
  double Gain(ProfilePhase phase) const;

 private:
  PControllerParams params_;
};

}  // namespace digihyd
