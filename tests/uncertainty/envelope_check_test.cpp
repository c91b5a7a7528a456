#include "uncertainty/envelope_check.hpp"

#include <algorithm>
#include <stdexcept>

#include <catch2/catch.hpp>

using namespace rths;

namespace {
constexpr double kTwoPi = 6.283185307179586;
/// Recomputing one perturbation with the same formula in a different order: rounding only.
constexpr double kRecomputeRelTol = 1e-12;
}  // namespace

TEST_CASE("Within the paper's +/-10 % box of Eq. 12 no interior sample exceeds the vertex envelope") {
  const model::ParameterBox box(model::ServoModel::Preset("tang2018"), 0.10);
  uncertainty::InteriorCheckOptions o;
  o.samples = 2000;
  const auto s = uncertainty::CheckEnvelopeInterior(box, o);
  INFO(s.FullReport());
  CHECK(s.samples == 2000);
  CHECK(s.seed == o.seed);
  CHECK(s.frequencies == 121);  // 6 decades at 20 per decade, both ends
  CHECK(s.vertices_suffice());
}

TEST_CASE("In a +/-30 % box interior plants exceed the vertex envelope, and each reported excess is genuine") {
  // |G/G0 - 1| is not convex in the coefficients; in a wide box the worst plant near the servo
  // resonance is interior. The check must find that and report it reproducibly.
  const model::ParameterBox box(model::ServoModel::Preset("tang2018"), 0.30);
  uncertainty::InteriorCheckOptions o;
  o.samples = 2000;
  const auto s = uncertainty::CheckEnvelopeInterior(box, o);
  INFO(s.FullReport());
  REQUIRE_FALSE(s.vertices_suffice());
  double largest = 0.0;
  for (const auto& e : s.exceedances) {
    const double w = kTwoPi * e.frequency_hz;
    CHECK(e.interior > e.envelope);
    CHECK_THAT(e.envelope, Catch::Matchers::WithinRel(uncertainty::VertexEnvelope(box, w).value, kRecomputeRelTol));
    const double again = uncertainty::NormalizedPerturbation(box.nominal(), model::ServoModel::FromArray(e.plant), w);
    CHECK_THAT(again, Catch::Matchers::WithinRel(e.interior, kRecomputeRelTol));
    for (int k = 0; k < 4; ++k) {
      CHECK(e.plant[k] >= box.Lower(k));
      CHECK(e.plant[k] <= box.Upper(k));
    }
    largest = std::max(largest, e.relative_excess);
  }
  CHECK(largest == s.max_relative_excess);
  // The same seed gives the same answer.
  const auto again = uncertainty::CheckEnvelopeInterior(box, o);
  CHECK(again.exceedances.size() == s.exceedances.size());
  CHECK(again.max_relative_excess == s.max_relative_excess);
}

TEST_CASE("Interior samples stay below the vertex envelope at high frequency, where it tends to the a0 bound") {
  // Far above the servo poles G/G0 - 1 -> a0/a0_nom - 1 (both denominators ~ s^4), which is largest
  // in magnitude at the a0 faces of the box, i.e. on vertices: no interior sample may exceed it there.
  const model::ParameterBox box(model::ServoModel::Preset("experimental"), 0.05);
  uncertainty::InteriorCheckOptions o;
  o.samples = 200;
  o.frequency_low_hz = 2e3;
  o.frequency_high_hz = 1e4;
  const auto s = uncertainty::CheckEnvelopeInterior(box, o);
  INFO(s.FullReport());
  CHECK(s.vertices_suffice());
}

TEST_CASE("Fig. 7: the envelope is the maximum of the 16 vertex curves and Eq. 15 lies above it") {
  const model::ParameterBox box(model::ServoModel::Preset("tang2018"), 0.10);
  const auto paper = uncertainty::PaperWeight(box.nominal());
  const auto vertices = box.Vertices();
  REQUIRE(vertices.size() == 16);
  for (int i = 0; i <= 120; ++i) {
    const double f_hz = std::pow(10.0, -3.0 + 6.0 * i / 120.0);
    double m = 0.0;
    for (const auto& v : vertices) m = std::max(m, uncertainty::NormalizedPerturbation(box.nominal(), v, kTwoPi * f_hz));
    const double envelope = uncertainty::VertexEnvelope(box, kTwoPi * f_hz).value;
    CHECK_THAT(envelope, Catch::Matchers::WithinRel(m, kRecomputeRelTol));
    CHECK(paper.Magnitude(kTwoPi * f_hz) >= envelope);  // Section 3.2: "covers ... over the frequency of interest"
  }
}

TEST_CASE("Envelope checks reject bad ranges and counts") {
  const model::ParameterBox box(model::ServoModel::Preset("tang2018"), 0.10);
  uncertainty::InteriorCheckOptions o;
  o.samples = 0;
  CHECK_THROWS_AS(uncertainty::CheckEnvelopeInterior(box, o), std::invalid_argument);
  o = {};
  o.frequency_low_hz = 10.0;
  o.frequency_high_hz = 1.0;
  CHECK_THROWS_WITH(uncertainty::CheckEnvelopeInterior(box, o), Catch::Contains("frequency range"));
  CHECK_THROWS_AS(uncertainty::CheckEnvelopeInterior(model::ParameterBox(box.nominal(), 0.0)), std::invalid_argument);
}
