#include "mbdc/computation_delay.h"

#include <gtest/gtest.h>

#include "core/config.h"
#include "mbdc/p_controller.h"

namespace digihyd {
namespace {

TEST(ComputationDelayTest, OutputsThePreviousCommand) {
  ComputationDelayController c(std::make_unique<PController>(PControllerParams{100.0, 1.0}));
  EXPECT_EQ(c.Name(), "p");
  Measurements m;
  ReferenceSample r;
  r.phase = ProfilePhase::kOpening;
  ValveCommand out;
  double expected_previous = 0.0;
  for (int k = 0; k < 10; ++k) {
    r.position_m = 0.001 * k;
    c.Step(m, r, &out);
    EXPECT_DOUBLE_EQ(out.spool_demand, expected_previous);
    expected_previous = 0.1 * k;
  }
  c.Reset();
  c.Step(m, r, &out);
  EXPECT_EQ(out.spool_demand, 0.0);
  EXPECT_THROW(ComputationDelayController(nullptr), InputError);
}

}  // namespace
}  // namespace digihyd
