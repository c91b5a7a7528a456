// The C++ side of the Python module's benchmark (bench/python_overhead.py, run by
// build/bench/bench_python, which prints both sides in the same run). Speed targets of the issue:
//  - a 200-point margin curve from Python within 5 % of the same curve in C++;
//  - a 10,000-point Python sweep of the nominal margin (one call per natural frequency) no slower
//    than 2x the same sweep in C++.
// Each workload is timed here through the library (what a C++ program calls) and through the
// command in-process (cli::RunInProcess: the flags parsed and the JSON built, the path the module
// takes), and printed as JSON for the driver: wall and process CPU seconds per run.
//
//   bench_python_overhead curve REPEATS   the 200-point curve of Eq. 22 (stiffness, nominal,
//                                         robust, box margins: `rths margin` with its defaults)
//   bench_python_overhead sweep POINTS    POINTS calls of one natural frequency each (nominal and
//                                         robust, no box margins: `--no-parametric`)

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bench_timing.hpp"
#include "cli/in_process.hpp"
#include "model/loop_description.hpp"
#include "stability/margin_analysis.hpp"

using namespace rths;

namespace {

std::vector<double> Linspace(double lo, double hi, int n) {
  std::vector<double> out;
  for (int i = 0; i < n; ++i) out.push_back(n == 1 ? lo : lo + (hi - lo) * i / (n - 1));
  return out;
}

// The loop `--servo-preset experimental` stands for, with `rths margin`'s damping ratio.
model::LoopDescription Eq22() {
  model::LoopDescription loop = model::LoopDescription::FromServo(model::ServoModel::Preset("experimental"), 0.10, "experimental");
  loop.damping_ratio = 0.02;
  return loop;
}

std::string Array(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{:.17g}", i ? ", " : "", v[i]);
  return s + "]";
}

int Curve(int repeats) {
  const model::LoopDescription loop = Eq22();
  const uncertainty::WeightChoice weight = stability::ChooseLoopWeight("paper", loop, {});
  stability::MarginOptions options;
  options.natural_frequencies_hz = Linspace(0.1, 20.0, 200);
  std::vector<double> library_wall, library_cpu, command_wall, command_cpu;
  double nominal_sum = 0.0;
  for (int r = 0; r < repeats; ++r) {
    const auto [lw, lc] = bench::Time(1, [&] {
      const auto c = stability::ComputeMarginCurve(loop, model::SpecimenTerm::kStiffness, weight.weight, std::nullopt, "none", options);
      nominal_sum = 0.0;
      for (const auto& p : c.points) nominal_sum += p.nominal.scale;
    });
    library_wall.push_back(lw);
    library_cpu.push_back(lc);
    const auto [cw, cc] = bench::Time(1, [&] {
      cli::InProcessContext context;
      cli::RunInProcess({"margin", "--servo-preset", "experimental", "--fn", "0.1:20:200", "--json", "-"}, context);
    });
    command_wall.push_back(cw);
    command_cpu.push_back(cc);
  }
  std::printf("{\"library_wall_s\": %s, \"library_cpu_s\": %s, \"command_wall_s\": %s, \"command_cpu_s\": %s, \"nominal_sum\": %.17g}\n",
              Array(library_wall).c_str(), Array(library_cpu).c_str(), Array(command_wall).c_str(), Array(command_cpu).c_str(), nominal_sum);
  return 0;
}

int Sweep(int points) {
  const model::LoopDescription loop = Eq22();
  const uncertainty::WeightChoice weight = stability::ChooseLoopWeight("paper", loop, {});
  const std::vector<double> fn = Linspace(0.1, 20.0, points);
  stability::MarginOptions options;
  options.compute_parametric = false;  // as --no-parametric
  options.compute_robust_parametric = false;
  double nominal_sum = 0.0;
  const auto [lw, lc] = bench::Time(1, [&] {
    for (double f : fn) {
      options.natural_frequencies_hz = {f};
      nominal_sum += stability::ComputeMarginCurve(loop, model::SpecimenTerm::kStiffness, weight.weight, std::nullopt, "none", options)
                         .points.front()
                         .nominal.scale;
    }
  });
  const auto [cw, cc] = bench::Time(1, [&] {
    for (double f : fn) {
      cli::InProcessContext context;
      cli::RunInProcess({"margin", "--servo-preset", "experimental", "--fn", fmt::format("{}", f), "--no-parametric", "--json", "-"}, context);
    }
  });
  std::printf("{\"library_wall_s\": [%.17g], \"library_cpu_s\": [%.17g], \"command_wall_s\": [%.17g], \"command_cpu_s\": [%.17g], "
              "\"nominal_sum\": %.17g}\n",
              lw, lc, cw, cc, nominal_sum);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  const int n = argc > 2 ? std::atoi(argv[2]) : 0;
  if (mode == "curve" && n > 0) return Curve(n);
  if (mode == "sweep" && n > 0) return Sweep(n);
  std::fprintf(stderr, "usage: %s curve REPEATS | sweep POINTS (run by build/bench/bench_python)\n", argv[0]);
  return 2;
}
