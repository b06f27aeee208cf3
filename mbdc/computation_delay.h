#pragma once
// Computation delay of one sample (controllers.md: "a computation delay of one sample").
// Wraps a controller: the command computed at step k is output at step k+1, as on a target
// that writes its outputs at the start of the next period. The first output after
// construction or Reset() is the all-closed command (spool 0, codes 0).

#include <memory>

#include "mbdc/controller.h"

namespace digihyd {

class ComputationDelayController final : public Controller {
 public:
  explicit ComputationDelayController(std::unique_ptr<Controller> inner);
  std::string_view Name() const override { return inner_->Name(); }
  void Reset() override;
  void Step(const Measurements& m, const ReferenceSample& ref, ValveCommand* out) override;
  // The inner controller follows `applied`, which is also what the next step outputs.
  void FollowCommand(const Measurements& m, const ReferenceSample& ref,
                     const ValveCommand& applied) override;
  void OnValveFault(ValveEdge edge, int index, ValveFault fault, double factor) override {
    inner_->OnValveFault(edge, index, fault, factor);
  }
  Controller& inner() { return *inner_; }

 private:
  std::unique_ptr<Controller> inner_;
  ValveCommand held_{};
};

}  // namespace digihyd
