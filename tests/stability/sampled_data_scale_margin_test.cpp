#include <catch2/catch.hpp>

#include <cmath>
#include <optional>
#include <string>

#include <fmt/format.h>

#include "lti/stability_tests.hpp"
#include "model/interface_receptance.hpp"
#include "model/loop_file.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/scale_margins.hpp"
#include "stability/sampled_data_scale_margin.hpp"
#include "support/eq1_sampled_data.hpp"

using namespace rths;
using model::IntegrationScheme;
using model::SpecimenTerm;

namespace {

constexpr double kDt = 0.5e-3;

// IC of Eq. 18 and PLC of Eq. 20 at 2000 Hz, typed in (the compensation module sits above this one).
lti::TransferFunction Ic() { return lti::TransferFunction(lti::Polynomial{-24.0, 25.0}, lti::Polynomial{0.0, 1.0}, kDt); }
lti::TransferFunction Plc() { return lti::TransferFunction(lti::Polynomial{1.0, -142.0, 147.0}, lti::Polynomial{1.0, 2.0, 3.0}, kDt); }

stability::LoopSampledDataOptions Options(double rate_hz, int d = 0, const std::string& force = "reconstructed",
                                          IntegrationScheme scheme = IntegrationScheme::kCentralDifference) {
  stability::LoopSampledDataOptions o;
  o.sample_rate_hz = rate_hz;
  o.scheme = scheme;
  o.conventions.computation_delay_steps = d;
  o.conventions.specimen_force = force;
  return o;
}

stability::SampledDataScaleOptions Scale(double scale_max, int exact_shift_max = 12) {
  stability::SampledDataScaleOptions o;
  o.scale_max = scale_max;
  o.exact_shift_max = exact_shift_max;
  return o;
}

// The largest scale in [0, scale_max] with every root of a + lambda b inside the unit circle, by
// a scan and bisection on the companion-matrix roots (a different algorithm from the w-plane
// crossing).
// The roots are those of the w image (z = (1 + w)/(1 - w)), whose clustered roots keep their accuracy.
double SchurBisection(const stability::DelayedSampledDataLoop& d, double scale_max, int scan = 4000) {
  const auto& l = d.full;
  auto stable = [&](double s) { return lti::SpectralAbscissa(l.a_w + l.b_w * s) < 0.0; };
  if (!stable(0.0)) return 0.0;
  double lo = 0.0, hi = -1.0;
  for (int i = 1; i <= scan; ++i) {
    const double s = scale_max * i / scan;
    if (!stable(s)) {
      hi = s;
      break;
    }
    lo = s;
  }
  if (hi < 0.0) return scale_max;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (stable(mid) ? lo : hi) = mid;
  }
  return lo;
}

// The public benchmark's 3-storey building (case 1) with its 5th-order plant (studies/loops),
// with a transport delay of 0.004 s.
model::LoopDescription Benchmark() {
  model::LoopDescription loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml");
  loop.actuator.delay_s = 0.004;
  return loop;
}

}  // namespace

TEST_CASE("The defaults (d = 0, reconstructed) reproduce the Eq. 1 sampled-data margins") {
  // Same loop, same w-plane construction; only the ZOH's realisation differs (rounding).
  constexpr double kSameLoop = 1e-9;
  for (const char* preset : {"tang2018", "experimental"}) {
    const auto servo = model::ServoModel::Preset(preset);
    for (auto scheme : {IntegrationScheme::kCentralDifference, IntegrationScheme::kNewmarkAverageAcceleration}) {
      for (auto term : model::AllSpecimenTerms()) {
        for (const std::optional<lti::TransferFunction>& c : {std::optional<lti::TransferFunction>(), std::optional(Ic()), std::optional(Plc())}) {
          for (double fn : {0.5, 2.0, 5.0, 12.0, 20.0}) {
            const model::Structure st{fn, 0.02};
            stability::SampledDataOptions old;
            old.scheme = scheme;
            const auto reference = stability::ComputeSampledDataMargin(st, term, servo, c, old);
            const auto loop = stability::BuildSdofSampledDataLoop(servo.TransferFunction(), 0.0, st, term, c, Options(2000.0, 0, "reconstructed", scheme));
            const auto m = stability::ComputeSampledDataScaleMargin(loop, Scale(1.0));
            INFO(preset << " " << model::to_string(scheme) << " " << model::to_string(term) << " fn " << fn << (c ? " compensated" : ""));
            CHECK_THAT(m.ratio, Catch::Matchers::WithinAbs(reference.ratio, kSameLoop));
            CHECK(m.limited == reference.limited);
            CHECK(m.status == reference.status);
            if (reference.limited) CHECK_THAT(m.crossing_frequency_hz, Catch::Matchers::WithinRel(reference.crossing_frequency_hz, kSameLoop));
          }
        }
      }
    }
  }
}

TEST_CASE("One step of computation delay is one more sample of loop delay: d = 1 equals tau = T") {
  // The loop gain gets z^-1 either way; the characteristic polynomials agree up to rounding.
  constexpr double kSameLoop = 1e-9;
  const auto servo = model::ServoModel::Preset("tang2018");
  for (auto term : model::AllSpecimenTerms())
    for (double fn : {1.0, 5.0, 15.0}) {
      const model::Structure st{fn, 0.02};
      const auto a = stability::ComputeSampledDataScaleMargin(
          stability::BuildSdofSampledDataLoop(servo.TransferFunction(), 0.0, st, term, std::nullopt, Options(2000.0, 1)), Scale(1.0));
      const auto b = stability::ComputeSampledDataScaleMargin(
          stability::BuildSdofSampledDataLoop(servo.TransferFunction(), kDt, st, term, std::nullopt, Options(2000.0, 0)), Scale(1.0));
      INFO(model::to_string(term) << " fn " << fn);
      CHECK_THAT(a.ratio, Catch::Matchers::WithinAbs(b.ratio, kSameLoop));
    }
}

TEST_CASE("A stiffness specimen has the same force measured or reconstructed") {
  // Z_e = p wn^2 is memoryless: the ZOH of G k e^{-s tau} is k times the ZOH of G e^{-s tau}.
  constexpr double kSameLoop = 1e-9;
  const auto servo = model::ServoModel::Preset("experimental");
  for (double fn : {1.0, 5.0, 15.0})
    for (double tau : {0.0, 1.3e-3}) {
      const model::Structure st{fn, 0.02};
      const auto r = stability::ComputeSampledDataScaleMargin(
          stability::BuildSdofSampledDataLoop(servo.TransferFunction(), tau, st, SpecimenTerm::kStiffness, Plc(), Options(2000.0)), Scale(1.0));
      const auto m = stability::ComputeSampledDataScaleMargin(
          stability::BuildSdofSampledDataLoop(servo.TransferFunction(), tau, st, SpecimenTerm::kStiffness, Plc(), Options(2000.0, 0, "measured")), Scale(1.0));
      CHECK_THAT(m.ratio, Catch::Matchers::WithinAbs(r.ratio, kSameLoop));
    }
}

TEST_CASE("The sampled-data margin of a delayed SDOF loop equals bisection on the z roots, for both conventions and d") {
  // The crossing is exact; bisection stops at 2^-60 of a scan step.
  // The crossing is exact; the roots of a polynomial with a root cluster near w = -1 (the
  // delay's z^K) are accurate to about 1e-7 of the scale.
  constexpr double kBisection = 1e-6;
  const auto servo = model::ServoModel::Preset("tang2018");
  for (const char* force : {"reconstructed", "measured"})
    for (int d : {0, 2})
      for (auto term : model::AllSpecimenTerms()) {
        const model::Structure st{4.0, 0.02};
        const auto loop = stability::BuildSdofSampledDataLoop(servo.TransferFunction(), 1.7e-3, st, term, std::nullopt, Options(2000.0, d, force));
        const auto m = stability::ComputeSampledDataScaleMargin(loop, Scale(1.0));
        INFO(force << " d " << d << " " << model::to_string(term) << ": " << m.ratio);
        CHECK_THAT(m.ratio, Catch::Matchers::WithinAbs(SchurBisection(loop, 1.0), kBisection));
      }
}

TEST_CASE("The sampled-data margin tends to the continuous margin as T -> 0: delayed SDOF loop") {
  // The sampled loop differs from the continuous one by O(T) (one sample of computation, the
  // hold's T/2, the backward differences): the error must shrink about tenfold per tenfold rate.
  const auto servo = model::ServoModel::Preset("tang2018");
  const double tau = 2.3e-3;
  // The damping term is not limited on [0, 1] for this servo and delay.
  for (auto term : {SpecimenTerm::kStiffness, SpecimenTerm::kMass}) {
    const model::Structure st{3.0, 0.02};
    const auto c = stability::ComputeScaleMargin(stability::MakeSdofLoop(servo.TransferFunction(), tau, st, term, std::nullopt));
    REQUIRE(c.limited);
    double previous = INFINITY;
    for (double rate : {2e3, 2e4, 2e5}) {
      const auto m = stability::ComputeSampledDataScaleMargin(
          stability::BuildSdofSampledDataLoop(servo.TransferFunction(), tau, st, term, std::nullopt, Options(rate)), Scale(1.0));
      const double err = std::abs(m.ratio - c.scale) / c.scale;
      INFO(model::to_string(term) << " rate " << rate << ": sampled " << m.ratio << " continuous " << c.scale);
      WARN(model::to_string(term) << " rate " << rate << ": sampled " << m.ratio << " continuous " << c.scale << " relative error " << err);
      CHECK(err < 0.3 * previous);
      previous = err;
    }
    CHECK(previous < 2e-3);
  }
}

TEST_CASE("MDOF: the sampled-data specimen scale margin equals bisection on the z roots and tends to the continuous margin") {
  const auto loop = Benchmark();
  const lti::Polynomial ze = loop.ImpedanceAt();
  const auto g = loop.ActuatorAt();
  const auto cont = stability::ComputeMdofLoop(loop, std::nullopt, "none");
  REQUIRE(cont.specimen_scale.limited);
  constexpr double kBisection = 1e-6;
  for (const char* force : {"reconstructed", "measured"})
    for (int d : {0, 1}) {
      const auto l = stability::BuildMdofSampledDataLoop(g, loop.actuator.delay_s, *loop.mdof, ze, std::nullopt, Options(2000.0, d, force));
      const auto m = stability::ComputeSampledDataScaleMargin(l, Scale(10.0));
      INFO(force << " d " << d << ": " << m.ratio);
      CHECK_THAT(m.ratio, Catch::Matchers::WithinRel(SchurBisection(l, 10.0), kBisection));
    }
  double previous = INFINITY;
  for (double rate : {2e3, 2e4, 2e5}) {
    const auto l = stability::BuildMdofSampledDataLoop(g, loop.actuator.delay_s, *loop.mdof, ze, std::nullopt, Options(rate));
    const auto m = stability::ComputeSampledDataScaleMargin(l, Scale(10.0));
    const double err = std::abs(m.ratio - cont.specimen_scale.scale) / cont.specimen_scale.scale;
    WARN("MDOF rate " << rate << ": sampled " << m.ratio << " continuous " << cont.specimen_scale.scale << " relative error " << err);
    CHECK(err < 0.3 * previous);
    previous = err;
  }
  CHECK(previous < 2e-3);
}

TEST_CASE("The measured convention is refused where the actuator's relative degree is below the impedance's degree") {
  // G = 9.0414e6 (1.3e-3 s + 1) / cubic: relative degree 2; a mass specimen (degree 2) is
  // accepted (biproper force), a degree-3 product is not possible with an impedance of degree <= 2,
  // so use a relative-degree-1 actuator.
  const lti::TransferFunction g1(lti::Polynomial{9.0e6, 1.2e4, 30.0}, lti::Polynomial{9.0e6, 1.2e5, 450.0, 1.0});
  const model::Structure st{2.0, 0.02};
  CHECK_THROWS_AS(stability::BuildSdofSampledDataLoop(g1, 0.0, st, SpecimenTerm::kMass, std::nullopt, Options(2000.0, 0, "measured")),
                  std::invalid_argument);
  CHECK_NOTHROW(stability::BuildSdofSampledDataLoop(g1, 0.0, st, SpecimenTerm::kDamping, std::nullopt, Options(2000.0, 0, "measured")));
  CHECK_THROWS_AS(stability::BuildSdofSampledDataLoop(g1, 0.0, st, SpecimenTerm::kMass, std::nullopt, Options(2000.0, -1)),
                  std::invalid_argument);
}

TEST_CASE("The two conventions change the mass margin (the figures the README quotes)") {
  // Not a reference comparison: the README's table is printed from here, and the test pins that
  // the conventions are different loops for a mass specimen.
  const auto servo = model::ServoModel::Preset("tang2018");
  for (double fn : {1.0, 2.0, 5.0, 10.0, 20.0}) {
    const model::Structure st{fn, 0.02};
    auto margin = [&](int d, const char* force) {
      return stability::ComputeSampledDataScaleMargin(
                 stability::BuildSdofSampledDataLoop(servo.TransferFunction(), 0.0, st, SpecimenTerm::kMass, std::nullopt, Options(2000.0, d, force)), Scale(1.0))
          .ratio;
    };
    const double base = margin(0, "reconstructed"), measured = margin(0, "measured"), delayed = margin(1, "reconstructed");
    WARN(fmt::format("fn {:5.1f} Hz: reconstructed d=0 {:.4f}, measured d=0 {:.4f} ({:+.1f} %), reconstructed d=1 {:.4f} ({:+.1f} %)", fn, base,
                     measured, 100.0 * (measured / base - 1.0), delayed, 100.0 * (delayed / base - 1.0)));
    CHECK(std::abs(measured - base) > 1e-3 * base);
    CHECK(delayed < base);
  }
}

TEST_CASE("The unit-circle sweep equals the exact crossing where both apply") {
  // Both locate the same crossing; the sweep's bisection refines it to round-off.
  constexpr double kSameCrossing = 1e-8;
  const auto servo = model::ServoModel::Preset("tang2018");
  const auto benchmark = Benchmark();
  for (double tau : {0.0, 1.7e-3, 4.2e-3})
    for (const char* force : {"reconstructed", "measured"})
      for (int d : {0, 1}) {
        for (auto term : model::AllSpecimenTerms()) {
          const auto loop = stability::BuildSdofSampledDataLoop(servo.TransferFunction(), tau, {3.0, 0.02}, term, Plc(), Options(2000.0, d, force));
          const auto exact = stability::ComputeSampledDataScaleMargin(loop, Scale(1.0, 100));
          const auto sweep = stability::ComputeSampledDataScaleMargin(loop, Scale(1.0, 0));
          INFO("tau " << tau << " " << force << " d " << d << " " << model::to_string(term) << ": " << exact.ratio << " vs " << sweep.ratio);
          CHECK_THAT(sweep.ratio, Catch::Matchers::WithinAbs(exact.ratio, kSameCrossing));
          CHECK(sweep.limited == exact.limited);
          if (exact.limited) CHECK_THAT(sweep.crossing_frequency_hz, Catch::Matchers::WithinRel(exact.crossing_frequency_hz, 1e-6));
        }
        const auto l = stability::BuildMdofSampledDataLoop(benchmark.ActuatorAt(), tau, *benchmark.mdof, benchmark.ImpedanceAt(), std::nullopt,
                                                           Options(2000.0, d, force));
        const auto exact = stability::ComputeSampledDataScaleMargin(l, Scale(10.0, 100));
        const auto sweep = stability::ComputeSampledDataScaleMargin(l, Scale(10.0, 0));
        INFO("MDOF tau " << tau << " " << force << " d " << d);
        CHECK_THAT(sweep.ratio, Catch::Matchers::WithinRel(exact.ratio, kSameCrossing));
      }
}

TEST_CASE("Schur's test of the sampled-data loop at one scale agrees with its margin on both sides, expanded and factored") {
  // A scale 0.1 % below the margin is stable and 0.1 % above it is not: far wider than the margin's
  // own precision (1e-8, the case above), far narrower than any change of the loop.
  constexpr double kSide = 1e-3;
  const auto servo = model::ServoModel::Preset("tang2018");
  for (double tau : {0.0, 1.7e-3, 9.3e-3})
    for (auto term : model::AllSpecimenTerms()) {
      const auto loop = stability::BuildSdofSampledDataLoop(servo.TransferFunction(), tau, {3.0, 0.02}, term, Plc(), Options(2000.0));
      const auto margin = stability::ComputeSampledDataScaleMargin(loop, Scale(1.0));
      INFO("tau " << tau << " " << model::to_string(term) << ": margin " << margin.ratio << ", K = " << loop.shift);
      if (!margin.limited) continue;
      for (int exact_shift_max : {100, 0}) {
        const auto below = stability::TestSampledDataLoop(loop, margin.ratio * (1.0 - kSide), Scale(1.0, exact_shift_max));
        const auto above = stability::TestSampledDataLoop(loop, margin.ratio * (1.0 + kSide), Scale(1.0, exact_shift_max));
        CHECK(below.stable);
        CHECK_FALSE(above.stable);
        if (loop.shift <= exact_shift_max) {
          // The radius from the w image is that of the bisection's roots: inside below, outside above.
          CHECK(below.spectral_radius < 1.0);
          CHECK(above.spectral_radius > 1.0);
          CHECK(std::isnan(below.margin));
        } else {
          // Factored: decided by the margin searched up to the scale; above it, the crossing itself.
          CHECK(std::isnan(below.spectral_radius));
          CHECK_THAT(above.margin, Catch::Matchers::WithinRel(margin.ratio, 1e-6));
        }
      }
    }
}

TEST_CASE("MDOF: the numerical substructure can be built from another specimen than the physical one") {
  const auto loop = Benchmark();
  const lti::Polynomial ze = loop.ImpedanceAt();
  const auto g = loop.ActuatorAt();
  // Default: the physical specimen is the one taken out; passing it explicitly changes nothing.
  const auto a = stability::BuildMdofSampledDataLoop(g, loop.actuator.delay_s, *loop.mdof, ze, std::nullopt, Options(2000.0));
  const auto b = stability::BuildMdofSampledDataLoop(g, loop.actuator.delay_s, *loop.mdof, ze, std::nullopt, Options(2000.0), ze);
  CHECK(a.full.a_w.ascending() == b.full.a_w.ascending());
  CHECK(a.full.b_w.ascending() == b.full.b_w.ascending());
  // A stiffer physical specimen over the nominal substructure: the substructure's polynomial (A at
  // lambda = 0) is the nominal one, the loop term follows the physical specimen.
  lti::Polynomial stiffer = ze;
  stiffer = stiffer + lti::Polynomial{0.1 * ze[0]};
  const auto c = stability::BuildMdofSampledDataLoop(g, loop.actuator.delay_s, *loop.mdof, stiffer, std::nullopt, Options(2000.0), ze);
  const auto d = stability::BuildMdofSampledDataLoop(g, loop.actuator.delay_s, *loop.mdof, stiffer, std::nullopt, Options(2000.0));
  CHECK(c.full.a_w.ascending() == a.full.a_w.ascending());
  CHECK_FALSE(c.full.b_w.ascending() == a.full.b_w.ascending());
  CHECK_FALSE(d.full.a_w.ascending() == a.full.a_w.ascending());
}
