#include <catch2/catch.hpp>

#include <cmath>

#include "uncertainty/weight.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;

TEST_CASE("Eq. (15) from Eq. (12) with the least-damped pole pair") {
  const auto w = uncertainty::PaperWeight(model::ServoModel::Preset("tang2018"));
  REQUIRE(w.rational());
  const auto& tf = *w.rational();
  // Eq. (15): (0.85 s + 3.844e-3)/(s + 221.11), printed to 4 and 5 significant figures.
  CHECK_THAT(tf.num()[1] / tf.den()[1], Catch::Matchers::WithinRel(0.85, 1e-12));
  CHECK_THAT(tf.num()[0] / tf.den()[1], Catch::Matchers::WithinAbs(3.844e-3, 0.0005e-3));
  CHECK_THAT(tf.den()[0] / tf.den()[1], Catch::Matchers::WithinAbs(221.11, 0.005));
}

TEST_CASE("The smallest-real-part rule picks the other pole pair, and does not reproduce Eq. (15)") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const double p = uncertainty::PaperWeightPole(servo, uncertainty::PaperWeightPoleRule::kSmallestRealPart);
  CHECK_THAT(p, Catch::Matchers::WithinAbs(136.14, 0.005));
  CHECK(std::abs(p - 221.11) > 1.0);
}

TEST_CASE("For Eq. (22) the least-damped pair is at -221.09 as well (NOTES.md)") {
  const double p = uncertainty::PaperWeightPole(model::ServoModel::Preset("experimental"), uncertainty::PaperWeightPoleRule::kLeastDampedPair);
  CHECK_THAT(p, Catch::Matchers::WithinAbs(221.09, 0.005));
}

TEST_CASE("The vertex envelope is the largest vertex perturbation and is zero for a zero-width box") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  for (double f : {0.01, 1.0, 10.0, 100.0}) {
    const double w = 2 * M_PI * f;
    double expected = 0.0;
    for (const auto& v : box.Vertices()) expected = std::max(expected, uncertainty::NormalizedPerturbation(servo, v, w));
    CHECK_THAT(uncertainty::VertexEnvelope(box, w).value, Catch::Matchers::WithinRel(expected, 1e-12));
  }
  const model::ParameterBox zero(servo, 0.0);
  CHECK(uncertainty::VertexEnvelope(zero, 10.0).value == 0.0);
  // At DC every plant has unit gain, so the perturbation vanishes.
  CHECK(uncertainty::VertexEnvelope(box, 1e-9).value < 1e-6);
}

TEST_CASE("Unknown weights are refused with the accepted names") {
  const model::ParameterBox box(model::ServoModel::Preset("tang2018"), 0.10);
  CHECK_THROWS_WITH(uncertainty::MakeWeight("papre", box), Catch::Contains("paper") && Catch::Contains("envelope"));
  CHECK(uncertainty::MakeWeight("envelope", box).name() == "envelope");
}
