#include "uncertainty/weight.hpp"

#include <algorithm>
#include <stdexcept>

#include <catch2/catch.hpp>

using namespace rths;

namespace {
constexpr double kTwoPi = 6.283185307179586;
/// Recomputing one perturbation with the same formula in a different order: rounding only.
constexpr double kRecomputeRelTol = 1e-12;
}  // namespace

// The interior check of the corners' envelope is tested in corner_envelope_test.cpp.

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
