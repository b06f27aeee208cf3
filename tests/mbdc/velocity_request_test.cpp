#include "mbdc/velocity_request.h"

#include <cmath>
#include <random>
#include <utility>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

TEST(VelocityRequestTest, DirectionDependentFeedforwardAndFeedback) {
  ModelBasedGains g{130, 95, 0.86, 1.2, 1.2};
  ReferenceSample r;
  r.position_m = 0.010;
  r.velocity_m_s = 2.0;
  r.phase = ProfilePhase::kOpening;
  EXPECT_NEAR(VelocityRequest(g, r, 0.009), 0.86 * 2.0 + 130 * 0.001, 1e-12);
  r.velocity_m_s = -2.0;
  r.phase = ProfilePhase::kClosing;
  EXPECT_NEAR(VelocityRequest(g, r, 0.011), 1.2 * -2.0 + 95 * -0.001, 1e-12);
}

// The close gains from the start of the fall through the closed period, the open gains through
// the rise and the dwell (ReferenceFalling, mbdc/direction.h, for every phase).
TEST(VelocityRequestTest, GainsOfEveryPhase) {
  const ModelBasedGains g{130, 95, 0.86, 1.2, 1.2};
  ReferenceSample r;
  r.position_m = 0.010;
  r.velocity_m_s = 2.0;
  const double open = 0.86 * 2.0 + 130 * 0.001, close = 1.2 * 2.0 + 95 * 0.001;
  const std::pair<ProfilePhase, double> expected[] = {{ProfilePhase::kClosed, close},
                                                      {ProfilePhase::kOpening, open},
                                                      {ProfilePhase::kDwell, open},
                                                      {ProfilePhase::kClosing, close}};
  for (const auto& [phase, v] : expected) {
    r.phase = phase;
    EXPECT_NEAR(VelocityRequest(g, r, 0.009), v, 1e-12) << static_cast<int>(phase);
    EXPECT_EQ(ReferenceFalling(phase), v == close);
  }
}

// The request for a predicted position y + c dq with dq entering last equals the request for
// that position up to rounding, in every phase, over the ranges the MBDC sees (lift 0-17 mm,
// c = tau / A_A with tau 0.2-2 ms and A_A 1e-4-1e-3 m^2, net flow +-5e-4 m^3/s).
TEST(VelocityRequestTest, PredictedRequestEqualsTheRequestForThePredictedPosition) {
  const ModelBasedGains g{130, 95, 0.86, 1.2, 1.2};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> lift(0.0, 0.017), tau(0.2e-3, 2e-3), area(1e-4, 1e-3),
      flow(-5e-4, 5e-4), v(-3.0, 3.0);
  for (int k = 0; k < 4000; ++k) {
    ReferenceSample r;
    r.position_m = lift(rng);
    r.velocity_m_s = v(rng);
    r.phase = static_cast<ProfilePhase>(k % 4);
    const double y = lift(rng), c = tau(rng) / area(rng), dq = flow(rng);
    const double direct = VelocityRequest(g, r, y + c * dq);
    const double folded = PredictedVelocityRequest(g, r, y, c, dq);
    // Rounding of the terms (|Kp c dq| up to 1.3e3 m/s here): a few ulps of the largest.
    const double scale = std::abs(g.kp_open_per_s * c * dq) + std::abs(direct) + 1.0;
    ASSERT_NEAR(folded, direct, 8e-16 * 8 * scale) << "k " << k;
  }
  // No prediction (dq = 0): the plain request exactly.
  ReferenceSample r;
  r.position_m = 0.010;
  r.velocity_m_s = 2.0;
  r.phase = ProfilePhase::kOpening;
  EXPECT_EQ(PredictedVelocityRequest(g, r, 0.009, 3.0, 0.0), VelocityRequest(g, r, 0.009));
}

TEST(StartBoostTest, ActiveFromTheStartOfTheRiseUntilTheThreshold) {
  StartBoost b(1e-3);
  // Closed: no boost.
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kClosed, 0.0), 0.1);
  EXPECT_FALSE(b.active());
  // Rise starts, lift below the threshold: at least the start velocity.
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kOpening, 0.0), 1.2);
  EXPECT_TRUE(b.active());
  EXPECT_EQ(b.Apply(2.0, 1.2, ProfilePhase::kOpening, 0.5e-3), 2.0);  // larger request kept
  // Lift passes the threshold: over for this event, even if it dips again.
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kOpening, 1.1e-3), 0.1);
  EXPECT_FALSE(b.active());
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kOpening, 0.9e-3), 0.1);
  // Next event re-arms.
  b.Apply(-1.0, 1.2, ProfilePhase::kClosing, 5e-3);
  b.Apply(0.0, 1.2, ProfilePhase::kClosed, 0.0);
  EXPECT_EQ(b.Apply(0.2, 1.2, ProfilePhase::kOpening, 0.0), 1.2);
  // Threshold 0 disables the boost.
  StartBoost off(0.0);
  EXPECT_EQ(off.Apply(0.1, 1.2, ProfilePhase::kOpening, 0.0), 0.1);
  // ... also when the seated actuator reads slightly below 0 (seat-contact penetration).
  EXPECT_EQ(off.Apply(0.1, 1.2, ProfilePhase::kOpening, -2e-5), 0.1);
  EXPECT_FALSE(off.active());
  EXPECT_THROW(StartBoost(-1e-3), InputError);
}

// The dwell disarms the boost: a rise that follows a dwell without a fall between (a profile
// edited mid-event) is not boosted, and the fall or the closed period re-arm it.
TEST(StartBoostTest, DwellDisarmsUntilTheNextFall) {
  StartBoost b(1e-3);
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kOpening, 0.0), 1.2);
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kDwell, 0.0), 0.1);
  EXPECT_FALSE(b.active());
  EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kOpening, 0.0), 0.1);
  EXPECT_FALSE(b.active());
  for (ProfilePhase rearm : {ProfilePhase::kClosing, ProfilePhase::kClosed}) {
    b.Apply(0.1, 1.2, ProfilePhase::kDwell, 0.0);
    EXPECT_EQ(b.Apply(-0.1, 1.2, rearm, 0.0), -0.1);  // re-armed, not active
    EXPECT_FALSE(b.active());
    EXPECT_EQ(b.Apply(0.1, 1.2, ProfilePhase::kOpening, 0.0), 1.2);
  }
}

}  // namespace
}  // namespace digihyd
