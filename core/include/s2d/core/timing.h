#pragma once
// Timing helpers for benchmarks and per-stage statistics: wall time, CPU time
// (less sensitive than wall time to other load on the machine) and the median
// that the benchmark tables report.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <vector>

namespace s2d {

using SteadyClock = std::chrono::steady_clock;

// Wall-clock milliseconds since t0.
inline double MsSince(SteadyClock::time_point t0) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - t0).count();
}

// CPU milliseconds used so far by the calling thread / by the whole process
// (all threads).
inline double ThreadCpuMs() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}
inline double ProcessCpuMs() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

// The median: the middle value, or the mean of the two middle values of an
// even count; 0 for no values.
inline double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  if (values.size() % 2) return values[mid];
  const double upper = values[mid];
  const double lower = *std::max_element(values.begin(), values.begin() + mid);
  return 0.5 * (lower + upper);
}

}  // namespace s2d
