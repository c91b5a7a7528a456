#include "simulation/loop_virtual_rths.hpp"

#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "model/loop_file.hpp"
#include "simulation/virtual_rths.hpp"
#include "stability/loop_sampled_data.hpp"

using namespace rths;
using namespace rths::simulation;

namespace {

constexpr double kRate = 2000.0;

GroundMotion Burst(double f_hz) { return ZeroPadded(HarmonicGroundMotion(1.0, f_hz, 2.0 / f_hz, kRate), 30.0); }

LoopVirtualRthsOptions Options(int d, const std::string& force) {
  LoopVirtualRthsOptions o;
  o.sample_rate_hz = kRate;
  o.conventions.computation_delay_steps = d;
  o.conventions.specimen_force = force;
  o.keep_histories = false;
  return o;
}

stability::LoopSampledDataOptions MarginOptions(int d, const std::string& force) {
  stability::LoopSampledDataOptions o;
  o.sample_rate_hz = kRate;
  o.conventions.computation_delay_steps = d;
  o.conventions.specimen_force = force;
  return o;
}

stability::SampledDataScaleOptions Scale(double scale_max) {
  stability::SampledDataScaleOptions o;
  o.scale_max = scale_max;
  return o;
}

// The public benchmark's 3-storey building (case 1) with its 5th-order plant (studies/loops),
// with a transport delay of 0.0043 s.
model::LoopDescription Benchmark() {
  model::LoopDescription loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml");
  loop.actuator.delay_s = 0.0043;
  return loop;
}

}  // namespace

TEST_CASE("The virtual RTHS of an Eq. 1 loop with the default conventions runs the existing virtual RTHS") {
  // Same discrete loop; the actuator runs as a state recursion here and as the difference
  // equation of z G_zoh there: they agree to round-off relative to the response's peak.
  constexpr double kRoundOff = 1e-9;
  const auto servo = model::ServoModel::Preset("tang2018");
  const GroundMotion g = Burst(5.0);
  for (auto term : model::AllSpecimenTerms()) {
    VirtualRthsOptions o;
    o.structure = {5.0, 0.02};
    o.term = term;
    o.ratio = 0.1;  // stable for every term at 5 Hz: both runs complete
    o.sample_rate_hz = kRate;
    o.compensator.sample_rate_hz = kRate;
    const VirtualRths reference(servo, g, o);
    const auto a = reference.Run();
    LoopVirtualRthsOptions lo = Options(0, "reconstructed");
    lo.keep_histories = true;
    const LoopVirtualRths general(servo.TransferFunction(), 0.0, o.structure, term, std::nullopt, g, lo);
    const auto b = general.Run(0.1);
    REQUIRE(a.stable);
    REQUIRE(a.histories.desired_displacement.size() == b.histories.desired_displacement.size());
    for (std::size_t k = 0; k < b.steps; k += 97)
      CHECK_THAT(b.histories.desired_displacement[k], Catch::Matchers::WithinAbs(a.histories.desired_displacement[k], kRoundOff * a.peak_desired));
    // The figures the command line reports, through the one result type (AsLoopSummary). An NRMSE
    // divides histories equal to kRoundOff of the peak by an RMS some ten times below the peak.
    constexpr double kNrmseRoundOff = 100.0 * kRoundOff;
    const LoopVirtualRthsSummary c = AsLoopSummary(a);
    CHECK(c.steps == b.steps);
    CHECK(c.steps_requested == b.steps_requested);
    CHECK(c.conventions == b.conventions);
    CHECK(c.peak_reference == b.peak_reference);  // the same ode5 solution of the same structure
    REQUIRE(b.histories.reference_displacement.size() == b.steps);
    CHECK(c.histories.reference_displacement == b.histories.reference_displacement);
    CHECK_THAT(b.reference_nrmse, Catch::Matchers::WithinAbs(c.reference_nrmse, kNrmseRoundOff));
    CHECK_THAT(b.tracking_peak_error, Catch::Matchers::WithinAbs(c.tracking_peak_error, kRoundOff * a.peak_desired));
    CHECK_THAT(b.tracking_nrmse, Catch::Matchers::WithinAbs(c.tracking_nrmse, kNrmseRoundOff));
  }
}

TEST_CASE("Virtual RTHS of a delayed SDOF loop: stable at 0.95x and unstable at 1.05x the sampled-data margin") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const double tau = 2.3e-3;  // 4.6 samples: whole and fractional
  for (auto term : {model::SpecimenTerm::kStiffness, model::SpecimenTerm::kMass})
    for (const char* force : {"reconstructed", "measured"})
      for (int d : {0, 1}) {
        const model::Structure st{3.0, 0.02};
        const auto m = stability::ComputeSampledDataScaleMargin(
            stability::BuildSdofSampledDataLoop(servo.TransferFunction(), tau, st, term, std::nullopt, MarginOptions(d, force)), Scale(1.0));
        REQUIRE(m.limited);
        const LoopVirtualRths rths(servo.TransferFunction(), tau, st, term, std::nullopt, Burst(3.0), Options(d, force));
        INFO(model::to_string(term) << " " << force << " d " << d << ": margin " << m.ratio);
        const auto below = rths.Run(0.95 * m.ratio), above = rths.Run(std::min(1.05 * m.ratio, 0.999));
        INFO(below.BriefReport() << " / " << above.BriefReport());
        CHECK(below.stable);
        CHECK_FALSE(above.stable);
      }
}

TEST_CASE("Virtual RTHS of an MDOF loop: stable at 0.95x and unstable at 1.05x the sampled-data specimen scale margin") {
  const auto loop = Benchmark();
  for (const char* force : {"reconstructed", "measured"})
    for (int d : {0, 2}) {
      const auto m = stability::ComputeSampledDataScaleMargin(
          stability::BuildMdofSampledDataLoop(loop.ActuatorAt(), loop.actuator.delay_s, *loop.mdof, loop.ImpedanceAt(), std::nullopt,
                                              MarginOptions(d, force)),
          Scale(10.0));
      REQUIRE(m.limited);
      const LoopVirtualRths rths(loop.ActuatorAt(), loop.actuator.delay_s, *loop.mdof, loop.ImpedanceAt(), std::nullopt, Burst(2.0),
                                 Options(d, force));
      INFO(force << " d " << d << ": margin " << m.ratio << " at " << m.crossing_frequency_hz << " Hz");
      const auto below = rths.Run(0.95 * m.ratio), above = rths.Run(1.05 * m.ratio);
      INFO(below.BriefReport() << " / " << above.BriefReport());
      CHECK(below.stable);
      CHECK_FALSE(above.stable);
    }
}

TEST_CASE("The loop virtual RTHS refuses an excitation at another rate and a measured force it cannot sample") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const GroundMotion slow = HarmonicGroundMotion(1.0, 1.0, 1.0, 1000.0);
  CHECK_THROWS_AS(LoopVirtualRths(servo.TransferFunction(), 0.0, {2.0, 0.02}, model::SpecimenTerm::kMass, std::nullopt, slow,
                                  Options(0, "reconstructed")),
                  std::invalid_argument);
  const lti::TransferFunction g1(lti::Polynomial{9.0e6, 1.2e4, 30.0}, lti::Polynomial{9.0e6, 1.2e5, 450.0, 1.0});
  CHECK_THROWS_AS(LoopVirtualRths(g1, 0.0, {2.0, 0.02}, model::SpecimenTerm::kMass, std::nullopt, Burst(2.0), Options(0, "measured")),
                  std::invalid_argument);
}
