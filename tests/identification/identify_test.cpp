#include "identification/identify.hpp"

#include <cmath>

#include <catch2/catch.hpp>

#include "identification/virtual_lab.hpp"

using namespace rths;
using namespace rths::identification;

TEST_CASE("The Pade approximant of a delay matches e^{-jw tau} in the band where margins are decided") {
  const double tau = 0.005;
  const auto tf = PadeDelay(tau, AutomaticPadeOrder(tau));
  // Phase error below 1e-3 rad up to 50 Hz (kPadeBandHz of identify.cpp) for the automatic order.
  constexpr double kPhaseTolerance = 1e-3;
  for (double f : {1.0, 5.0, 20.0, 50.0}) {
    const double w = 2 * 3.14159265358979323846 * f;
    const auto h = tf.FrequencyResponse(w);
    CHECK_THAT(std::abs(h), Catch::Matchers::WithinAbs(1.0, 1e-12));
    CHECK(std::abs(std::arg(h * std::polar(1.0, w * tau))) < kPhaseTolerance);
  }
}

TEST_CASE("Identify on a clean record keeps the four-pole model and its margins") {
  VirtualLabOptions lab;
  lab.duration_s = 60.0;
  const auto servo = model::ServoModel::Preset("experimental");
  const auto s = Identify(GenerateVirtualLabRecord(servo, {}, lab));
  CHECK(s.diagnosis.Name() == "none");
  CHECK(s.margins_after.nominal.ratio == s.margins_before.nominal.ratio);
  // The fitted model's margin is the true servo's: 0.148 at 5 Hz (stiffness), within the fit's
  // precision on 60 s (the response is matched to ~1e-3, which moves the margin by < 0.005).
  constexpr double kMarginTolerance = 0.005;
  CHECK_THAT(s.margins_before.nominal.ratio,
             Catch::Matchers::WithinAbs(ComputeLoopMargins(servo, std::vector<model::ActuatorEffect>{}, LoopScenario{}).nominal.ratio, kMarginTolerance));
  CHECK(s.frf_before.rms_deg < 2.0 * s.frf_before.noise_floor_deg);
}

TEST_CASE("Identify refuses a record shorter than two FFT segments") {
  VirtualLabOptions lab;
  lab.duration_s = 0.2;
  const auto d = GenerateVirtualLabRecord(model::ServoModel::Preset("tang2018"), {}, lab);
  CHECK_THROWS_WITH(Identify(d), Catch::Contains("shorter than two FFT segments"));
}
