// Benchmark: the minimum-conservatism margins of 20 natural frequencies x 3 terms x
// weights of orders 1-4 (target < 5 s), with the weights fitted once per servo. Baseline measured
// in the same run: per-analysis fitting, as a study with one margin_curve analysis per term and
// weights paper, box-envelope, fitted:1..4 runs it (each `fitted:N` is its own chained fit of
// orders 1..N, repeated for every term), with the same margins.

#include <chrono>
#include <ctime>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <omp.h>

#include "stability/conservatism.hpp"

using namespace rths;

namespace {

constexpr int kRepeats = 3;  // each figure is the minimum over this many runs (load on a shared machine)

struct Timing {
  double wall_s = std::numeric_limits<double>::infinity();
  double cpu_s = std::numeric_limits<double>::infinity();
};

template <class F>
Timing Time(int repeats, F&& f) {
  Timing t;
  for (int k = 0; k < repeats; ++k) {
    const auto w0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    f();
    t.cpu_s = std::min(t.cpu_s, static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
    t.wall_s = std::min(t.wall_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count());
  }
  return t;
}

std::vector<double> Linear(double lo, double hi, int n) {
  std::vector<double> out;
  for (int i = 0; i < n; ++i) out.push_back(lo + (hi - lo) * i / (n - 1));
  return out;
}

}  // namespace

int main() {
  const auto fns = Linear(1.0, 20.0, 20);
  std::cout << fmt::format("conservatism benchmark: 20 natural frequencies x 3 terms x orders 1-4, {} thread(s), "
                           "min of {} runs (baseline: 1 run)\n",
                           omp_get_max_threads(), kRepeats);
  for (const std::string preset : {"tang2018", "experimental"}) {
    const model::LoopDescription loop = model::LoopDescription::FromServo(model::ServoModel::Preset(preset), 0.10, preset);
    stability::ConservatismOptions o;
    o.margins.natural_frequencies_hz = fns;
    stability::ConservatismResult s;
    const Timing ours = Time(kRepeats, [&] { s = stability::ComputeConservatism(loop, std::nullopt, "none", o); });
    int fits_baseline = 0;
    const Timing baseline = Time(1, [&] {
      for (auto term : model::AllSpecimenTerms()) {
        stability::MarginOptions mo;
        mo.natural_frequencies_hz = fns;
        for (const std::string spec : {"paper", "box-envelope", "fitted:1", "fitted:2", "fitted:3", "fitted:4"}) {
          const auto weight = stability::ChooseLoopWeight(spec, loop).weight;
          if (spec.rfind("fitted:", 0) == 0) fits_baseline += spec.back() - '0';
          mo.compute_parametric = mo.compute_robust_parametric = spec == "paper";
          (void)stability::ComputeMarginCurve(loop, term, weight, std::nullopt, "none", mo);
        }
      }
    });
    std::cout << fmt::format("\n{}:\n  fitted once per servo: {:.3f} s wall, {:.3f} s CPU (target < 5 s); {} fit run, {} weights "
                             "(fits {:.3f} s, margins {:.3f} s)\n",
                             preset, ours.wall_s, ours.cpu_s, s.fit_runs, s.weights_fitted, s.fit_time_s, s.margin_time_s);
    std::cout << fmt::format("  baseline, per-analysis fitting: {:.3f} s wall, {:.3f} s CPU; {} weights fitted\n", baseline.wall_s,
                             baseline.cpu_s, fits_baseline);
    // --fit-band auto, for information (one run): one extra fit of orders 1-4 per distinct band.
    o.fit_band = stability::FitBand::kAuto;
    stability::ConservatismResult a;
    const Timing autoband = Time(1, [&] { a = stability::ComputeConservatism(loop, std::nullopt, "none", o); });
    std::cout << fmt::format("  with --fit-band auto: {:.3f} s wall; {} fit runs, better at {} points\n", autoband.wall_s, a.fit_runs,
                             a.points_auto_better);
  }
  return 0;
}
