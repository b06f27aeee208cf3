#include "mbdc/computation_delay.h"

#include "core/config.h"

namespace digihyd {

ComputationDelayController::ComputationDelayController(std::unique_ptr<Controller> inner)
    : inner_(std::move(inner)) {
  if (!inner_) throw InputError("ComputationDelayController needs a controller");
}

void ComputationDelayController::Reset() {
  inner_->Reset();
  held_ = ValveCommand{};
}

void ComputationDelayController::Step(const Measurements& m, const ReferenceSample& ref,
                                      ValveCommand* out) {
  *out = held_;
  inner_->Step(m, ref, &held_);
}

void ComputationDelayController::FollowCommand(const Measurements& m, const ReferenceSample& ref,
                                               const ValveCommand& applied) {
  inner_->FollowCommand(m, ref, applied);
  held_ = applied;
}

}  // namespace digihyd
