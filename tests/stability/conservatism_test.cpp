#include "stability/conservatism.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include <catch2/catch.hpp>
#include <fmt/format.h>

#include "model/loop_file.hpp"
#include "model/servo_model.hpp"

using namespace rths;

namespace {

/// The robust and parametric margins are found to ~1e-6 in the ratio (the tolerances of
/// scale_margins.cpp); orderings are checked up to that resolution.
constexpr double kMarginResolution = 1e-6;
/// Conservatism is 1 - robust / reference computed from the same two doubles: only rounding apart.
constexpr double kConservatismRounding = 1e-12;

/// An actuator that is neither preset: two pole pairs, 25 Hz with damping ratio 0.7 and 60 Hz with
/// 0.35, multiplied out into Eq. (1)'s coefficients (unit DC gain).
model::ServoModel OwnActuator() {
  constexpr double kTwoPi = 6.283185307179586;
  const double w1 = kTwoPi * 25.0, z1 = 0.7, w2 = kTwoPi * 60.0, z2 = 0.35;
  const double a3 = 2.0 * z1 * w1 + 2.0 * z2 * w2;
  const double a2 = w1 * w1 + w2 * w2 + 4.0 * z1 * z2 * w1 * w2;
  const double a1 = 2.0 * z1 * w1 * w2 * w2 + 2.0 * z2 * w2 * w1 * w1;
  const double a0 = w1 * w1 * w2 * w2;
  return model::ServoModel(a3, a2, a1, a0, "test actuator");
}

model::LoopDescription Eq1Loop(const model::ServoModel& servo) { return model::LoopDescription::FromServo(servo, 0.10); }

/// The same Eq. 1 box written as four named parameters: not the Eq. 1 family for the engine choice.
model::LoopDescription NamedParameterLoop(const model::ServoModel& servo) {
  const auto a = servo.coefficients();
  const char* names[4] = {"a3", "a2", "a1", "a0"};
  std::string text = "[parameters]\n";
  for (int k = 0; k < 4; ++k)
    text += fmt::format("{} = {{ nominal = {:.17g}, range = [{:.17g}, {:.17g}] }}\n", names[k], a[k], 0.9 * a[k], 1.1 * a[k]);
  text += "[actuator]\nnumerator = [\"a0\"]\ndenominator = [1, \"a3\", \"a2\", \"a1\", \"a0\"]\n[structure]\ndamping_ratio = 0.02\n";
  return model::ParseLoopText(text, "named.toml");
}

/// The largest robust ratio among the weights that cover the box, found here from the entries.
double LargestCovering(const stability::ConservatismPoint& p) {
  double best = -1.0;
  if (p.paper.covers_box) best = p.paper.robust.ratio;
  for (const auto& m : p.fitted)
    if (m.covers_box) best = std::max(best, m.robust.ratio);
  for (const auto& m : p.fitted_auto)
    if (m.covers_box) best = std::max(best, m.robust.ratio);
  return best;
}

}  // namespace

TEST_CASE("On the Eq. 1 family the weights are set against the exact box margin, which lies within the certified bounds") {
  for (const model::ServoModel& servo : {model::ServoModel::Preset("tang2018"), model::ServoModel::Preset("experimental"), OwnActuator()}) {
    stability::ConservatismOptions o;
    o.terms = {model::SpecimenTerm::kStiffness, model::SpecimenTerm::kMass};
    o.margins.natural_frequencies_hz = {0.5, 2.0, 8.0, 15.0};
    const auto r = stability::ComputeConservatism(Eq1Loop(servo), std::nullopt, "none", o);
    INFO(servo.a0() << "\n" << r.FullReport());
    REQUIRE(r.exact);
    CHECK(r.fit_runs == 1);
    CHECK(r.weights_fitted == 4);
    int fitted_wins = 0;
    for (const auto& t : r.terms)
      for (const auto& p : t.points) {
        INFO(model::to_string(t.term) << " fn = " << p.fn_hz << " Hz");
        REQUIRE(p.exact);
        const double exact = p.exact->ratio;
        // Two engines: the Edge Theorem's exact margin against branch and bound's certified bounds.
        REQUIRE(stability::IsCertified(p.reference));
        CHECK(exact >= p.reference.lower_bound - kMarginResolution);
        CHECK(exact <= p.reference.upper_bound + kMarginResolution);
        for (const auto* m : {&p.paper, &p.envelope}) {
          CHECK_THAT(m->conservatism, Catch::WithinAbs(1.0 - m->robust.ratio / exact, kConservatismRounding));
          CHECK(m->conservatism_at_most == m->conservatism);
        }
        CHECK(p.envelope.covers_box);
        for (const auto& m : p.fitted) {
          CHECK(m.robust.ratio <= exact + kMarginResolution);
          // |W| >= the envelope everywhere it is certified: no covering weight beats the envelope itself.
          if (m.covers_box) CHECK(m.robust.ratio <= p.envelope.robust.ratio + kMarginResolution);
          CHECK_THAT(m.conservatism, Catch::WithinAbs(1.0 - m.robust.ratio / exact, kConservatismRounding));
        }
        CHECK(p.envelope.robust.ratio <= exact + kMarginResolution);
        REQUIRE(p.best_ratio >= 0.0);
        CHECK(p.best_ratio == LargestCovering(p));
        CHECK(p.best_ratio >= p.paper.robust.ratio - kMarginResolution);
        CHECK_THAT(p.best_conservatism, Catch::WithinAbs(1.0 - p.best_ratio / exact, kConservatismRounding));
        if (p.best_ratio > p.paper.robust.ratio + kMarginResolution) ++fitted_wins;
      }
    // Fitted weights win back margin from Eq. 14 somewhere (else the comparison shows nothing).
    CHECK(fitted_wins > 0);
  }
}

TEST_CASE("The same Eq. 1 box written as named parameters: no exact margin, the same bounds and paper weight, the reference within them") {
  const model::ServoModel servo = model::ServoModel::Preset("experimental");
  stability::ConservatismOptions o;
  o.terms = {model::SpecimenTerm::kStiffness};
  o.orders = {2};
  o.margins.natural_frequencies_hz = {1.0, 5.0, 12.0};
  const auto eq1 = stability::ComputeConservatism(Eq1Loop(servo), std::nullopt, "none", o);
  const auto named = stability::ComputeConservatism(NamedParameterLoop(servo), std::nullopt, "none", o);
  REQUIRE(eq1.exact);
  REQUIRE_FALSE(named.exact);
  for (std::size_t i = 0; i < o.margins.natural_frequencies_hz.size(); ++i) {
    const auto& p = eq1.terms[0].points[i];
    const auto& q = named.terms[0].points[i];
    INFO("fn = " << p.fn_hz << " Hz");
    CHECK_FALSE(q.exact);
    CHECK_THAT(q.reference.lower_bound, Catch::WithinRel(p.reference.lower_bound, 1e-9));
    CHECK_THAT(q.reference.upper_bound, Catch::WithinRel(p.reference.upper_bound, 1e-9));
    CHECK_THAT(q.paper.robust.ratio, Catch::WithinRel(p.paper.robust.ratio, 1e-9));
    // Outside Eq. 1 the conservatism is the range [1 - r/lower, 1 - r/upper], which holds the exact one.
    CHECK(q.paper.conservatism <= p.paper.conservatism + kConservatismRounding);
    CHECK(q.paper.conservatism_at_most >= p.paper.conservatism - kConservatismRounding);
    // One branch and bound over one box (its parameters in name order, however written) gives the
    // box's true envelope in both spellings, and so one fit: Ipopt starts from the same numbers.
    CHECK_THAT(q.envelope.robust.ratio, Catch::WithinRel(p.envelope.robust.ratio, 1e-9));
    CHECK_THAT(q.fitted[0].robust.ratio, Catch::WithinRel(p.fitted[0].robust.ratio, 1e-9));
  }
}

TEST_CASE("Outside the Eq. 1 family a weight's conservatism is the range its certified bounds allow") {
  const auto loop = model::ParseLoopText(
      "[parameters]\ntau = { nominal = 0.012, range = [0.009, 0.016] }\n[actuator]\nexpression = \"1/(tau*s + 1)\"\ndelay_s = 0.002\n"
      "[structure]\ndamping_ratio = 0.05\n",
      "lag.toml");
  stability::ConservatismOptions o;
  o.terms = {model::SpecimenTerm::kStiffness};
  o.orders = {1, 2};
  o.margins.natural_frequencies_hz = {2.0, 6.0};
  const auto r = stability::ComputeConservatism(loop, std::nullopt, "none", o);
  INFO(r.FullReport());
  CHECK_FALSE(r.exact);
  for (const auto& p : r.terms[0].points) {
    CHECK_FALSE(p.exact);
    REQUIRE(stability::IsCertified(p.reference));
    const double lo = p.reference.lower_bound, up = p.reference.upper_bound;
    for (const auto* m : {&p.paper, &p.envelope, &p.fitted[0], &p.fitted[1]}) {
      // 1 - r/p grows with p: least at the lower bound, most at the upper.
      CHECK_THAT(m->conservatism, Catch::WithinAbs(1.0 - m->robust.ratio / lo, kConservatismRounding));
      CHECK_THAT(m->conservatism_at_most, Catch::WithinAbs(1.0 - m->robust.ratio / up, kConservatismRounding));
      CHECK(m->conservatism <= m->conservatism_at_most);
      // A weight covering the box claims no more than a plant of the box allows.
      if (m->covers_box) CHECK(m->robust.ratio <= up * (1.0 + 1e-9));
    }
    CHECK(p.best_ratio == LargestCovering(p));
  }
}

TEST_CASE("A weight that does not cover the box is never chosen for the minimum-conservatism margin, even when it gives more") {
  const model::LoopDescription loop = Eq1Loop(OwnActuator());
  stability::ConservatismOptions o;
  o.orders = {1, 2};
  o.margins.natural_frequencies_hz = {1.0, 5.0, 12.0};
  stability::ConservatismWeights w = stability::ChooseConservatismWeights(loop, o.orders);
  // The order-2 fit at half the gain: it no longer covers the envelope (checked here), so its
  // robust margins are larger but unfounded.
  uncertainty::WeightChoice& loose = w.choices[3];
  REQUIRE(loose.fit);
  loose.fit->transfer_function = loose.fit->transfer_function * 0.5;
  const uncertainty::Weight target = w.choices[1].weight;
  const auto figures = uncertainty::EvaluateWeight(loose.fit->weight(), [target](double x) { return target.Magnitude(x); }, 0.1, 100.0, 1e-3, 1e4,
                                                   200, 200);
  REQUIRE(figures.max_coverage_ratio > 1.0);
  loose.fit->certified = false;
  loose.weight = loose.fit->weight().WithCoverage(false, "half the order-2 fit");
  const auto r = stability::ComputeConservatism(loop, w, std::nullopt, "none", o);
  int tempting = 0;
  for (const auto& t : r.terms)
    for (const auto& p : t.points) {
      REQUIRE(p.fitted.size() == 2);
      CHECK_FALSE(p.fitted[1].covers_box);
      CHECK(p.best_order != 2);
      CHECK(p.best_ratio == LargestCovering(p));
      if (p.fitted[1].robust.ratio > p.best_ratio + kMarginResolution) ++tempting;
    }
  // The loose weight did offer a larger margin somewhere, so the refusal was tested.
  CHECK(tempting > 0);
}

TEST_CASE("The fitted weights are one chain of orders fitted once and reused across natural frequencies and terms") {
  const model::LoopDescription loop = Eq1Loop(OwnActuator());
  stability::ConservatismOptions o;
  o.orders = {2, 4};
  o.margins.natural_frequencies_hz = {1.0, 4.0, 16.0};
  const auto r = stability::ComputeConservatism(loop, std::nullopt, "none", o);
  CHECK(r.fit_runs == 1);
  CHECK(r.weights_fitted == 4);  // the chain 1..4, of which orders 2 and 4 are compared
  REQUIRE(r.weights.choices.size() == 4);
  // fitted:N is the weight `rths margin --weight fitted:N` uses: the chain 1..N.
  for (int order : o.orders) {
    const auto alone = stability::ChooseLoopWeight(fmt::format("fitted:{}", order), loop);
    const auto& here = *r.weights.choices[order == 2 ? 2 : 3].fit;
    CHECK(here.order == order);
    CHECK(here.gain == alone.fit->gain);
    CHECK(here.poles_rad_s == alone.fit->poles_rad_s);
  }
  for (const auto& t : r.terms)
    for (const auto& p : t.points) {
      REQUIRE(p.fitted.size() == 2);
      CHECK(p.fitted[0].weight == "fitted:2");
      CHECK(p.fitted[1].weight == "fitted:4");
    }
}

TEST_CASE("The auto fit band is fitted once per distinct band, keeps the whole coverage and is compared with the uniform fit") {
  const model::LoopDescription loop = Eq1Loop(OwnActuator());
  stability::ConservatismOptions o;
  o.terms = {model::SpecimenTerm::kStiffness, model::SpecimenTerm::kMass};
  o.orders = {2};
  o.margins.natural_frequencies_hz = {2.0, 2.05, 9.0};  // the first two share their band
  o.fit_band = stability::FitBand::kAuto;
  const auto r = stability::ComputeConservatism(loop, std::nullopt, "none", o);
  INFO(r.FullReport());
  std::set<long> keys;
  for (const auto& t : r.terms)
    for (const auto& p : t.points) keys.insert(std::lround(std::log10(p.envelope.robust.critical_frequency_hz) / o.auto_band_step_decades));
  CHECK(r.auto_fits.size() == keys.size());
  CHECK(r.fit_runs == 1 + static_cast<int>(keys.size()));
  const auto& uniform = *r.weights.choices[2].fit;
  for (const auto& b : r.auto_fits) {
    REQUIRE(b.choices.size() == 1);
    CHECK(b.choices[0].fit->coverage_low_hz == uniform.coverage_low_hz);
    CHECK(b.choices[0].fit->coverage_high_hz == uniform.coverage_high_hz);
    CHECK(b.band_high_hz / b.band_low_hz < uniform.band_high_hz / uniform.band_low_hz);
  }
  int better = 0;
  for (const auto& t : r.terms)
    for (const auto& p : t.points) {
      INFO(model::to_string(t.term) << " fn = " << p.fn_hz << " Hz");
      REQUIRE(p.fitted_auto.size() == 1);
      const double fc = p.envelope.robust.critical_frequency_hz;
      CHECK(p.auto_band_low_hz < fc);
      CHECK(p.auto_band_high_hz > fc);
      const auto& a = p.fitted_auto[0];
      const auto& u = p.fitted[0];
      CHECK(p.auto_beats_uniform == (a.covers_box && a.robust.ratio > (u.covers_box ? u.robust.ratio : -1.0) + kMarginResolution));
      CHECK(p.best_ratio == LargestCovering(p));
      CHECK(p.best_ratio <= p.exact->ratio + kMarginResolution);
      better += p.auto_beats_uniform ? 1 : 0;
    }
  CHECK(better == r.points_auto_better);
}

TEST_CASE("Conservatism refuses bad orders, terms, auto band settings, an MDOF loop and a loop with nothing uncertain") {
  const model::LoopDescription loop = Eq1Loop(OwnActuator());
  stability::ConservatismOptions o;
  auto run = [&] { return stability::ComputeConservatism(loop, std::nullopt, "none", o); };
  o.orders = {0};
  CHECK_THROWS_WITH(run(), Catch::Contains("order 0"));
  o.orders = {5};
  CHECK_THROWS_WITH(run(), Catch::Contains("order 5"));
  o.orders = {2, 1};
  CHECK_THROWS_WITH(run(), Catch::Contains("increase"));
  o.orders = {1};
  o.terms = {};
  CHECK_THROWS_WITH(run(), Catch::Contains("terms"));
  o.terms = {model::SpecimenTerm::kMass, model::SpecimenTerm::kMass};
  CHECK_THROWS_WITH(run(), Catch::Contains("twice"));
  o.terms = {model::SpecimenTerm::kMass};
  o.auto_band_factor = 1.0;
  CHECK_THROWS_WITH(run(), Catch::Contains("auto_band_factor"));
  o.auto_band_factor = 2.0;
  o.fit.band_low_hz = 5.0;
  o.fit.band_high_hz = 5.0;
  CHECK_THROWS_AS(run(), std::invalid_argument);
  o.fit = {};
  o.margins.natural_frequencies_hz = {-1.0};
  CHECK_THROWS_WITH(run(), Catch::Contains("-1"));
  o.margins.natural_frequencies_hz = {1.0};
  model::LoopDescription certain = loop;
  certain.relative_uncertainty = 0.0;
  CHECK_THROWS_WITH(stability::ComputeConservatism(certain, std::nullopt, "none", o), Catch::Contains("nothing is uncertain"));
  CHECK(stability::ParseFitBand("auto") == stability::FitBand::kAuto);
  CHECK_THROWS_WITH(stability::ParseFitBand("narrow"), Catch::Contains("narrow"));
}

TEST_CASE("A servo loop's box envelope is one branch and bound with the named-parameter box's, within the Eq. 13 box's own algorithm's tolerance") {
  // Two independent certified upper bounds of the same true envelope, each within 1 % above it:
  // the loop's (stability::LoopBoxEnvelopeWeight, any polynomial family) and the Eq. 13 box's own
  // (uncertainty::BoxEnvelopeWeight), which must agree within that; and the same box written as
  // four named parameters goes through the loop's algorithm to the same numbers.
  const model::ServoModel servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  const auto on_loop = stability::MakeLoopWeight("box-envelope", Eq1Loop(servo));
  const auto on_named = stability::MakeLoopWeight("box-envelope", NamedParameterLoop(servo));
  const auto reference = uncertainty::BoxEnvelopeWeight(box);
  CHECK(on_loop.covers_box());
  for (int i = 0; i <= 40; ++i) {
    const double w = 6.283185307179586 * std::pow(10.0, -2.0 + 4.0 * i / 40.0);
    INFO("w = " << w);
    const double a = on_loop.Magnitude(w), b = reference.Magnitude(w);
    CHECK_THAT(on_named.Magnitude(w), Catch::WithinRel(a, 1e-9));
    CHECK(std::abs(a - b) <= 0.01 * std::max(a, b));
    // Both are upper bounds of the true envelope, so both lie above the 16 vertices'.
    CHECK(a >= uncertainty::VertexEnvelope(box, w).value * (1.0 - 1e-12));
  }
}

TEST_CASE("fitted:N on a loop is a chained fit named after its order that covers the box, and so the vertices") {
  const model::ServoModel servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  for (int n : {1, 4}) {
    const auto c = stability::ChooseLoopWeight("fitted:" + std::to_string(n), Eq1Loop(servo));
    REQUIRE(c.fit);
    CHECK(c.weight.name() == "fitted:" + std::to_string(n));
    REQUIRE(c.weight.rational().has_value());
    CHECK(c.weight.rational()->den().degree() == n);
    CHECK(c.weight.covers_box() == c.fit->certified);
    CHECK(c.fit->certified);
    CHECK(uncertainty::EvaluateWeight(c.weight, box, 0.1, 100.0, 1e-3, 1e4).max_coverage_ratio <= 1.0);
  }
}
