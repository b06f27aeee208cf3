#include "mbdc/state_feedback_controller.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

TEST(StateFeedbackControllerTest, EstimatorFollowsAParabolaThroughNoise) {
  StateFeedbackParams p;
  StateFeedbackController c(p);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 5e-6);
  const double a = 500.0;  // m/s^2
  ValveCommand out;
  ReferenceSample ref;
  for (int k = 0; k <= 100; ++k) {  // 20 ms
    const double t = k * p.period_s;
    Measurements m;
    m.position_m = 0.5 * a * t * t + noise(rng);
    c.Step(m, ref, &out);
  }
  const double t = 100 * p.period_s;
  EXPECT_NEAR(c.velocity_estimate_m_s(), a * t, 0.05 * a * t);
  EXPECT_NEAR(c.accel_estimate_m_s2(), a, 0.25 * a);
}

TEST(StateFeedbackControllerTest, DirectionGainsAndSectionFeedforward) {
  StateFeedbackParams p;
  p.kp_open_per_m = 100.0;
  p.kp_close_per_m = 200.0;
  p.ref_kv_s_per_m = {0.1, 0.2, 0.3};
  p.ref_ka_s2_per_m = {0.0, 0.0, 0.0};
  StateFeedbackController c(p);
  Measurements m;
  m.position_m = 0.010;
  ReferenceSample ref;
  ref.position_m = 0.011;
  ref.velocity_m_s = 0.0;
  ref.phase = ProfilePhase::kOpening;
  ValveCommand out;
  c.Step(m, ref, &out);
  EXPECT_NEAR(out.spool_demand, 0.1, 1e-12);  // 100 * 1 mm
  c.Reset();
  ref.phase = ProfilePhase::kClosing;
  c.Step(m, ref, &out);
  EXPECT_NEAR(out.spool_demand, 0.2, 1e-12);  // 200 * 1 mm
  // Feedforward of the section the reference is in (4-15 mm: 0.2 s/m).
  c.Reset();
  ref.position_m = m.position_m;
  ref.velocity_m_s = -1.0;
  c.Step(m, ref, &out);
  EXPECT_NEAR(out.spool_demand, -0.2, 1e-12);
  EXPECT_EQ(c.SectionOf(0.002), 0);
  EXPECT_EQ(c.SectionOf(0.016), 2);
  ref.velocity_m_s = -100.0;
  c.Step(m, ref, &out);
  EXPECT_EQ(out.spool_demand, -1.0);  // clamped
}

TEST(StateFeedbackControllerTest, RejectsBadParameters) {
  StateFeedbackParams p;
  p.section_upper_m = {0.01, 0.005};
  EXPECT_THROW(StateFeedbackController{p}, InputError);
  p = StateFeedbackParams{};
  p.estimator_bandwidth_hz = 0.0;
  EXPECT_THROW(StateFeedbackController{p}, InputError);
  p = StateFeedbackParams{};
  p.kv_open_s_per_m = -1.0;
  EXPECT_THROW(StateFeedbackController{p}, InputError);
}

}  // namespace
}  // namespace digihyd
