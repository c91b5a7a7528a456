#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"

using rths::test::RunRths;

namespace {

/// Eq. (1) coefficients of an actuator that is neither preset: pole pairs at 25 Hz (damping 0.7)
/// and 60 Hz (0.35), multiplied out.
std::string OwnActuatorFlag() {
  constexpr double kTwoPi = 6.283185307179586;
  const double w1 = kTwoPi * 25.0, z1 = 0.7, w2 = kTwoPi * 60.0, z2 = 0.35;
  return fmt::format("{:.17g},{:.17g},{:.17g},{:.17g}", 2.0 * z1 * w1 + 2.0 * z2 * w2,
                     w1 * w1 + w2 * w2 + 4.0 * z1 * z2 * w1 * w2, 2.0 * z1 * w1 * w2 * w2 + 2.0 * z2 * w2 * w1 * w1,
                     w1 * w1 * w2 * w2);
}

/// The margins are found to ~1e-6 in the ratio (margins.hpp); orderings are checked to that.
constexpr double kMarginResolution = 1e-6;
/// JSON numbers are printed with round-trip precision; conservatism is recomputed from them.
constexpr double kConservatismRounding = 1e-12;

}  // namespace

TEST_CASE("rths conservatism writes the documented JSON per point, from one fit for all terms") {
  const auto dir = rths::test::ScratchDir("conservatism_json");
  const auto file = (dir / "c.json").string();
  const auto r = RunRths("conservatism --servo " + OwnActuatorFlag() + " --term all --fn 1,6,14 --orders 1-4 --json " + file);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(rths::test::ReadAll(file));
  CHECK(j["command"] == "conservatism");
  CHECK(j["fit_runs"] == 1);
  CHECK(j["weights_fitted"] == 4);
  REQUIRE(j["terms"].size() == 3);
  for (const auto& term : j["terms"]) {
    REQUIRE(term["points"].size() == 3);
    for (const auto& p : term["points"]) {
      INFO(term["term"] << " " << p.dump());
      for (const char* key : {"fn_hz", "parametric", "paper", "envelope", "fitted", "min_conservatism"}) CHECK(p.contains(key));
      const double parametric = p["parametric"];
      for (const char* w : {"paper", "envelope"}) {
        const double ratio = p[w]["ratio"];
        CHECK_THAT(p[w]["conservatism"].get<double>(), Catch::WithinAbs(1.0 - ratio / parametric, kConservatismRounding));
      }
      REQUIRE(p["fitted"].size() == 4);
      double best_certified = -1.0;
      for (int k = 0; k < 4; ++k) {
        const auto& f = p["fitted"][k];
        CHECK(f["order"] == k + 1);
        for (const char* key : {"ratio", "conservatism", "certified", "mean_gap_db"}) CHECK(f.contains(key));
        CHECK_THAT(f["conservatism"].get<double>(),
                   Catch::WithinAbs(1.0 - f["ratio"].get<double>() / parametric, kConservatismRounding));
        if (f["certified"].get<bool>()) best_certified = std::max(best_certified, f["ratio"].get<double>());
      }
      const auto& m = p["min_conservatism"];
      REQUIRE(m["ratio"].is_number());
      const double best = m["ratio"];
      CHECK(best <= parametric + kMarginResolution);
      CHECK(best <= p["envelope"]["ratio"].get<double>() + kMarginResolution);
      CHECK(best >= best_certified);
      CHECK_THAT(m["conservatism"].get<double>(), Catch::WithinAbs(1.0 - best / parametric, kConservatismRounding));
      if (m["weight"] == "fitted") CHECK(p["fitted"][m["order"].get<int>() - 1]["certified"] == true);
    }
  }
}

TEST_CASE("rths conservatism takes a single order and prints a table without --json") {
  const auto r = RunRths("conservatism --servo-preset tang2018 --term mass --fn 5 --orders 2");
  REQUIRE(r.status == 0);
  CHECK_THAT(r.out, Catch::Contains("mass minimum-conservatism margin") && Catch::Contains("fitted:2") &&
                        !Catch::Contains("fitted:1") && Catch::Contains("floor of the disk model"));
}

TEST_CASE("rths conservatism --fit-band auto reports the auto-band fits beside the uniform ones") {
  const auto dir = rths::test::ScratchDir("conservatism_auto");
  const auto file = (dir / "c.json").string();
  const auto r = RunRths("conservatism --servo-preset tang2018 --term stiffness --fn 5 --orders 2 --fit-band auto --json " + file);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(rths::test::ReadAll(file));
  CHECK(j["fit_runs"] == 2);  // the uniform fit and the one band around 5 Hz
  const auto& p = j["terms"][0]["points"][0];
  REQUIRE(p["fitted_auto"].size() == 1);
  const double lo = p["auto_band_hz"][0], hi = p["auto_band_hz"][1];
  const double fc = p["envelope"]["critical_frequency_hz"];
  CHECK(lo < fc);
  CHECK(hi > fc);
  const bool beats = p["fitted_auto"][0]["certified"].get<bool>() &&
                     p["fitted_auto"][0]["ratio"].get<double>() > p["fitted"][0]["ratio"].get<double>() + kMarginResolution;
  CHECK(p["auto_beats_uniform"] == beats);
}

namespace {
// The benchmark's SDOF rig (studies/loops/benchmark_actuator_sdof.toml) with its actuator written as
// numerator/denominator formulas, the denominator multiplied out by hand.
std::string BenchmarkSdofAsRational() {
  std::ifstream in(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_actuator_sdof.toml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string expr = "expression = \"gain*a1b0/((s^2+beta1*s+beta2)*((s+a3)*(me*s^2+ce*s+ke)+a2*s)+a1b0)\"";
  const std::string rational =
      "numerator = [\"gain*a1b0\"]\n"
      "denominator = [\"me\", \"ce + a3*me + beta1*me\", \"ke + a3*ce + a2 + beta1*(ce + a3*me) + beta2*me\",\n"
      "  \"a3*ke + beta1*(ke + a3*ce + a2) + beta2*(ce + a3*me)\", \"beta1*a3*ke + beta2*(ke + a3*ce + a2)\", \"beta2*a3*ke + a1b0\"]";
  text.replace(text.find(expr), expr.size(), rational);
  return text;
}
}  // namespace

TEST_CASE("rths conservatism --loop of a loop outside Eq. 1 sets each weight against the certified box bounds, one answer per spelling") {
  const auto dir = rths::test::ScratchDir("conservatism_loop");
  std::ofstream(dir / "rational.toml") << BenchmarkSdofAsRational();
  const std::string expression = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_actuator_sdof.toml";
  const auto a = RunRths("conservatism --loop " + expression + " --fn 2 --orders 1 --json -");
  const auto b = RunRths("conservatism --loop " + (dir / "rational.toml").string() + " --fn 2 --orders 1 --json -");
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  REQUIRE(ja["terms"].size() == 1);  // the file's own term
  const auto& p = ja["terms"][0]["points"][0];
  for (const char* key : {"fn_hz", "parametric", "robust_parametric", "vertex_bound", "paper", "envelope", "fitted", "min_conservatism"})
    CHECK(p.contains(key));
  CHECK(p["parametric"].is_null());  // no exact box margin outside Eq. 1
  const auto& bound = p["robust_parametric"];
  REQUIRE(bound["certified"] == true);
  const double lo = bound["lower_bound"], up = bound["upper_bound"];
  CHECK(lo <= up);
  // A weight that covers the box gives a margin no plant of the box contradicts: at most the upper bound.
  std::vector<nlohmann::json> entries = {p["paper"], p["envelope"]};
  for (const auto& f : p["fitted"]) entries.push_back(f);
  for (const auto& e : entries) {
    const double r = e["ratio"];
    if (e["covers_box"] == true) CHECK(r <= up * (1.0 + 1e-9));
    // 1 - r/p grows with p, so over p in [lo, up] it is least at lo.
    CHECK(e["conservatism"].get<double>() == Approx(1.0 - r / lo).epsilon(1e-12));
    CHECK(e["conservatism_at_most"].get<double>() == Approx(1.0 - r / up).epsilon(1e-12));
    CHECK(e["conservatism"].get<double>() <= e["conservatism_at_most"].get<double>());
  }
  CHECK(p["envelope"]["covers_box"] == true);
  const auto& best = p["min_conservatism"];
  REQUIRE(best["weight"] != "none");
  for (const auto& f : p["fitted"])
    if (f["certified"] == true) CHECK(best["ratio"].get<double>() >= f["ratio"].get<double>());
  // The same rig written as numerator/denominator formulas: the same numbers.
  const auto& q = jb["terms"][0]["points"][0];
  CHECK(q["robust_parametric"]["lower_bound"].get<double>() == Approx(lo).epsilon(1e-6));
  CHECK(q["robust_parametric"]["upper_bound"].get<double>() == Approx(up).epsilon(1e-6));
  for (const char* key : {"paper", "envelope"}) CHECK(q[key]["ratio"].get<double>() == Approx(p[key]["ratio"].get<double>()).epsilon(1e-6));
  CHECK(q["fitted"][0]["ratio"].get<double>() == Approx(p["fitted"][0]["ratio"].get<double>()).epsilon(1e-6));
  CHECK(q["min_conservatism"]["ratio"].get<double>() == Approx(best["ratio"].get<double>()).epsilon(1e-6));
  // An MDOF loop is sent to `rths margin --loop`.
  const auto mdof = RunRths("conservatism --loop " + std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml --fn 2");
  CHECK(mdof.status == 2);
  CHECK_THAT(mdof.err, Catch::Contains("MDOF") && Catch::Contains("rths margin --loop"));
}
