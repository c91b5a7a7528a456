#include <catch2/catch.hpp>

#include <string>

#include "model/loop_file.hpp"
#include "stability/engine_choice.hpp"

using namespace rths;

namespace {
model::LoopDescription Loop(const std::string& actuator, const std::string& parameters = "") {
  return model::ParseLoopText(parameters + "[actuator]\n" + actuator + "\n[structure]\ndamping_ratio = 0.02\n", "e.toml");
}
}  // namespace

TEST_CASE("The Eq. 1 engine is chosen only for the Eq. 1 family over its Eq. 13 box") {
  const auto preset = stability::ChooseEngine(Loop("preset = \"experimental\""));
  REQUIRE(preset.eq1());
  CHECK(preset.eq1_box->nominal().a0() == 1.942e10);
  CHECK(preset.eq1_box->relative_half_width() == 0.10);
  CHECK(stability::ChooseEngine(Loop("coefficients = [954.5, 5.712e5, 1.716e8, 1.942e10]")).eq1());
  // A fixed named parameter keeps the family Eq. 1 with the Eq. 13 box.
  CHECK(stability::ChooseEngine(Loop("coefficients = [954.5, 5.712e5, 1.716e8, \"a0\"]", "[parameters]\na0 = 1.942e10\n")).eq1());

  // The reported probe: a coefficient of an uncertain named parameter makes another box.
  const auto probe = stability::ChooseEngine(
      Loop("coefficients = [954.5, 5.712e5, 1.716e8, \"a0\"]", "[parameters]\na0 = { nominal = 1.942e10, range = [1.1652e10, 2.7188e10] }\n"));
  CHECK_FALSE(probe.eq1());
  CHECK_THAT(probe.why_not_eq1, Catch::Contains("uncertain named parameters"));
  CHECK_THROWS_WITH(stability::RequireEq1Family(Loop("coefficients = [954.5, 5.712e5, 1.716e8, \"a0\"]",
                                                     "[parameters]\na0 = { nominal = 1.942e10, range = [1.1652e10, 2.7188e10] }\n"),
                                                "conservatism"),
                    Catch::Contains("rths conservatism") && Catch::Contains("uncertain named parameters"));

  CHECK_FALSE(stability::ChooseEngine(Loop("preset = \"experimental\"\ndelay_s = 0.001")).eq1());
  CHECK_FALSE(stability::ChooseEngine(Loop("numerator = [1.942e10]\ndenominator = [1, 954.5, 5.712e5, 1.716e8, 1.942e10]")).eq1());
  CHECK_FALSE(stability::ChooseEngine(model::ParseLoopText("[actuator]\npreset = \"experimental\"\n[uncertainty]\nrelative = 0\n", "z.toml")).eq1());
  const auto mdof = stability::ChooseEngine(model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml"));
  CHECK_FALSE(mdof.eq1());
}
