#include "uncertainty/weight_spec.hpp"

#include <stdexcept>

#include <catch2/catch.hpp>

#include "uncertainty/weight_fit.hpp"

using namespace rths;

TEST_CASE("MakeWeight on an Eq. 13 box gives paper and envelope, and sends box-envelope and fitted:N to the loop's weight choice") {
  const model::ParameterBox box(model::ServoModel::Preset("tang2018"), 0.10);
  for (const char* bad : {"fitted:0", "fitted:5", "fitted:", "fitted:12", "fitted:x", "fit"})
    CHECK_THROWS_AS(uncertainty::MakeWeight(bad, box), std::invalid_argument);
  CHECK_THROWS_WITH(uncertainty::MakeWeight("fitted:7", box), Catch::Contains("1, 2, 3 or 4"));
  CHECK(uncertainty::MakeWeight("paper", box).name() == "paper");
  CHECK(uncertainty::MakeWeight("envelope", box).name() == "envelope");
  for (const char* loop_only : {"box-envelope", "fitted:2"})
    CHECK_THROWS_WITH(uncertainty::MakeWeight(loop_only, box), Catch::Contains("ChooseLoopWeight"));
}
