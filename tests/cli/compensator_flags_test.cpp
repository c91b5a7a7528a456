// Every subcommand builds its compensator through one path (cli/compensator_flags.hpp): without a
// delay flag the delay is the estimate for the servo at hand, and the table says which.
#include <catch2/catch.hpp>

#include <string>

#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"

using rths::test::RunRths;

namespace {
// Eq. 22's actuator: its largest phase delay over 0.1-30 Hz is 8.84 ms = 17.7 samples at 2000 Hz,
// so 18 steps (Section 5.1); Eq. 12's is 11.85 ms = 23.7 samples, so 24 (Section 4.1). The paper
// states both numbers; the old fixed default (24) was right for Eq. 12 only.
constexpr int kExperimentalSteps = 18;
const std::string kElCentro = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_dt002.at2";
}  // namespace

TEST_CASE("Without a delay flag every subcommand uses the estimated delay of the servo at hand") {
  SECTION("margin") {
    const auto r = RunRths("margin --servo-preset experimental --fn 5 --compensator lae --no-parametric --json -");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["compensator"]["inputs"]["delay_steps"] == kExperimentalSteps);
    CHECK(j["compensator"]["delay_source"] == "estimated");
  }
  SECTION("montecarlo") {
    const auto r = RunRths("montecarlo --servo-preset experimental --fn 5 --ratio 0.1 --samples 10 --compensator ic --json -");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["compensator"]["inputs"]["delay_steps"] == kExperimentalSteps);
    CHECK(j["compensator"]["delay_source"] == "estimated");
  }
  SECTION("simulate") {
    const auto r = RunRths("simulate --servo-preset experimental --fn 5 --ratio 0.1 --ground-motion '" + kElCentro +
                           "' --pad 1 --compensator plc --json -");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["inputs"]["delay_steps"] == kExperimentalSteps);
    CHECK(j["inputs"]["delay_source"] == "estimated");
  }
  SECTION("compensator") {
    const auto r = RunRths("compensator --kind lae --servo-preset experimental --json -");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["inputs"]["delay_steps"] == kExperimentalSteps);
  }
}

TEST_CASE("The table names the compensator's delay and where it came from") {
  auto r = RunRths("margin --servo-preset experimental --fn 5 --compensator lae --no-parametric");
  REQUIRE(r.status == 0);
  CHECK_THAT(r.out, Catch::Contains("LAE, 18 steps = 9 ms, estimated"));
  r = RunRths("montecarlo --servo-preset tang2018 --fn 5 --ratio 0.1 --samples 10 --compensator ic --delay-steps 25");
  REQUIRE(r.status == 0);
  CHECK_THAT(r.out, Catch::Contains("IC, 25 steps = 12.5 ms, given"));
}
