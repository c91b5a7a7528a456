#include <catch2/catch.hpp>

#include "stability/margin_curve.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;

TEST_CASE("A margin curve has one point per natural frequency and a readable report") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  stability::Eq1MarginCurveOptions opt;
  opt.natural_frequencies_hz = {1.0, 2.0, 3.0};
  const auto s = stability::ComputeEq1MarginCurve(servo, model::SpecimenTerm::kMass, box, uncertainty::MakeWeight("paper", box),
                                                  std::nullopt, "none", opt);
  REQUIRE(s.points.size() == 3);
  CHECK(s.points[1].fn_hz == 2.0);
  CHECK(s.points[1].robust.has_value());
  CHECK(s.points[1].parametric.has_value());
  CHECK_THAT(s.FullReport(), Catch::Contains("mass margin") && Catch::Contains("parametric_exact"));
}

TEST_CASE("Margin curve options are validated") {
  stability::Eq1MarginCurveOptions opt;
  opt.natural_frequencies_hz = {1.0, -2.0};
  CHECK_THROWS_WITH(opt.Validate(), Catch::Contains("fn = -2"));
  opt.natural_frequencies_hz = {};
  CHECK_THROWS_WITH(opt.Validate(), Catch::Contains("empty"));
  opt.natural_frequencies_hz = {1.0};
  opt.damping_ratio = 1.5;
  CHECK_THROWS_WITH(opt.Validate(), Catch::Contains("damping ratio = 1.5"));
}
