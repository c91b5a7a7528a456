#include <catch2/catch.hpp>

#include <fstream>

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

TEST_CASE("rths montecarlo --table1 runs on a loop file of the Eq. 1 family and refuses any other box, naming why") {
  const auto dir = rths::test::ScratchDir("montecarlo_table1_loop");
  const auto preset = (dir / "preset.toml").string();
  std::ofstream(preset) << "[actuator]\npreset = \"tang2018\"\n[structure]\ndamping_ratio = 0.02\n";
  const std::string common = " --table1 --fn 1 --samples 200 --no-parametric --json -";
  const auto a = RunRths("--reproducible montecarlo --servo-preset tang2018" + common);
  const auto b = RunRths("--reproducible montecarlo --loop " + preset + common);
  INFO(a.err << b.err);
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  CHECK(jb["inputs"]["compared_with_paper"] == true);
  ja.erase("loop");
  jb.erase("loop");
  CHECK(ja == jb);
  const auto named = (dir / "named.toml").string();
  std::ofstream(named) << "[parameters]\nwn = { nominal = 120.0, range = [100.0, 140.0] }\n[actuator]\n"
                          "expression = \"wn^2/(s^2 + 1.2*wn*s + wn^2)\"\n[structure]\ndamping_ratio = 0.02\n";
  const auto r = RunRths("montecarlo --loop " + named + common);
  CHECK(r.status == 2);
  CHECK_THAT(r.err, Catch::Contains("--table1") && Catch::Contains("Eq. 13"));
}

TEST_CASE("rths montecarlo maps --distribution, --sigma, --ratio and --no-worst onto the loop's Monte Carlo") {
  const std::string base = "montecarlo --servo-preset tang2018 --fn 5 --samples 400 --seed 3 --json -";
  // Normal sampling of the Eq. 13 box: untruncated, sigma relative to each nominal coefficient.
  auto r = RunRths(base + " --ratio 0.2 --distribution normal --sigma 0.05");
  INFO(r.err);
  REQUIRE(r.status == 0);
  auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["distributions"].size() == 4);
  for (const auto& d : j["distributions"]) {
    CHECK(d["law"] == "normal");
    CHECK(d["sigma"].get<double>() == Approx(0.05 * d["nominal"].get<double>()).epsilon(1e-12));
    CHECK(d["lower"].is_null());
  }
  CHECK(j["worst_sample"]["parameters"].contains("a0"));
  // The default sigma: half-width / 3.
  j = nlohmann::json::parse(RunRths(base + " --ratio 0.2 --distribution normal --uncertainty 0.15").out);
  CHECK(j["distributions"][1]["sigma"].get<double>() == Approx(0.05 * j["distributions"][1]["nominal"].get<double>()).epsilon(1e-12));
  // --ratio parametric: the Edge Theorem's exact margin on the Eq. 1 family.
  j = nlohmann::json::parse(RunRths(base + " --ratio parametric --no-worst").out);
  CHECK(j["ratio_source"]["kind"] == "parametric_exact");
  CHECK(j["ratio"] == j["ratio_source"]["margin"]["ratio"]);
  CHECK(j["unstable"] == 0);  // the family is stable at its exact margin
  CHECK(j["worst_sample"].is_null());
  CHECK(j["sampled_data"]["worst_sample"].is_null());
  j = nlohmann::json::parse(RunRths(base + " --ratio nominal").out);
  CHECK(j["ratio_source"]["kind"] == "nominal");
  // A named-parameter box: its own laws; --ratio parametric is its certified lower bound.
  const auto dir = rths::test::ScratchDir("montecarlo_named_box");
  const auto named = (dir / "named.toml").string();
  std::ofstream(named) << "[parameters]\nwn = { nominal = 120.0, range = [100.0, 140.0] }\n[actuator]\n"
                          "expression = \"wn^2/(s^2 + 1.2*wn*s + wn^2)\"\n[structure]\ndamping_ratio = 0.02\n";
  r = RunRths("montecarlo --loop " + named + " --fn 3 --ratio parametric --samples 300 --json -");
  INFO(r.err);
  REQUIRE(r.status == 0);
  j = nlohmann::json::parse(r.out);
  CHECK(j["ratio_source"]["kind"] == "certified_lower_bound");
  CHECK(j["ratio_source"]["margin"]["certified"] == true);
  CHECK(j["unstable"] == 0);
  r = RunRths("montecarlo --loop " + named + " --fn 3 --ratio 0.1 --distribution normal");
  CHECK(r.status == 2);
  CHECK_THAT(r.err, Catch::Contains("--distribution") && Catch::Contains("own laws"));
  r = RunRths(base + " --ratio 0.1 --sigma 0.05");
  CHECK(r.status == 2);
  CHECK_THAT(r.err, Catch::Contains("--sigma: only with --distribution normal"));
}

TEST_CASE("rths montecarlo counts a box's unstable actuators as unstable samples, with a compensator too (the sampled-data test)") {
  // s^2 + 200 q s + 1e5 with q uniform over [-0.5, 1.5]: the actuator is unstable exactly where
  // q < 0, a quarter of the box. At a specimen ratio of 1e-6 the actuator's own poles decide each
  // sample, so both tests (continuous, sampled-data) find about a quarter unstable, and no sample
  // makes the command fail.
  const auto dir = rths::test::ScratchDir("montecarlo_unstable_samples");
  const auto file = (dir / "unstable_samples.toml").string();
  std::ofstream(file) << "[parameters]\nq = { nominal = 1.0, range = [-0.5, 1.5] }\n[actuator]\nnumerator = [1e5]\n"
                         "denominator = [1, \"200*q\", 1e5]\n[structure]\ndamping_ratio = 0.03\n[compensator]\nkind = \"lae\"\n";
  constexpr int kSamples = 2000;
  const auto r = RunRths("--reproducible montecarlo --loop " + file + " --fn 3 --ratio 1e-6 --samples " + std::to_string(kSamples) + " --quiet --json -");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  // Binomial(2000, 1/4): mean 500, standard deviation 19.4; four deviations either side.
  const int unstable = j["unstable"];
  CHECK(unstable >= 500 - 78);
  CHECK(unstable <= 500 + 78);
  CHECK(j["sampled_data"]["unstable"] == unstable);
  CHECK(j["worst_sample"]["parameters"]["q"].get<double>() < 0.0);
  CHECK(j["sampled_data"]["worst_sample"]["parameters"]["q"].get<double>() < 0.0);
}
