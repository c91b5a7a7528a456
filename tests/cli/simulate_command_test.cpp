#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"

using rths::test::RunRths;

namespace {
const std::string kElCentro = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
}  // namespace

TEST_CASE("rths simulate writes the verdict, peaks and tracking error as JSON and the histories as CSV") {
  const auto dir = rths::test::ScratchDir("simulate_json");
  const auto json = (dir / "s.json").string();
  const auto csv = (dir / "s.csv").string();
  const auto r = RunRths("simulate --servo-preset experimental --term stiffness --fn 5 --ratio 0.14 --ground-motion '" +
                         kElCentro + "' --pga 1.0 --pad 10 --effect transport_delay:delay_s=0.002 --json " + json +
                         " --out " + csv);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(rths::test::ReadAll(json));
  for (const char* key : {"stable", "growth_rate_per_s", "peak_desired", "peak_achieved", "tracking_nrmse", "verdict"})
    CHECK(j.contains(key));
  CHECK(j["stable"] == false);  // Section 5.2 plant at p = 0.14 with an undeclared 2 ms delay
  CHECK(j["growth_rate_per_s"].get<double>() > 0.0);
  CHECK(j["inputs"]["effects"][0] == "transport_delay:delay_s=0.002");
  CHECK(j["inputs"]["pga_m_s2"].get<double>() == Approx(1.0));
  CHECK(j["inputs"]["ratio"] == 0.14);
  CHECK(j["inputs"]["record_points"] == 4000);
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  CHECK(header.rfind("time_s,ground_acceleration_m_s2,desired_displacement_m", 0) == 0);
  std::size_t rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  CHECK(rows == j["steps"].get<std::size_t>());
}

TEST_CASE("rths simulate with a compensator reports the delay it used and a stable verdict at p = 0.20") {
  const auto r = RunRths("simulate --servo-preset experimental --fn 5 --ratio 0.2 --ground-motion '" + kElCentro +
                         "' --pga 1 --pad 10 --compensator lae --delay-steps 18 --json -");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["stable"] == true);
  CHECK(j["inputs"]["compensator"] == "lae");
  CHECK(j["inputs"]["delay_steps"] == 18);
}

TEST_CASE("rths simulate refuses bad input with one line, exit status 2 and no output file") {
  const auto dir = rths::test::ScratchDir("simulate_bad");
  const auto bad_at2 = (dir / "bad.at2").string();
  {
    std::ofstream out(bad_at2);
    out << "line 1\nline 2\nline 3\nNPTS=  3, DT= .01000 SEC\n0.1 0.2\n";
  }
  const auto json = (dir / "bad.json").string();
  const std::string base = "simulate --servo-preset experimental --fn 5 --pga 1 ";
  const std::pair<std::string, std::string> cases[] = {
      {"--ratio 0.1 --ground-motion " + (dir / "missing.at2").string(), "cannot be opened"},
      {"--ratio 0.1 --ground-motion " + bad_at2, "NPTS = 3 but 2 values"},
      {"--ratio 1.5 --ground-motion '" + kElCentro + "'", "--ratio = 1.5"},
      {"--ratio -0.1 --ground-motion '" + kElCentro + "'", "[0, 1)"},
      {"--ratio 0.1 --ground-motion '" + kElCentro + "' --sample-rate 100", "highest frequency of interest"},
      {"--ratio 0.1 --ground-motion '" + kElCentro + "' --effect warp:speed=9", "--effect"},
      {"--ratio 0.1 --ground-motion '" + kElCentro + "' --compensator magic", "--compensator"},
      {"--ratio 0.1", "--ground-motion is required"},
  };
  for (const auto& [args, needle] : cases) {
    const auto r = RunRths(base + args + " --json " + json);
    INFO(args << "\n" << r.err);
    CHECK(r.status == 2);
    CHECK_THAT(r.err, Catch::Contains(needle));
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_FALSE(std::filesystem::exists(json));
  }
}

TEST_CASE("rths simulate --loop runs an MDOF loop: stable below and unstable above its sampled-data margin") {
  const std::string loop = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml";
  const auto m = RunRths("margin --loop " + loop + " --sampled-data --no-parametric --json -");
  REQUIRE(m.status == 0);
  const double margin = nlohmann::json::parse(m.out)["sampled_data"]["specimen_scale_margin"];
  const std::string gm = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
  for (double factor : {0.95, 1.05}) {
    std::ostringstream args;
    args.precision(17);
    args << "simulate --loop " << loop << " --scale " << factor * margin << " --ground-motion " << gm << " --pad 20 --json -";
    const auto r = RunRths(args.str());
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["stable"] == (factor < 1.0));
    CHECK(j["inputs"]["specimen_force"] == "reconstructed");
    CHECK(j.contains("conventions"));
  }
}
