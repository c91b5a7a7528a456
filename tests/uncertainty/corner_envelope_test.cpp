#include "uncertainty/corner_envelope.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>

#include <catch2/catch.hpp>

#include "model/loop_file.hpp"
#include "uncertainty/envelope_check.hpp"
#include "uncertainty/weight.hpp"

using namespace rths;

namespace {
constexpr double kTwoPi = 6.283185307179586;
/// The same perturbation by two formulas (the loop's transfer functions, the Eq. 1 coefficients): rounding only.
constexpr double kTwoFormulasRelTol = 1e-10;

// A lightly damped second-order actuator whose natural frequency wn is uncertain over [100, 150]
// rad/s: between the two corners the plant with wn = w resonates at w, so interior plants exceed
// the corners' envelope there.
const char* const kResonantLoop =
    "[parameters]\nwn = { nominal = 125.0, range = [100.0, 150.0] }\n[actuator]\nexpression = \"wn^2/(s^2 + 0.04*wn*s + wn^2)\"\n"
    "[structure]\ndamping_ratio = 0.02\n";

std::complex<double> Resonant(double wn, double w) {
  const std::complex<double> s(0.0, w);
  return wn * wn / (s * s + 0.04 * wn * s + wn * wn);
}
}  // namespace

TEST_CASE("A servo's loop: its corners are the 16 vertices and their envelope is Eq. 16's, computed from the coefficients") {
  const model::ServoModel servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  const auto c = uncertainty::MakeCornerPerturbations(model::LoopDescription::FromServo(servo, 0.10));
  REQUIRE(c.corners.size() == 16);
  const auto vertices = box.Vertices();
  for (int i = 0; i <= 120; ++i) {
    const double w = kTwoPi * std::pow(10.0, -3.0 + 6.0 * i / 120.0);
    INFO("w = " << w);
    CHECK_THAT(c.Envelope(w), Catch::Matchers::WithinRel(uncertainty::VertexEnvelope(box, w).value, kTwoFormulasRelTol));
    // Corner by corner, as a set: the loop's corners and the box's vertices give the same curves.
    std::vector<double> a, b;
    for (std::size_t v = 0; v < 16; ++v) {
      a.push_back(c.At(v, w));
      b.push_back(uncertainty::NormalizedPerturbation(servo, vertices[v], w));
    }
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    for (std::size_t v = 0; v < 16; ++v) CHECK_THAT(a[v], Catch::Matchers::WithinRel(b[v], kTwoFormulasRelTol));
  }
}

TEST_CASE("The interior check of a servo's loop: none in +/-10 %, in +/-30 % excesses each recomputed from its Eq. 1 coefficients") {
  const model::ServoModel servo = model::ServoModel::Preset("tang2018");
  uncertainty::InteriorCheckOptions o;
  o.samples = 2000;
  const auto paper_box = uncertainty::CheckCornerEnvelopeInterior(model::LoopDescription::FromServo(servo, 0.10), o);
  CHECK(paper_box.vertices_suffice());
  CHECK(paper_box.samples == 2000);
  CHECK(paper_box.seed == o.seed);
  CHECK(paper_box.frequencies == 121);  // 6 decades at 20 per decade, both ends
  const model::ParameterBox box(servo, 0.30);
  const auto s = uncertainty::CheckCornerEnvelopeInterior(model::LoopDescription::FromServo(servo, 0.30), o);
  INFO(s.FullReport());
  REQUIRE_FALSE(s.vertices_suffice());
  CHECK(s.frequencies == 121);
  double largest = 0.0;
  for (const auto& e : s.exceedances) {
    const double w = kTwoPi * e.frequency_hz;
    CHECK_THAT(e.envelope, Catch::Matchers::WithinRel(uncertainty::VertexEnvelope(box, w).value, kTwoFormulasRelTol));
    // The sample, rebuilt as Eq. 1 coefficients, gives the reported perturbation by the Eq. 1 formula.
    const model::ServoModel plant(e.parameters.at("a3"), e.parameters.at("a2"), e.parameters.at("a1"), e.parameters.at("a0"), "sample");
    CHECK_THAT(uncertainty::NormalizedPerturbation(servo, plant, w), Catch::Matchers::WithinRel(e.interior, kTwoFormulasRelTol));
    for (int k = 0; k < 4; ++k) {
      CHECK(plant.coefficients()[k] >= box.Lower(k));
      CHECK(plant.coefficients()[k] <= box.Upper(k));
    }
    CHECK(e.interior > e.envelope);
    largest = std::max(largest, e.relative_excess);
  }
  CHECK(largest == s.max_relative_excess);
  // The same seed gives the same answer.
  const auto again = uncertainty::CheckCornerEnvelopeInterior(model::LoopDescription::FromServo(servo, 0.30), o);
  CHECK(again.exceedances.size() == s.exceedances.size());
  CHECK(again.max_relative_excess == s.max_relative_excess);
}

TEST_CASE("Interior samples stay below the vertex envelope at high frequency, where it tends to the a0 bound") {
  // Far above the servo poles G/G0 - 1 -> a0/a0_nom - 1 (both denominators ~ s^4), which is largest
  // in magnitude at the a0 faces of the box, i.e. on vertices: no interior sample may exceed it there.
  uncertainty::InteriorCheckOptions o;
  o.samples = 200;
  o.frequency_low_hz = 2e3;
  o.frequency_high_hz = 1e4;
  const auto s = uncertainty::CheckCornerEnvelopeInterior(model::LoopDescription::FromServo(model::ServoModel::Preset("experimental"), 0.05), o);
  INFO(s.FullReport());
  CHECK(s.vertices_suffice());
}

TEST_CASE("On a named parameter the interior check finds the resonance between the corners, as a dense scan of wn finds it") {
  const auto loop = model::ParseLoopText(kResonantLoop, "resonant.toml");
  const auto c = uncertainty::MakeCornerPerturbations(loop);
  REQUIRE(c.corners.size() == 2);
  uncertainty::InteriorCheckOptions o;
  o.samples = 2000;
  o.frequency_low_hz = 1.0;
  o.frequency_high_hz = 100.0;
  const auto s = uncertainty::CheckCornerEnvelopeInterior(loop, o);
  INFO(s.FullReport());
  const auto g0 = [](double w) { return Resonant(125.0, w); };
  const double f_lo = o.frequency_low_hz, decades = 2.0;
  const int n = s.frequencies;
  REQUIRE(n == 41);
  int expected = 0;
  for (int i = 0; i < n; ++i) {
    const double f = f_lo * std::pow(10.0, decades * i / (n - 1)), w = kTwoPi * f;
    // The reference: the corners' envelope and a dense scan of wn over its range, in closed form.
    const double corners = std::max(std::abs(Resonant(100.0, w) / g0(w) - 1.0), std::abs(Resonant(150.0, w) / g0(w) - 1.0));
    double scan = 0.0;
    for (int k = 0; k <= 20000; ++k) scan = std::max(scan, std::abs(Resonant(100.0 + 50.0 * k / 20000.0, w) / g0(w) - 1.0));
    CHECK_THAT(c.Envelope(w), Catch::Matchers::WithinRel(corners, 1e-12));
    const auto it = std::find_if(s.exceedances.begin(), s.exceedances.end(), [&](const uncertainty::EnvelopeExcess& e) {
      return std::abs(e.frequency_hz - f) < 1e-9 * f;
    });
    INFO("f = " << f << " Hz: corners " << corners << ", scan " << scan);
    if (scan > corners * 1.01) {
      ++expected;
      REQUIRE(it != s.exceedances.end());
      // Samples never beat the true supremum, and 2000 of them come within 1 % of it.
      CHECK(it->interior <= scan * (1.0 + 1e-6));
      CHECK(it->interior >= scan * 0.99);
      const double wn = it->parameters.at("wn");
      CHECK(wn > 100.0);
      CHECK(wn < 150.0);
    } else if (scan <= corners * (1.0 + 1e-12)) {
      CHECK(it == s.exceedances.end());
    }
  }
  CHECK(expected > 0);  // the resonance between the corners was there to be found
}

TEST_CASE("The interior check rejects bad ranges and counts, and corner perturbations a loop with nothing uncertain") {
  const auto eq12 = model::LoopDescription::FromServo(model::ServoModel::Preset("tang2018"), 0.10);
  uncertainty::InteriorCheckOptions o;
  o.samples = 0;
  CHECK_THROWS_AS(uncertainty::CheckCornerEnvelopeInterior(eq12, o), std::invalid_argument);
  o = {};
  o.frequency_low_hz = 10.0;
  o.frequency_high_hz = 1.0;
  CHECK_THROWS_WITH(uncertainty::CheckCornerEnvelopeInterior(eq12, o), Catch::Contains("frequency range"));
  const auto loop = model::ParseLoopText("[actuator]\nexpression = \"1/(0.01*s + 1)\"\n[uncertainty]\nrelative = 0\n", "fixed.toml");
  CHECK_THROWS_WITH(uncertainty::MakeCornerPerturbations(loop), Catch::Contains("nothing is uncertain"));
  CHECK_THROWS_WITH(uncertainty::CheckCornerEnvelopeInterior(loop), Catch::Contains("fixed.toml"));
}
