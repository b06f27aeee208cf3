#include "study/interrupt.h"

#include <csignal>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

TEST(InterruptTest, FirstCtrlCStopsTakingJobsTheSecondAbandons) {
  StopRequest r;
  {
    InterruptHandler h(&r);
    std::raise(SIGINT);
    EXPECT_TRUE(r.stop_taking.load());
    EXPECT_FALSE(r.abandon.load());
    std::raise(SIGINT);
    EXPECT_TRUE(r.abandon.load());
  }
  EXPECT_EQ(r.signals.load(), 2);
}

TEST(InterruptTest, TermAbandonsAtOnce) {
  StopRequest r;
  InterruptHandler h(&r);
  std::raise(SIGTERM);
  EXPECT_TRUE(r.stop_taking.load());
  EXPECT_TRUE(r.abandon.load());
}

TEST(InterruptTest, PreviousHandlerIsRestored) {
  static volatile std::sig_atomic_t seen = 0;
  auto* previous = std::signal(SIGINT, [](int) { seen = 1; });
  {
    StopRequest r;
    InterruptHandler h(&r);
    std::raise(SIGINT);
    EXPECT_EQ(seen, 0);
  }
  std::raise(SIGINT);
  EXPECT_EQ(seen, 1);
  std::signal(SIGINT, previous);
}

}  // namespace
}  // namespace digihyd
