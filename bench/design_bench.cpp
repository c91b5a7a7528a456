// The design benchmark's speed target: one compensator designed at one natural frequency in under 2 s for LAE
// and IC, under 10 s for PLC (two free parameters), beside a brute-force grid of the same
// parameters in the same run (its best margin and its time). Eq. 22's actuator at 10 Hz, 18 steps,
// robust margin with the paper weight, tracking error at most 0.5 over 0-20 Hz. Times are wall
// and process CPU: on a shared, loaded machine the CPU time is the fairer figure.

#include <chrono>
#include <cstdio>
#include <ctime>
#include <vector>

#include <omp.h>

#include "design/compensator_design.hpp"
#include "uncertainty/weight_spec.hpp"
#include "bench_timing.hpp"

using namespace rths;

using bench::CpuSeconds;
using bench::Seconds;

int main() {
  omp_set_num_threads(1);
  const auto servo = model::ServoModel::Preset("experimental");
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("paper", box);
  const double fn_hz = 10.0;
  std::printf("compensator design, Eq. 22 at %g Hz, robust margin (paper weight), tracking error <= 0.5 over 0-20 Hz\n", fn_hz);
  std::printf("%-14s %9s %8s %8s %7s %7s | %11s %9s %8s %8s  %s\n", "compensator", "margin", "wall[s]", "cpu[s]", "evals", "target",
              "brute grid", "margin", "wall[s]", "cpu[s]", "design/brute");
  for (auto family : {design::DesignFamily::kLae, design::DesignFamily::kIc, design::DesignFamily::kPlc}) {
    design::DesignOptions o;
    o.family = family;
    o.delay_steps = 18;
    o.constraints.max_tracking_error = 0.5;
    auto t0 = std::chrono::steady_clock::now();
    double c0 = CpuSeconds();
    const auto s = design::DesignCompensator(servo, box, weight, fn_hz, o);
    const double wall = Seconds(t0), cpu = CpuSeconds() - c0;
    const double target = family == design::DesignFamily::kPlc ? 10.0 : 2.0;

    // The brute-force grid: 400 lead times, every IC step count, 60 x 60 (W1, W2).
    const int n = family == design::DesignFamily::kLae ? 400 : family == design::DesignFamily::kPlc ? 60 : 0;
    std::vector<std::vector<double>> points;
    const auto r0 = design::DefaultRange(s.parameters[0], o);
    if (family == design::DesignFamily::kIc) {
      for (int k = static_cast<int>(r0.lower); k <= static_cast<int>(r0.upper); ++k) points.push_back({static_cast<double>(k)});
    } else if (s.parameters.size() == 1) {
      for (int i = 0; i < n; ++i) points.push_back({r0.lower + (r0.upper - r0.lower) * i / (n - 1)});
    } else {
      const auto r1 = design::DefaultRange(s.parameters[1], o);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
          points.push_back({r0.lower + (r0.upper - r0.lower) * i / (n - 1), r1.lower + (r1.upper - r1.lower) * j / (n - 1)});
    }
    t0 = std::chrono::steady_clock::now();
    c0 = CpuSeconds();
    double brute = 0.0;
    for (const auto& v : points) {
      auto c = design::CompensatorOptionsAt(o, s.parameters, v);
      c.allow_unstable = true;
      const auto built = compensation::MakeCompensator(c);
      if (!built.is_stable() || design::TrackingError(built.discrete(), servo, 20.0) > 0.5) continue;
      brute = std::max(brute, design::MarginOf(built, servo, box, weight, fn_hz, o));
    }
    const double brute_wall = Seconds(t0), brute_cpu = CpuSeconds() - c0;
    std::printf("%-14s %9.5f %8.3f %8.3f %7d %6.0fs | %11zu %9.5f %8.3f %8.3f  %.4f %s\n", design::to_string(family).c_str(),
                s.best.margin, wall, cpu, s.evaluations, target, points.size(), brute, brute_wall, brute_cpu, s.best.margin / brute,
                cpu < target ? "(target met)" : "(TARGET MISSED)");
  }
  return 0;
}
