#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"

using rths::test::RunRths;

TEST_CASE("rths montecarlo --table1 compares with the paper's Table 1 only for the paper's actuator") {
  const std::string common = " --table1 --fn 1 --samples 200 --no-parametric --json -";
  auto r = RunRths("montecarlo --servo-preset tang2018" + common);
  INFO(r.err);
  REQUIRE(r.status == 0);
  auto j = nlohmann::json::parse(r.out);
  CHECK(j["inputs"]["compared_with_paper"] == true);
  CHECK(j["table1"]["compared_cells"] == 5);
  CHECK_FALSE(j["table1"]["rows"][0]["paper_percent"].is_null());
  // Eq. 22's actuator: the paper printed no Table 1 for it.
  r = RunRths("montecarlo --servo-preset experimental" + common);
  REQUIRE(r.status == 0);
  j = nlohmann::json::parse(r.out);
  CHECK(j["inputs"]["compared_with_paper"] == false);
  CHECK(j["table1"]["compared_cells"] == 0);
  CHECK(j["table1"]["rows"][0]["paper_percent"].is_null());
  // Nor for Eq. 12's actuator in another set-up (a wider box).
  r = RunRths("montecarlo --servo-preset tang2018 --uncertainty 0.2" + common);
  REQUIRE(r.status == 0);
  CHECK(nlohmann::json::parse(r.out)["table1"]["compared_cells"] == 0);
  const auto table = RunRths("montecarlo --servo-preset experimental --table1 --fn 1 --samples 200 --no-parametric");
  CHECK_THAT(table.out, Catch::Contains("no reference table"));
}
