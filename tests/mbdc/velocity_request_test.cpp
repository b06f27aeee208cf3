#include "mbdc/velocity_request.h"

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
