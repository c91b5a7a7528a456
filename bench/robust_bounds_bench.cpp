// Speed targets of the certified robust bounds (robust_bounds.hpp):
//  - the benchmark loop (3 DOF building, 5th-order actuator, 4 normal parameters at +/-1.6 sigma):
//    lower and upper bounds of specimen_scale_margin within 1 % in < 2 s;
//  - a 200-point SDOF curve of certified bounds over the 4-coefficient box of Eq. 13 in < 5 s.
// Baselines in the same run: the 16-corner bound of the benchmark loop and today's Edge-Theorem
// curve (ComputeParametricMargin) over the same 200 natural frequencies; and the true envelope of
// the benchmark actuator over its box against the corners' envelope at the same 200 frequencies.
// Times are wall and process CPU on one core (CPU is the fairer figure on a shared machine).

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <ctime>
#include <vector>
#include <string>

#include "model/interface_receptance.hpp"
#include "model/loop_file.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/margin_curve.hpp"
#include "stability/robust_bounds.hpp"
#include "bench_timing.hpp"

using namespace rths;

using bench::CpuSeconds;
using bench::Time;

int main() {
  const model::LoopDescription loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml");
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  stability::ScaleMarginOptions scale;
  scale.scale_max = 1000.0;
  stability::RobustBoundSummary r;
  const auto [wall, cpu] = Time(3, [&] { r = stability::ComputeRobustScaleBound(stability::MakeMdofFamily(loop, h, std::nullopt), scale); });
  std::printf("benchmark loop, specimen_scale_margin over the 4-parameter box: lower %.5f upper %.5f (gap %.2f %%, %s, %d boxes): "
              "%.3f s wall, %.3f s CPU\n",
              r.lower_bound, r.upper_bound, 100.0 * r.relative_gap, stability::to_string(r.status).c_str(), r.boxes, wall, cpu);
  stability::MarginOptions corners;
  corners.compute_robust_parametric = false;
  stability::MdofLoopSummary v;
  const auto [vwall, vcpu] = Time(3, [&] { v = stability::ComputeMdofLoop(loop, std::nullopt, "none", corners); });
  std::printf("  baseline: 16-corner bound %.5f (an upper bound only) with the nominal margins: %.3f s wall, %.3f s CPU\n",
              v.vertex_bound->scale, vwall, vcpu);

  const model::ServoModel servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  std::vector<double> fn;
  for (int i = 0; i < 200; ++i) fn.push_back(0.1 + (20.0 - 0.1) * i / 199.0);
  stability::Eq1MarginCurveOptions edge;
  edge.natural_frequencies_hz = fn;
  edge.compute_robust = false;
  stability::Eq1MarginCurveOptions certified = edge;
  certified.compute_parametric = false;
  certified.compute_robust_parametric = true;
  const uncertainty::Weight weight("none", [](double) { return 0.0; });  // robust margin not computed
  stability::Eq1MarginCurve a, b;
  const auto [ewall, ecpu] = Time(1, [&] { a = stability::ComputeEq1MarginCurve(servo, model::SpecimenTerm::kStiffness, box, weight, std::nullopt, "none", edge); });
  const auto [cwall, ccpu] = Time(1, [&] { b = stability::ComputeEq1MarginCurve(servo, model::SpecimenTerm::kStiffness, box, weight, std::nullopt, "none", certified); });
  double worst_gap = 0.0, worst_diff = 0.0;
  int converged = 0;
  for (std::size_t i = 0; i < fn.size(); ++i) {
    const auto& rb = *b.points[i].robust_parametric;
    worst_gap = std::max(worst_gap, rb.relative_gap);
    worst_diff = std::max(worst_diff, a.points[i].parametric->ratio - rb.lower_bound);
    converged += rb.status == stability::RobustBoundStatus::kConverged;
  }
  std::printf("SDOF stiffness curve, 200 points, Eq. 13 box +/-10 %% (Tang 2018): certified bounds %.3f s wall, %.3f s CPU "
              "(%d/200 within 1 %%, largest gap %.2f %%, Edge margin - lower at most %.2e)\n",
              cwall, ccpu, converged, 100.0 * worst_gap, worst_diff);
  std::printf("  baseline: Edge-Theorem curve (5 samples per edge, not a bound from below): %.3f s wall, %.3f s CPU\n", ewall, ecpu);

  // The true envelope of the benchmark actuator over its named box (+/-1.6 sigma, 4 parameters)
  // at 200 frequencies, against the corners' envelope (16 plants, not a bound) at the same ones.
  const std::vector<double> grid = [] {
    std::vector<double> g;
    for (int i = 0; i < 200; ++i) g.push_back(6.283185307179586 * std::pow(10.0, -2.0 + 5.0 * i / 199.0));
    return g;
  }();
  const auto envelope = stability::ActuatorBoxEnvelope::Build(stability::ActuatorFamily(loop));
  int within = 0, boxes = 0;
  double true_max = 0.0;
  const auto [bwall, bcpu] = Time(1, [&] {
    for (double w : grid) {
      const auto p = envelope->At(w);
      true_max = std::max(true_max, p.upper);
      within += p.status == uncertainty::BoxEnvelopeStatus::kCertified;
      boxes += p.boxes;
    }
  });
  const uncertainty::Weight corners_weight = stability::MakeLoopWeight("envelope", loop);
  double corners_max = 0.0;
  const auto [vw, vc] = Time(1, [&] {
    for (double w : grid) corners_max = std::max(corners_max, corners_weight.Magnitude(w));
  });
  std::printf("true envelope of the benchmark actuator over its 4-parameter box, 200 frequencies 0.01 Hz-1 kHz: %.3f s wall, %.3f s CPU "
              "(%d/200 within 1 %%, %d sub-boxes; largest r %.5f)\n",
              bwall, bcpu, within, boxes, true_max);
  std::printf("  baseline: the 16 corners' envelope at the same frequencies: %.4f s wall, %.4f s CPU (largest r %.5f)\n", vw, vc, corners_max);
  return 0;
}
