#include "compensation/compensator_settings.hpp"

#include <cmath>
#include <complex>
#include <stdexcept>

#include <catch2/catch.hpp>

using rths::compensation::CompensatorKind;
using rths::compensation::CompensatorOptionsFor;
using rths::compensation::CompensatorSettings;
using rths::compensation::DelaySource;
using rths::model::ServoModel;

namespace {

// The phase delay -angle G(jw)/w of Eq. 1's four-pole model, maximised over 0.1-30 Hz by a plain
// grid of 30,000 points: an independent route to the estimate (EstimateDelay refines a 300-point
// grid by golden section). One step at 2000 Hz is 0.5 ms; a grid of 1 mHz spacing locates the
// maximum of this smooth curve far closer than the half step that rounding could flip.
double BruteForceMaxPhaseDelayS(const ServoModel& s) {
  double best = 0.0;
  for (int i = 0; i <= 30000; ++i) {
    const double f = 0.1 + (30.0 - 0.1) * i / 30000.0;
    const double w = 2.0 * M_PI * f;
    const std::complex<double> jw(0.0, w);
    const std::complex<double> den = s.a3() * jw * jw * jw + s.a2() * jw * jw + s.a1() * jw + s.a0();
    // The phase of a0 / den, unwrapped: below 30 Hz the model's phase stays in (-pi, 0).
    const double phase = -std::arg(den);
    best = std::max(best, -phase / w);
  }
  return best;
}

}  // namespace

TEST_CASE("Without a given delay the compensator uses the estimated delay of this actuator, not 24 steps") {
  CompensatorSettings s;
  s.kind = CompensatorKind::kLae;
  SECTION("Eq. 22's actuator: 18 steps, the paper's value of Section 5.1") {
    const auto servo = ServoModel::Preset("experimental");
    const auto c = CompensatorOptionsFor(servo, s);
    CHECK(c.source == DelaySource::kEstimated);
    CHECK(c.options.DelaySteps() == static_cast<int>(std::lround(BruteForceMaxPhaseDelayS(servo) * 2000.0)));
    CHECK(c.options.DelaySteps() == 18);
    CHECK(c.Describe() == "LAE, 18 steps = 9 ms, estimated");
  }
  SECTION("Eq. 12's actuator: 24 steps, the delay of Section 4.1") {
    const auto c = CompensatorOptionsFor(ServoModel::Preset("tang2018"), s);
    CHECK(c.options.DelaySteps() == 24);
  }
  SECTION("a slower actuator gets its own, longer delay") {
    const auto base = ServoModel::Preset("tang2018");
    // a0 and a1 halved: the same shape, slower; the low-frequency delay a1/a0 is unchanged but
    // the largest phase delay over the band grows.
    const ServoModel slow(base.a3(), base.a2(), base.a1() * 0.6, base.a0() * 0.5, "slow");
    const auto c = CompensatorOptionsFor(slow, s);
    const int expected = static_cast<int>(std::lround(BruteForceMaxPhaseDelayS(slow) * 2000.0));
    CHECK(c.options.DelaySteps() == expected);
    CHECK(c.options.DelaySteps() != 24);
  }
}

TEST_CASE("A given delay is used as given and the estimate is asked only for auto") {
  const auto servo = ServoModel::Preset("tang2018");
  CompensatorSettings s;
  s.kind = CompensatorKind::kIc;
  s.delay_steps = 25;
  auto c = CompensatorOptionsFor(servo, s);
  CHECK(c.source == DelaySource::kSteps);
  CHECK_FALSE(c.estimate.has_value());
  CHECK(c.Describe() == "IC, 25 steps = 12.5 ms, given");
  s.delay_steps.reset();
  s.delay_s = 0.009;
  c = CompensatorOptionsFor(servo, s);
  CHECK(c.options.DelaySteps() == 18);
  s.delay_s.reset();
  s.kind = CompensatorKind::kLae;
  s.estimate_exact = true;
  c = CompensatorOptionsFor(servo, s);
  CHECK(c.source == DelaySource::kEstimatedExact);
  REQUIRE(c.estimate.has_value());
  // LAE takes tau unrounded (23.7 steps for Eq. 12, the tau behind Eq. 17).
  constexpr double kSameDouble = 1e-15;  // copied, not recomputed
  CHECK_THAT(c.options.DelayS(), Catch::WithinAbs(c.estimate->delay_s, kSameDouble));
  CHECK(c.Describe().rfind("LAE, tau = 11.8", 0) == 0);
}

TEST_CASE("A delay given two ways or out of range is refused naming it") {
  const auto servo = ServoModel::Preset("tang2018");
  CompensatorSettings s;
  s.kind = CompensatorKind::kLae;
  s.delay_steps = 10;
  s.delay_s = 0.01;
  CHECK_THROWS_AS(CompensatorOptionsFor(servo, s), std::invalid_argument);
  s.delay_s.reset();
  s.delay_steps = 0;
  CHECK_THROWS_WITH(CompensatorOptionsFor(servo, s), Catch::Contains("0 steps"));
  s.delay_steps.reset();
  s.sample_rate_hz = 0.0;
  CHECK_THROWS_WITH(CompensatorOptionsFor(servo, s), Catch::Contains("sample rate"));
}

TEST_CASE("No compensator and a custom C(z) choose no delay") {
  CompensatorSettings s;
  const auto c = CompensatorOptionsFor(ServoModel::Preset("tang2018"), s);
  CHECK(c.source == DelaySource::kNone);
  CHECK(c.Describe() == "none");
}
