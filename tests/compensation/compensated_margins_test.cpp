// Acceptance tests: the compensated margins of Fig. 10 / Section 4.3 and Section 5.2,
// with the compensators built from their formulas and placed in the loop as Tustin equivalents.

#include <catch2/catch.hpp>

#include <vector>

#include "compensation/compensator.hpp"
#include "lti/stability_tests.hpp"
#include "stability/margin_curve.hpp"
#include "support/eq1_sampled_data.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;
using compensation::CompensatorKind;

namespace {

stability::Eq1MarginCurve Curve(const model::ServoModel& servo, CompensatorKind kind, int delay_steps,
                                const std::string& weight_spec, const std::vector<double>& fn_hz, bool robust) {
  compensation::CompensatorOptions o;
  o.kind = kind;
  o.delay_steps = delay_steps;
  const auto c = compensation::MakeCompensator(o);
  const model::ParameterBox box(servo, 0.10);  // Eq. 13: +/- 10 %
  const auto weight = uncertainty::MakeWeight(weight_spec, box);
  stability::Eq1MarginCurveOptions options;
  options.natural_frequencies_hz = fn_hz;
  options.compute_robust = robust;
  options.compute_parametric = false;
  return stability::ComputeEq1MarginCurve(servo, model::SpecimenTerm::kStiffness, box, weight,
                                          kind == CompensatorKind::kNone ? std::nullopt : std::optional<lti::TransferFunction>(c.continuous()),
                                          compensation::to_string(kind), options);
}

std::vector<double> Range(double from, double to, double step) {
  std::vector<double> out;
  for (double f = from; f <= to + 1e-9; f += step) out.push_back(f);
  return out;
}

}  // namespace

TEST_CASE("Fig. 10 nominal: LAE allows the whole stiffness from 0 to 20 Hz, PLC >= IC, both below 0.8 above 8 Hz") {
  const auto servo = model::ServoModel::Preset("tang2018");  // Eq. 12, 24 steps at 2000 Hz
  const auto fn = Range(0.5, 20.0, 0.5);
  const auto lae = Curve(servo, CompensatorKind::kLae, 24, "envelope", fn, false);
  const auto ic = Curve(servo, CompensatorKind::kIc, 24, "envelope", fn, false);
  const auto plc = Curve(servo, CompensatorKind::kPlc, 24, "envelope", fn, false);
  const auto none = Curve(servo, CompensatorKind::kNone, 24, "envelope", fn, false);
  for (std::size_t i = 0; i < fn.size(); ++i) {
    INFO("fn = " << fn[i] << " Hz: none " << none.points[i].nominal.ratio << " LAE " << lae.points[i].nominal.ratio << " IC "
                 << ic.points[i].nominal.ratio << " PLC " << plc.points[i].nominal.ratio);
    CHECK(lae.points[i].nominal.ratio == 1.0);  // "the entire stiffness ... from 0 Hz to 20 Hz"
    CHECK(plc.points[i].nominal.ratio >= ic.points[i].nominal.ratio);  // "PLC performs slightly better than IC"
    CHECK(ic.points[i].nominal.ratio >= none.points[i].nominal.ratio);  // compensation helps (stiffness term)
    if (fn[i] > 8.0) {  // "decreases significantly when the natural frequency is larger than 8 Hz"
      CHECK(ic.points[i].nominal.ratio < 0.8);
      CHECK(plc.points[i].nominal.ratio < 0.8);
    }
  }
}

TEST_CASE("Fig. 10 robust (vertex envelope): all three allow 100 % below 1.8 Hz and LAE stays above 10 % at 20 Hz") {
  const auto servo = model::ServoModel::Preset("tang2018");
  // NOTES.md: Section 4.3's statements hold with the worst-case vertex envelope as the weight.
  std::vector<double> fn = Range(0.2, 1.8, 0.2);
  fn.push_back(20.0);
  for (auto kind : {CompensatorKind::kLae, CompensatorKind::kIc, CompensatorKind::kPlc}) {
    const auto curve = Curve(servo, kind, 24, "envelope", fn, true);
    for (const auto& p : curve.points) {
      REQUIRE(p.robust);
      INFO(compensation::to_string(kind) << " fn = " << p.fn_hz << " Hz: robust " << p.robust->ratio);
      if (p.fn_hz <= 1.8) CHECK(p.robust->ratio == 1.0);
    }
    if (kind == CompensatorKind::kLae) CHECK(curve.points.back().robust->ratio > 0.10);
  }
}

TEST_CASE("Section 5.2 (Eq. 22, 18 steps): p = 0.20 is robustly stable at 5 Hz, and at 15 Hz it lies between robust and nominal for IC and PLC") {
  const auto servo = model::ServoModel::Preset("experimental");
  constexpr double kTestedRatio = 0.20;  // the stiffness ratio of the experiment
  for (auto kind : {CompensatorKind::kLae, CompensatorKind::kIc, CompensatorKind::kPlc}) {
    const auto curve = Curve(servo, kind, 18, "paper", {5.0, 15.0}, true);
    const auto& at5 = curve.points[0];
    const auto& at15 = curve.points[1];
    INFO(compensation::to_string(kind) << ": 5 Hz robust " << at5.robust->ratio << ", 15 Hz robust " << at15.robust->ratio
                                       << " nominal " << at15.nominal.ratio);
    CHECK(kTestedRatio < at5.robust->ratio);
    if (kind != CompensatorKind::kLae) {
      CHECK(at15.robust->ratio < kTestedRatio);
      CHECK(kTestedRatio < at15.nominal.ratio);
    }
  }
  // Without compensation the nominal margin at 5 Hz is 0.15 (Section 5.2, printed to two figures).
  constexpr double kPrinted = 0.005;
  const auto none = Curve(servo, CompensatorKind::kNone, 18, "paper", {5.0}, false);
  CHECK_THAT(none.points[0].nominal.ratio, Catch::Matchers::WithinAbs(0.15, kPrinted));
}

TEST_CASE("A PLC with poles just inside the unit circle is analysed, and one just outside is refused") {
  // W1 z^2 + W2 z + 1 has complex poles of modulus 1/sqrt(W1) when W2^2 < 4 W1.
  compensation::CompensatorOptions near;
  near.kind = CompensatorKind::kPlc;
  near.delay_steps = 24;
  near.w1 = 1.002;  // |z| = 0.9990
  near.w2 = 1.0;
  const auto c = compensation::MakeCompensator(near);
  CHECK(c.is_stable());
  const auto servo = model::ServoModel::Preset("tang2018");
  for (double fn : {2.0, 10.0}) {
    const model::RthsLoop loop({fn, 0.02}, model::SpecimenTerm::kStiffness, servo, c.continuous());
    const auto tustin = stability::ComputeNominalMargin(loop.Affine());
    INFO("fn " << fn << " Tustin margin " << tustin.ratio);
    CHECK(tustin.ratio >= 0.0);
    CHECK(tustin.ratio <= 1.0);
    const auto sd = stability::BuildSampledDataLoop({fn, 0.02}, model::SpecimenTerm::kStiffness, servo, c.discrete());
    const auto m = stability::ComputeSampledDataMargin(sd);
    INFO("sampled-data margin " << m.ratio);
    CHECK(m.ratio >= 0.0);
    CHECK(m.ratio <= 1.0);
    // Never a false "stable" just past the margin.
    if (m.limited) CHECK_FALSE(lti::IsSchur(sd.a + sd.b * (m.ratio * (1.0 + 1e-6))));
    CHECK(lti::IsSchur(sd.a + sd.b * (m.ratio * (1.0 - 1e-6))));
  }
  compensation::CompensatorOptions outside = near;
  outside.w1 = 0.998;  // |z| = 1.0010
  CHECK_THROWS_WITH(compensation::MakeCompensator(outside), Catch::Contains("unstable"));
  outside.allow_unstable = true;
  CHECK_FALSE(compensation::MakeCompensator(outside).is_stable());
}

TEST_CASE("A custom C(z) holding LAE's 24-step coefficients gives the built-in LAE's margins to 1e-9") {
  // The built-in LAE with exactly 24 steps reduces to (325 z^2 - 624 z + 300)/z^2 (Table 2);
  // the custom kind must take the same coefficients through the same exact Tustin path.
  constexpr double kSameMargin = 1e-9;  // both paths are exact: only rounding may differ
  const auto servo = model::ServoModel::Preset("tang2018");
  compensation::CompensatorOptions lae;
  lae.kind = CompensatorKind::kLae;
  lae.delay_steps = 24;
  compensation::CompensatorOptions custom;
  custom.kind = CompensatorKind::kCustom;
  custom.numerator_z = {325.0, -624.0, 300.0};
  custom.denominator_z = {1.0, 0.0, 0.0};
  const auto c_lae = compensation::MakeCompensator(lae);
  const auto c_custom = compensation::MakeCompensator(custom);
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("envelope", box);
  stability::Eq1MarginCurveOptions options;
  options.natural_frequencies_hz = {1.0, 5.0, 12.0, 20.0};
  const auto a = stability::ComputeEq1MarginCurve(servo, model::SpecimenTerm::kStiffness, box, weight, c_lae.continuous(), "lae", options);
  const auto b = stability::ComputeEq1MarginCurve(servo, model::SpecimenTerm::kStiffness, box, weight, c_custom.continuous(), "custom", options);
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    INFO("fn = " << a.points[i].fn_hz);
    CHECK_THAT(b.points[i].nominal.ratio, Catch::Matchers::WithinAbs(a.points[i].nominal.ratio, kSameMargin));
    CHECK_THAT(b.points[i].robust->ratio, Catch::Matchers::WithinAbs(a.points[i].robust->ratio, kSameMargin));
    CHECK_THAT(b.points[i].parametric->ratio, Catch::Matchers::WithinAbs(a.points[i].parametric->ratio, kSameMargin));
  }
  const model::Structure s{5.0, 0.02};
  const auto sa = stability::ComputeSampledDataMargin(s, model::SpecimenTerm::kMass, servo, c_lae.discrete());
  const auto sb = stability::ComputeSampledDataMargin(s, model::SpecimenTerm::kMass, servo, c_custom.discrete());
  CHECK_THAT(sb.ratio, Catch::Matchers::WithinAbs(sa.ratio, kSameMargin));
}

TEST_CASE("A custom C(z) that is improper, empty or has a zero denominator is refused with the field named") {
  compensation::CompensatorOptions o;
  o.kind = CompensatorKind::kCustom;
  o.numerator_z = {1.0, 0.0, 0.0};
  o.denominator_z = {0.0, 1.0};
  CHECK_THROWS_WITH(compensation::MakeCompensator(o), Catch::Contains("numerator_z") && Catch::Contains("proper"));
  o.numerator_z = {1.0};
  o.denominator_z = {0.0, 0.0};
  CHECK_THROWS_WITH(compensation::MakeCompensator(o), Catch::Contains("denominator_z is zero"));
  o.denominator_z = {};
  CHECK_THROWS_WITH(compensation::MakeCompensator(o), Catch::Contains("denominator_z is empty"));
}
