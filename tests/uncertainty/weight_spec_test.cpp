#include "uncertainty/weight_spec.hpp"

#include <stdexcept>

#include <catch2/catch.hpp>

#include "uncertainty/weight_fit.hpp"

using namespace rths;

TEST_CASE("MakeWeight builds fitted:N weights named after their order, which cover the envelope") {
  const model::ParameterBox box(model::ServoModel::Preset("tang2018"), 0.10);
  for (int n : {1, 4}) {
    const auto w = uncertainty::MakeWeight("fitted:" + std::to_string(n), box);
    CHECK(w.name() == "fitted:" + std::to_string(n));
    REQUIRE(w.rational().has_value());
    CHECK(w.rational()->den().degree() == n);
    const auto fig = uncertainty::EvaluateWeight(w, box, 0.1, 100.0, 1e-3, 1e4);
    CHECK(fig.max_coverage_ratio <= 1.0);
  }
}

TEST_CASE("MakeWeight rejects fitted orders outside 1..4 and unknown names") {
  const model::ParameterBox box(model::ServoModel::Preset("tang2018"), 0.10);
  for (const char* bad : {"fitted:0", "fitted:5", "fitted:", "fitted:12", "fitted:x", "fit"})
    CHECK_THROWS_AS(uncertainty::MakeWeight(bad, box), std::invalid_argument);
  CHECK_THROWS_WITH(uncertainty::MakeWeight("fitted:7", box), Catch::Contains("1, 2, 3 or 4"));
  CHECK(uncertainty::MakeWeight("paper", box).name() == "paper");
}
