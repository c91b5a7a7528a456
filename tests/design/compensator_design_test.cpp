// Compensator design: the design against a brute-force grid with refinement, its constraints
// recomputed here, its C(z) given back as a custom compensator, over-compensation with and
// without the tracking constraint, and infeasible constraints.

#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <functional>
#include <vector>

#include <fmt/format.h>

#include "compensation/compensator.hpp"
#include "design/compensator_design.hpp"
#include "model/loop_file.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/margin_curve.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;
using design::DesignFamily;
using design::FreeParameter;

namespace {

constexpr double kPi = 3.14159265358979323846;
// The acceptance level: the design reaches 99 % of the brute-force optimum.
constexpr double kBruteForceFraction = 0.99;
// Constraints recomputed here on a grid 100 times denser than the design's; the design's
// golden-section refinement finds the same maximum, so they agree to rounding. A bound met by the
// design holds here up to this relative slack.
constexpr double kConstraintSlack = 1e-6;
// The margin is computed twice through the same functions from C(z) coefficients that differ only
// by rounding (the formula's symbolic evaluation against the coefficients themselves).
constexpr double kSameMarginRelative = 1e-6;

// A servo model of our own (not the paper's): two pole pairs, 35 Hz (zeta 0.6) and 80 Hz (0.8).
model::ServoModel OwnServo() {
  const double w1 = 2 * kPi * 35, z1 = 0.6, w2 = 2 * kPi * 80, z2 = 0.8;
  return {2 * (z1 * w1 + z2 * w2), w1 * w1 + w2 * w2 + 4 * z1 * z2 * w1 * w2, 2 * w1 * w2 * (z1 * w2 + z2 * w1), w1 * w1 * w2 * w2};
}
constexpr double kFn = 8.0;
constexpr int kDelaySteps = 20;  // the plant's largest phase delay over 0.1-30 Hz is 20.5 steps at 2000 Hz

// C(z) at a point, from descending coefficients.
std::complex<double> Horner(const std::vector<double>& descending, std::complex<double> z) {
  std::complex<double> v = 0.0;
  for (double c : descending) v = v * z + c;
  return v;
}

struct Independent {
  double pole_radius, hf_gain, tracking_error;
};

// The three constraint values from the coefficients alone: poles of a denominator of degree <= 2
// in closed form, C(-1) by Horner, the tracking error on a uniform grid of `points`.
Independent Check(const std::vector<double>& num, const std::vector<double>& den, const model::ServoModel& servo, double band_hz,
                  int points = 20000) {
  Independent out{};
  std::vector<double> d = den;
  while (!d.empty() && d.back() == 0.0) d.pop_back();  // factors z: poles at 0
  REQUIRE(d.size() <= 3);
  if (d.size() == 2) out.pole_radius = std::abs(d[1] / d[0]);
  if (d.size() == 3) {
    const std::complex<double> disc = std::sqrt(std::complex<double>(d[1] * d[1] - 4 * d[0] * d[2]));
    out.pole_radius = std::max(std::abs((-d[1] + disc) / (2 * d[0])), std::abs((-d[1] - disc) / (2 * d[0])));
  }
  out.hf_gain = std::abs(Horner(num, -1.0) / Horner(den, -1.0));
  const double dt = 1.0 / 2000.0;
  for (int k = 1; k <= points; ++k) {
    const double w = 2 * kPi * band_hz * k / points;
    const std::complex<double> z = std::exp(std::complex<double>(0.0, w * dt)), s(0.0, w);
    const std::complex<double> g = servo.a0() / ((((s + servo.a3()) * s + servo.a2()) * s + servo.a1()) * s + servo.a0());
    out.tracking_error = std::max(out.tracking_error, std::abs(Horner(num, z) / Horner(den, z) * g - 1.0));
  }
  return out;
}

// The robust margin of a compensator through ComputeEq1MarginCurve (the path of `rths margin`).
double RobustMargin(const compensation::CompensatorOptions& o, const model::ServoModel& servo, double fn_hz) {
  const auto c = compensation::MakeCompensator(o);
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("paper", box);
  stability::Eq1MarginCurveOptions m;
  m.natural_frequencies_hz = {fn_hz};
  m.compute_parametric = false;
  return stability::ComputeEq1MarginCurve(servo, model::SpecimenTerm::kStiffness, box, weight, c.continuous(), "c", m).points[0].robust->ratio;
}

// The design's C(z) as a custom compensator: its coefficients, nothing of how it was found.
compensation::CompensatorOptions AsCustom(const design::DesignSummary& s) {
  compensation::CompensatorOptions custom;
  custom.kind = compensation::CompensatorKind::kCustom;
  custom.numerator_z = s.discrete.num().Descending();
  custom.denominator_z = s.discrete.den().Descending();
  return custom;
}

bool Meets(const Independent& v, const design::DesignConstraints& k) {
  return v.pole_radius < 1.0 && v.pole_radius <= k.max_pole_radius && v.hf_gain <= k.max_hf_gain &&
         v.tracking_error <= k.max_tracking_error;
}

// Brute force: every point of a uniform grid of `n` points per parameter, feasibility checked
// here, then a grid of 11 points per parameter over the best point's cell and its neighbours.
double BruteForce(const design::DesignOptions& o, const model::ServoModel& servo, const std::vector<FreeParameter>& params, int n) {
  std::vector<design::ParameterRange> ranges;
  for (auto p : params) ranges.push_back(design::DefaultRange(p, o));
  auto value = [&](const std::vector<double>& v) {
    const auto c = design::CompensatorOptionsAt(o, params, v);
    auto probe = c;
    probe.allow_unstable = true;
    const auto built = compensation::MakeCompensator(probe);
    const Independent k = Check(built.discrete().num().Descending(), built.discrete().den().Descending(), servo,
                                o.constraints.tracking_band_hz, 2000);
    if (!Meets(k, o.constraints)) return -1.0;
    return RobustMargin(c, servo, kFn);
  };
  double best = -1.0;
  std::vector<double> arg;
  auto grid = [&](const std::vector<double>& lo, const std::vector<double>& hi, int points) {
    std::vector<int> i(params.size(), 0);
    while (true) {
      std::vector<double> v(params.size());
      for (std::size_t d = 0; d < params.size(); ++d) {
        v[d] = lo[d] + (hi[d] - lo[d]) * i[d] / (points - 1);
        if (ranges[d].integer) v[d] = std::round(v[d]);
      }
      const double m = value(v);
      if (m > best) best = m, arg = v;
      std::size_t d = 0;
      while (d < params.size() && ++i[d] == points) i[d++] = 0;
      if (d == params.size()) break;
    }
  };
  std::vector<double> lo, hi;
  for (const auto& r : ranges) lo.push_back(r.lower), hi.push_back(r.upper);
  grid(lo, hi, n);
  REQUIRE(best >= 0.0);
  std::vector<double> llo, lhi;
  for (std::size_t d = 0; d < params.size(); ++d) {
    const double h = (hi[d] - lo[d]) / (n - 1);
    llo.push_back(std::max(lo[d], arg[d] - h));
    lhi.push_back(std::min(hi[d], arg[d] + h));
  }
  if (!ranges[0].integer) grid(llo, lhi, 11);
  return best;
}

void RequireDesignMeetsConstraints(const design::DesignSummary& s, const design::DesignOptions& o, const model::ServoModel& servo) {
  REQUIRE(s.status == design::DesignStatus::kOk);
  const Independent k = Check(s.discrete.num().Descending(), s.discrete.den().Descending(), servo, o.constraints.tracking_band_hz);
  CHECK(k.pole_radius < 1.0);
  CHECK(k.pole_radius <= o.constraints.max_pole_radius * (1 + kConstraintSlack));
  CHECK(k.hf_gain <= o.constraints.max_hf_gain * (1 + kConstraintSlack));
  CHECK(k.tracking_error <= o.constraints.max_tracking_error * (1 + kConstraintSlack));
  CHECK_THAT(s.best.hf_gain, Catch::Matchers::WithinRel(k.hf_gain, 1e-9));
  CHECK_THAT(s.best.tracking_error, Catch::Matchers::WithinRel(k.tracking_error, 1e-4));
}

}  // namespace

TEST_CASE("The design reaches the brute-force optimum of each compensator and meets every constraint") {
  const auto servo = OwnServo();
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("paper", box);
  struct Case {
    DesignFamily family;
    std::function<void(design::DesignConstraints*)> constrain;
    int brute_points;
    std::string active;  // the constraint that limits the design, when one does
  };
  const std::vector<Case> cases = {
      {DesignFamily::kLae, [](auto* k) { k->max_hf_gain = 700; }, 240, "max_hf_gain"},
      {DesignFamily::kIc, [](auto* k) { k->max_tracking_error = 1.0; }, 60, ""},
      {DesignFamily::kPlc, [](auto* k) { k->max_pole_radius = 0.95; }, 40, "max_pole_radius"},
      {DesignFamily::kCustomFamily, [](auto* k) { k->max_hf_gain = 700, k->max_tracking_error = 0.8; }, 40, "max_hf_gain"},
  };
  for (const auto& c : cases) {
    design::DesignOptions o;
    o.family = c.family;
    o.delay_steps = kDelaySteps;
    c.constrain(&o.constraints);
    INFO(design::to_string(c.family));
    const auto s = design::DesignCompensator(servo, box, weight, kFn, o);
    RequireDesignMeetsConstraints(s, o, servo);
    const double brute = BruteForce(o, servo, s.parameters, c.brute_points);
    INFO("design " << s.best.margin << " brute force " << brute);
    CHECK(s.best.margin >= kBruteForceFraction * brute);
    // The design is worth having: at least the paper setting's margin when that meets the constraints.
    if (s.paper.feasible) CHECK(s.best.margin >= s.paper.margin);
    if (!c.active.empty()) CHECK(std::count(s.active_constraints.begin(), s.active_constraints.end(), c.active) == 1);
  }
}

TEST_CASE("The designed C(z) given back as a custom compensator gives the reported margin") {
  const auto servo = model::ServoModel::Preset("experimental");
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("paper", box);
  for (auto family : {DesignFamily::kLae, DesignFamily::kPlc}) {
    design::DesignOptions o;
    o.family = family;
    o.delay_steps = 18;
    o.constraints.max_tracking_error = 0.5;
    const auto s = design::DesignCompensator(servo, box, weight, 10.0, o);
    REQUIRE(s.status == design::DesignStatus::kOk);
    const compensation::CompensatorOptions custom = AsCustom(s);
    INFO(design::to_string(family));
    CHECK_THAT(RobustMargin(custom, servo, 10.0), Catch::Matchers::WithinRel(s.best.margin, kSameMarginRelative));
    // And the design improves on the paper setting at this constraint.
    CHECK(s.best.margin > s.paper.margin);
  }
}

TEST_CASE("With the parametric and nominal objectives the reported margin is that of the C(z) given back") {
  const auto servo = model::ServoModel::Preset("experimental");
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("paper", box);
  for (auto objective : {design::DesignObjective::kParametric, design::DesignObjective::kNominal}) {
    design::DesignOptions o;
    o.family = DesignFamily::kIc;
    o.delay_steps = 18;
    o.objective = objective;
    o.constraints.max_tracking_error = 0.5;
    const auto s = design::DesignCompensator(servo, box, weight, 10.0, o);
    REQUIRE(s.status == design::DesignStatus::kOk);
    const compensation::CompensatorOptions custom = AsCustom(s);
    const model::RthsLoop loop({10.0, 0.02}, model::SpecimenTerm::kStiffness, servo, compensation::MakeCompensator(custom).continuous());
    const double reference = objective == design::DesignObjective::kNominal ? stability::ComputeNominalMargin(loop.Affine()).ratio
                                                                            : stability::ComputeParametricMargin(loop, box).ratio;
    INFO(design::MarginName(objective));
    CHECK_THAT(s.best.margin, Catch::Matchers::WithinRel(reference, kSameMarginRelative));
  }
}

TEST_CASE("Over-compensation wins without the tracking constraint and does not with it") {
  // Eq. 22's actuator at 10 Hz: its delay is 17.7 steps (the paper's 18).
  const auto servo = model::ServoModel::Preset("experimental");
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("paper", box);
  const double delay_s = compensation::EstimateDelay(servo).delay_s;
  design::DesignOptions o;
  o.family = DesignFamily::kLae;
  o.delay_steps = 18;
  const auto free = design::DesignCompensator(servo, box, weight, 10.0, o);
  REQUIRE(free.status == design::DesignStatus::kOk);
  const double free_lead = free.best.values[0];
  o.constraints.max_tracking_error = 0.3;
  const auto tracked = design::DesignCompensator(servo, box, weight, 10.0, o);
  REQUIRE(tracked.status == design::DesignStatus::kOk);
  const double tracked_lead = tracked.best.values[0];
  INFO("delay " << delay_s << " s, lead without " << free_lead << " s, with " << tracked_lead << " s");
  // Without it the best LAE leads by a fifth more than the actuator lags, and the compensated
  // actuator overshoots the command by more than half of it within 20 Hz.
  CHECK(free_lead > 1.2 * delay_s);
  const auto k = Check(free.discrete.num().Descending(), free.discrete.den().Descending(), servo, 20.0);
  CHECK(k.tracking_error > 0.5);
  // With it the lead stays within 10 % of the delay: the bound, not the margin, decides.
  CHECK(tracked_lead < 1.1 * delay_s);
  CHECK(tracked.best.tracking_error <= 0.3 * (1 + kConstraintSlack));
  CHECK(std::count(tracked.active_constraints.begin(), tracked.active_constraints.end(), "max_tracking_error") == 1);
  CHECK(tracked.best.margin < free.best.margin);
}

TEST_CASE("Freeing beta and gamma never gives a worse LAE than the lead time alone") {
  const auto servo = model::ServoModel::Preset("experimental");
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("paper", box);
  design::DesignOptions o;
  o.family = DesignFamily::kLae;
  o.delay_steps = 18;
  o.constraints.max_tracking_error = 0.3;
  const auto one = design::DesignCompensator(servo, box, weight, 10.0, o);
  o.extra_free = {FreeParameter::kBeta, FreeParameter::kGamma};
  const auto three = design::DesignCompensator(servo, box, weight, 10.0, o);
  REQUIRE(one.status == design::DesignStatus::kOk);
  REQUIRE(three.status == design::DesignStatus::kOk);
  CHECK(three.parameters.size() == 3);
  CHECK(three.best.margin >= one.best.margin);
  RequireDesignMeetsConstraints(three, o, servo);
}

TEST_CASE("An infeasible constraint is named, not broken") {
  const auto servo = OwnServo();
  const model::ParameterBox box(servo, 0.10);
  const auto weight = uncertainty::MakeWeight("paper", box);
  design::DesignOptions o;
  o.family = DesignFamily::kIc;
  o.delay_steps = kDelaySteps;
  // IC's |C(-1)| = 2n + 1 >= 3 for every n >= 1.
  o.constraints.max_hf_gain = 2.5;
  const auto s = design::DesignCompensator(servo, box, weight, kFn, o);
  CHECK(s.status == design::DesignStatus::kInfeasible);
  CHECK(s.unmet == std::vector<std::string>{"max_hf_gain"});
  CHECK_THAT(s.message, Catch::Contains("max high-frequency gain H = 2.5") && Catch::Contains("smallest |C(-1)| 3"));
  // Two constraints that can each be met but not together.
  design::DesignOptions both;
  both.family = DesignFamily::kLae;
  both.delay_steps = kDelaySteps;
  both.constraints.max_hf_gain = 40;       // only short leads
  both.constraints.max_tracking_error = 0.3;  // only leads near the actuator's delay
  const auto t = design::DesignCompensator(servo, box, weight, kFn, both);
  CHECK(t.status == design::DesignStatus::kInfeasible);
  CHECK_THAT(t.message, Catch::Contains("cannot be met"));
}

TEST_CASE("Free parameters, objectives and constraint bounds are validated") {
  CHECK(design::ParseFreeParameters("beta,gamma", DesignFamily::kLae) ==
        std::vector<FreeParameter>{FreeParameter::kBeta, FreeParameter::kGamma});
  CHECK(design::ParseFreeParameters("alpha", DesignFamily::kPlc) == std::vector<FreeParameter>{FreeParameter::kAlpha});
  CHECK_THROWS_WITH(design::ParseFreeParameters("alpha", DesignFamily::kLae), Catch::Contains("'alpha'") && Catch::Contains("beta, gamma"));
  CHECK_THROWS_WITH(design::ParseDesignFamily("none"), Catch::Contains("none"));
  design::DesignOptions o;
  o.constraints.max_pole_radius = 1.0;
  CHECK_THROWS_WITH(o.Validate(), Catch::Contains("R = 1"));
  o = {};
  o.constraints.max_hf_gain = 0.5;
  CHECK_THROWS_WITH(o.Validate(), Catch::Contains("H = 0.5"));
  o = {};
  o.constraints.max_tracking_error = 0.0;
  CHECK_THROWS_WITH(o.Validate(), Catch::Contains("E = 0"));
}

TEST_CASE("The custom family at lead L and curvature 1 is LAE's beta = 0 form") {
  // Table 2 with beta = 0, gamma = 0.5 and tau/dt = 24 is (325 z^2 - 624 z + 300)/z^2 (NOTES.md).
  design::DesignOptions o;
  o.family = DesignFamily::kCustomFamily;
  const auto c = design::CompensatorOptionsAt(o, {FreeParameter::kLeadSteps, FreeParameter::kCurvature}, {24.0, 1.0});
  compensation::CompensatorOptions lae;
  lae.kind = compensation::CompensatorKind::kLae;
  lae.delay_steps = 24;
  const auto reference = compensation::MakeCompensator(lae).discrete().num().Descending();
  REQUIRE(c.numerator_z.size() == reference.size());
  for (std::size_t i = 0; i < reference.size(); ++i) CHECK_THAT(c.numerator_z[i], Catch::Matchers::WithinRel(reference[i], 1e-12));
  CHECK_THAT(c.numerator_z[0] + c.numerator_z[1] + c.numerator_z[2], Catch::Matchers::WithinAbs(1.0, 1e-12));  // unit DC gain
}

namespace {

// OwnServo's Eq. 1 coefficients written as a loop file's text, with its box either as
// [uncertainty] relative (the Eq. 1 family) or as named parameters a3..a0 with the same ranges.
std::string OwnServoLoop(bool named, const std::string& extra = "") {
  const auto c = OwnServo().coefficients();
  const char* names[4] = {"a3", "a2", "a1", "a0"};
  std::string t;
  if (named) {
    t += "[parameters]\n";
    for (int k = 0; k < 4; ++k)
      t += fmt::format("{} = {{ nominal = {:.17g}, range = [{:.17g}, {:.17g}] }}\n", names[k], c[k], c[k] * (1.0 - 0.1), c[k] * (1.0 + 0.1));
    t += "[actuator]\nnumerator = [\"a0\"]\ndenominator = [1, \"a3\", \"a2\", \"a1\", \"a0\"]\n";
  } else {
    t += fmt::format("[actuator]\ncoefficients = [{:.17g}, {:.17g}, {:.17g}, {:.17g}]\n", c[0], c[1], c[2], c[3]);
  }
  return t + extra + "[structure]\ndamping_ratio = 0.02\n";
}

}  // namespace

TEST_CASE("Designing for a loop: the Eq. 1 family takes the fast path and its box as named parameters gives the same design") {
  design::DesignOptions o;
  o.family = DesignFamily::kLae;
  o.delay_steps = kDelaySteps;
  o.objective = design::DesignObjective::kRobust;
  const auto servo = OwnServo();
  const model::ParameterBox box(servo, 0.10);
  const auto eq1 = design::DesignCompensator(servo, box, uncertainty::MakeWeight("paper", box), kFn, o);
  const auto coefficients = model::ParseLoopText(OwnServoLoop(false), "c.toml");
  const auto fast = design::DesignCompensator(coefficients, stability::MakeLoopWeight("paper", coefficients), kFn, o);
  REQUIRE(fast.status == design::DesignStatus::kOk);
  CHECK(fast.best.margin == eq1.best.margin);
  CHECK(fast.best.values == eq1.best.values);
  // The general engine on the same box: the robust and nominal objectives are the same numbers.
  const auto named = model::ParseLoopText(OwnServoLoop(true), "n.toml");
  for (auto objective : {design::DesignObjective::kRobust, design::DesignObjective::kNominal}) {
    o.objective = objective;
    const auto a = design::DesignCompensator(servo, box, uncertainty::MakeWeight("paper", box), kFn, o);
    const auto b = design::DesignCompensator(named, stability::MakeLoopWeight("paper", named), kFn, o);
    INFO(design::to_string(objective));
    REQUIRE(b.status == design::DesignStatus::kOk);
    CHECK(b.best.margin == Approx(a.best.margin).epsilon(1e-6));
    CHECK(b.best.values.at(0) == Approx(a.best.values.at(0)).epsilon(1e-4));
  }
  // The parametric objective outside the Eq. 1 family is the certified lower bound: never above
  // the Edge Theorem's exact margin of the same design, and within the bound's 1 % gap of it.
  o.objective = design::DesignObjective::kParametric;
  const auto exact = design::DesignCompensator(servo, box, uncertainty::MakeWeight("paper", box), kFn, o);
  const auto certified = design::DesignCompensator(named, stability::MakeLoopWeight("paper", named), kFn, o);
  REQUIRE(certified.status == design::DesignStatus::kOk);
  CHECK_THAT(certified.margin_method, Catch::Contains("certified lower bound"));
  CHECK_THAT(exact.margin_method, Catch::Contains("Edge Theorem"));
  const auto c = compensation::MakeCompensator(certified.compensator);
  const double edge = design::MarginOf(c, servo, box, uncertainty::MakeWeight("paper", box), kFn, o);
  CHECK(certified.best.margin <= edge + 1e-12);
  CHECK(certified.best.margin >= 0.98 * exact.best.margin);
}

TEST_CASE("Designing for a delayed loop: the design's margin is recomputed and the delay is part of the tracking error") {
  const auto loop = model::ParseLoopText(OwnServoLoop(false, "delay_s = 0.003\n"), "d.toml");
  design::DesignOptions o;
  o.family = DesignFamily::kLae;
  o.delay_steps = kDelaySteps + 6;  // 3 ms more
  o.objective = design::DesignObjective::kNominal;
  const auto s = design::DesignCompensator(loop, stability::MakeLoopWeight("paper", loop), kFn, o);
  REQUIRE(s.status == design::DesignStatus::kOk);
  // The margin of the design, recomputed through the loop engine; better than no compensator.
  const auto c = compensation::MakeCompensator(s.compensator);
  stability::MarginOptions m;
  m.natural_frequencies_hz = {kFn};
  const auto none = stability::ComputeMarginCurve(loop, o.term, stability::MakeLoopWeight("paper", loop), std::nullopt, "none", m);
  const auto with = stability::ComputeMarginCurve(loop, o.term, stability::MakeLoopWeight("paper", loop), c.continuous(), "lae", m);
  CHECK(with.points[0].nominal.scale == Approx(s.best.margin).epsilon(1e-12));
  CHECK(s.best.margin > none.points[0].nominal.scale);
  // The tracking error includes the transport delay: |C G e^{-jw tau} - 1| computed here.
  const auto g = loop.ActuatorAt();
  double worst = 0.0;
  for (int k = 1; k <= 20000; ++k) {
    const double w = 2.0 * kPi * 20.0 * k / 20000;
    worst = std::max(worst, std::abs(s.discrete.FrequencyResponse(w) * g.FrequencyResponse(w) * std::polar(1.0, -w * 0.003) - 1.0));
  }
  CHECK(design::TrackingError(s.discrete, [&](double w) { return g.FrequencyResponse(w) * std::polar(1.0, -w * 0.003); }, 20.0) ==
        Approx(worst).epsilon(1e-6));
}
