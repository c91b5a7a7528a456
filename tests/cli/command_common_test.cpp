// What every subcommand shares: --help with defaults, suggestions for mistyped flags, limits on
// lists, and messages without internal type names.
#include "cli/command_common.hpp"

#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "cli_test_support.hpp"

using rths::test::RunRths;

TEST_CASE("Help of every subcommand shows the defaults, including the silent ones") {
  const auto margin = RunRths("margin --help");
  REQUIRE(margin.status == 0);
  for (const char* shown : {"--term TEXT=stiffness", "--fn TEXT=1", "--sample-rate FLOAT=2000", "--uncertainty FLOAT=0.1",
                            "--damping-ratio FLOAT=0.02", "--weight TEXT=paper", "--compensator TEXT=none",
                            "--delay-steps INT=the estimated delay of the servo"})
    CHECK_THAT(margin.out, Catch::Contains(shown));
  CHECK_THAT(RunRths("simulate --help").out, Catch::Contains("--pga FLOAT=the record's own PGA"));
  for (const char* sub : {"margin", "montecarlo", "weight", "compensator", "simulate", "identify", "virtual-lab", "study"}) {
    const auto r = RunRths(std::string(sub) + " --help");
    INFO(sub);
    CHECK(r.status == 0);
    CHECK(r.out.find("=nan") == std::string::npos);  // "not given" is not a default to show
    CHECK(r.out.find("=-2147483648") == std::string::npos);
  }
}

TEST_CASE("A mistyped flag is refused with the nearest flag suggested") {
  const auto r = RunRths("margin --servo-preset tang2018 --fnn 5");
  CHECK(r.status == 2);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK_THAT(r.err, Catch::Contains("--fnn") && Catch::Contains("did you mean --fn?"));
  CHECK_THAT(RunRths("montecarlo --servo-preset tang2018 --fn 5 --ratio 0.1 --sample 10").err, Catch::Contains("did you mean --samples?"));
  // Nothing near: no guess.
  const auto far = RunRths("margin --servo-preset tang2018 --xyzzy 5");
  CHECK(far.status == 2);
  CHECK(far.err.find("did you mean") == std::string::npos);
}

TEST_CASE("NearestFlag suggests only near misses") {
  const std::vector<std::string> flags = {"--fn", "--term", "--weight", "--weight-pole-rule", "--samples"};
  CHECK(rths::cli::NearestFlag("--wieght", flags) == "--weight");
  CHECK(rths::cli::NearestFlag("--sample", flags) == "--samples");
  CHECK(rths::cli::NearestFlag("--banana", flags).empty());
}

TEST_CASE("Library messages reach the user without internal type names") {
  CHECK(rths::cli::WithoutInternalNames("VirtualRthsOptions::sample_rate_hz = 10 Hz: must be > 0") == "sample_rate_hz = 10 Hz: must be > 0");
  CHECK(rths::cli::WithoutInternalNames("CompensatorOptions::beta = 0.7") == "beta = 0.7");
  CHECK(rths::cli::WithoutInternalNames("--fn = 5 Hz") == "--fn = 5 Hz");
}
