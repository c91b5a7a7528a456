// Benchmark: a stiffness margin curve of 200 natural frequencies from 0.1 to 20 Hz
// with the nominal, the paper-weight robust and the exact parametric margin, on one core;
// beside it, the baseline of GNU Octave's control package (bisection on
// isstable(feedback(...)), bench/margin_baseline.m) on a subset of the points.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "stability/margin_curve.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;

namespace {
double Seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}
}  // namespace

int main() {
  const auto servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("paper", box);
  stability::Eq1MarginCurveOptions opt;
  opt.natural_frequencies_hz.clear();
  for (int i = 0; i < 200; ++i) opt.natural_frequencies_hz.push_back(0.1 + (20.0 - 0.1) * i / 199.0);

  std::vector<double> full, nominal_only;
  stability::Eq1MarginCurve last;
  for (int rep = 0; rep < 5; ++rep) {
    auto t0 = std::chrono::steady_clock::now();
    last = stability::ComputeEq1MarginCurve(servo, model::SpecimenTerm::kStiffness, box, weight, std::nullopt, "none", opt);
    full.push_back(Seconds(t0));
    auto opt_nominal = opt;
    opt_nominal.compute_robust = false;
    opt_nominal.compute_parametric = false;
    t0 = std::chrono::steady_clock::now();
    stability::ComputeEq1MarginCurve(servo, model::SpecimenTerm::kStiffness, box, weight, std::nullopt, "none", opt_nominal);
    nominal_only.push_back(Seconds(t0));
  }
  std::sort(full.begin(), full.end());
  std::sort(nominal_only.begin(), nominal_only.end());
  fmt::print("rths: 200-point stiffness curve (nominal + robust(paper) + parametric_exact), one core: median {:.3f} s (min {:.3f} s)\n",
             full[2], full[0]);
  fmt::print("rths: nominal margins only: median {:.4f} s for 200 points = {:.1f} us per point\n", nominal_only[2],
             1e6 * nominal_only[2] / 200);

  // Baseline: Octave on 10 of the points.
  std::string fns;
  for (int i = 0; i < 200; i += 20) fns += (fns.empty() ? "" : ",") + fmt::format("{:.6f}", opt.natural_frequencies_hz[i]);
  const std::string script = std::string(RTHS_SOURCE_DIR) + "/bench/margin_baseline.m";
  const std::string cmd = "RTHS_FN=" + fns + " octave-cli --no-gui -q " + script + " 2>/dev/null";
  FILE* pipe = popen(cmd.c_str(), "r");
  double octave_per_fn = -1.0;
  int agree = 0, compared = 0;
  if (pipe) {
    char line[256];
    while (fgets(line, sizeof line, pipe)) {
      double fn = 0, m = 0;
      if (std::sscanf(line, "seconds_per_fn %lf", &octave_per_fn) == 1) continue;
      if (std::sscanf(line, "%lf %lf", &fn, &m) == 2) {
        for (const auto& p : last.points)
          if (std::abs(p.fn_hz - fn) < 1e-5) {
            ++compared;
            agree += std::abs(p.nominal.ratio - m) < 1e-6;
          }
      }
    }
    pclose(pipe);
  }
  if (octave_per_fn <= 0) {
    fmt::print("baseline: octave-cli with the control package is not available (RTHS_WITH_OCTAVE=1 scripts/install-deps installs it)\n");
    return 0;
  }
  fmt::print("baseline (Octave control, bisection on isstable(feedback)): {:.3f} s per point, nominal only; "
             "200 points would take {:.0f} s\n", octave_per_fn, 200 * octave_per_fn);
  fmt::print("nominal margins agreeing with Octave to 1e-6: {} of {}\n", agree, compared);
  fmt::print("ratio, nominal margin per point: Octave / rths = {:.0f}x\n", octave_per_fn / (nominal_only[2] / 200));
  fmt::print("ratio, Octave nominal-only curve / rths full curve (nominal+robust+parametric): {:.0f}x\n",
             200 * octave_per_fn / full[2]);
  return 0;
}
