// Speed targets of the loop file (any actuator, exact delay, MDOF):
//  - MDOF margins (3 DOF benchmark building, 5th-order actuator with control-structure
//    interaction, custom C(z)): stable, specimen_scale_margin, delay_margin_s < 20 ms per loop;
//  - an SDOF curve of 200 natural frequencies with an exact transport delay < 1 s.
// Baselines in the same run: the same MDOF loop without delay, and the delay-free SDOF curve.
// Times are wall and process CPU on one core (CPU is the fairer figure on a shared machine).

#include <chrono>
#include <cstdio>
#include <ctime>
#include <string>

#include "compensation/loop_compensator.hpp"
#include "model/loop_file.hpp"
#include "stability/margin_analysis.hpp"
#include "bench_timing.hpp"

using namespace rths;

using bench::CpuSeconds;
using bench::Time;

int main() {
  const std::string path = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml";
  model::LoopDescription loop = model::ReadLoopFile(path);
  // A custom C(z): the phase-lead compensator's coefficients at 4096 Hz, given as plain numbers.
  loop.compensator.kind = "plc";
  const auto plc = compensation::MakeLoopCompensator(loop).compensator;
  loop.compensator.kind = "custom";
  loop.compensator.numerator_z = plc.discrete().num().Descending();
  loop.compensator.denominator_z = plc.discrete().den().Descending();
  const auto custom = compensation::MakeLoopCompensator(loop).compensator;
  stability::MarginOptions options;
  options.compute_parametric = false;
  stability::MdofLoopSummary last;
  for (double delay : {0.0, 0.002}) {
    loop.actuator.delay_s = delay;
    const auto [wall, cpu] = Time(20, [&] { last = stability::ComputeMdofLoop(loop, custom.continuous(), "custom", options); });
    std::printf("MDOF 3 DOF, 5th-order actuator, custom C(z), delay %.3f s: %.2f ms wall, %.2f ms CPU per loop "
                "(stable %d, specimen_scale_margin %.4f, delay_margin_s %.6f)\n",
                delay, 1e3 * wall, 1e3 * cpu, last.stable ? 1 : 0, last.specimen_scale.scale, last.delay.delay_margin_s);
  }
  // The SDOF curve of the experimental actuator (Eq. 22), nominal + robust (paper weight) +
  // the 16-corner bound, with and without a 2 ms transport delay.
  model::LoopDescription sdof = model::ParseLoopText("[actuator]\npreset = \"experimental\"\n[structure]\ndamping_ratio = 0.02\n", "eq22");
  const auto weight = stability::MakeLoopWeight("paper", sdof);
  stability::MarginOptions curve;
  curve.natural_frequencies_hz.clear();
  for (int i = 0; i < 200; ++i) curve.natural_frequencies_hz.push_back(0.1 + (20.0 - 0.1) * i / 199.0);
  for (bool parametric : {false, true})
    for (double delay : {0.0, 0.002}) {
      sdof.actuator.delay_s = delay;
      curve.compute_parametric = parametric;
      curve.compute_robust_parametric = false;  // timed in robust_bounds_bench
      stability::MarginCurve c;
      const auto [wall, cpu] = Time(1, [&] { c = stability::ComputeMarginCurve(sdof, model::SpecimenTerm::kStiffness, weight, std::nullopt, "none", curve); });
      std::printf("SDOF stiffness curve, 200 points, nominal + robust%s, delay %.3f s: %.3f s wall, %.3f s CPU (margin at 5 Hz %.4f)\n",
                  parametric ? " + 16-corner bound" : "", delay, wall, cpu, c.points[49].nominal.scale);
    }
  return 0;
}
