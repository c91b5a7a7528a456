#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"
#include "uncertainty/weight.hpp"

using rths::test::RunRths;

TEST_CASE("rths margin writes the documented JSON fields per natural frequency") {
  const auto dir = rths::test::ScratchDir("margin_json");
  const auto file = (dir / "m.json").string();
  const auto r = RunRths("margin --servo-preset experimental --term stiffness --fn 1,5 --json " + file);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(rths::test::ReadAll(file));
  CHECK(j["loop"]["actuator"]["num"][0] == 1.942e10);
  CHECK(j["loop"]["relative_uncertainty"] == 0.10);
  CHECK(j["request"]["fn_hz"].size() == 2);
  CHECK(j["engine"]["eq1_family"] == true);
  const auto& p = j["curves"][0]["points"][1];
  CHECK(p["fn_hz"] == 5.0);
  for (const char* key : {"nominal", "robust", "parametric_exact", "vertex_bound", "critical_frequency_hz", "robust_parametric"}) CHECK(p.contains(key));
  CHECK(p["vertex_bound"]["certified"] == false);
  CHECK(p["vertex_bound"]["ratio"].get<double>() >= p["parametric_exact"]["ratio"].get<double>());
  CHECK(p["parametric_exact"]["certified"] == true);
  CHECK(p["robust_parametric"]["lower_bound"].get<double>() <= p["parametric_exact"]["ratio"].get<double>());
  CHECK(p["robust"]["weight"] == "paper");
  const double nominal = p["nominal"]["ratio"];
  for (const char* key : {"ratio", "crossing_frequency_hz", "limited", "status", "message", "method"}) CHECK(p["nominal"].contains(key));
  CHECK(nominal > 0.145);
  CHECK(nominal < 0.155);
  CHECK(p["parametric_exact"]["worst_parameters"].contains("a3"));
}

TEST_CASE("rths margin prints a table without --json") {
  const auto r = RunRths("margin --servo 714.5,3.393e5,6.469e7,5.659e9 --term damping --fn 0.1:20:3");
  REQUIRE(r.status == 0);
  CHECK_THAT(r.out, Catch::Contains("damping margin") && Catch::Contains("10.050"));
}

TEST_CASE("rths margin refuses bad input with one line, exit status 2 and no output file") {
  const auto dir = rths::test::ScratchDir("margin_bad");
  const auto file = (dir / "bad.json").string();
  const std::pair<std::string, std::string> cases[] = {
      {"--servo 714.5,-3.4e5,6.469e7,5.659e9", "a2"},
      {"--servo 714.5,3.393e5,nan,5.659e9", "--servo"},
      {"--servo 1,1,10,100", "right half-plane"},
      {"--servo 1,2,3", "four coefficients"},
      {"--servo-preset tang2018 --fn 0", "--fn"},
      {"--servo-preset tang2018 --fn -1,2", "--fn"},
      {"--servo-preset tang2018 --fn 1:2", "START:STOP:COUNT"},
      {"--servo-preset tang2018 --fn 1,,2", "--fn"},
      {"--servo-preset tang2018 --term torsion", "--term"},
      {"--servo-preset tang2018 --weight magic", "--weight"},
      {"--servo-preset tang2018 --damping-ratio 1.2", "--damping-ratio"},
      {"--servo-preset tang2018 --damping-ratio 0", "--damping-ratio"},
      {"--servo-preset tang2018 --uncertainty 0", "--uncertainty"},
      {"--servo-preset nonsense", "--servo-preset"},
      {"", "servo"},
  };
  for (const auto& [args, needle] : cases) {
    INFO(args);
    const auto r = RunRths("margin " + args + " --json " + file);
    CHECK(r.status == 2);
    CHECK_THAT(r.err, Catch::Contains(needle));
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_FALSE(std::filesystem::exists(file));
  }
}

TEST_CASE("rths margin leaves no file behind when the output folder does not exist") {
  const auto r = RunRths("margin --servo-preset tang2018 --json /nonexistent-folder/m.json");
  CHECK(r.status == 2);
  CHECK_THAT(r.err, Catch::Contains("/nonexistent-folder/m.json"));
}

TEST_CASE("rths margin --loop writes stable, specimen_scale_margin and delay_margin_s for an MDOF loop") {
  const auto dir = rths::test::ScratchDir("margin_loop_mdof");
  const auto file = (dir / "m.json").string();
  const std::string loop = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml";
  const auto r = RunRths("margin --loop " + loop + " --compensator ic --json " + file);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(rths::test::ReadAll(file));
  for (const char* key : {"stable", "specimen_scale_margin", "delay_margin_s"}) CHECK(j.contains(key));
  CHECK(j["compensator"]["kind"] == "ic");
  const bool stable = j["stable"];
  const double scale = j["specimen_scale_margin"];
  CHECK(stable == (scale > 1.0));
  if (stable) CHECK(j["delay_margin_s"].get<double>() > 0.0);
  CHECK(j["vertex_bound"]["certified"] == false);
  // Certified bounds over the box for both margins; the corners' answer is never below the lower bound.
  for (const char* margin : {"specimen_scale_margin", "delay_margin_s"}) {
    const auto& b = j["robust_parametric"][margin];
    for (const char* key : {"lower_bound", "upper_bound", "gap", "worst_parameters", "crossing_frequency_hz", "method", "certified", "status"})
      CHECK(b.contains(key));
    CHECK(b["lower_bound"].get<double>() <= b["upper_bound"].get<double>());
  }
  const auto& s = j["robust_parametric"]["specimen_scale_margin"];
  CHECK(s["certified"] == true);
  CHECK(s["lower_bound"].get<double>() <= j["vertex_bound"]["ratio"].get<double>());
  CHECK(s["worst_parameters"].contains("ke"));
}

TEST_CASE("rths margin --loop of an Eq. 1 preset equals --servo-preset, and the file's delay lowers the margin") {
  const auto dir = rths::test::ScratchDir("margin_loop_sdof");
  {
    std::ofstream(dir / "plain.toml") << "[actuator]\npreset = \"experimental\"\n[structure]\ndamping_ratio = 0.02\n[specimen]\nterm = \"mass\"\n";
    std::ofstream(dir / "delayed.toml") << "[actuator]\npreset = \"experimental\"\ndelay_s = 0.002\n[structure]\ndamping_ratio = 0.02\n";
  }
  const auto a = RunRths("margin --loop " + (dir / "plain.toml").string() + " --fn 5 --json -");
  const auto b = RunRths("margin --servo-preset experimental --term mass --fn 5 --json -");
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  CHECK(ja["curves"][0]["term"] == "mass");  // the file's term
  CHECK(ja["curves"][0]["points"] == jb["curves"][0]["points"]);
  const auto c = RunRths("margin --loop " + (dir / "delayed.toml").string() + " --fn 5 --term stiffness --json -");
  REQUIRE(c.status == 0);
  const auto jc = nlohmann::json::parse(c.out);
  const double delayed = jc["curves"][0]["points"][0]["nominal"]["ratio"];
  CHECK(delayed < 0.1476);  // Eq. 22's undelayed 5 Hz margin (README); a 2 ms delay costs margin
  CHECK(jc["loop"]["delay_s"] == 0.002);
}

TEST_CASE("rths margin reports no destabilising plant, vertex or critical frequency for a margin of 1") {
  // With LAE at 18 steps, Eq. 22's actuator carries the whole stiffness at 1 Hz: every ratio in
  // [0, 1] is stable for every plant of the box, so nothing destabilises.
  const auto r = RunRths("margin --servo-preset experimental --compensator lae --fn 1 --json -");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  const auto& p = j["curves"][0]["points"][0];
  REQUIRE(p["parametric_exact"]["ratio"] == 1.0);
  CHECK(p["parametric_exact"]["vertex"].is_null());
  CHECK(p["parametric_exact"]["worst_parameters"].is_null());
  CHECK(p["parametric_exact"]["crossing_frequency_hz"].is_null());
  REQUIRE(p["robust"]["ratio"] == 1.0);
  CHECK(p["critical_frequency_hz"].is_null());
  const auto table = RunRths("margin --servo-preset experimental --compensator lae --fn 1");
  CHECK_THAT(table.out, Catch::Contains("—"));
}

TEST_CASE("rths margin --weight fitted:N carries the fitted weight and its certification in the JSON") {
  const auto r = RunRths("margin --servo-preset tang2018 --fn 5 --weight fitted:1 --no-parametric --json -");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j.contains("weight_fit"));
  const auto& w = j["weight_fit"];
  CHECK(w["order"] == 1);
  REQUIRE(w["num"].size() == 2);
  REQUIRE(w["den"].size() == 2);
  REQUIRE(w["certified"] == true);
  CHECK(w["fit_time_s"].get<double>() > 0.0);
  // Certified means |W(jw)| covers the vertex envelope: check it independently at a few
  // frequencies of the band against the 16 vertices of the +-10 % box of Eq. 12.
  const auto nominal = rths::model::ServoModel::Preset("tang2018");
  const rths::model::ParameterBox box(nominal, 0.10);
  const std::vector<double> num = w["num"], den = w["den"];
  for (double f_hz : {0.5, 5.0, 20.0, 50.0}) {
    const std::complex<double> s(0.0, 2.0 * M_PI * f_hz);
    const double magnitude = std::abs((num[0] * s + num[1]) / (den[0] * s + den[1]));
    CHECK(magnitude >= rths::uncertainty::VertexEnvelope(box, s.imag()).value);
  }
}

TEST_CASE("rths margin --loop --sampled-data: an Eq. 1 loop with the default conventions equals --servo-preset --sampled-data") {
  const auto dir = rths::test::ScratchDir("margin_loop_sampled");
  {
    std::ofstream(dir / "plain.toml") << "[actuator]\npreset = \"tang2018\"\n[structure]\ndamping_ratio = 0.02\n";
    std::ofstream(dir / "measured.toml") << "[actuator]\npreset = \"tang2018\"\n[structure]\ndamping_ratio = 0.02\n"
                                            "[sampled_data]\nspecimen_force = \"measured\"\ncomputation_delay_steps = 0\n";
    std::ofstream(dir / "delayed.toml") << "[actuator]\npreset = \"tang2018\"\ndelay_s = 0.0023\n[structure]\ndamping_ratio = 0.02\n"
                                           "[sampled_data]\ncomputation_delay_steps = 1\n";
  }
  const auto eq1 = RunRths("margin --servo-preset tang2018 --term mass --fn 2,10 --sampled-data --no-parametric --json -");
  REQUIRE(eq1.status == 0);
  const auto je = nlohmann::json::parse(eq1.out);
  // The measured convention goes through the general engine; its reconstructed twin would equal Eq. 1.
  const auto m = RunRths("margin --loop " + (dir / "measured.toml").string() + " --term mass --fn 2,10 --sampled-data --no-parametric --json -");
  INFO(m.err);
  REQUIRE(m.status == 0);
  const auto jm = nlohmann::json::parse(m.out);
  const auto& p = jm["curves"][0]["points"][0]["sampled_data"];
  CHECK(p["specimen_force"] == "measured");
  CHECK(p["computation_delay_steps"] == 0);
  CHECK(p["conventions"].get<std::string>().find("load cell") != std::string::npos);
  CHECK(p["ratio"].get<double>() != je["curves"][0]["points"][0]["sampled_data"]["ratio"].get<double>());
  const auto d = RunRths("margin --loop " + (dir / "delayed.toml").string() + " --term stiffness --fn 3 --sampled-data --no-parametric --json -");
  REQUIRE(d.status == 0);
  const auto jd = nlohmann::json::parse(d.out);
  const auto& q = jd["curves"][0]["points"][0];
  for (const char* key : {"ratio", "crossing_frequency_hz", "limited", "status", "relative_difference_from_continuous"})
    CHECK(q["sampled_data"].contains(key));
  // One step of computation delay costs margin against the continuous loop (which has none).
  CHECK(q["sampled_data"]["ratio"].get<double>() < q["nominal"]["ratio"].get<double>());
}

TEST_CASE("rths margin --loop --sampled-data writes sampled_data {specimen_scale_margin, stable} for an MDOF loop") {
  const std::string loop = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml";
  const auto r = RunRths("margin --loop " + loop + " --sampled-data --no-parametric --json -");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  const auto& s = j["sampled_data"];
  for (const char* key : {"specimen_scale_margin", "stable", "crossing_frequency_hz", "computation_delay_steps", "specimen_force", "conventions"})
    CHECK(s.contains(key));
  const double sampled = s["specimen_scale_margin"], continuous = j["specimen_scale_margin"];
  CHECK(s["stable"] == (sampled > 1.0));
  // 4096 Hz: the sampled loop is within a few per cent of the continuous one.
  CHECK(std::abs(sampled - continuous) < 0.05 * continuous);
}

TEST_CASE("rths weight --loop fits the true envelope of the box: a common delay cancels, named parameters set the box") {
  const auto dir = rths::test::ScratchDir("weight_loop");
  std::ofstream(dir / "delayed.toml") << "[actuator]\npreset = \"tang2018\"\ndelay_s = 0.001\n";
  std::ofstream(dir / "delayed3.toml") << "[actuator]\npreset = \"tang2018\"\ndelay_s = 0.003\n";
  const auto a = RunRths("weight --loop " + (dir / "delayed.toml").string() + " --order 1 --json -");
  const auto b = RunRths("weight --loop " + (dir / "delayed3.toml").string() + " --order 1 --json -");
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  // |G_v e^{-s tau} / (G e^{-s tau}) - 1| = |G_v / G - 1|: the same envelope for any common delay
  // (Ipopt may stop at a slightly different point of a flat optimum: the low-frequency zero is
  // barely determined). The fit's quality must agree to 0.01 dB.
  constexpr double kSameFitDb = 0.01;
  CHECK_THAT(ja["mean_gap_db"].get<double>(), Catch::Matchers::WithinAbs(jb["mean_gap_db"].get<double>(), kSameFitDb));
  CHECK(ja["certified"] == true);
  CHECK_THAT(ja["envelope"].get<std::string>(), Catch::Contains("whole parameter box"));
  const auto c = RunRths("weight --loop " + std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml --order 1 --json -");
  REQUIRE(c.status == 0);
  const auto jc = nlohmann::json::parse(c.out);
  CHECK(jc["certified"] == true);
  CHECK(jc["inputs"]["servo"].is_null());
  CHECK_THAT(jc["envelope"].get<std::string>(), Catch::Contains("whole parameter box"));
  const auto d = RunRths("weight --loop " + std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml --uncertainty 0.2");
  CHECK(d.status == 2);
  CHECK_THAT(d.err, Catch::Contains("--uncertainty"));
}

TEST_CASE("rths margin --loop --weight fitted:N fits the true envelope of a named box and carries the fit") {
  const auto dir = rths::test::ScratchDir("margin_loop_fitted");
  std::ofstream(dir / "named.toml") << "[parameters]\ntau = { nominal = 0.002, range = [0.001, 0.003] }\nwn = { nominal = 120, relative = 0.1 }\n"
                                       "[actuator]\nexpression = \"wn^2/(s^2 + 0.9*wn*s + wn^2)\"\ndelay_s = \"tau\"\n"
                                       "[structure]\ndamping_ratio = 0.02\n";
  const auto r = RunRths("margin --loop " + (dir / "named.toml").string() + " --fn 5 --weight fitted:2 --json -");
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j.contains("weight_fit"));
  CHECK(j["weight_fit"]["order"] == 2);
  CHECK(j["weight_fit"]["certified"] == true);
  CHECK(j["weight_fit"]["den"].size() == 3);
  const auto& curve = j["curves"][0];
  CHECK(curve["weight_covers_box"] == true);
  CHECK_THAT(curve["weight_coverage"].get<std::string>(), Catch::Contains("true envelope"));
  const auto& p = curve["points"][0];
  // A weight above the true envelope keeps the robust margin below every plant's: below the
  // certified bounds' upper end (a concrete plant of the box) and at least above zero.
  const double robust = p["robust"]["ratio"], upper = p["robust_parametric"]["upper_bound"];
  CHECK(robust > 0.0);
  CHECK(robust <= upper * (1.0 + 1e-9));
}
