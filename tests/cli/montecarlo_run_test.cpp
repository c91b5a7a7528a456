// `rths montecarlo --loop`: the JSON fields, the sampled-data test of an Eq. 1 loop, thread
// independence through the command line.
#include <catch2/catch.hpp>

#include <fstream>

#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"

using rths::test::RunRths;

TEST_CASE("rths montecarlo --loop writes unstable_fraction, ci95 and the worst sample for an MDOF loop") {
  const std::string loop = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml";
  const auto a = RunRths("montecarlo --loop " + loop + " --ratio 0.62 --samples 2000 --seed 5 --threads 1 --json -");
  const auto b = RunRths("montecarlo --loop " + loop + " --ratio 0.62 --samples 2000 --seed 5 --threads 2 --json -");
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  for (const char* key : {"unstable_fraction", "ci95", "worst_sample", "distributions", "specimen_scale", "test"}) CHECK(ja.contains(key));
  CHECK(ja["distributions"].size() == 4);
  CHECK(ja["distributions"][0]["law"] == "normal");
  CHECK(ja["worst_sample"]["parameters"].contains("ke"));
  for (auto* j : {&ja, &jb}) {
    j->erase("solve_time_s");
    j->erase("threads");
  }
  CHECK(ja == jb);
}

TEST_CASE("rths montecarlo --loop of an Eq. 1 preset adds the sampled-data Schur test") {
  const auto dir = rths::test::ScratchDir("montecarlo_loop_eq1");
  std::ofstream(dir / "lae.toml") << "[actuator]\npreset = \"tang2018\"\n[structure]\ndamping_ratio = 0.02\n[compensator]\nkind = \"lae\"\n"
                                     "delay_steps = 24\nsample_rate_hz = 2000\n";
  const auto r = RunRths("montecarlo --loop " + (dir / "lae.toml").string() + " --fn 5 --ratio 0.3 --samples 500 --json -");
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["compensator"]["kind"] == "lae");
  REQUIRE(j["sampled_data"].is_object());
  CHECK(j["sampled_data"]["test"] == "Schur test of the sampled-data characteristic polynomial");
  CHECK(j["distributions"][0]["law"] == "uniform");
  const double f = j["unstable_fraction"], fz = j["sampled_data"]["unstable_fraction"];
  CHECK((f >= 0.0 && f <= 1.0));
  CHECK((fz >= 0.0 && fz <= 1.0));
}

TEST_CASE("rths montecarlo --loop gives the sampled-data test of any loop: the benchmark at lambda = 1 with PLC") {
  const std::string loop = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml";
  const auto a = RunRths("montecarlo --loop " + loop + " --compensator plc --samples 600 --seed 7 --threads 1 --json -");
  const auto b = RunRths("montecarlo --loop " + loop + " --compensator plc --samples 600 --seed 7 --threads 2 --json -");
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  CHECK(ja["compensator"]["kind"] == "plc");
  CHECK(ja["specimen_scale"] == 1.0);
  REQUIRE(ja["sampled_data"].is_object());
  for (const char* key : {"unstable_fraction", "ci95", "worst_sample", "test", "sample_rate_hz", "conventions"}) CHECK(ja["sampled_data"].contains(key));
  CHECK(ja["sampled_data"]["sample_rate_hz"] == 4096.0);
  CHECK(ja["sampled_data"]["worst_sample"]["parameters"].contains("ke"));
  for (auto* j : {&ja, &jb}) {
    j->erase("solve_time_s");
    j->erase("threads");
  }
  CHECK(ja == jb);
}

TEST_CASE("rths montecarlo --loop of a named-parameter SDOF actuator with a delay has a sampled-data block") {
  const auto dir = rths::test::ScratchDir("montecarlo_loop_named");
  std::ofstream(dir / "named.toml") << "[parameters]\nwn = { nominal = 120.0, sigma = 12.0 }\n[actuator]\n"
                                       "expression = \"wn^2/(s^2 + 1.2*wn*s + wn^2)\"\ndelay_s = 0.0021\n[structure]\ndamping_ratio = 0.02\n"
                                       "[compensator]\nkind = \"none\"\nsample_rate_hz = 1000\n";
  const auto r = RunRths("montecarlo --loop " + (dir / "named.toml").string() + " --fn 3 --ratio 0.2 --samples 300 --json -");
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["sampled_data"].is_object());
  CHECK(j["sampled_data"]["worst_sample"]["parameters"].contains("wn"));
  const double fz = j["sampled_data"]["unstable_fraction"];
  CHECK((fz >= 0.0 && fz <= 1.0));
}
