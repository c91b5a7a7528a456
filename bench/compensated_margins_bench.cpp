// The speed target: the four Fig. 10 curves (none, LAE, IC, PLC), 200 natural frequencies,
// nominal + robust margin with the vertex-envelope weight, under 2 s on one core. Also times the
// symbolic construction of the compensators and the exact sampled-data margins of the same curves.
// Baseline in the same run: the uncompensated curve (the engine without a compensator). Times are
// wall and process CPU: on a shared, loaded machine the CPU time is the fairer figure.

#include <chrono>
#include <cstdio>
#include <ctime>
#include <optional>
#include <vector>

#include <omp.h>

#include "compensation/compensator.hpp"
#include "stability/margin_curve.hpp"
#include "stability/sampled_data_scale_margin.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;

namespace {
double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
// CPU time of this process [s]: on a shared, loaded machine the wall time overstates the cost.
double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }
}  // namespace

int main() {
  omp_set_num_threads(1);  // the target is for one core
  const auto servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("envelope", box);
  stability::Eq1MarginCurveOptions options;
  options.natural_frequencies_hz.clear();
  for (int i = 0; i < 200; ++i) options.natural_frequencies_hz.push_back(0.1 + (20.0 - 0.1) * i / 199.0);
  options.compute_parametric = false;

  auto t0 = std::chrono::steady_clock::now();
  std::vector<compensation::Compensator> compensators;
  for (auto kind : compensation::AllCompensatorKinds()) {
    compensation::CompensatorOptions o;
    o.kind = kind;
    compensators.push_back(compensation::MakeCompensator(o));
  }
  const double build_s = Seconds(t0);

  double total_s = 0.0, baseline_s = 0.0;
  t0 = std::chrono::steady_clock::now();
  const double cpu0 = CpuSeconds();
  double baseline_cpu_s = 0.0;
  for (const auto& c : compensators) {
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = CpuSeconds();
    const bool none = c.kind() == compensation::CompensatorKind::kNone;
    const auto curve = stability::ComputeEq1MarginCurve(servo, model::SpecimenTerm::kStiffness, box, weight,
                                                        none ? std::nullopt : std::optional<lti::TransferFunction>(c.continuous()),
                                                        compensation::to_string(c.kind()), options);
    const double s = Seconds(t1), cpu = CpuSeconds() - c1;
    if (none) {
      baseline_s = s;
      baseline_cpu_s = cpu;
    }
    double lo = 1.0, hi = 0.0;
    for (const auto& p : curve.points) {
      lo = std::min(lo, p.robust->ratio);
      hi = std::max(hi, p.nominal.ratio);
    }
    std::printf("curve %-4s: 200 points nominal + robust(envelope) in %.3f s wall, %.3f s CPU (robust min %.4f, nominal max %.4f)\n",
                compensation::to_string(c.kind()).c_str(), s, cpu, lo, hi);
  }
  total_s = Seconds(t0);
  const double total_cpu_s = CpuSeconds() - cpu0;

  t0 = std::chrono::steady_clock::now();
  int flagged = 0;
  for (const auto& c : compensators) {
    const bool none = c.kind() == compensation::CompensatorKind::kNone;
    for (double fn : options.natural_frequencies_hz) {
      const model::Structure st{fn, 0.02};
      const auto m = stability::ComputeSampledDataScaleMargin(stability::BuildSdofSampledDataLoop(
          servo.TransferFunction(), 0.0, st, model::SpecimenTerm::kStiffness,
          none ? std::nullopt : std::optional<lti::TransferFunction>(c.discrete())));
      const auto tustin = stability::ComputeNominalMargin(
          model::RthsLoop(st, model::SpecimenTerm::kStiffness, servo, none ? std::nullopt : std::optional<lti::TransferFunction>(c.continuous()))
              .Affine());
      if (stability::RelativeDisagreement(m.ratio, tustin.ratio) > stability::kSampledDataDisagreementFlag) ++flagged;
    }
  }
  const double sampled_s = Seconds(t0);


  std::printf("building the four compensators symbolically (GiNaC, Tustin, agreement limits): %.3f s\n", build_s);
  std::printf("four Fig. 10 curves, one core: %.3f s wall, %.3f s CPU (target < 2 s CPU: %s); baseline uncompensated curve alone: "
              "%.3f s wall, %.3f s CPU\n",
              total_s, total_cpu_s, total_cpu_s < 2.0 ? "met" : "MISSED", baseline_s, baseline_cpu_s);
  std::printf("sampled-data + Tustin nominal margins, 4 x 200 points: %.3f s; %d of 800 disagree by more than 5 %%\n", sampled_s,
              flagged);
  return 0;
}
