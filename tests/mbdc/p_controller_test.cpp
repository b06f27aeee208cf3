#include "mbdc/p_controller.h"

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

ReferenceSample Ref(double y, ProfilePhase phase) {
  ReferenceSample r;
  r.position_m = y;
  r.target_m = y;
  r.phase = phase;
  return r;
}

TEST(PControllerTest, DirectionDependentGain) {
  PController c({100.0, 1.3});
  Measurements m;
  m.position_m = 0.005;
  ValveCommand out;
  c.Step(m, Ref(0.006, ProfilePhase::kOpening), &out);  // rising: Kp_open
  EXPECT_NEAR(out.spool_demand, 100.0 * 0.001, 1e-12);
  c.Step(m, Ref(0.006, ProfilePhase::kDwell), &out);  // dwell: Kp_open
  EXPECT_NEAR(out.spool_demand, 0.1, 1e-12);
  c.Step(m, Ref(0.004, ProfilePhase::kClosing), &out);  // falling: 1.3 * Kp_open
  EXPECT_NEAR(out.spool_demand, -130.0 * 0.001, 1e-12);
  c.Step(m, Ref(0.0, ProfilePhase::kClosed), &out);  // landing after the fall: Kp_close
  EXPECT_NEAR(out.spool_demand, -0.65, 1e-12);
  EXPECT_EQ(out.supply_code, 0u);
  EXPECT_EQ(c.Gain(ProfilePhase::kOpening), 100.0);
  EXPECT_EQ(c.Gain(ProfilePhase::kClosing), 130.0);
}

TEST(PControllerTest, SaturatesAtFullSpool) {
  PController c({50.0, 1.0});
  Measurements m;
  m.position_m = 0.0;
  ValveCommand out;
  c.Step(m, Ref(0.017, ProfilePhase::kOpening), &out);  // 50 * 17 mm = 0.85
  EXPECT_NEAR(out.spool_demand, 0.85, 1e-12);
  c.Step(m, Ref(0.03, ProfilePhase::kOpening), &out);
  EXPECT_EQ(out.spool_demand, 1.0);
  m.position_m = 0.05;
  c.Step(m, Ref(0.0, ProfilePhase::kClosing), &out);
  EXPECT_EQ(out.spool_demand, -1.0);
}

TEST(PControllerTest, RejectsBadGains) {
  EXPECT_THROW(PController({0.0, 1.0}), InputError);
  EXPECT_THROW(PController({-10.0, 1.0}), InputError);
  EXPECT_THROW(PController({50.0, 0.0}), InputError);
}

}  // namespace
}  // namespace digihyd
