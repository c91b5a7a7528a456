// The loop Monte Carlo (family_monte_carlo.hpp) on the benchmark loop with PLC at lambda = 1,
// 10,000 samples of its own distributions: the continuous test alone (the baseline) beside the
// continuous and the sampled-data Schur test, on one thread and on two. Times are wall and
// process CPU per run (CPU is the fairer figure on a shared machine).

#include <cstdio>
#include <string>

#include "compensation/loop_compensator.hpp"
#include "model/interface_receptance.hpp"
#include "model/loop_file.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/family_monte_carlo.hpp"
#include "bench_timing.hpp"

using namespace rths;

int main() {
  model::LoopDescription loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml");
  loop.compensator.kind = "plc";
  const compensation::Compensator c = compensation::MakeLoopCompensator(loop).compensator;
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  const auto family = stability::MakeMdofFamily(loop, h, c.continuous());
  const auto test = stability::MakeMdofSampledDataTest(loop, c.discrete());
  const auto laws = stability::LoopDistributions(loop);
  for (int threads : {1, 2}) {
    stability::MonteCarloOptions o;
    o.samples = 10000;
    o.seed = 2026;
    o.threads = threads;
    stability::MonteCarloSummary alone, both;
    const auto [wall0, cpu0] = bench::Time(2, [&] { alone = stability::RunMonteCarlo(family, laws, 1.0, o); });
    const auto [wall1, cpu1] = bench::Time(2, [&] { both = stability::RunMonteCarlo(family, laws, 1.0, o, test); });
    std::printf("benchmark loop, PLC, lambda = 1, 10000 samples, %d thread(s): continuous only %.3f s wall, %.3f s CPU (%zu unstable); "
                "with the sampled-data test %.3f s wall, %.3f s CPU (%zu and %zu unstable)\n",
                threads, wall0, cpu0, alone.continuous.unstable, wall1, cpu1, both.continuous.unstable, both.sampled_data->unstable);
  }
  return 0;
}
