#pragma once
// Timing shared by the benchmarks: wall and process CPU time. On a shared, loaded machine the CPU
// time is the fairer figure.

#include <chrono>
#include <ctime>
#include <utility>

namespace rths::bench {

/// CPU time of this process [s].
inline double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

/// Wall seconds since t0.
inline double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Runs f `repeats` times; {wall, CPU} seconds per run.
template <class F>
std::pair<double, double> Time(int repeats, F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = CpuSeconds();
  for (int i = 0; i < repeats; ++i) f();
  return {Seconds(t0) / repeats, (CpuSeconds() - c0) / repeats};
}

}  // namespace rths::bench
