#include "s2d/core/timing.h"

#include <gtest/gtest.h>

#include <thread>

namespace s2d {
namespace {

TEST(Timing, MedianOfOddAndEvenCounts) {
  EXPECT_EQ(Median({}), 0);
  EXPECT_EQ(Median({4}), 4);
  EXPECT_EQ(Median({9, 1, 5}), 5);
  EXPECT_EQ(Median({9, 1, 5, 3}), 4);  // mean of 3 and 5
  EXPECT_EQ(Median({2, 2, 7, 7, 7, 1}), 4.5);
}

// A sleep takes wall time but (almost) no CPU time; a busy loop takes both.
TEST(Timing, WallAndCpuClocksTellSleepingFromWorking) {
  const auto t0 = SteadyClock::now();
  const double cpu0 = ThreadCpuMs();
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_GE(MsSince(t0), 29.0);
  EXPECT_LT(ThreadCpuMs() - cpu0, 10.0);

  const double cpu1 = ThreadCpuMs(), process1 = ProcessCpuMs();
  volatile double x = 0;
  while (ThreadCpuMs() - cpu1 < 20) x = x + 1;
  EXPECT_GE(ProcessCpuMs() - process1, 19.0);
}

}  // namespace
}  // namespace s2d
