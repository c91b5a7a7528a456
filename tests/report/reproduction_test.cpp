#include "report/reproduction.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "compensation/compensator.hpp"
#include "model/rths_loop.hpp"
#include "stability/margin_curve.hpp"
#include "stability/margins.hpp"
#include "uncertainty/weight.hpp"

using namespace rths::report;
namespace model = rths::model;
namespace stability = rths::stability;

namespace {

const ReproductionRow& RowOf(const ReproductionSummary& s, const std::string& id) {
  for (const auto& r : s.rows)
    if (r.claim.id == id) return r;
  FAIL("no row " << id);
  return s.rows.front();
}

// A margin curve as a margin_curve analysis of the study hands it over, with the margins given
// (not computed), so that a test can see which numbers a row reads.
MarginCurveResult GivenCurve(const std::string& id, const char* preset, model::SpecimenTerm term, const std::string& compensator,
                             const std::string& weight, const std::vector<double>& fn_hz, const std::vector<double>& nominal,
                             const std::vector<double>& robust) {
  MarginCurveResult r;
  r.analysis_id = id;
  r.servo = preset;
  r.weight = weight;
  r.compensator = compensator;
  r.compensator_design = compensator;
  r.coefficients = model::ServoModel::Preset(preset).coefficients();
  r.relative_half_width = 0.10;
  r.damping_ratio = 0.02;
  r.curve.term = term;
  r.curve.compensator = compensator;
  for (std::size_t i = 0; i < fn_hz.size(); ++i) {
    stability::MarginPoint p;
    p.fn_hz = fn_hz[i];
    p.nominal.scale = nominal[i];
    p.robust = stability::RobustMargin{};
    p.robust->ratio = robust[i];
    r.curve.points.push_back(p);
  }
  return r;
}

}  // namespace

TEST_CASE("A printed value agrees within half a unit of its last digit") {
  PaperClaim c;
  c.kind = ClaimKind::kEquals;
  c.value = 0.15;
  c.resolution = 0.01;
  CHECK(Agrees(c, 0.1476));
  CHECK(Agrees(c, 0.155));
  CHECK_FALSE(Agrees(c, 0.1449));
  CHECK_FALSE(Agrees(c, NAN));
  c.kind = ClaimKind::kMoreThan;
  c.value = 0.63;
  CHECK(Agrees(c, 0.6366));
  CHECK_FALSE(Agrees(c, 0.63));
  c.kind = ClaimKind::kLessThan;
  c.value = 0.75;
  CHECK(Agrees(c, 0.7489));
  CHECK_FALSE(Agrees(c, 0.76));
}

TEST_CASE("Every claim of the paper gets a row, computed or saying that this study does not compute it") {
  const ReproductionSummary s = ComputeReproduction();
  REQUIRE(s.rows.size() == PaperClaims().size());
  for (const auto& r : s.rows) {
    INFO(r.claim.id);
    CHECK((r.computed || !r.reading.empty()));
    CHECK(r.AgreementText() == (!r.computed ? "n/a" : r.agrees ? "yes" : "no"));
    // Without the analyses' results only the model facts (Eq. 13's box, Eq. 15's pole, the
    // compensators' coefficients and delay) are filled: every other row says what it needs.
    if (!r.computed) CHECK_THAT(r.reading, Catch::StartsWith(kNotComputedByStudy));
  }
  for (const char* id : {"s32_mc_half_at_pkn", "s32_fig7_cover", "s32_full_stiffness_below_hz", "s43_robust_full_below_1p8",
                         "s52_nominal_5hz", "s52_p020_compensated_5hz", "s61_mass_robust_min", "s62_damping_compensated_full"}) {
    INFO(id);
    CHECK_FALSE(RowOf(s, id).computed);
  }
  CHECK_THAT(RowOf(s, "s52_nominal_5hz").reading, Catch::Contains("margin_curve analysis of Eq. 22 (stiffness, compensator none"));
  CHECK(RowOf(s, "eq15_pole").computed);
  CHECK_FALSE(RowOf(s, "eq17_b2").computed);
  CHECK_THAT(RowOf(s, "eq17_b2").reading, Catch::Contains("compensators analysis of Eq. 12"));
  CHECK(s.contradictions.size() >= 2);
}


TEST_CASE("Table 1 inputs fill the Monte Carlo rows") {
  ReproductionInputs in;
  Table1Computed row;
  row.fn_hz = 1.0;
  row.unstable_fraction = {0.0, 0.02, 0.12, 0.29, 0.5};
  in.table1 = {row};
  const ReproductionSummary s = ComputeReproduction({}, in);
  for (const auto& r : s.rows)
    if (r.claim.id.rfind("s32_mc_", 0) == 0) {
      INFO(r.claim.id);
      CHECK(r.computed);
      CHECK(r.agrees);
    }
}

TEST_CASE("A virtual RTHS row stores the growth rate its verdict rests on and names the analysis") {
  ReproductionInputs in;
  in.simulation_verdicts["s52_sim_014_unstable"] = true;
  in.simulation_texts["s52_sim_014_unstable"] = "my_fig14: virtual RTHS";
  in.simulation_growth_rates["s52_sim_014_unstable"] = 0.25;  // made up: the row must show this number
  const ReproductionSummary s = ComputeReproduction({}, in);
  const auto& r = RowOf(s, "s52_sim_014_unstable");
  REQUIRE(r.computed);
  CHECK(r.agrees);
  CHECK(r.ours == 0.25);
  CHECK_THAT(r.ours_text, Catch::Contains("+0.250 1/s"));
  CHECK_THAT(r.reading, Catch::StartsWith("my_fig14"));
  CHECK_FALSE(RowOf(s, "s52_sim_008_stable").computed);
}

TEST_CASE("Each paper claim id is unique and has a printed form") {
  const auto& claims = PaperClaims();
  for (std::size_t i = 0; i < claims.size(); ++i) {
    CHECK(!claims[i].printed.empty());
    for (std::size_t j = i + 1; j < claims.size(); ++j) CHECK(claims[i].id != claims[j].id);
  }
  CHECK(FindPaperClaim("s52_nominal_5hz").value == 0.15);
  CHECK_THROWS(FindPaperClaim("nope"));
  CHECK(PaperTable1().size() == 20);
}


TEST_CASE("Section 5.2's p = 0.20 rows store the margins of the study's curves, not the paper's 0.20") {
  // The curves as the margin_curve analysis computes them: Eq. 22, Eq. 14's W, each compensator
  // with the 18 steps of Section 5.1, at 5 and 15 Hz.
  const auto servo = model::ServoModel::Preset("experimental");
  const auto w = rths::uncertainty::PaperWeight(servo);
  stability::MarginOptions mo;
  mo.natural_frequencies_hz = {5.0, 15.0};
  mo.compute_parametric = false;
  mo.compute_robust_parametric = false;
  const auto loop = model::LoopDescription::FromServo(servo, 0.10);
  ReproductionInputs in;
  double min5 = 1.0, max15 = 0.0;
  for (const char* kind : {"lae", "ic", "plc"}) {
    rths::compensation::CompensatorOptions o;
    o.kind = rths::compensation::ParseCompensatorKind(kind);
    o.delay_steps = 18;
    const auto c = rths::compensation::MakeCompensator(o).continuous();
    in.margin_curves.push_back({"fig13_test", "eq22", "paper", kind, std::string(kind) + ", 18 steps", servo.coefficients(), 0.10, 0.02,
                                stability::ComputeMarginCurve(loop, model::SpecimenTerm::kStiffness, w, c, kind, mo)});
    // Independently: the robust margins through the stability module's single-point function.
    const model::RthsLoop at5({5.0, 0.02}, model::SpecimenTerm::kStiffness, servo, c);
    const model::RthsLoop at15({15.0, 0.02}, model::SpecimenTerm::kStiffness, servo, c);
    min5 = std::min(min5, stability::ComputeRobustMargin(at5, w).ratio);
    max15 = std::max(max15, stability::ComputeRobustMargin(at15, w).ratio);
  }
  const ReproductionSummary s = ComputeReproduction({}, in);
  // The curve's point and the single-point margin are the same computation of the same loop.
  constexpr double kSameComputation = 1e-9;
  const auto& r5 = RowOf(s, "s52_p020_compensated_5hz");
  REQUIRE(r5.computed);
  CHECK_THAT(r5.ours, Catch::WithinAbs(min5, kSameComputation));
  CHECK(r5.agrees == (0.20 < min5));
  CHECK_THAT(r5.reading, Catch::Contains("fig13_test") && Catch::Contains("18 steps"));
  const auto& r15 = RowOf(s, "s52_p020_between_15hz");
  CHECK_THAT(r15.ours, Catch::WithinAbs(max15, kSameComputation));
  // The uncompensated rows need a curve without compensator: these inputs have none.
  CHECK_FALSE(RowOf(s, "s52_nominal_5hz").computed);
}

TEST_CASE("A margin row takes its number from the analysis' curve and names the analysis") {
  // Margins made up for the test: a recomputation would give Eq. 22's 0.1476 and 0.1027.
  ReproductionInputs in;
  in.margin_curves.push_back(GivenCurve("my_eq22", "experimental", model::SpecimenTerm::kStiffness, "none", "paper", {4.0, 5.0, 6.0},
                                        {0.9, 0.151, 0.7}, {0.8, 0.112, 0.6}));
  const ReproductionSummary s = ComputeReproduction({}, in);
  const auto& nominal = RowOf(s, "s52_nominal_5hz");
  REQUIRE(nominal.computed);
  CHECK(nominal.ours == 0.151);
  CHECK(nominal.agrees);  // 0.15 printed: 0.151 is within half a unit of its last digit
  CHECK_THAT(nominal.reading, Catch::Contains("at 5 Hz of my_eq22"));
  CHECK(RowOf(s, "s52_robust_5hz").ours == 0.112);
  // A curve of another box or damping ratio is a different setting: it is not read.
  ReproductionInputs other = in;
  other.margin_curves.front().relative_half_width = 0.05;
  CHECK_FALSE(RowOf(ComputeReproduction({}, other), "s52_nominal_5hz").computed);
  ReproductionOptions xi;
  xi.damping_ratio = 0.05;
  CHECK_FALSE(RowOf(ComputeReproduction(xi, in), "s52_nominal_5hz").computed);
  // Nor a curve without the statement's frequency.
  ReproductionInputs off_grid;
  off_grid.margin_curves.push_back(GivenCurve("coarse", "experimental", model::SpecimenTerm::kStiffness, "none", "paper", {4.0, 6.0},
                                              {0.9, 0.7}, {0.8, 0.6}));
  const ReproductionSummary c = ComputeReproduction({}, off_grid);
  CHECK_FALSE(RowOf(c, "s52_nominal_5hz").computed);
  CHECK_THAT(RowOf(c, "s52_nominal_5hz").reading, Catch::Contains("fn = 5 Hz"));
}

TEST_CASE("The compensator rows read the compensators the study's analysis built, not the paper's settings") {
  // An LAE of exactly 24 steps: Table 2 with beta = 0, gamma = 0.5 then gives
  // (n^2 + 3n + 2)/2 = 325, -(n^2 + 2n) = -624, (n^2 + n)/2 = 300 (NOTES.md), not Eq. 17's 317.3, -608.8, 292.6.
  ReproductionInputs in;
  rths::compensation::CompensatorOptions o;
  o.kind = rths::compensation::CompensatorKind::kLae;
  o.delay_steps = 24;
  in.compensators.push_back({"my_fig09", model::ServoModel::Preset("tang2018").coefficients(), "lae", "LAE, 24 steps = 12 ms, given",
                             std::nullopt, rths::compensation::MakeCompensator(o)});
  const ReproductionSummary s = ComputeReproduction({}, in);
  constexpr double kCoefficientRounding = 1e-9;  // integers from a symbolic formula evaluated in double
  CHECK_THAT(RowOf(s, "eq17_b2").ours, Catch::WithinAbs(325.0, kCoefficientRounding));
  CHECK_THAT(RowOf(s, "eq17_b1").ours, Catch::WithinAbs(-624.0, kCoefficientRounding));
  CHECK_THAT(RowOf(s, "eq17_b0").ours, Catch::WithinAbs(300.0, kCoefficientRounding));
  CHECK_FALSE(RowOf(s, "eq17_b2").agrees);
  CHECK_THAT(RowOf(s, "eq17_b2").reading, Catch::Contains("my_fig09") && Catch::Contains("24 steps"));
  // The delay was given, not estimated: Section 4.1's estimate is not computed by this study.
  CHECK_FALSE(RowOf(s, "s41_delay_s").computed);
  // IC and PLC were not built: their rows and the Tustin limit of all three say what they need.
  CHECK_FALSE(RowOf(s, "eq18_b1").computed);
  CHECK_FALSE(RowOf(s, "s42_tustin_250hz").computed);
}

TEST_CASE("A threshold row is the last natural frequency of the analysis' grid before the statement first fails") {
  // Robust damping margin of 100 % up to 16 Hz, then below (made-up numbers on a 1 Hz grid).
  std::vector<double> fn, nominal, robust;
  for (int i = 1; i <= 20; ++i) {
    fn.push_back(i);
    nominal.push_back(1.0);
    robust.push_back(i <= 16 ? 1.0 : 0.9 - 0.01 * i);
  }
  robust[18] = 1.0;  // a later point back at 100 % does not extend the threshold
  ReproductionInputs in;
  in.margin_curves.push_back(GivenCurve("damping_grid", "tang2018", model::SpecimenTerm::kDamping, "none", "paper", fn, nominal, robust));
  const ReproductionSummary s = ComputeReproduction({}, in);
  const auto& onset = RowOf(s, "s62_damping_robust_onset");
  REQUIRE(onset.computed);
  CHECK(onset.ours == 16.0);
  CHECK_THAT(onset.reading, Catch::Contains("damping_grid (20 fn on [1, 20] Hz)"));
  CHECK(RowOf(s, "s62_damping_robust_20hz").ours == robust.back());
  CHECK(RowOf(s, "s62_damping_nominal_full").agrees);
}

TEST_CASE("The conclusions name the weight that is closer to each statement from the computed rows") {
  const ReproductionSummary none = ComputeReproduction();
  CHECK_THAT(none.conclusions, Catch::Contains("1.8~Hz statement") && Catch::Contains("not computed by this study"));
  // Made-up compensated stiffness curves: 100 % up to 3 Hz with the envelope, up to 1.5 Hz with Eq. 15's W.
  ReproductionInputs in;
  std::vector<double> fn, nominal, env, w;
  for (int i = 1; i <= 40; ++i) {
    fn.push_back(0.5 * i);
    nominal.push_back(1.0);
    env.push_back(0.5 * i <= 3.0 ? 1.0 : 0.5);
    w.push_back(0.5 * i <= 1.5 ? 1.0 : 0.4);
  }
  for (const char* kind : {"lae", "ic", "plc"}) {
    in.margin_curves.push_back(GivenCurve("env", "tang2018", model::SpecimenTerm::kStiffness, kind, "envelope", fn, nominal, env));
    in.margin_curves.push_back(GivenCurve("w", "tang2018", model::SpecimenTerm::kStiffness, kind, "paper", fn, nominal, w));
  }
  const ReproductionSummary s = ComputeReproduction({}, in);
  CHECK(RowOf(s, "s43_robust_full_below_1p8").ours == 3.0);
  CHECK_THAT(s.conclusions, Catch::Contains("up to 3~Hz (the statement holds)") && Catch::Contains("up to 1.5~Hz (it fails)"));
  CHECK_THAT(s.conclusions, Catch::Contains("Eq.~15's $W$ is the closer to 1.8~Hz"));
  // The sentence names no weight as reproducing Table 1 unless a Table 1 was computed.
  CHECK_THAT(s.conclusions, !Catch::Contains("Table~1"));
  CHECK_THAT(s.conclusions, Catch::Contains("Section~6's robust mass and damping statements"));
  // LaTeX: every percent sign is escaped (a bare % would hide the rest of the line).
  for (std::size_t i = 0; i < s.conclusions.size(); ++i)
    if (s.conclusions[i] == '%') CHECK((i > 0 && s.conclusions[i - 1] == '\\'));
}
