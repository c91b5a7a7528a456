// Studies on loop files: every loop analysis writes its numbers to summary.json (the library's
// result writers) and the CSV of its figures or table to data/; the virtual RTHS of a loop draws
// every storey; the compensators of a loop analysis default to the loop file's own.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include "report/analyses_detail.hpp"
#include "report/study.hpp"
#include "report/study_runner.hpp"
#include "report/result_json.hpp"
#include "simulation/ground_motion.hpp"
#include "simulation/evaluation.hpp"
#include "simulation/virtual_rths.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/conservatism.hpp"
#include "stability/family_monte_carlo.hpp"
#include "stability/sampled_data_scale_margin.hpp"
#include "stability/tracking_margins.hpp"

using namespace rths;
using namespace rths::report;
namespace fs = std::filesystem;

namespace {

// summary.json holds the library's doubles printed with 17 significant digits, which read back
// exactly; the study and the test run the same computation, so they agree to round-off.
constexpr double kSameComputationRel = 1e-12;

// A fresh output folder for one test's study, removed when the test ends.
struct Scratch {
  fs::path path;
  explicit Scratch(const std::string& name) : path(fs::path(RTHS_BINARY_DIR) / "test_output" / (name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path);
  }
  ~Scratch() { fs::remove_all(path); }
  // Runs the study (no LaTeX) and returns its summary.json.
  nlohmann::json Run(const std::string& toml) const {
    StudyRunOptions o;
    o.output_dir = path.string();
    o.latexmk = "/nonexistent/latexmk";
    RunStudy(ParseStudy(toml, "inline.toml", "/"), o);
    std::ifstream in(path / "summary.json");
    return nlohmann::json::parse(in);
  }
  std::string Tex() const {
    std::ifstream in(path / "report.tex");
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
};

// A CSV's header and its rows, every cell a number (an empty cell is NaN).
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
};
Csv ReadCsv(const fs::path& p) {
  REQUIRE(fs::exists(p));
  std::ifstream in(p);
  Csv c;
  std::string line;
  std::getline(in, line);
  std::stringstream h(line);
  for (std::string cell; std::getline(h, cell, ',');) c.header.push_back(cell);
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream r(line);
    for (std::string cell; std::getline(r, cell, ',');) row.push_back(cell.empty() ? NAN : std::stod(cell));
    if (!line.empty() && line.back() == ',') row.push_back(NAN);
    REQUIRE(row.size() == c.header.size());
    c.rows.push_back(row);
  }
  return c;
}

bool IsFiniteNumber(const nlohmann::json& j) { return j.is_number() && std::isfinite(j.get<double>()); }

const char* kSdofLoop = R"(
[[loop]]
name = "eq12"
[loop.actuator]
preset = "tang2018"
[loop.structure]
damping_ratio = 0.02
)";

const char* kThreeStoreyLoop = R"(
[[loop]]
name = "three"
[loop.actuator]
numerator = [3.0e7]
denominator = [1, 480, 1.1e5, 3.0e7]
delay_s = 0.001
[loop.structure]
mass = [[1000, 0, 0], [0, 1000, 0], [0, 0, 1000]]
damping = [[4000, -2000, 0], [-2000, 4000, -2000], [0, -2000, 2000]]
stiffness = [[4.0e6, -2.0e6, 0], [-2.0e6, 4.0e6, -2.0e6], [0, -2.0e6, 2.0e6]]
interface_dof = 1
[loop.specimen]
impedance = "2.0e5"
[loop.compensator]
sample_rate_hz = 1000
)";

std::string GroundMotionFile() { return std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2"; }

// The excitation a virtual_rths analysis with pga = 1.0 and duration_s = 2 documents: the first
// 2 s of the record scaled to the PGA, 10 s of zeros after it, at a loop's 1000 Hz.
simulation::GroundMotion TwoSecondsAt1kHz() {
  simulation::GroundMotion raw = simulation::ReadAt2File(GroundMotionFile());
  raw.acceleration_m_s2.resize(static_cast<std::size_t>(2.0 / raw.time_step_s));
  simulation::GroundMotionOptions go;
  go.target_pga_m_s2 = 1.0;
  go.sample_rate_hz = 1000.0;
  go.pad_s = 10.0;
  return simulation::PrepareGroundMotion(raw, go);
}

// The three-storey loop's virtual RTHS from the library under that excitation.
simulation::VirtualRths ThreeStoreyVirtualRths(const model::LoopDescription& loop) {
  simulation::VirtualRthsOptions o;
  o.sample_rate_hz = 1000.0;
  o.conventions = loop.sampled_data;
  return simulation::VirtualRths(loop.ActuatorAt(), loop.actuator.delay_s, *loop.mdof, loop.ImpedanceAt(), std::nullopt, TwoSecondsAt1kHz(), o);
}

}  // namespace

TEST_CASE("A loop_margins study on an SDOF loop writes each curve to summary.json as the library computes it and its CSV to data") {
  const Scratch out("loop_margins_json");
  const std::string toml = std::string("[study]\ntitle = \"sdof\"\n") + kSdofLoop + R"(
[[analysis]]
kind = "loop_margins"
id = "m"
loop = "eq12"
fn_hz = [2, 6]
weights = ["paper"]
compensators = ["none"]
)";
  const nlohmann::json j = out.Run(toml);
  REQUIRE(j["analyses"].size() == 1);
  const nlohmann::json& entry = j["analyses"][0];
  for (const char* key : {"id", "kind", "run_time_s", "note", "files"}) CHECK(entry.contains(key));
  const nlohmann::json& curves = entry["results"]["curves"];
  REQUIRE(curves.size() == 1);
  CHECK(curves[0]["compensator"] == "none");
  CHECK(curves[0]["weight"] == "paper");
  CHECK(entry["results"]["loop"].contains("actuator_form"));
  // The same curve from the library.
  const Study study = ParseStudy(toml, "inline.toml", "/");
  const model::LoopDescription& loop = study.Loop("eq12").description;
  stability::MarginOptions o;
  o.natural_frequencies_hz = {2, 6};
  const auto c = stability::ComputeMarginCurve(loop, model::SpecimenTerm::kStiffness, stability::MakeLoopWeight("paper", loop), std::nullopt,
                                               "none", o);
  REQUIRE(curves[0]["points"].size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    const nlohmann::json& p = curves[0]["points"][i];
    REQUIRE(IsFiniteNumber(p["nominal"]["ratio"]));
    REQUIRE(IsFiniteNumber(p["robust"]["ratio"]));
    CHECK_THAT(p["nominal"]["ratio"].get<double>(), Catch::Matchers::WithinRel(c.points[i].nominal.scale, kSameComputationRel));
    CHECK_THAT(p["robust"]["ratio"].get<double>(), Catch::Matchers::WithinRel(c.points[i].robust->ratio, kSameComputationRel));
  }
  const Csv csv = ReadCsv(out.path / "data" / "m.csv");
  CHECK(csv.header.front() == "fn_hz");
  CHECK(std::find(csv.header.begin(), csv.header.end(), "none_nominal") != csv.header.end());
  REQUIRE(csv.rows.size() == 2);
  CHECK_THAT(csv.rows[0][1], Catch::Matchers::WithinRel(c.points[0].nominal.scale, 1e-6));  // the CSV prints 7 significant digits
  CHECK(std::find(entry["files"].begin(), entry["files"].end(), "data/m.csv") != entry["files"].end());
}

TEST_CASE("A loop_margins study on an MDOF loop writes the MDOF summary of each compensator and its figures' CSVs to data") {
  const Scratch out("mdof_margins_json");
  const std::string toml = std::string("[study]\ntitle = \"mdof\"\n") + kThreeStoreyLoop + R"(
[[analysis]]
kind = "loop_margins"
id = "three"
loop = "three"
compensators = ["none", "ic"]
)";
  const nlohmann::json j = out.Run(toml);
  const nlohmann::json& comps = j["analyses"][0]["results"]["compensators"];
  REQUIRE(comps.size() == 2);
  const Study study = ParseStudy(toml, "inline.toml", "/");
  const model::LoopDescription& loop = study.Loop("three").description;
  stability::MarginOptions o;
  const auto s = stability::ComputeMdofLoop(loop, std::nullopt, "none", o);
  CHECK(comps[0]["compensator"] == "none");
  CHECK(comps[1]["compensator"] == "ic");
  CHECK(comps[0]["stable"].get<bool>() == s.stable);
  REQUIRE(IsFiniteNumber(comps[0]["specimen_scale_margin"]));
  CHECK_THAT(comps[0]["specimen_scale_margin"].get<double>(), Catch::Matchers::WithinRel(s.specimen_scale.scale, kSameComputationRel));
  for (const char* stem : {"three_nyquist", "three_delay"}) {
    const Csv csv = ReadCsv(out.path / "data" / (std::string(stem) + ".csv"));
    CHECK_FALSE(csv.rows.empty());
  }
  const Csv delay = ReadCsv(out.path / "data" / "three_delay.csv");
  CHECK(delay.header == std::vector<std::string>{"extra_delay_ms", "none_specimen_scale_margin", "ic_specimen_scale_margin", "design_scale"});
  CHECK_THAT(delay.rows[0][1], Catch::Matchers::WithinRel(s.specimen_scale.scale, 1e-6));  // no extra delay: the table's margin
}

TEST_CASE("A robust_bounds study on an SDOF loop writes the certified bounds to summary.json and its band CSV to data") {
  const Scratch out("bounds_json");
  const nlohmann::json j = out.Run(std::string("[study]\ntitle = \"bounds\"\n") + kSdofLoop + R"(
[[analysis]]
kind = "robust_bounds"
id = "band"
loop = "eq12"
fn_hz = [1, 6]
compensators = ["none"]
samples = 200
seed = 3
)");
  const nlohmann::json& r = j["analyses"][0]["results"];
  REQUIRE(r["curves"].size() == 1);
  const nlohmann::json& points = r["curves"][0]["points"];
  REQUIRE(points.size() == 2);
  for (const auto& p : points) {
    const nlohmann::json& b = p["robust_parametric"];
    REQUIRE(b.is_object());
    REQUIRE(IsFiniteNumber(b["lower_bound"]));
    REQUIRE(IsFiniteNumber(b["upper_bound"]));
    CHECK(b["lower_bound"].get<double>() <= b["upper_bound"].get<double>());
    CHECK(b["upper_bound"].get<double>() <= p["nominal"]["ratio"].get<double>() * (1.0 + 1e-9));
    CHECK(b.contains("certified"));
  }
  // The Monte Carlo at each certified lower bound: counts and fractions as `rths montecarlo --loop` writes them.
  REQUIRE_FALSE(r["monte_carlo"].empty());
  for (const auto& m : r["monte_carlo"]) {
    CHECK(m["samples"] == 200);
    CHECK(m["unstable_fraction"].get<double>() >= 0.0);
    CHECK(m["ci95"].size() == 2);
  }
  const Csv csv = ReadCsv(out.path / "data" / "band.csv");
  CHECK(csv.header == std::vector<std::string>{"fn_hz", "none_nominal", "none_lower_bound", "none_upper_bound"});
  CHECK(csv.rows.size() == 2);
}

TEST_CASE("A monte_carlo study on a loop writes the counts of both tests as the library computes them and a CSV to data") {
  const Scratch out("loop_mc_json");
  const std::string toml = R"toml(
[study]
title = "loop Monte Carlo"
[[loop]]
name = "lab"
[loop.parameters]
wn = { nominal = 120.0, sigma = 12.0 }
[loop.actuator]
expression = "wn^2/(s^2 + 1.2*wn*s + wn^2)"
delay_s = 0.0021
[loop.structure]
damping_ratio = 0.02
[loop.compensator]
sample_rate_hz = 1000
[[analysis]]
kind = "monte_carlo"
id = "lab_mc"
loop = "lab"
fn_hz = [4]
ratios = [0.05, 0.4]
compensators = ["none"]
samples = 300
seed = 9
)toml";
  const nlohmann::json j = out.Run(toml);
  const nlohmann::json& rows = j["analyses"][0]["results"]["rows"];
  REQUIRE(rows.size() == 2);
  const Study study = ParseStudy(toml, "inline.toml", "/");
  const model::LoopDescription& loop = study.Loop("lab").description;
  const model::Structure structure{4.0, 0.02};
  stability::MonteCarloOptions o;
  o.samples = 300;
  o.seed = 9;
  const double ratios[] = {0.05, 0.4};
  for (std::size_t i = 0; i < 2; ++i) {
    const auto s = stability::RunMonteCarlo(stability::MakeSdofFamily(loop, structure, model::SpecimenTerm::kStiffness, std::nullopt),
                                            stability::LoopDistributions(loop), ratios[i], o,
                                            stability::MakeSdofSampledDataTest(loop, structure, model::SpecimenTerm::kStiffness, std::nullopt));
    CHECK(rows[i]["compensator"] == "none");
    CHECK(rows[i]["ratio"].get<double>() == ratios[i]);
    CHECK(rows[i]["samples"] == 300);
    CHECK(rows[i]["seed"] == 9);
    CHECK(rows[i]["unstable"].get<std::size_t>() == s.continuous.unstable);
    REQUIRE(rows[i]["sampled_data"].is_object());
    REQUIRE(s.sampled_data);
    CHECK(rows[i]["sampled_data"]["unstable"].get<std::size_t>() == s.sampled_data->unstable);
    CHECK(rows[i]["ci95"].size() == 2);
  }
  const Csv csv = ReadCsv(out.path / "data" / "lab_mc.csv");
  CHECK(csv.header == std::vector<std::string>{"fn_hz", "ratio", "none_unstable_fraction", "none_ci95_low", "none_ci95_high",
                                               "none_sampled_data_unstable_fraction", "none_sampled_data_ci95_low", "none_sampled_data_ci95_high"});
  REQUIRE(csv.rows.size() == 2);
  for (const auto& row : csv.rows)
    for (double x : row) CHECK(std::isfinite(x));
}

TEST_CASE("A virtual_rths analysis of an MDOF loop draws every storey and its verdict is the library's") {
  const Scratch out("loop_vrths");
  const std::string toml = std::string("[study]\ntitle = \"loop virtual RTHS\"\n") + kThreeStoreyLoop + R"(
[[analysis]]
kind = "virtual_rths"
id = "vr"
loop = "three"
compensators = ["none"]
ground_motion = ")" + GroundMotionFile() + R"("
pga = 1.0
duration_s = 2
)";
  const nlohmann::json j = out.Run(toml);
  const nlohmann::json& r = j["analyses"][0]["results"];
  CHECK(j["analyses"][0]["kind"] == "virtual_rths");
  CHECK(r["storeys"] == 3);
  REQUIRE(r["runs"].size() == 1);
  const nlohmann::json& run = r["runs"][0];
  // The same run from the library, with the excitation the analysis documents (the first 2 s,
  // scaled to the PGA, 10 s of zeros after it, at the loop's rate).
  const Study study = ParseStudy(toml, "inline.toml", "/");
  const model::LoopDescription& loop = study.Loop("three").description;
  const auto s = ThreeStoreyVirtualRths(loop).Run(1.0);
  CHECK(run["stable"].get<bool>() == s.stable);
  CHECK(run["verdict_status"] == simulation::to_string(s.verdict.status));
  REQUIRE(IsFiniteNumber(run["growth_rate_per_s"]));
  CHECK_THAT(run["growth_rate_per_s"].get<double>(), Catch::Matchers::WithinRel(s.verdict.growth_rate_per_s, kSameComputationRel));
  CHECK_THAT(run["tracking_nrmse"].get<double>(), Catch::Matchers::WithinRel(s.tracking_nrmse, kSameComputationRel));
  REQUIRE(run["peak_storey_displacement"].size() == 3);
  for (std::size_t i = 0; i < 3; ++i) {
    REQUIRE(IsFiniteNumber(run["peak_storey_displacement"][i]));
    CHECK(run["peak_storey_displacement"][i].get<double>() > 0.0);
  }
  // The interface DOF's peak is the desired displacement's peak.
  CHECK(run["peak_storey_displacement"][static_cast<std::size_t>(loop.mdof->interface_dof)].get<double>() == run["peak_desired"].get<double>());
  // One column per storey, in data/ and beside the figure.
  const Csv csv = ReadCsv(out.path / "data" / "vr.csv");
  CHECK(csv.header == std::vector<std::string>{"time_s", "none_storey1_mm", "none_storey2_mm", "none_storey3_mm"});
  CHECK(csv.rows.size() > 100);
  CHECK(fs::exists(out.path / "figures" / "vr.png"));
  // Each storey moves: its column's largest |x| [mm] is the run's peak [m] (the figure keeps every stride-th sample).
  for (std::size_t i = 0; i < 3; ++i) {
    double peak_mm = 0.0;
    for (const auto& row : csv.rows)
      if (std::isfinite(row[i + 1])) peak_mm = std::max(peak_mm, std::fabs(row[i + 1]));
    CHECK(peak_mm > 0.0);
    CHECK(peak_mm <= 1e3 * s.peak_storey_displacement[i] * (1.0 + 1e-6));
  }
  CHECK_THAT(out.Tex(), Catch::Contains("every storey"));
}

TEST_CASE("A virtual_rths analysis of a loop with a tracking controller runs the plant under the discrete controllers") {
  const Scratch out("loop_vrths_controller");
  std::string loop_toml = kThreeStoreyLoop;
  loop_toml.replace(loop_toml.find("delay_s = 0.001\n"), 16, "");  // feedback around a delayed plant is refused
  loop_toml += R"(
[loop.controller]
feedback = { kind = "pi", kp = 0.3, ki = 20 }
feedforward = { kind = "lead", gain = 1.5, zero = 150, pole = 600 }
)";
  const std::string toml = std::string("[study]\ntitle = \"controlled\"\n") + loop_toml + R"(
[[analysis]]
kind = "virtual_rths"
id = "vrc"
loop = "three"
compensators = ["none"]
ground_motion = ")" + GroundMotionFile() + R"("
pga = 1.0
duration_s = 2
)";
  const nlohmann::json j = out.Run(toml);
  const nlohmann::json& run = j["analyses"][0]["results"]["runs"][0];
  const Study study = ParseStudy(toml, "inline.toml", "/");
  const model::LoopDescription& loop = study.Loop("three").description;
  REQUIRE(loop.controller.present());
  const simulation::GroundMotion g = TwoSecondsAt1kHz();
  const auto s = simulation::MakeVirtualRths(loop, std::nullopt, g, simulation::VirtualRthsOptions{}).Run(1.0);
  CHECK(run["controller"] == true);
  CHECK_THAT(run["tracking_nrmse"].get<double>(), Catch::Matchers::WithinRel(s.tracking_nrmse, kSameComputationRel));
  CHECK_THAT(run["evaluation"]["J2"].get<double>(), Catch::Matchers::WithinRel(s.evaluation.J2, kSameComputationRel));
  // Not the continuous closed tracking loop the analyses take (ActuatorAt) run as if it were the actuator.
  simulation::VirtualRthsOptions o;
  o.sample_rate_hz = 1000.0;
  const auto continuous = simulation::VirtualRths(loop.ActuatorAt(), 0.0, *loop.mdof, loop.ImpedanceAt(), std::nullopt, g, o).Run(1.0);
  CHECK(std::abs(continuous.tracking_nrmse - s.tracking_nrmse) > 1e-6 * s.tracking_nrmse);
  CHECK_THAT(out.Tex(), Catch::Contains("tracking controller"));
}

TEST_CASE("A virtual_rths analysis on a loop runs a true actuator's effects and an MDOF loop refuses ratios") {
  const std::string base = std::string("[study]\ntitle = \"t\"\n") + kThreeStoreyLoop +
                           "[[analysis]]\nkind = \"virtual_rths\"\nid = \"vr\"\nloop = \"three\"\nground_motion = \"" + GroundMotionFile() +
                           "\"\npga = 1.0\nduration_s = 2\n";
  const Scratch out("loop_vrths_effects");
  StudyRunOptions o;
  o.output_dir = out.path.string();
  o.latexmk = "/nonexistent/latexmk";
  CHECK_THROWS_WITH(RunStudy(ParseStudy(base + "effects = [\"warp:x=1\"]\n", "inline.toml", "/"), o),
                    Catch::Contains("'vr'") && Catch::Contains("effects") && Catch::Contains("warp"));
  CHECK_THROWS_WITH(RunStudy(ParseStudy(base + "ratios = [0.1]\n", "inline.toml", "/"), o), Catch::Contains("'vr'") && Catch::Contains("lambda = 1"));
  // The run with the effects is the library's run of the loop's plant with them (WithEffects).
  const std::string toml = base + "effects = [\"transport_delay:delay_s=0.0012\", \"backlash:width=2e-5\"]\n";
  const nlohmann::json j = Scratch("loop_vrths_effects_run").Run(toml);
  const nlohmann::json& r = j["analyses"][0]["results"];
  CHECK(r["effects"] == nlohmann::json::array({"transport_delay:delay_s=0.0012", "backlash:width=2e-05"}));
  REQUIRE(r["runs"].size() == 1);
  const nlohmann::json& run = r["runs"][0];
  const Study study = ParseStudy(toml, "inline.toml", "/");
  const model::LoopDescription& loop = study.Loop("three").description;
  const simulation::VirtualRths rths = ThreeStoreyVirtualRths(loop);
  simulation::PhysicalPlant truth{loop.ActuatorAt(), loop.actuator.delay_s + 0.0012, loop.ImpedanceAt(), 2e-5};
  const auto with = rths.Run(1.0, truth), without = rths.Run(1.0);
  CHECK(run["stable"].get<bool>() == with.stable);
  CHECK_THAT(run["tracking_nrmse"].get<double>(), Catch::Matchers::WithinRel(with.tracking_nrmse, kSameComputationRel));
  CHECK_THAT(run["peak_achieved"].get<double>(), Catch::Matchers::WithinRel(with.peak_achieved, kSameComputationRel));
  CHECK(std::abs(with.tracking_nrmse - without.tracking_nrmse) > 1e-3 * without.tracking_nrmse);
}

TEST_CASE("compensators = custom runs the loop file's own C(z) and the section names it") {
  const Scratch out("custom_json");
  const nlohmann::json j = out.Run(R"(
[study]
title = "custom"
[[loop]]
name = "lab"
[loop.actuator]
numerator = [2.0e7]
denominator = [1, 300, 9.0e4, 2.0e7]
delay_s = 0.0015
[loop.structure]
damping_ratio = 0.02
[loop.compensator]
kind = "custom"
numerator = [325, -624, 300]
denominator = [1, 0, 0]
[[analysis]]
kind = "loop_margins"
id = "m"
loop = "lab"
fn_hz = [1, 5]
compensators = ["custom"]
)");
  const nlohmann::json& curves = j["analyses"][0]["results"]["curves"];
  REQUIRE(curves.size() == 1);
  CHECK(curves[0]["compensator"] == "custom");
  CHECK_THAT(curves[0]["compensator_design"].get<std::string>(), Catch::Contains("custom C(z)"));
  CHECK_THAT(out.Tex(), Catch::Contains("custom C(z)"));
}

TEST_CASE("compensators = custom on a loop without a custom C(z) names the study file the analysis and the key") {
  try {
    ParseStudy(std::string("[study]\ntitle = \"t\"\n") + kSdofLoop +
                   "[[analysis]]\nkind = \"loop_margins\"\nid = \"m\"\nloop = \"eq12\"\nfn_hz = [1]\ncompensators = [\"custom\"]\n",
               "inline.toml", "/");
    FAIL("custom was accepted on a loop without a custom C(z)");
  } catch (const std::invalid_argument& e) {
    CHECK_THAT(e.what(), Catch::Contains("inline.toml") && Catch::Contains("'m'") && Catch::Contains("compensators") && Catch::Contains("custom"));
  }
}

TEST_CASE("A loop analysis without compensators keeps the loop file's own compensator") {
  const Scratch out("own_compensator");
  const nlohmann::json j = out.Run(R"(
[study]
title = "own"
[[loop]]
name = "eq12 with LAE"
[loop.actuator]
preset = "tang2018"
[loop.structure]
damping_ratio = 0.02
[loop.compensator]
kind = "lae"
[[analysis]]
kind = "loop_margins"
id = "m"
loop = "eq12 with LAE"
fn_hz = [2, 6]
)");
  const nlohmann::json& curves = j["analyses"][0]["results"]["curves"];
  REQUIRE(curves.size() == 1);
  CHECK(curves[0]["compensator"] == "lae");
  CHECK_THAT(curves[0]["compensator_design"].get<std::string>(), Catch::StartsWith("LAE"));
  CHECK_THAT(out.Tex(), Catch::Contains("LAE"));
}

TEST_CASE("A compensator_design study without a delay key designs at the servo's estimated delay") {
  const Scratch out("design_estimated_delay");
  const std::string toml = R"(
[study]
title = "design"
[[servo]]
name = "eq22"
preset = "experimental"
[[analysis]]
kind = "compensator_design"
id = "d"
fn_hz = [10]
compensators = ["ic"]
)";
  out.Run(toml);
  const Study study = ParseStudy(toml, "inline.toml", "/");
  const int steps = detail::CompensatorChoiceFor("ic", study.Servo("eq22"), study).options.DelaySteps();
  CHECK(steps >= 1);
  CHECK_THAT(out.Tex(), Catch::Contains(fmt::format("$\\alpha = {}$", steps)));
  CHECK(fs::exists(out.path / "figures" / "d_parameter.csv"));
}

TEST_CASE("A min_conservatism study on a loop outside Eq. 1 writes the weights against the certified bounds to summary.json and a CSV to data") {
  const Scratch out("loop_conservatism_json");
  const std::string toml = R"([study]
title = "conservatism of a loop"
[[loop]]
name = "lag"
[loop.parameters]
k = { nominal = 3.0e7, relative = 0.1 }
[loop.actuator]
numerator = ["k"]
denominator = [1, 480, 1.1e5, "k"]
[loop.structure]
damping_ratio = 0.02
[loop.specimen]
term = "stiffness"
[[analysis]]
kind = "min_conservatism"
id = "c"
loop = "lag"
fn_hz = [2, 8]
)";
  const nlohmann::json j = out.Run(toml);
  REQUIRE(j["analyses"].size() == 1);
  const nlohmann::json& terms = j["analyses"][0]["results"]["terms"];
  REQUIRE(terms.size() == 1);
  REQUIRE(terms[0]["points"].size() == 2);
  // The same numbers from the library.
  const Study study = ParseStudy(toml, "inline.toml", "/");
  const model::LoopDescription& loop = study.Loop("lag").description;
  stability::ConservatismOptions o;
  o.terms = {model::SpecimenTerm::kStiffness};
  o.margins.natural_frequencies_hz = {2, 8};
  const auto s = stability::ComputeConservatism(loop, std::nullopt, "none", o).terms;
  for (std::size_t i = 0; i < 2; ++i) {
    const nlohmann::json& p = terms[0]["points"][i];
    CHECK(p["parametric"].is_null());
    CHECK(p["robust_parametric"]["certified"] == true);
    CHECK_THAT(p["robust_parametric"]["lower_bound"].get<double>(), Catch::Matchers::WithinRel(s[0].points[i].reference.lower_bound, kSameComputationRel));
    CHECK_THAT(p["paper"]["ratio"].get<double>(), Catch::Matchers::WithinRel(s[0].points[i].paper.robust.ratio, kSameComputationRel));
    REQUIRE(p["fitted"].size() == 4);
    // A weight covering the box never claims more than a plant of the box allows.
    for (const auto& f : p["fitted"])
      if (f["certified"] == true) CHECK(f["ratio"].get<double>() <= p["robust_parametric"]["upper_bound"].get<double>() * (1.0 + 1e-9));
  }
  const Csv csv = ReadCsv(out.path / "data" / "c.csv");
  CHECK(csv.header.front() == "fn_hz");
  CHECK(std::find(csv.header.begin(), csv.header.end(), "stiffness_certified_lower") != csv.header.end());
  REQUIRE(csv.rows.size() == 2);
}

TEST_CASE("An evaluation study writes rths evaluate's results for every variant and case as the library computes them, and its CSVs to data") {
  const Scratch out("evaluation_json");
  const std::string loops = std::string(RTHS_SOURCE_DIR) + "/studies/loops/";
  const std::string toml = "[study]\ntitle = \"evaluation\"\n[[loop]]\nname = \"case 1\"\nfile = \"" + loops +
                           "benchmark_case1_sample_controller.toml\"\n[[loop]]\nname = \"case 3\"\nfile = \"" + loops +
                           "benchmark_case3_sample_controller.toml\"\n[[controller]]\nname = \"sample\"\n[[controller]]\nname = \"designed + PLC\"\n"
                           "file = \"" + loops + "benchmark_case1_designed_controller.toml\"\ncompensator = \"plc\"\n"
                           "[[analysis]]\nkind = \"evaluation\"\nid = \"ev\"\nloops = [\"case 1\", \"case 3\"]\nground_motions = [\"" +
                           GroundMotionFile() + "\"]\nground_motion_scale = 0.4\ntrials = 2\nseed = 5\ncontrollers = [\"sample\", \"designed + PLC\"]\n"
                           "certified = true\n";
  const nlohmann::json summary = out.Run(toml);
  const nlohmann::json& results = summary["analyses"][0]["results"];
  REQUIRE(results["results"].size() == 4);  // 2 variants x 2 cases x 1 record
  CHECK(results["request"]["ground_motion_scale"] == 0.4);
  CHECK(results["request"]["trials"] == 2);
  CHECK(results["variants"][1]["compensator"] == "plc");
  const Study study = ParseStudy(toml, "inline.toml", "/");
  const simulation::GroundMotion raw = simulation::ReadAt2File(GroundMotionFile());
  const char* const criteria[] = {"J1", "J2", "J3", "J4", "J5", "J6", "J7", "J8", "J9"};
  const Csv table = ReadCsv(out.path / "data" / "ev.csv");
  REQUIRE(table.rows.size() == 9);
  std::size_t k = 0;
  for (const char* variant : {"sample", "designed + PLC"})
    for (const char* name : {"case 1", "case 3"}) {
      INFO(variant << ", " << name);
      const nlohmann::json& r = results["results"][k++];
      CHECK(r["variant"] == variant);
      CHECK(r["case"] == name);
      // The library's computation, as rths evaluate runs it.
      const model::LoopDescription loop = study.Controller(variant).Apply(study.Loop(name).description);
      const detail::LoopCompensatorOf c = detail::BuildLoopCompensator(loop, loop.compensator.kind);
      std::vector<model::ParameterValues> values;
      const auto plants = simulation::TrialPlants(loop, 2, 5, &values);
      simulation::RecordEvaluationOptions o;
      o.ground_motion.scale = 0.4;
      const simulation::RecordEvaluation ev = simulation::EvaluateLoopRecord(loop, c.discrete, plants, raw, o);
      CHECK(r["loop"] == loop.source);
      CHECK(r["trials"] == 2);
      CHECK(r["record_samples"] == ev.record_samples);
      CHECK_THAT(r["pga_m_s2"].get<double>(), Catch::Matchers::WithinRel(ev.pga_m_s2, kSameComputationRel));
      CHECK(r["unstable"] == ev.summary.unstable);
      for (const auto& [stat, e] : {std::pair<const char*, const simulation::EvaluationCriteria*>{"nominal", &ev.summary.nominal},
                                    {"mean", &ev.summary.mean}, {"std", &ev.summary.std}, {"max", &ev.summary.max}})
        for (std::size_t j = 0; j < 9; ++j) {
          INFO(stat << " " << criteria[j]);
          REQUIRE(IsFiniteNumber(r[stat][criteria[j]]));
          CHECK_THAT(r[stat][criteria[j]].get<double>(), Catch::Matchers::WithinRel(e->Values()[j], kSameComputationRel));
        }
      REQUIRE(r["trial_results"].size() == 2);
      CHECK(r["trial_results"][1]["parameters"]["ke"] == values[1].at("ke"));
      // The margins rths evaluate --certified puts beside them, and the tracking loop's.
      stability::MarginOptions mo;
      mo.compute_parametric = true;
      mo.compute_robust_parametric = true;
      const auto m = stability::ComputeMdofLoop(loop, c.continuous, c.name, mo);
      CHECK_THAT(r["margins"]["specimen_scale_margin"].get<double>(), Catch::Matchers::WithinRel(m.specimen_scale.scale, kSameComputationRel));
      CHECK_THAT(r["margins"]["robust_parametric"]["specimen_scale_margin"]["lower_bound"].get<double>(),
                 Catch::Matchers::WithinRel(m.robust_scale->lower_bound, kSameComputationRel));
      CHECK(r["margins"]["certified_bounds"] == true);
      const auto tracking = stability::ComputeTrackingMargins(loop);
      CHECK_THAT(r["tracking_margins"]["discrete"]["gain_margin"].get<double>(),
                 Catch::Matchers::WithinRel(tracking->discrete.gain_margin, kSameComputationRel));
      // The tables' CSV: a column per variant, case and statistic, a row per criterion.
      const std::string stem = detail::ColumnSafe(std::string(variant) + "_" + name);
      const auto col = std::find(table.header.begin(), table.header.end(), stem + "_nominal");
      REQUIRE(col != table.header.end());
      // The CSV prints 10 significant digits.
      for (std::size_t j = 0; j < 9; ++j)
        CHECK_THAT(table.rows[j][static_cast<std::size_t>(col - table.header.begin())],
                   Catch::Matchers::WithinRel(ev.summary.nominal.Values()[j], 1e-9));
      CHECK(std::find(table.header.begin(), table.header.end(), stem + "_std") != table.header.end());
    }
  // The figures' CSVs, and the tracking figure's target is the nominal run's.
  for (const char* stem : {"ev_criteria", "ev_delay", "ev_tracking", "ev_tracking_zoom", "ev_tracking_error", "ev_tracking_error_zoom", "ev_nyquist", "ev_margins"})
    CHECK(fs::exists(out.path / "data" / (std::string(stem) + ".csv")));
  {
    // The tracking error of every variant and case: the first variant's first case is the
    // detailed tracking figure's error, sample by sample; the other runs differ from it.
    const Csv all = ReadCsv(out.path / "data" / "ev_tracking_error.csv");
    const Csv first = ReadCsv(out.path / "data" / "ev_tracking.csv");
    REQUIRE(all.header.size() == 5);  // time and 2 variants x 2 cases
    const auto col = [](const Csv& c, const std::string& name) {
      const auto it = std::find(c.header.begin(), c.header.end(), name);
      REQUIRE(it != c.header.end());
      return static_cast<std::size_t>(it - c.header.begin());
    };
    const std::size_t e11 = col(all, "error_mm_variant1_case1"), e21 = col(all, "error_mm_variant2_case1"),
                      e12 = col(all, "error_mm_variant1_case2"), e0 = col(first, "error_xm_minus_yn_mm");
    REQUIRE(all.rows.size() == first.rows.size());
    double differ21 = 0.0, differ12 = 0.0, peak = 0.0;
    for (std::size_t k = 0; k < all.rows.size(); ++k) {
      CHECK(all.rows[k][e11] == Approx(first.rows[k][e0]).margin(1e-9));
      differ21 = std::max(differ21, std::abs(all.rows[k][e21] - all.rows[k][e11]));
      differ12 = std::max(differ12, std::abs(all.rows[k][e12] - all.rows[k][e11]));
      peak = std::max(peak, std::abs(all.rows[k][e11]));
    }
    CHECK(differ21 > 0.01 * peak);
    CHECK(differ12 > 0.01 * peak);
  }
  const Csv nyquist = ReadCsv(out.path / "data" / "ev_nyquist.csv");
  // Two tracking loops (the sample and the designed feedback), and the discrete L(e^{jwT}) drawn is
  // DiscreteTrackingLoop's where the curve enters the view (the integrator keeps it out below).
  const auto re = std::find(nyquist.header.begin(), nyquist.header.end(), "sample_re");
  REQUIRE(re != nyquist.header.end());
  CHECK(std::find(nyquist.header.begin(), nyquist.header.end(), "designed___PLC_re") != nyquist.header.end());
  const auto re_col = static_cast<std::size_t>(re - nyquist.header.begin());
  std::size_t row = 0;
  while (row < nyquist.rows.size() && !std::isfinite(nyquist.rows[row][re_col])) ++row;
  REQUIRE(row < nyquist.rows.size());
  const lti::TransferFunction l = *stability::DiscreteTrackingLoop(study.Loop("case 1").description);
  const std::complex<double> v = l(std::exp(std::complex<double>(0.0, 2.0 * M_PI * nyquist.rows[row][0] * l.sample_time_s())));
  const auto im_col = static_cast<std::size_t>(std::find(nyquist.header.begin(), nyquist.header.end(), "sample_im") - nyquist.header.begin());
  // L(z) in powers of z at f/fs ~ 1e-3, where z is within 1e-2 of 1 and the poles near it, loses
  // about ten of its digits to cancellation: the CSV's frequency, rounded to 10 digits, moves the
  // value by up to some 1e-6 of |L|. 1e-4 of |L| is far below what a plot shows.
  constexpr double kIllConditionedLoopRel = 1e-4;
  CHECK(std::abs(std::complex<double>(nyquist.rows[row][re_col], nyquist.rows[row][im_col]) - v) < kIllConditionedLoopRel * std::abs(v));
  CHECK(std::abs(v) < 4.0);
  const std::string tex = out.Tex();
  CHECK(tex.find("tab:ev_margins") != std::string::npos);
  CHECK(tex.find("tab:ev_tracking_margins") != std::string::npos);
}

TEST_CASE("An evaluation study names the analysis and the key of a record that does not exist") {
  const Scratch out("evaluation_missing_record");
  const std::string toml = "[study]\ntitle = \"evaluation\"\n[[loop]]\nname = \"c\"\nfile = \"" + std::string(RTHS_SOURCE_DIR) +
                           "/studies/loops/benchmark_case1_sample_controller.toml\"\n[[analysis]]\nkind = \"evaluation\"\nid = \"ev\"\n"
                           "loops = [\"c\"]\nground_motions = [\"/nonexistent/record.at2\"]\n";
  CHECK_THROWS_WITH(out.Run(toml), Catch::Contains("ground_motions") && Catch::Contains("'ev'") && Catch::Contains("/nonexistent/record.at2"));
}

TEST_CASE("A [[controller]] variant written inline is the loop file's controller written in it, and bad inline keys name the variant") {
  const std::string loops = std::string(RTHS_SOURCE_DIR) + "/studies/loops/";
  const std::string head = "[study]\ntitle = \"inline controllers\"\n[[loop]]\nname = \"case 1\"\nfile = \"" + loops +
                           "benchmark_case1_sample_controller.toml\"\n[[controller]]\nname = \"as it is\"\n";
  // The sample controller's keys (studies/loops/benchmark_case1_sample_controller.toml), inline,
  // and another proportional gain.
  const std::string same = "[[controller]]\nname = \"inline copy\"\nsample_rate_hz = 4096\ndiscretisation = \"tustin\"\n"
                           "feedback = { kind = \"pi\", kp = 2, ki = 95 }\n"
                           "feedforward = { kind = \"lead\", gain = 50.8316336, zero = 168.6036181, pole = 8570.397339 }\n";
  const std::string stiffer = "[[controller]]\nname = \"kp 3\"\nfeedback = { kind = \"pi\", kp = 3, ki = 95 }\n"
                              "feedforward = { kind = \"lead\", gain = 50.8316336, zero = 168.6036181, pole = 8570.397339 }\n";
  const std::string analysis = "[[analysis]]\nkind = \"evaluation\"\nid = \"ev\"\nloops = [\"case 1\"]\nground_motions = [\"" + GroundMotionFile() +
                               "\"]\nground_motion_scale = 0.4\ncontrollers = [\"as it is\", \"inline copy\", \"kp 3\"]\n";
  const Study study = ParseStudy(head + same + stiffer + analysis, "inline.toml", "/");
  const model::LoopDescription& own = study.Loop("case 1").description;
  const model::LoopDescription copy = study.Controller("inline copy").Apply(own);
  const model::LoopDescription other = study.Controller("kp 3").Apply(own);
  CHECK(copy.controller.feedback->kp == own.controller.feedback->kp);
  CHECK(copy.controller.feedforward->pole == own.controller.feedforward->pole);
  CHECK(other.controller.feedback->kp == 3.0);
  CHECK(other.controller.sample_rate_hz == own.controller.sample_rate_hz);  // no rate given: the loop's
  const nlohmann::json summary = Scratch("inline_controllers").Run(head + same + stiffer + analysis);
  const nlohmann::json& results = summary["analyses"][0]["results"]["results"];
  REQUIRE(results.size() == 3);
  for (const char* j : {"J1", "J2", "J3", "J4", "J5", "J6", "J7", "J8", "J9"}) {
    INFO(j);
    CHECK(results[1]["nominal"][j] == results[0]["nominal"][j]);
  }
  CHECK(results[2]["nominal"]["J2"] != results[0]["nominal"]["J2"]);
  // Bad input: both a file and inline keys; a key the [controller] table does not have; a bad block.
  for (const auto& [text, names] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"[[controller]]\nname = \"x\"\nfile = \"" + loops + "benchmark_case1_designed_controller.toml\"\nfeedback = { kind = \"pi\", kp = 1 }\n",
            {"'x'", "file"}},
           {"[[controller]]\nname = \"x\"\nfeedback = { kind = \"pi\", kp = 1 }\nfeedbak = 2\n", {"'x'", "feedbak"}},
           {"[[controller]]\nname = \"x\"\nfeedback = { kind = \"lead\", kp = 1 }\n", {"kind", "lead"}}}) {
    INFO(text);
    try {
      ParseStudy(head + text, "inline.toml", "/");
      FAIL("accepted");
    } catch (const std::invalid_argument& e) {
      CHECK_THAT(e.what(), Catch::Contains("inline.toml"));
      for (const auto& n : names) CHECK_THAT(e.what(), Catch::Contains(n));
    }
  }
}

TEST_CASE("A perturbations analysis writes each weight's coverage of the vertex envelope, as the loop's corners give it") {
  const Scratch out("perturbations_json");
  const nlohmann::json j = out.Run(R"(
[study]
title = "perturbations"
[[servo]]
name = "eq12"
preset = "tang2018"
[[analysis]]
kind = "perturbations"
id = "pert"
weights = ["paper", "envelope"]
points = 200
)");
  const nlohmann::json& r = j["analyses"][0]["results"];
  REQUIRE(r["weights"].size() == 2);
  // Independently: the servo as a loop, its 16 corners (LoopDescription::Vertices), the envelope
  // max_v |G_v/G - 1| and Eq. 14's weight from the loop's poles, on the figure's own grid.
  const auto loop = model::LoopDescription::FromServo(model::ServoModel::Preset("tang2018"), 0.10);
  const auto corners = loop.Vertices();
  REQUIRE(corners.size() == 16);
  const lti::TransferFunction g = loop.ActuatorAt();
  const uncertainty::Weight paper = stability::MakeLoopWeight("paper", loop);
  const Csv csv = ReadCsv(out.path / "figures" / "pert.csv");
  REQUIRE(csv.header.front() == "frequency_hz");
  REQUIRE(csv.rows.size() == 200);
  double worst = 0.0, worst_hz = 0.0;
  for (const auto& row : csv.rows) {
    const double w = 2.0 * 3.14159265358979323846 * row.front();
    double envelope = 0.0;
    for (const auto& c : corners) envelope = std::max(envelope, std::abs(c.actuator.FrequencyResponse(w) / g.FrequencyResponse(w) - 1.0));
    const double ratio = envelope / paper.Magnitude(w);
    if (row.front() <= 100.0 && ratio > worst) worst = ratio, worst_hz = row.front();
  }
  const nlohmann::json& p = r["weights"][0];
  CHECK(p["weight"] == "paper");
  // The CSV prints the grid to 10 significant digits.
  CHECK_THAT(p["max_ratio_to_100hz"].get<double>(), Catch::Matchers::WithinRel(worst, 1e-6));
  CHECK_THAT(p["max_ratio_to_100hz_at_hz"].get<double>(), Catch::Matchers::WithinRel(worst_hz, 1e-8));
  CHECK(p["max_ratio"].get<double>() < 1.0);  // Fig. 7: Eq. 14's W covers the vertices
  CHECK(r["weights"][1]["max_ratio"].get<double>() == Approx(1.0).epsilon(1e-12));  // the envelope is its own weight
  CHECK(r["interior_check"]["vertices_suffice"].is_boolean());
}

TEST_CASE("A servo_response analysis of a loop draws its actuator at the corners of its box and a servo's is the same rig's") {
  // References written here: the second-order actuator wn^2 / (s^2 + 1.2 wn s + wn^2) e^{-s tau}
  // at both ends of wn's range, evaluated in the test; and the [[servo]] against the same Eq. 1
  // rig written as a [[loop]] (its Eq. 13 box), number for number.
  const Scratch out("loop_servo_response");
  const auto j = out.Run(R"toml(
[study]
title = "responses"
[[servo]]
name = "eq22"
preset = "experimental"
[[loop]]
name = "eq22_loop"
[loop.actuator]
preset = "experimental"
[loop.structure]
damping_ratio = 0.02
[[loop]]
name = "lab"
[loop.parameters]
wn = { nominal = 120.0, range = [100.0, 150.0] }
[loop.actuator]
expression = "wn^2/(s^2 + 1.2*wn*s + wn^2)"
delay_s = 0.0021
[loop.structure]
damping_ratio = 0.02
[[analysis]]
kind = "servo_response"
id = "on_servo"
servo = "eq22"
points = 40
[[analysis]]
kind = "servo_response"
id = "on_loop"
loop = "eq22_loop"
points = 40
[[analysis]]
kind = "servo_response"
id = "lab"
loop = "lab"
points = 40
)toml");
  const auto& servo = j["analyses"][0]["results"];
  const auto& same = j["analyses"][1]["results"];
  const auto& lab = j["analyses"][2]["results"];
  REQUIRE(servo["spread"].size() == 5);
  CHECK(servo["vertices"] == 16);
  CHECK(same["vertices"] == 16);
  for (std::size_t i = 0; i < 5; ++i)
    for (const char* key : {"nominal_magnitude_db", "vertex_min_magnitude_db", "vertex_max_magnitude_db", "phase_spread_deg"}) {
      INFO(i << " " << key);
      CHECK_THAT(same["spread"][i][key].get<double>(), Catch::Matchers::WithinRel(servo["spread"][i][key].get<double>(), 1e-12));
    }
  const Csv a = ReadCsv(out.path / "figures" / "on_servo.csv"), b = ReadCsv(out.path / "figures" / "on_loop.csv");
  REQUIRE(a.header == b.header);
  for (std::size_t r = 0; r < a.rows.size(); ++r)
    for (std::size_t c = 0; c < a.header.size(); ++c) CHECK_THAT(b.rows[r][c], Catch::Matchers::WithinAbs(a.rows[r][c], 1e-9));

  CHECK(lab["vertices"] == 2);
  REQUIRE(lab["spread"].size() == 5);
  auto h = [](double wn, double f_hz) {
    const std::complex<double> s(0.0, 2.0 * 3.141592653589793 * f_hz);
    return wn * wn / (s * s + 1.2 * wn * s + wn * wn) * std::exp(-s * 0.0021);
  };
  for (const auto& row : lab["spread"]) {
    const double f = row["frequency_hz"];
    INFO(f << " Hz");
    const auto h0 = h(120.0, f), h1 = h(100.0, f), h2 = h(150.0, f);
    const double d1 = std::arg(h1 / h0) * 180.0 / 3.141592653589793, d2 = std::arg(h2 / h0) * 180.0 / 3.141592653589793;
    CHECK_THAT(row["nominal_magnitude_db"].get<double>(), Catch::Matchers::WithinAbs(20.0 * std::log10(std::abs(h0)), 1e-9));
    CHECK_THAT(row["vertex_min_magnitude_db"].get<double>(),
               Catch::Matchers::WithinAbs(20.0 * std::log10(std::min(std::abs(h1), std::abs(h2))), 1e-9));
    CHECK_THAT(row["vertex_max_magnitude_db"].get<double>(),
               Catch::Matchers::WithinAbs(20.0 * std::log10(std::max(std::abs(h1), std::abs(h2))), 1e-9));
    CHECK_THAT(row["phase_spread_deg"].get<double>(), Catch::Matchers::WithinAbs(std::abs(d1 - d2), 1e-9));
  }
  // The delay is in the phase: at 50 Hz it alone is 2.1 ms x 50 Hz x 360 deg = 37.8 deg.
  const Csv l = ReadCsv(out.path / "figures" / "lab.csv");
  CHECK(out.Tex().find("2 corners of its parameter box") != std::string::npos);
  CHECK(std::find(l.header.begin(), l.header.end(), "vertex01_phase_deg") != l.header.end());
  // One actuator per analysis.
  CHECK_THROWS_WITH(ParseStudy("[[servo]]\nname = \"s\"\npreset = \"experimental\"\n" + std::string(kSdofLoop) +
                                   "[[analysis]]\nkind = \"servo_response\"\nid = \"r\"\nservo = \"s\"\nloop = \"eq12\"\n",
                               "inline.toml", "/"),
                    Catch::Contains("give servo or loop, not both"));
  CHECK_THROWS_WITH(ParseStudy(std::string(kSdofLoop) + "[[analysis]]\nkind = \"servo_response\"\nid = \"r\"\nloop = \"nope\"\n",
                               "inline.toml", "/"),
                    Catch::Contains("nope"));
}

TEST_CASE("A perturbations analysis of a loop draws its corners' perturbations and checks its interior, and a servo's is the same rig's") {
  // References written here: a lightly damped second-order actuator wn^2 / (s^2 + 0.04 wn s + wn^2)
  // with wn in [100, 150] (nominal 125), evaluated in the test at both corners; the [[servo]]
  // against the same Eq. 1 rig written as a [[loop]] (its Eq. 13 box), number for number.
  const Scratch out("loop_perturbations");
  const auto j = out.Run(R"toml(
[study]
title = "perturbations"
[[servo]]
name = "eq12"
preset = "tang2018"
[[loop]]
name = "eq12_loop"
[loop.actuator]
preset = "tang2018"
[[loop]]
name = "resonant"
[loop.parameters]
wn = { nominal = 125.0, range = [100.0, 150.0] }
[loop.actuator]
expression = "wn^2/(s^2 + 0.04*wn*s + wn^2)"
[[analysis]]
kind = "perturbations"
id = "on_servo"
servo = "eq12"
points = 60
weights = ["paper", "envelope", "fitted:1"]
[[analysis]]
kind = "perturbations"
id = "on_loop"
loop = "eq12_loop"
points = 60
weights = ["paper", "envelope", "fitted:1"]
[[analysis]]
kind = "perturbations"
id = "resonant"
loop = "resonant"
frequency_min_hz = 1
frequency_max_hz = 100
points = 81
weights = ["paper", "envelope"]
)toml");
  const auto& servo = j["analyses"][0]["results"];
  const auto& same = j["analyses"][1]["results"];
  CHECK(servo["vertices"] == 16);
  CHECK(same["vertices"] == 16);
  REQUIRE(servo["weights"].size() == 3);
  for (std::size_t w = 0; w < 3; ++w)
    for (const char* key : {"max_ratio_to_100hz", "max_ratio", "mean_gap_db"}) {
      INFO(servo["weights"][w]["weight"] << " " << key);
      CHECK_THAT(same["weights"][w][key].get<double>(), Catch::Matchers::WithinRel(servo["weights"][w][key].get<double>(), 1e-12));
    }
  CHECK(same["interior_check"] == servo["interior_check"]);
  // The fitted weight covers the true envelope of the box, so it covers the vertices too.
  CHECK(servo["weights"][2]["covers_box"] == true);
  CHECK(servo["weights"][2]["max_ratio"].get<double>() <= 1.0);
  const Csv a = ReadCsv(out.path / "figures" / "on_servo.csv"), b = ReadCsv(out.path / "figures" / "on_loop.csv");
  REQUIRE(a.header == b.header);
  for (std::size_t r = 0; r < a.rows.size(); ++r)
    for (std::size_t c = 0; c < a.header.size(); ++c) CHECK_THAT(b.rows[r][c], Catch::Matchers::WithinAbs(a.rows[r][c], 1e-9));

  const auto& resonant = j["analyses"][2]["results"];
  CHECK(resonant["vertices"] == 2);
  // Between the corners the plant with wn = w resonates: the interior exceeds the corners' envelope.
  CHECK(resonant["interior_check"]["vertices_suffice"] == false);
  const Csv r = ReadCsv(out.path / "figures" / "resonant.csv");
  REQUIRE(r.header.size() >= 4);
  CHECK(r.header[1] == "vertex00_db");
  CHECK(r.header[2] == "vertex01_db");
  CHECK(r.header[3] == "envelope_db");
  auto g = [](double wn, double f_hz) {
    const std::complex<double> s(0.0, 2.0 * 3.141592653589793 * f_hz);
    return wn * wn / (s * s + 0.04 * wn * s + wn * wn);
  };
  for (const auto& row : r.rows) {
    const double f = row[0];
    const double corners = std::max(std::abs(g(100.0, f) / g(125.0, f) - 1.0), std::abs(g(150.0, f) / g(125.0, f) - 1.0));
    INFO(f << " Hz");
    CHECK_THAT(row[3], Catch::Matchers::WithinAbs(20.0 * std::log10(corners), 1e-5));  // the CSV's digits
  }
  CHECK(out.Tex().find("the 2 vertices of loop") != std::string::npos);
  CHECK_THROWS_WITH(ParseStudy("[[servo]]\nname = \"s\"\npreset = \"experimental\"\n" + std::string(kSdofLoop) +
                                   "[[analysis]]\nkind = \"perturbations\"\nid = \"p\"\nservo = \"s\"\nloop = \"eq12\"\n",
                               "inline.toml", "/"),
                    Catch::Contains("give servo or loop, not both"));
}
