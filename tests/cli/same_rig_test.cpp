// One rig written in several ways must give one answer, through every command. The loops here
// are drawn at random by a generator of this test (stable actuators of order 2-6, with and
// without a transport delay, 1-4 uncertain named parameters, random compensators) and written
// out as TOML text by hand, independently of the loop reader under test.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <complex>
#include <fstream>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"

using rths::test::RunRths;

namespace {

constexpr double kPi = 3.14159265358979323846;

// The probe of the report: Eq. 22's actuator with a0 uncertain over [0.6, 1.4] x nominal.
const char* const kProbeParameters = "[parameters]\na0 = { nominal = 1.942e10, range = [1.1652e10, 2.7188e10] }\n";
const char* const kProbeStructure = "[structure]\ndamping_ratio = 0.02\n[specimen]\nterm = \"stiffness\"\n";

std::string Probe(const std::string& actuator) { return std::string(kProbeParameters) + "[actuator]\n" + actuator + "\n" + kProbeStructure; }

std::string Write(const std::filesystem::path& dir, const std::string& name, const std::string& text) {
  const auto path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

nlohmann::json Json(const std::string& args) {
  const auto r = RunRths("--reproducible " + args + " --json -");
  INFO(args << "\n" << r.err);
  REQUIRE(r.status == 0);
  return nlohmann::json::parse(r.out);
}

// `rths study FILE` into `out` (no LaTeX) and its summary, which must come with exit status 0.
nlohmann::json StudyJson(const std::string& study, const std::filesystem::path& out) {
  const auto r = RunRths("--reproducible study " + study + " --out " + out.string() + " --no-latex --quiet --json -");
  INFO(r.err);
  REQUIRE(r.status == 0);
  return nlohmann::json::parse(r.out);
}

// Eq. 22's coefficients a3..a0 and its Eq. 13 box (+-10 %) written as four named parameters.
constexpr double kEq22[4] = {954.5, 5.712e5, 1.716e8, 1.942e10};
std::string Eq22BoxAsNamedParameters() {
  const char* names[4] = {"a3", "a2", "a1", "a0"};
  std::string parameters = "[parameters]\n";
  for (int k = 0; k < 4; ++k)
    parameters += fmt::format("{} = {{ nominal = {:.17g}, range = [{:.17g}, {:.17g}] }}\n", names[k], kEq22[k], 0.9 * kEq22[k], 1.1 * kEq22[k]);
  return parameters;
}

// Every key path of `j` (arrays by index), for comparing key sets.
void Keys(const nlohmann::json& j, const std::string& at, std::set<std::string>* out) {
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) {
      out->insert(at + "/" + k);
      Keys(v, at + "/" + k, out);
    }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) Keys(j[i], at + "/" + std::to_string(i), out);
  }
}

// Numbers agree to `tolerance` relative, strings and booleans exactly, null with null; `skip`
// names top-level keys that describe the spelling itself (the input echo, the engine).
void Same(const nlohmann::json& a, const nlohmann::json& b, const std::string& at, double tolerance, std::string* why) {
  if (!why->empty()) return;
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    if (!(std::abs(x - y) <= tolerance * std::max({1e-300, std::abs(x), std::abs(y)})))
      *why = fmt::format("{}: {:.17g} vs {:.17g}", at, x, y);
  } else if (a.is_object() && b.is_object()) {
    // Work counters say how a search went (how many sub-boxes or plants it visited), not what it
    // found: a last-digit difference of the spelling may send a pattern search one step further.
    static const std::set<std::string> kWork = {"boxes", "plants_evaluated", "margins_evaluated", "frequencies_evaluated"};
    for (const auto& [k, v] : a.items())
      if (b.contains(k) && !kWork.count(k)) Same(v, b[k], at + "/" + k, tolerance, why);
  } else if (a.is_array() && b.is_array()) {
    if (a.size() != b.size()) *why = fmt::format("{}: {} vs {} items", at, a.size(), b.size());
    for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) Same(a[i], b[i], at + "/" + std::to_string(i), tolerance, why);
  } else if (a != b) {
    *why = at + ": " + a.dump() + " vs " + b.dump();
  }
}

// The JSON of one spelling against another's: identical key sets, equal values, except the
// spelling's own echo.
void RequireSameAnswer(nlohmann::json a, nlohmann::json b, double tolerance, const std::vector<std::string>& skip = {"loop", "engine"}) {
  for (const auto& k : skip) {
    a.erase(k);
    b.erase(k);
  }
  std::set<std::string> ka, kb;
  Keys(a, "", &ka);
  Keys(b, "", &kb);
  CHECK(ka == kb);
  std::string why;
  Same(a, b, "", tolerance, &why);
  INFO(why);
  CHECK(why.empty());
}

// A random stable actuator: a monic denominator of order n (pairs wn^2 + 2 zeta wn s + s^2 and
// real poles), DC gain 1, and which coefficient each uncertain parameter multiplies.
struct RandomLoop {
  int order = 0;
  std::vector<double> den;  // descending, den[0] = 1
  struct Parameter {
    std::string name;
    int coefficient = 0;  // index into den it multiplies (0 < index <= order); `order` also scales the numerator
    double lower = 0.0, upper = 0.0;
    double sigma = 0.0;  // > 0: written as a sigma (box nominal +- sigma)
  };
  std::vector<Parameter> parameters;
  double delay_s = 0.0;
  bool delay_parameter = false;  // delay_s = "tau", tau uncertain over [delay/2, 1.5 delay]
  std::string compensator = "none";
};

std::vector<double> Multiply(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> c(a.size() + b.size() - 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) c[i + j] += a[i] * b[j];
  return c;
}

RandomLoop Draw(std::mt19937_64& g) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  RandomLoop l;
  l.order = 2 + static_cast<int>(g() % 5);
  l.den = {1.0};
  for (int k = 0; k + 1 < l.order; k += 2) {
    const double wn = 2.0 * kPi * (15.0 + 105.0 * u(g)), zeta = 0.3 + 0.6 * u(g);
    l.den = Multiply(l.den, {1.0, 2.0 * zeta * wn, wn * wn});
  }
  if (l.order % 2 == 1) l.den = Multiply(l.den, {1.0, 2.0 * kPi * (15.0 + 185.0 * u(g))});
  const int uncertain = 1 + static_cast<int>(g() % 4);
  std::vector<int> coefficients;
  for (int k = 1; k <= l.order; ++k) coefficients.push_back(k);
  std::shuffle(coefficients.begin(), coefficients.end(), g);
  const bool delayed = u(g) < 0.5;
  if (delayed) l.delay_s = 0.0005 + 0.0035 * u(g);
  l.delay_parameter = delayed && uncertain >= 2 && u(g) < 0.5;
  const int in_coefficients = std::min<int>(l.order, uncertain - (l.delay_parameter ? 1 : 0));
  for (int j = 0; j < in_coefficients; ++j) {
    RandomLoop::Parameter p;
    p.name = "q" + std::to_string(j + 1);
    p.coefficient = coefficients[static_cast<std::size_t>(j)];
    if (u(g) < 0.7) {
      p.lower = 1.0 - 0.15 * u(g);
      p.upper = 1.0 + 0.15 * u(g);
    } else {
      p.sigma = 0.02 + 0.04 * u(g);
    }
    l.parameters.push_back(p);
  }
  const char* kinds[] = {"none", "lae", "ic", "plc"};
  l.compensator = kinds[g() % 4];
  return l;
}

std::string ParametersToml(const RandomLoop& l, bool sigma_as_range) {
  std::string t = "[parameters]\n";
  for (const auto& p : l.parameters) {
    if (p.sigma > 0.0 && !sigma_as_range)
      t += fmt::format("{} = {{ nominal = 1.0, sigma = {:.17g} }}\n", p.name, p.sigma);
    else if (p.sigma > 0.0)
      t += fmt::format("{} = {{ nominal = 1.0, range = [{:.17g}, {:.17g}] }}\n", p.name, 1.0 - p.sigma, 1.0 + p.sigma);
    else
      t += fmt::format("{} = {{ nominal = 1.0, range = [{:.17g}, {:.17g}] }}\n", p.name, p.lower, p.upper);
  }
  if (l.delay_parameter) t += fmt::format("tau = {{ nominal = {:.17g}, range = [{:.17g}, {:.17g}] }}\n", l.delay_s, 0.5 * l.delay_s, 1.5 * l.delay_s);
  return t;
}

// Coefficient k of the denominator (and the numerator's, for k = order) as a formula.
std::string Coefficient(const RandomLoop& l, int k) {
  std::string f = fmt::format("{:.17g}", l.den[static_cast<std::size_t>(k)]);
  for (const auto& p : l.parameters)
    if (p.coefficient == k) f += "*" + p.name;
  return f;
}

std::string Tail(const RandomLoop& l) {
  std::string t;
  if (l.delay_parameter) t += "delay_s = \"tau\"\n";
  else if (l.delay_s > 0.0) t += fmt::format("delay_s = {:.17g}\n", l.delay_s);
  t += "[structure]\ndamping_ratio = 0.03\n[specimen]\nterm = \"stiffness\"\n";
  if (l.compensator != "none") t += fmt::format("[compensator]\nkind = \"{}\"\n", l.compensator);
  return t;
}

// numerator = [...] / denominator = [...], formulas per coefficient.
std::string AsRational(const RandomLoop& l, bool sigma_as_range = false) {
  std::string num = "\"" + Coefficient(l, l.order) + "\"", den = "\"1\"";
  for (int k = 1; k <= l.order; ++k) den += ", \"" + Coefficient(l, k) + "\"";
  return ParametersToml(l, sigma_as_range) + "[actuator]\nnumerator = [" + num + "]\ndenominator = [" + den + "]\n" + Tail(l);
}

// expression = "(...)/(s^n + ...)", one formula; the denominator's terms in a shuffled order.
std::string AsExpression(const RandomLoop& l, std::mt19937_64& g) {
  std::vector<std::string> terms{fmt::format("s^{}", l.order)};
  for (int k = 1; k <= l.order; ++k) {
    const int power = l.order - k;
    terms.push_back(Coefficient(l, k) + (power == 0 ? "" : power == 1 ? "*s" : fmt::format("*s^{}", power)));
  }
  std::shuffle(terms.begin(), terms.end(), g);
  std::string den;
  for (const auto& t : terms) den += (den.empty() ? "" : " + ") + t;
  return ParametersToml(l, false) + "[actuator]\nexpression = \"(" + Coefficient(l, l.order) + ")/(" + den + ")\"\n" + Tail(l);
}

// coefficients = [a3, a2, a1, a0] (Eq. 1 form), for a fourth-order actuator.
std::string AsCoefficients(const RandomLoop& l) {
  std::string c;
  for (int k = 1; k <= 4; ++k) c += (k > 1 ? ", " : "") + std::string("\"") + Coefficient(l, k) + "\"";
  return ParametersToml(l, false) + "[actuator]\ncoefficients = [" + c + "]\n" + Tail(l);
}

}  // namespace

TEST_CASE("The reported probe: one certified bound in every spelling and no command computes it over another box") {
  const auto dir = rths::test::ScratchDir("same_rig_probe");
  const std::vector<std::string> files = {
      Write(dir, "coefficients.toml", Probe("coefficients = [954.5, 5.712e5, 1.716e8, \"a0\"]")),
      Write(dir, "rational.toml", Probe("numerator = [\"a0\"]\ndenominator = [1, 954.5, 5.712e5, 1.716e8, \"a0\"]")),
      Write(dir, "expression.toml", Probe("expression = \"a0/(s^4 + 954.5*s^3 + 5.712e5*s^2 + 1.716e8*s + a0)\"")),
  };
  std::vector<nlohmann::json> answers;
  for (const auto& f : files) answers.push_back(Json("margin --loop " + f + " --fn 5"));
  const auto& p = answers[0]["curves"][0]["points"][0];
  const auto& rp = p["robust_parametric"];
  REQUIRE(rp["certified"] == true);
  // The bound over the file's own box (0.6 to 1.4 x a0), not over the Eq. 13 +-10 % box (0.1225).
  CHECK(std::round(rp["lower_bound"].get<double>() * 1e4) / 1e4 == Approx(0.0962).margin(1e-12));
  CHECK(p["parametric_exact"].is_null());
  CHECK(answers[0]["engine"]["eq1_family"] == false);
  for (std::size_t i = 1; i < answers.size(); ++i) {
    INFO(files[i]);
    RequireSameAnswer(answers[0], answers[i], 1e-9);
  }
  // Monte Carlo over the file's box at the certified bound finds no unstable plant; above the
  // vertex bound it finds some.
  const double lower = rp["lower_bound"], vertex = p["vertex_bound"]["ratio"];
  for (const auto& f : files) {
    const auto below = Json(fmt::format("montecarlo --loop {} --fn 5 --ratio {:.17g} --samples 5000 --seed 3", f, 0.999 * lower));
    CHECK(below["unstable"] == 0);
  }
  const auto above = Json(fmt::format("montecarlo --loop {} --fn 5 --ratio {:.17g} --samples 5000 --seed 3", files[0], 1.01 * vertex));
  CHECK(above["unstable"].get<int>() > 0);
  // conservatism sets its weights against the loop's own box, never the Eq. 13 box: the same
  // certified bound as margin's, in every spelling.
  for (const auto& f : files) {
    const auto c = Json("conservatism --fn 5 --orders 1 --loop " + f);
    INFO(f);
    const auto& point = c["terms"][0]["points"][0];
    CHECK(c["engine"]["eq1_family"] == false);
    CHECK(point["robust_parametric"]["certified"] == true);
    CHECK(point["robust_parametric"]["lower_bound"].get<double>() == Approx(lower).epsilon(1e-9));
  }
  // design works on the loop's own box: its parametric objective is the certified lower bound,
  // the same in every spelling, and Monte Carlo over the box at 0.999 x it finds no unstable plant
  // with the designed compensator.
  std::vector<nlohmann::json> designs;
  for (const auto& f : files) designs.push_back(Json("design --loop " + f + " --compensator lae --fn 5 --objective parametric"));
  const auto& d = designs[0]["designs"][0];
  CHECK_THAT(d["margin_method"].get<std::string>(), Catch::Contains("certified lower bound"));
  for (std::size_t i = 1; i < designs.size(); ++i) RequireSameAnswer(designs[0], designs[i], 1e-9);
  const double designed = d["parametric_exact"], tau = d["parameters"]["tau_s"];
  CHECK(designed > lower);  // the compensator raises the certified margin
  const std::string compensated = Write(dir, "compensated.toml", Probe("coefficients = [954.5, 5.712e5, 1.716e8, \"a0\"]") +
                                                                     fmt::format("[compensator]\nkind = \"lae\"\ndelay_s = {:.17g}\n", tau));
  const auto checked = Json("margin --loop " + compensated + " --fn 5");
  CHECK(checked["curves"][0]["points"][0]["robust_parametric"]["lower_bound"].get<double>() == Approx(designed).epsilon(1e-9));
  const auto mc = Json(fmt::format("montecarlo --loop {} --fn 5 --ratio {:.17g} --samples 5000 --seed 5", compensated, 0.999 * designed));
  CHECK(mc["unstable"] == 0);
}

namespace {

// The release suite checks 50 loops with 20,000 draws each and five of them as studies; the
// sanitizer build (ten times slower) checks 10 with 2,000 and one study, which exercises the same code.
#ifdef RTHS_SANITIZED
constexpr int kLoopsPerCase = 2;
constexpr int kDraws = 2000;
constexpr bool kStudyInEveryRange = false;  // the study of loop 0 only
#else
constexpr int kLoopsPerCase = 10;
constexpr int kDraws = 20000;
constexpr bool kStudyInEveryRange = true;
#endif

struct Coverage {
  int fourth_order = 0, delayed = 0, compensated = 0, certified = 0, sampled = 0, refused = 0;
};

// Loop i of the generator (each from its own seed, so that the ranges of loops can run in
// parallel) written in each spelling that applies, and the natural frequency it is tested at; the
// generator goes on from there.
struct RandomRig {
  RandomLoop loop;
  std::vector<std::string> files;  // numerator/denominator, expression, and Eq. 1 coefficients for order 4
  double fn_hz = 0.0;
  std::mt19937_64 generator;
};

RandomRig WriteRandomRig(const std::filesystem::path& dir, int i) {
  RandomRig r;
  r.generator.seed(20261220 + static_cast<std::uint64_t>(i));
  r.loop = Draw(r.generator);
  r.files = {Write(dir, fmt::format("{}_rational.toml", i), AsRational(r.loop)),
             Write(dir, fmt::format("{}_expression.toml", i), AsExpression(r.loop, r.generator))};
  if (r.loop.order == 4) r.files.push_back(Write(dir, fmt::format("{}_coefficients.toml", i), AsCoefficients(r.loop)));
  r.fn_hz = 2.0 + 8.0 * std::uniform_real_distribution<double>(0.0, 1.0)(r.generator);
  return r;
}

// Loops first .. first + count - 1 of the generator (each from its own seed, so that the cases
// below can run in parallel): every spelling gives one JSON answer, and Monte Carlo at 0.999 x the
// certified lower bound finds no unstable plant of the box.
void CheckRandomLoops(int first, int count, Coverage* seen) {
  const auto dir = rths::test::ScratchDir(fmt::format("same_rig_random_{}", first));
  for (int i = first; i < first + count; ++i) {
    RandomRig rig = WriteRandomRig(dir, i);
    const RandomLoop& l = rig.loop;
    const std::vector<std::string>& files = rig.files;
    const double fn = rig.fn_hz;
    std::mt19937_64& g = rig.generator;
    seen->fourth_order += l.order == 4;
    seen->delayed += l.delay_s > 0.0;
    seen->compensated += l.compensator != "none";
    const std::string flags = fmt::format(" --fn {:.17g} --term all", fn);
    const nlohmann::json reference = Json("margin --loop " + files[0] + flags);
    for (std::size_t k = 1; k < files.size(); ++k) {
      INFO("loop " << i << ": " << files[k] << "\n" << rths::test::ReadAll(files[k]));
      RequireSameAnswer(reference, Json("margin --loop " + files[k] + flags), 1e-9);
    }
    // A certificate is never contradicted: the vertex bound is never below the lower bound, and
    // (for one term of each loop, drawn at random) no unstable plant among kDraws draws from the
    // box at 0.999 x the lower bound. A sigma's box is its nominal +- sigma: the draws are uniform
    // over that box (the file written with ranges), not normal.
    const std::string box_file = Write(dir, fmt::format("{}_box.toml", i), AsRational(l, true));
    const std::size_t sampled_term = g() % 3;
    for (std::size_t t = 0; t < reference["curves"].size(); ++t) {
      const auto& curve = reference["curves"][t];
      const auto& p = curve["points"][0];
      INFO("loop " << i << " " << curve["term"] << "\n" << rths::test::ReadAll(box_file));
      REQUIRE(p["robust_parametric"].is_object());
      const auto& rp = p["robust_parametric"];
      if (rp["certified"] != true) continue;
      ++seen->certified;
      const double lower = rp["lower_bound"];
      CHECK(p["vertex_bound"]["ratio"].get<double>() >= lower);
      CHECK(rp["upper_bound"].get<double>() >= lower);
      if (t != sampled_term || !(lower > 0.0)) continue;
      ++seen->sampled;
      const auto mc = Json(fmt::format("montecarlo --loop {} --fn {:.17g} --term {} --ratio {:.17g} --samples {} --seed {}", box_file, fn,
                                       curve["term"].get<std::string>(), 0.999 * lower, kDraws, i + 1));
      CHECK(mc["samples"] == kDraws);
      CHECK(mc["unstable"] == 0);
    }
  }
}

}  // namespace

TEST_CASE("Same rig in any spelling (random loops 0-9): one JSON answer and certificates that hold under Monte Carlo") {
  Coverage seen;
  CheckRandomLoops(0, kLoopsPerCase, &seen);
  // Monte Carlo ran on at least one certified bound.
  CHECK(seen.sampled >= 1);
}
TEST_CASE("Same rig in any spelling (random loops 10-19)") {
  Coverage seen;
  CheckRandomLoops(10, kLoopsPerCase, &seen);
}
TEST_CASE("Same rig in any spelling (random loops 20-29)") {
  Coverage seen;
  CheckRandomLoops(20, kLoopsPerCase, &seen);
}
TEST_CASE("Same rig in any spelling (random loops 30-39)") {
  Coverage seen;
  CheckRandomLoops(30, kLoopsPerCase, &seen);
}
TEST_CASE("Same rig in any spelling (random loops 40-49)") {
  Coverage seen;
  CheckRandomLoops(40, kLoopsPerCase, &seen);
}

namespace {

// A study of the loop file `file` as a [[loop]]: its min_conservatism, compensator_design,
// monte_carlo and virtual_rths analyses write to summary.json what rths conservatism, design,
// montecarlo and simulate write for the same loop (the study's row labels and input echoes aside).
void CheckStudyOfLoop(const std::filesystem::path& dir, int i, const std::string& file, double fn, double ratio, const std::string& kind,
                      const std::string& gm) {
  const std::string study = Write(dir, fmt::format("{}_study.toml", i), fmt::format(R"([study]
title = "random loop {0}"
[[loop]]
name = "r"
file = "{1}"
[[analysis]]
kind = "min_conservatism"
id = "c"
loop = "r"
fn_hz = [{2:.17g}]
[[analysis]]
kind = "compensator_design"
id = "d"
loop = "r"
fn_hz = [{2:.17g}]
compensators = ["{4}"]
[[analysis]]
kind = "monte_carlo"
id = "m"
loop = "r"
fn_hz = [{2:.17g}]
ratios = [{3:.17g}]
samples = 400
compensators = ["{4}"]
[[analysis]]
kind = "virtual_rths"
id = "v"
loop = "r"
fn_hz = [{2:.17g}]
ratios = [{3:.17g}]
compensators = ["{4}"]
ground_motion = "{5}"
pga = 1
)", i, std::filesystem::path(file).filename().string(), fn, ratio, kind, gm));
  const auto run = RunRths("--reproducible study " + study + " --out " + (dir / fmt::format("{}_study", i)).string() + " --no-latex --quiet --json -");
  INFO("loop " << i << " as a study\n" << rths::test::ReadAll(study) << "\n" << run.err);
  // A study of a rig a weight cannot cover refuses it as rths conservatism does.
  const auto conservatism = RunRths(fmt::format("--reproducible conservatism --fn {:.17g} --loop {} --json -", fn, file));
  if (conservatism.status != 0) {
    CHECK(run.status != 0);
    return;
  }
  REQUIRE(run.status == 0);
  const auto summary = nlohmann::json::parse(run.out);
  REQUIRE(summary["analyses"].size() == 4);
  const auto& c = summary["analyses"][0]["results"];
  const auto& d = summary["analyses"][1]["results"];
  const auto& m = summary["analyses"][2]["results"]["rows"];
  const auto& v = summary["analyses"][3]["results"]["runs"];
  RequireSameAnswer(nlohmann::json::parse(conservatism.out), c, 1e-9, {"command", "inputs", "loop", "engine"});
  RequireSameAnswer(Json(fmt::format("design --compensator {} --fn {:.17g} --loop {}", kind, fn, file)), d, 1e-9,
                    {"command", "inputs", "loop", "engine", "delay_steps", "weight"});
  REQUIRE(m.size() == 1);
  RequireSameAnswer(Json(fmt::format("montecarlo --fn {:.17g} --ratio {:.17g} --samples 400 --compensator {} --quiet --loop {}", fn, ratio, kind, file)),
                    m[0], 1e-9, {"command", "engine", "loop", "ratio_source", "request", "specimen_scale", "compensator"});
  REQUIRE(v.size() == 1);
  RequireSameAnswer(Json(fmt::format("simulate --fn {:.17g} --ratio {:.17g} --ground-motion {} --pga 1 --compensator {} --loop {}", fn, ratio, gm, kind, file)),
                    v[0], 1e-9,
                    {"command", "engine", "histories_csv", "inputs", "loop", "compensator", "compensator_design", "damping_ratio", "fn_hz", "ratio", "term"});
}

// Loops first .. first + count - 1 again, through every other command that takes a loop:
// montecarlo, weight, conservatism, design, simulate and compensator. Each spelling gives the JSON
// of the first (numbers to 1e-9, identical key sets), the spelling's own echo aside; the first
// loop of the range also as a study.
void CheckEveryCommand(int first, int count, Coverage* seen) {
  const auto dir = rths::test::ScratchDir(fmt::format("same_rig_commands_{}", first));
  const std::string gm = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
  const std::vector<std::string> skip = {"command", "inputs", "loop", "engine"};
  for (int i = first; i < first + count; ++i) {
    const RandomRig rig = WriteRandomRig(dir, i);
    const RandomLoop& l = rig.loop;
    const std::vector<std::string>& files = rig.files;
    const double fn = rig.fn_hz;
    // The nominal margin of the stiffness term, from the first spelling: the virtual RTHS runs at
    // half of it, a stable loop.
    const auto margin = Json(fmt::format("margin --loop {} --fn {:.17g} --term stiffness", files[0], fn));
    const double nominal = margin["curves"][0]["points"][0]["nominal"]["ratio"];
    REQUIRE(nominal > 0.0);
    const std::string kind = l.compensator == "none" ? "lae" : l.compensator;
    const std::vector<std::string> commands = {
        fmt::format("montecarlo --fn {:.17g} --term stiffness --ratio nominal --samples 400 --seed {} --quiet", fn, i + 1),
        "weight --order 1 --quiet",
        fmt::format("conservatism --fn {:.17g} --term stiffness --orders 1", fn),
        fmt::format("design --compensator {} --fn {:.17g} --objective nominal", kind, fn),
        fmt::format("simulate --fn {:.17g} --ratio {:.17g} --ground-motion {} --pga 1 --pad 2", fn, 0.5 * nominal, gm),
        "compensator --kind " + kind,
    };
    for (const auto& command : commands) {
      // A command may refuse a rig (exit status 2: a weight cannot cover a box whose plants cross
      // the imaginary axis); then every spelling refuses it with the same message.
      auto run = [&](const std::string& file) {
        auto r = RunRths("--reproducible " + command + " --loop " + file + " --json -");
        for (auto at = r.err.find(file); at != std::string::npos; at = r.err.find(file)) r.err.replace(at, file.size(), "FILE");
        return r;
      };
      const auto reference = run(files[0]);
      INFO("loop " << i << ": " << command << "\n" << reference.err);
      REQUIRE((reference.status == 0 || reference.status == 2));
      if (reference.status == 2) {
        CHECK((command.rfind("weight", 0) == 0 || command.rfind("conservatism", 0) == 0));
        ++seen->refused;
      }
      for (std::size_t k = 1; k < files.size(); ++k) {
        INFO("on " << files[k] << "\n" << rths::test::ReadAll(files[k]));
        const auto other = run(files[k]);
        REQUIRE(other.status == reference.status);
        if (reference.status == 0) RequireSameAnswer(nlohmann::json::parse(reference.out), nlohmann::json::parse(other.out), 1e-9, skip);
        else CHECK(other.err == reference.err);
        ++seen->sampled;
      }
    }
    if (i == first && (kStudyInEveryRange || first == 0)) CheckStudyOfLoop(dir, i, files[0], fn, 0.5 * nominal, kind, gm);
  }
}

}  // namespace

TEST_CASE("Same rig in any spelling through montecarlo, weight, conservatism, design, simulate and compensator (random loops 0-9)") {
  Coverage seen;
  CheckEveryCommand(0, kLoopsPerCase, &seen);
  CHECK(seen.sampled >= 6 * kLoopsPerCase);
  CHECK(seen.refused < 2 * kLoopsPerCase);
}
TEST_CASE("Same rig in any spelling through every command (random loops 10-19)") {
  Coverage seen;
  CheckEveryCommand(10, kLoopsPerCase, &seen);
}
TEST_CASE("Same rig in any spelling through every command (random loops 20-29)") {
  Coverage seen;
  CheckEveryCommand(20, kLoopsPerCase, &seen);
}
TEST_CASE("Same rig in any spelling through every command (random loops 30-39)") {
  Coverage seen;
  CheckEveryCommand(30, kLoopsPerCase, &seen);
}
TEST_CASE("Same rig in any spelling through every command (random loops 40-49)") {
  Coverage seen;
  CheckEveryCommand(40, kLoopsPerCase, &seen);
}

// What the 50 loops cover, drawn again without running anything (the generator alone).
TEST_CASE("The random loops of the same-rig test cover orders 2-6, delays, delay parameters, sigmas and compensators") {
  int orders[7] = {0}, delayed = 0, delay_parameter = 0, sigma = 0, compensated = 0, many = 0;
  for (int i = 0; i < 50; ++i) {
    std::mt19937_64 g(20261220 + static_cast<std::uint64_t>(i));
    const RandomLoop l = Draw(g);
    ++orders[l.order];
    delayed += l.delay_s > 0.0;
    delay_parameter += l.delay_parameter;
    compensated += l.compensator != "none";
    many += l.parameters.size() + l.delay_parameter >= 3;
    for (const auto& p : l.parameters) sigma += p.sigma > 0.0;
  }
  for (int n = 2; n <= 6; ++n) CHECK(orders[n] >= 3);
  CHECK(delayed >= 10);
  CHECK(delay_parameter >= 3);
  CHECK(sigma >= 5);
  CHECK(compensated >= 20);
  CHECK(many >= 5);
}

TEST_CASE("The Eq. 1 family: --servo-preset and coefficients and the same box as named parameters give one answer") {
  const auto dir = rths::test::ScratchDir("same_rig_eq1");
  const double* a = kEq22;
  const std::string parameters = Eq22BoxAsNamedParameters();
  const std::string tail = "[structure]\ndamping_ratio = 0.02\n";
  const auto coefficients = Write(dir, "coefficients.toml", fmt::format("[actuator]\ncoefficients = [{}, {}, {}, {}]\n", a[0], a[1], a[2], a[3]) + tail);
  const auto named = Write(dir, "named.toml", parameters + "[actuator]\nnumerator = [\"a0\"]\ndenominator = [1, \"a3\", \"a2\", \"a1\", \"a0\"]\n" + tail);
  const std::string flags = " --fn 1,5,10 --term all";
  const auto preset = Json("margin --servo-preset experimental" + flags);
  RequireSameAnswer(preset, Json("margin --loop " + coefficients + flags), 1e-9);
  const auto general = Json("margin --loop " + named + flags);
  CHECK(preset["engine"]["eq1_family"] == true);
  CHECK(general["engine"]["eq1_family"] == false);
  // The exact box margin exists only where it is exact; everything else is the same number.
  for (std::size_t c = 0; c < 3; ++c)
    for (std::size_t i = 0; i < 3; ++i) {
      auto& p = preset["curves"][c]["points"][i];
      const auto& q = general["curves"][c]["points"][i];
      REQUIRE(p["parametric_exact"].is_object());
      CHECK(q["parametric_exact"].is_null());
      const double exact = p["parametric_exact"]["ratio"];
      CHECK(exact >= q["robust_parametric"]["lower_bound"].get<double>() - 1e-9);
      CHECK(exact <= q["vertex_bound"]["ratio"].get<double>() + 1e-9);
    }
  nlohmann::json p = preset, q = general;
  for (auto* j : {&p, &q})
    for (auto& c : (*j)["curves"])
      for (auto& pt : c["points"]) pt.erase("parametric_exact");
  RequireSameAnswer(p, q, 1e-9);
}

TEST_CASE("rths conservatism on the Eq. 1 family: one answer per spelling, and the same keys when the box is written as named parameters") {
  const auto dir = rths::test::ScratchDir("same_rig_conservatism");
  const double* a = kEq22;
  const std::string parameters = Eq22BoxAsNamedParameters();
  const std::string tail = "[structure]\ndamping_ratio = 0.02\n";
  const auto preset = Write(dir, "preset.toml", "[actuator]\npreset = \"experimental\"\n" + tail);
  const auto coefficients = Write(dir, "coefficients.toml", fmt::format("[actuator]\ncoefficients = [{}, {}, {}, {}]\n", a[0], a[1], a[2], a[3]) + tail);
  const auto named = Write(dir, "named.toml", parameters + "[actuator]\nnumerator = [\"a0\"]\ndenominator = [1, \"a3\", \"a2\", \"a1\", \"a0\"]\n" + tail);
  const std::string flags = " --fn 2,8 --term stiffness --orders 2";
  const std::vector<std::string> skip = {"command", "inputs", "loop", "engine"};
  const auto reference = Json("conservatism --servo-preset experimental" + flags);
  CHECK(reference["reference"] == "exact");
  for (const auto& f : {preset, coefficients}) {
    INFO(f);
    RequireSameAnswer(reference, Json("conservatism --loop " + f + flags), 1e-9, skip);
  }
  // The same box as named parameters goes to the general engine: the same keys, no exact margin,
  // the same certified bounds and paper weight, and the exact conservatism inside its range.
  auto general = Json("conservatism --loop " + named + flags);
  CHECK(general["reference"] == "certified_bounds");
  nlohmann::json p = reference, q = general;
  for (auto* j : {&p, &q})
    for (const auto& k : skip) j->erase(k);
  std::set<std::string> kp, kq;
  Keys(p, "", &kp);
  Keys(q, "", &kq);
  CHECK(kp == kq);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& x = p["terms"][0]["points"][i];
    const auto& y = q["terms"][0]["points"][i];
    REQUIRE(x["parametric"].is_number());
    CHECK(y["parametric"].is_null());
    std::string why;
    Same(x["robust_parametric"], y["robust_parametric"], "robust_parametric", 1e-9, &why);
    Same(x["paper"]["ratio"], y["paper"]["ratio"], "paper", 1e-9, &why);
    // One branch and bound gives the box's true envelope however the box is written, and one fit.
    Same(x["envelope"]["ratio"], y["envelope"]["ratio"], "envelope", 1e-9, &why);
    REQUIRE(x["fitted"].size() == y["fitted"].size());
    for (std::size_t k = 0; k < x["fitted"].size(); ++k) {
      Same(x["fitted"][k]["ratio"], y["fitted"][k]["ratio"], "fitted ratio", 1e-9, &why);
      Same(x["fitted"][k]["mean_gap_db"], y["fitted"][k]["mean_gap_db"], "fitted mean gap", 1e-9, &why);
    }
    INFO(why);
    CHECK(why.empty());
    const double exact_conservatism = x["paper"]["conservatism"];
    CHECK(y["paper"]["conservatism"].get<double>() <= exact_conservatism + 1e-12);
    CHECK(y["paper"]["conservatism_at_most"].get<double>() >= exact_conservatism - 1e-12);
  }
}

TEST_CASE("rths weight fits one envelope whichever way the rig is written, the weight rths margin --weight fitted:N uses") {
  const auto dir = rths::test::ScratchDir("same_rig_weight");
  const auto preset = Write(dir, "preset.toml", "[actuator]\npreset = \"tang2018\"\n");
  // Eq. 12 as printed in the paper.
  const auto coefficients = Write(dir, "coefficients.toml", "[actuator]\ncoefficients = [714.5, 3.393e5, 6.469e7, 5.659e9]\n");
  const std::vector<std::string> skip = {"command", "inputs", "loop", "engine"};
  const auto reference = Json("weight --servo-preset tang2018 --order 2 --quiet");
  CHECK(reference["certified"] == true);
  CHECK_THAT(reference["envelope"].get<std::string>(), Catch::Contains("whole parameter box"));
  // The same box as named parameters a3..a0: the box's parameters are taken in name order however
  // they are written, so one branch and bound, one envelope and one fit.
  const auto named = Write(dir, "named.toml", "[parameters]\na3 = { nominal = 714.5, relative = 0.1 }\na2 = { nominal = 3.393e5, relative = 0.1 }\n"
                                              "a1 = { nominal = 6.469e7, relative = 0.1 }\na0 = { nominal = 5.659e9, relative = 0.1 }\n"
                                              "[actuator]\nnumerator = [\"a0\"]\ndenominator = [1, \"a3\", \"a2\", \"a1\", \"a0\"]\n");
  for (const std::string& f : {preset, coefficients, named}) {
    INFO(f);
    RequireSameAnswer(reference, Json("weight --quiet --order 2 --loop " + f), 1e-9, skip);
  }
  // The weight fitted here is the one `margin --weight fitted:2` uses (margin echoes its fit).
  const auto margin = Json("margin --servo-preset tang2018 --fn 5 --weight fitted:2");
  const auto& fit = margin["weight_fit"];
  REQUIRE(fit.is_object());
  CHECK(fit["num"] == reference["num"]);
  CHECK(fit["den"] == reference["den"]);
}

TEST_CASE("The Eq. 1 family through montecarlo and simulate: --servo-preset, coefficients and the box as named parameters give one answer") {
  const auto dir = rths::test::ScratchDir("same_rig_eq1_mc_sim");
  const double* a = kEq22;
  const std::string parameters = Eq22BoxAsNamedParameters();
  const std::string tail = "[structure]\ndamping_ratio = 0.02\n[compensator]\nkind = \"lae\"\n";
  const auto preset_file = Write(dir, "preset.toml", "[actuator]\npreset = \"experimental\"\n" + tail);
  const auto coefficients =
      Write(dir, "coefficients.toml", fmt::format("[actuator]\ncoefficients = [{}, {}, {}, {}]\n", a[0], a[1], a[2], a[3]) + tail);
  const auto named = Write(dir, "named.toml", parameters + "[actuator]\nnumerator = [\"a0\"]\ndenominator = [1, \"a3\", \"a2\", \"a1\", \"a0\"]\n" + tail);
  // The Eq. 13 box is uniform in a3..a0 whichever way it is written: the same draws, the same answer.
  const std::string mc = " --fn 5 --ratio nominal --samples 2000 --seed 4";
  const auto preset = Json("montecarlo --servo-preset experimental --compensator lae" + mc);
  CHECK(preset["engine"]["eq1_family"] == true);
  CHECK(preset["unstable"].get<int>() > 0);
  RequireSameAnswer(preset, Json("montecarlo --loop " + preset_file + mc), 1e-9);
  RequireSameAnswer(preset, Json("montecarlo --loop " + coefficients + mc), 1e-9);
  // A box lists its parameters in name order however it is written, and a parameter's draws follow its name.
  RequireSameAnswer(preset, Json("montecarlo --loop " + named + mc), 1e-9);
  // --ratio nominal: the nominal margin, the same number whichever way the rig is written.
  const auto nominal = Json("montecarlo --servo-preset experimental --compensator lae --fn 5 --ratio nominal --samples 500");
  RequireSameAnswer(nominal, Json("montecarlo --loop " + named + " --fn 5 --ratio nominal --samples 500"), 1e-9);
  // The virtual RTHS: one loop, one run, one JSON.
  const std::string gm = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
  const std::string sim = " --fn 5 --ratio 0.2 --ground-motion " + gm + " --pga 1 --pad 5";
  const auto run = Json("simulate --servo-preset experimental --compensator lae" + sim);
  CHECK(run["peak_reference"].is_number());
  for (const auto& f : {preset_file, coefficients, named}) RequireSameAnswer(run, Json("simulate --loop " + f + sim), 1e-9);
}

TEST_CASE("A compensator_design analysis designs for a [[servo]] and for the same rig as a [[loop]] what rths design designs") {
  // The same rig three ways: a study's [[servo]], a study's [[loop]] (the Eq. 1 preset in a loop
  // file) and the command line. Every design's numbers and keys agree (the run time aside).
  const auto dir = rths::test::ScratchDir("same_rig_design_study");
  const std::string loop_file = Write(dir, "eq22.toml", "[actuator]\npreset = \"experimental\"\n[structure]\ndamping_ratio = 0.02\n");
  const std::string study = Write(dir, "design.toml", R"(
[study]
title = "design two ways"
[[servo]]
name = "eq22"
preset = "experimental"
[[loop]]
name = "eq22_loop"
file = "eq22.toml"
[[analysis]]
kind = "compensator_design"
id = "on_servo"
servo = "eq22"
fn_hz = [10]
compensators = ["lae", "ic"]
[[analysis]]
kind = "compensator_design"
id = "on_loop"
loop = "eq22_loop"
fn_hz = [10]
compensators = ["lae", "ic"]
)");
  const auto j = StudyJson(study, dir / "out");
  const auto& on_servo = j["analyses"][0]["results"];
  const auto& on_loop = j["analyses"][1]["results"];
  REQUIRE(on_servo["designs"].size() == 2);
  REQUIRE(on_loop["designs"].size() == 2);
  CHECK(on_servo["delay_steps"] == 18);  // the estimated delay of Eq. 22, in whole samples
  CHECK(on_loop["delay_steps"] == 18);
  CHECK(on_servo["engine"]["eq1_family"] == true);
  CHECK(on_loop["engine"]["eq1_family"] == true);
  std::size_t i = 0;
  for (const char* kind : {"lae", "ic"})
    for (const char* fn : {"10"}) {
      INFO(kind << " at " << fn << " Hz");
      auto cli = Json(std::string("design --servo-preset experimental --compensator ") + kind + " --fn " + fn)["designs"][0];
      auto a = on_servo["designs"][i], b = on_loop["designs"][i];
      ++i;
      CHECK(a["status"] == "ok");
      for (auto* d : {&cli, &a, &b}) d->erase("solve_time_s");
      RequireSameAnswer(cli, a, 1e-9);
      RequireSameAnswer(cli, b, 1e-9);
    }
}

TEST_CASE("A [[servo]]'s margin_curve, virtual_rths, Table 1, compensators and min_conservatism write the command line's numbers to summary.json") {
  const auto dir = rths::test::ScratchDir("same_rig_servo_study");
  const std::string gm = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
  const std::string study = Write(dir, "servo.toml", R"(
[study]
title = "a servo as a loop"
[[servo]]
name = "eq22"
preset = "experimental"
[[analysis]]
kind = "margin_curve"
id = "curves"
fn_hz = [2, 5]
weights = ["paper"]
compensators = ["none", "lae"]
[[analysis]]
kind = "virtual_rths"
id = "runs"
fn_hz = [5]
ratios = [0.1]
compensators = ["none", "lae"]
ground_motion = ")" + gm + R"("
pga = 1.0
duration_s = 10
[[analysis]]
kind = "monte_carlo"
id = "table"
fn_hz = [2, 5]
samples = 2000
seed = 3
[[analysis]]
kind = "compensators"
id = "compensators"
compensators = ["lae", "ic", "plc"]
[[analysis]]
kind = "min_conservatism"
id = "conservatism"
fn_hz = [5]
)");
  const auto j = StudyJson(study, dir / "out");
  const auto& curves = j["analyses"][0]["results"]["curves"];
  REQUIRE(curves.size() == 2);
  CHECK(j["analyses"][0]["results"]["engine"]["eq1_family"] == true);
  std::size_t i = 0;
  for (const char* compensator : {"none", "lae"}) {
    INFO(compensator);
    const auto cli = Json(std::string("margin --servo-preset experimental --fn 2,5 --weight paper --compensator ") + compensator);
    const auto& expected = cli["curves"][0]["points"];
    const auto& got = curves[i++]["points"];
    REQUIRE(got.size() == 2);
    for (std::size_t k = 0; k < 2; ++k)
      for (const char* key : {"nominal", "robust", "parametric_exact", "vertex_bound"}) {
        INFO(key << " at point " << k);
        RequireSameAnswer(expected[k][key], got[k][key], 1e-9, {});
      }
  }
  // The runs carry `rths simulate`'s result keys (one writer, report::VirtualRthsJson), with the
  // run's own settings beside them.
  const auto& runs = j["analyses"][1]["results"]["runs"];
  REQUIRE(runs.size() == 2);
  auto sim = Json("simulate --servo-preset experimental --fn 5 --ratio 0.1 --ground-motion " + gm + " --pga 1 --pad 10");
  for (const char* key : {"command", "loop", "engine", "inputs", "compensator", "histories_csv"}) sim.erase(key);
  std::set<std::string> expected_keys;
  for (const auto& [k, v] : sim.items()) expected_keys.insert(k);
  for (auto run : runs) {
    CHECK(run["stable"] == true);
    for (const char* key : {"J1", "J2", "J3", "J4", "J5"}) CHECK(run["evaluation"][key].is_number());
    CHECK(run["peak_reference"].is_number());
    for (const char* key : {"compensator", "compensator_design", "fn_hz", "term", "damping_ratio", "ratio"}) CHECK(run.erase(key) == 1);
    std::set<std::string> keys;
    for (const auto& [k, v] : run.items()) keys.insert(k);
    CHECK(keys == expected_keys);
  }
  // Table 1: `rths montecarlo --table1`'s table with the analysis's weight (a study's default, paper),
  // the same numbers (its run times aside).
  auto table = j["analyses"][2]["results"]["table1"];
  auto cli_table = Json("montecarlo --servo-preset experimental --table1 --fn 2,5 --samples 2000 --seed 3 --weight paper")["table1"];
  for (auto* t : {&table, &cli_table})
    for (const char* key : {"margins_time_s", "monte_carlo_time_s", "parametric_time_s", "total_time_s", "threads"}) t->erase(key);
  REQUIRE(table["rows"].size() == 2);
  RequireSameAnswer(cli_table, table, 1e-9, {});
  // The compensators: `rths compensator`'s JSON for each, with its design beside it.
  const auto& compensators = j["analyses"][3]["results"]["compensators"];
  REQUIRE(compensators.size() == 3);
  std::size_t c = 0;
  for (const char* kind : {"lae", "ic", "plc"}) {
    INFO(kind);
    auto got = compensators[c++];
    CHECK(got["design"].get<std::string>().find("estimated") != std::string::npos);
    got.erase("design");
    RequireSameAnswer(Json(std::string("compensator --servo-preset experimental --kind ") + kind), got, 1e-12, {});
  }
  // The conservatism: `rths conservatism`'s results (its fits, weights and margins per term).
  RequireSameAnswer(Json("conservatism --servo-preset experimental --fn 5"), j["analyses"][4]["results"], 1e-9, {"command", "inputs", "loop"});
}

TEST_CASE("rths compensator and rths margin write one delay estimate for the same compensator") {
  // The estimated delay of Eq. 22 through both commands: one writer, the same keys and numbers,
  // and the steps are the estimate in samples at the controller rate.
  for (const char* kind : {"lae", "ic", "plc"}) {
    INFO(kind);
    const auto built = Json(std::string("compensator --kind ") + kind + " --servo-preset experimental");
    const auto margin = Json(std::string("margin --servo-preset experimental --fn 5 --compensator ") + kind);
    const auto& a = built["inputs"]["delay_estimate"];
    const auto& b = margin["compensator"]["delay_estimate"];
    REQUIRE(a.is_object());
    RequireSameAnswer(a, b, 1e-12);
    CHECK(built["inputs"]["delay_source"] == margin["compensator"]["delay_source"]);
    const double steps = a["delay_s"].get<double>() * 2000.0;
    CHECK(std::abs(a["steps_exact"].get<double>() - steps) <= 1e-9 * steps);
    CHECK(a["delay_steps"].get<int>() == static_cast<int>(std::lround(steps)));
  }
  // A delay given is no estimate: neither command writes one.
  CHECK_FALSE(Json("compensator --kind lae --delay-steps 18 --servo-preset experimental")["inputs"].contains("delay_estimate"));
  CHECK(Json("margin --servo-preset experimental --fn 5 --compensator lae --delay-steps 18")["compensator"]["delay_estimate"].is_null());
}

TEST_CASE("rths compensator --loop builds what --servo-preset builds for the same rig and a study's compensators on the loop write it") {
  const auto dir = rths::test::ScratchDir("same_rig_compensator_loop");
  const std::string loop_file = Write(dir, "eq22.toml", "[actuator]\npreset = \"experimental\"\n[structure]\ndamping_ratio = 0.02\n");
  const std::string fast = Write(dir, "fast.toml",
                                 "[actuator]\npreset = \"experimental\"\n[structure]\ndamping_ratio = 0.02\n"
                                 "[compensator]\nsample_rate_hz = 4096\ndelay_steps = 20\n");
  for (const char* kind : {"lae", "ic", "plc"}) {
    INFO(kind);
    const auto servo = Json(std::string("compensator --kind ") + kind + " --servo-preset experimental");
    const auto loop = Json(std::string("compensator --kind ") + kind + " --loop " + loop_file);
    RequireSameAnswer(servo, loop, 1e-12);
    // The file's rate and delay are the compensator's; a flag given overrides the file.
    const auto at_4096 = Json(std::string("compensator --kind ") + kind + " --loop " + fast);
    CHECK(at_4096["inputs"]["sample_rate_hz"] == 4096.0);
    const auto servo_4096 = Json(std::string("compensator --kind ") + kind + " --servo-preset experimental --sample-rate 4096 --delay-steps 20");
    RequireSameAnswer(servo_4096, at_4096, 1e-12);
    CHECK(Json(std::string("compensator --kind ") + kind + " --loop " + fast + " --sample-rate 2000")["inputs"]["sample_rate_hz"] == 2000.0);
  }
  const std::string study = Write(dir, "study.toml", R"(
[study]
title = "compensators of a loop"
[[loop]]
name = "eq22_loop"
file = "eq22.toml"
[[analysis]]
kind = "compensators"
id = "on_loop"
loop = "eq22_loop"
compensators = ["lae", "ic", "plc"]
)");
  const auto j = StudyJson(study, dir / "out");
  const auto& got = j["analyses"][0]["results"]["compensators"];
  REQUIRE(got.size() == 3);
  std::size_t i = 0;
  for (const char* kind : {"lae", "ic", "plc"}) {
    INFO(kind);
    auto expected = Json(std::string("compensator --kind ") + kind + " --loop " + loop_file);
    auto g = got[i++];
    CHECK(g["design"].is_string());
    g.erase("design");
    RequireSameAnswer(expected, g, 1e-12);
  }
}
