// `rths design` with loops that have a [controller]: the JSON contract, the design's objective
// recomputed by `rths margin --loop` on loop files written with the designed values (by
// --write-loop and by this test), the table, and the one-loop compensator design left as it was.

#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"

namespace fs = std::filesystem;
using rths::test::ReadAll;
using rths::test::RunRths;

namespace {

const std::string kLoops = std::string(RTHS_SOURCE_DIR) + "/studies/loops/";

std::string CaseFile(int c) { return kLoops + fmt::format("benchmark_case{}_sample_controller.toml", c); }

// The certified lower bound of the specimen scale margin `rths margin --loop` reports.
double MarginLowerBound(const std::string& loop_file) {
  const auto r = RunRths("margin --loop " + loop_file + " --json -");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["robust_parametric"]["specimen_scale_margin"]["certified"] == true);
  return j["robust_parametric"]["specimen_scale_margin"]["lower_bound"].get<double>();
}

}  // namespace

TEST_CASE("rths design --loop A --loop B: the shared controller's objective is what rths margin --loop gives on the designed loop files") {
  const fs::path dir = rths::test::ScratchDir("controller_design");
  const fs::path json = dir / "design.json";
  const auto r = RunRths("design --loop " + CaseFile(1) + " --loop " + CaseFile(4) + " --tune feedback.kp --max-evaluations 12 --write-loop " +
                         (dir / "designed").string() + " --json " + json.string());
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(ReadAll(json));
  CHECK(j["command"] == "design");
  CHECK(j["target"] == "controller");
  REQUIRE(j["free"].size() == 1);
  CHECK(j["free"][0]["name"] == "feedback.kp");
  CHECK(j["free"][0]["lower"].get<double>() == 0.2);
  CHECK(j["free"][0]["upper"].get<double>() == 20.0);
  for (const char* key : {"evaluations", "candidates", "status", "message", "better", "certified_better", "active_constraints", "inputs"})
    CHECK(j.contains(key));
  CHECK(j["evaluations"].get<int>() <= 12);
  for (const char* point : {"design", "baseline"}) {
    INFO(point);
    const auto& p = j[point];
    for (const char* key : {"values", "objective", "upper_bound", "feasible", "per_loop"}) CHECK(p.contains(key));
    REQUIRE(p["per_loop"].size() == 2);
    for (const auto& l : p["per_loop"])
      for (const char* key : {"loop", "certified_lower_bound", "upper_bound", "certified", "nominal_margin", "tracking_error", "phase_margin_deg",
                              "tracking_stable", "tracking_box_stable", "feasible", "violated"})
        CHECK(l.contains(key));
  }
  CHECK(j["baseline"]["values"]["feedback.kp"] == 2.0);
  const double kp = j["design"]["values"]["feedback.kp"].get<double>();
  const double objective = j["design"]["objective"].get<double>();
  CHECK(objective >= j["baseline"]["objective"].get<double>());

  // The files --write-loop wrote, through rths margin --loop: the smallest bound is the objective.
  REQUIRE(j["written_loops"].size() == 2);
  double smallest = 1e300;
  for (int i = 0; i < 2; ++i) {
    const std::string written = j["written_loops"][i].get<std::string>();
    const double m = MarginLowerBound(written);
    CHECK(m == j["design"]["per_loop"][i]["certified_lower_bound"].get<double>());
    smallest = std::min(smallest, m);
  }
  CHECK(smallest == objective);

  // The same with loop files written here: the original text with kp replaced.
  for (int c : {1, 4}) {
    std::string text = ReadAll(CaseFile(c));
    const std::string pi = "kind = \"pi\", kp = 2,";
    REQUIRE(text.find(pi) != std::string::npos);
    text.replace(text.find(pi), pi.size(), fmt::format("kind = \"pi\", kp = {:.17g},", kp));
    const fs::path mine = dir / fmt::format("mine_case{}.toml", c);
    std::ofstream(mine) << text;
    CHECK(MarginLowerBound(mine.string()) == j["design"]["per_loop"][c == 1 ? 0 : 1]["certified_lower_bound"].get<double>());
  }
}

TEST_CASE("rths design of a controller prints the loop files' controller beside the design") {
  const auto r = RunRths("design --loop " + CaseFile(2) + " --tune feedback.kp --max-evaluations 6");
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK_THAT(r.out, Catch::Contains("controller design over 1 loops"));
  CHECK_THAT(r.out, Catch::Contains("baseline (the loop files' controller)"));
  CHECK_THAT(r.out, Catch::Contains("feedback.kp"));
  CHECK_THAT(r.out, Catch::Contains("tracking: ") && Catch::Contains("no worse than the baseline"));
  CHECK(r.err.empty());
}

TEST_CASE("rths design --loop with one loop and --compensator is the compensator design it was") {
  const fs::path dir = rths::test::ScratchDir("compensator_design_one_loop");
  std::ofstream(dir / "lab.toml") << "[actuator]\npreset = \"tang2018\"\ndelay_s = 0.001\n[structure]\ndamping_ratio = 0.02\n";
  const auto r = RunRths("design --loop " + (dir / "lab.toml").string() + " --compensator lae --fn 5 --json -");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["command"] == "design");
  CHECK_FALSE(j.contains("target"));
  REQUIRE(j["designs"].size() == 1);
  CHECK(j["designs"][0]["compensator"] == "lae");
}

TEST_CASE("rths design tunes each case's series compensator with the controller (compensator.delay_scale) and writes its delay_s") {
  // Cases 1 and 2 with an LAE compensator each (the sample controller files, kind = "lae"): the
  // delay scale is tuned with kp, each loop's LAE at that multiple of its own estimated delay.
  const fs::path dir = rths::test::ScratchDir("controller_design_compensator");
  std::vector<std::string> files;
  for (int c : {1, 2}) {
    std::string text = ReadAll(CaseFile(c));
    const std::string none = "[compensator]\nkind = \"none\"";
    const auto at = text.find(none);
    REQUIRE(at != std::string::npos);
    text.replace(at, none.size(), "[compensator]\nkind = \"lae\"");
    files.push_back((dir / fmt::format("case{}.toml", c)).string());
    std::ofstream(files.back()) << text;
  }
  const fs::path json = dir / "design.json";
  const auto r = RunRths("design --loop " + files[0] + " --loop " + files[1] + " --tune feedback.kp,compensator.delay_scale " +
                         "--max-tracking-error 0.4 --max-evaluations 40 --write-loop " + (dir / "designed").string() + " --json " + json.string());
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(ReadAll(json));
  REQUIRE(j["free"].size() == 2);
  CHECK(j["free"][1]["name"] == "compensator.delay_scale");
  CHECK(j["free"][1]["lower"].get<double>() == 0.5);
  CHECK(j["free"][1]["upper"].get<double>() == 2.0);
  const double scale = j["design"]["values"]["compensator.delay_scale"];
  CHECK(j["baseline"]["values"]["compensator.delay_scale"] == 1.0);
  CHECK(std::abs(scale - 1.0) > 0.05);  // the search moved the compensator
  for (std::size_t i = 0; i < 2; ++i) {
    INFO(files[i]);
    const auto& design = j["design"]["per_loop"][i];
    const double own = j["baseline"]["per_loop"][i]["compensator_delay_s"];
    CHECK(own > 0.0);
    CHECK_THAT(design["compensator_delay_s"].get<double>(), Catch::Matchers::WithinRel(scale * own, 1e-12));
    // The written file holds that delay and the designed margin, read back by rths margin.
    const std::string written = (dir / "designed" / fmt::format("case{}.toml", i + 1)).string();
    const auto m = nlohmann::json::parse(RunRths("margin --loop " + written + " --json -").out);
    CHECK_THAT(m["compensator"]["inputs"]["delay_s"].get<double>(), Catch::Matchers::WithinRel(design["compensator_delay_s"].get<double>(), 1e-12));
    CHECK(m["compensator"]["delay_source"] != "estimated");
    CHECK_THAT(MarginLowerBound(written), Catch::Matchers::WithinRel(design["certified_lower_bound"].get<double>(), 1e-9));
  }
  CHECK(j["design"]["objective"].get<double>() > j["baseline"]["objective"].get<double>());
  // A loop without a compensator to scale is refused, naming it.
  const auto none = RunRths("design --loop " + CaseFile(1) + " --tune compensator.delay_scale --max-evaluations 4");
  CHECK(none.status == 2);
  CHECK_THAT(none.err, Catch::Contains("compensator.delay_scale") && Catch::Contains("none"));
}

TEST_CASE("rths design tunes a rational block's coefficient: the PI written as numerator/denominator designs as the PI does") {
  // The same controller two ways: kind = "pi" with kp = 2, ki = 95, and the rational block
  // (2 s + 95)/s. Tuning feedback.kp on the one and feedback.numerator[0] on the other is the same
  // search over the same loops: the same design, margins and written numbers.
  const fs::path dir = rths::test::ScratchDir("controller_design_rational");
  std::string text = ReadAll(CaseFile(1));
  const std::string pi = "feedback = { kind = \"pi\", kp = 2, ki = 95 }";
  const auto at = text.find(pi);
  REQUIRE(at != std::string::npos);
  text.replace(at, pi.size(), "feedback = { numerator = [2, 95], denominator = [1, 0] }");
  const std::string rational = (dir / "rational.toml").string();
  std::ofstream(rational) << text;
  const auto a = RunRths("design --loop " + CaseFile(1) + " --tune feedback.kp --max-evaluations 10 --json -");
  const auto b = RunRths("design --loop " + rational + " --tune 'feedback.numerator[0]' --max-evaluations 10 --write-loop " +
                         (dir / "designed").string() + " --json -");
  INFO(a.err << b.err);
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  CHECK(jb["free"][0]["name"] == "feedback.numerator[0]");
  const double value = jb["design"]["values"]["feedback.numerator[0]"];
  CHECK_THAT(value, Catch::Matchers::WithinRel(ja["design"]["values"]["feedback.kp"].get<double>(), 1e-9));
  CHECK_THAT(jb["design"]["objective"].get<double>(), Catch::Matchers::WithinRel(ja["design"]["objective"].get<double>(), 1e-9));
  CHECK_THAT(jb["baseline"]["objective"].get<double>(), Catch::Matchers::WithinRel(ja["baseline"]["objective"].get<double>(), 1e-9));
  CHECK(jb["design"]["objective"].get<double>() > jb["baseline"]["objective"].get<double>());
  // The written file holds the designed coefficient, and rths margin reads the designed margin from it.
  const std::string written = (dir / "designed" / "rational.toml").string();
  CHECK(ReadAll(written).find(fmt::format("numerator = [{}, 95]", value)) != std::string::npos);
  CHECK_THAT(MarginLowerBound(written), Catch::Matchers::WithinRel(jb["design"]["objective"].get<double>(), 1e-9));
  // A coefficient the block lacks, a named number of another kind and a malformed index, each named.
  for (const auto& [tune, says] : {std::pair<const char*, const char*>{"feedback.numerator[2]", "indices 0 to 1"},
                                   {"feedback.kp", "rational"},
                                   {"feedback.numerator[x]", "feedback.numerator[i]"}}) {
    INFO(tune);
    const auto r = RunRths("design --loop " + rational + " --tune '" + tune + "' --max-evaluations 2");
    CHECK(r.status == 2);
    CHECK_THAT(r.err, Catch::Contains(says));
  }
}
