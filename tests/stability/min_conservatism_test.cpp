#include "stability/min_conservatism.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include <catch2/catch.hpp>

#include "uncertainty/weight_spec.hpp"

using namespace rths;

namespace {

/// The robust and parametric margins are found to ~1e-6 in the ratio (golden-section and
/// edge-refinement tolerances of margins.hpp); orderings are checked up to that resolution.
constexpr double kMarginResolution = 1e-6;

const std::vector<double> kNaturalFrequenciesHz{0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 20.0};

}  // namespace

TEST_CASE("Fitted weights are less conservative than Eq. 14 and never beat the exact margin, stiffness and mass") {
  for (const std::string preset : {"tang2018", "experimental"}) {
    const model::ParameterBox box(model::ServoModel::Preset(preset), 0.10);
    const auto fits = uncertainty::FitWeights(box, {1, 2, 3, 4});
    for (auto term : {model::SpecimenTerm::kStiffness, model::SpecimenTerm::kMass}) {
      stability::MinConservatismOptions o;
      o.natural_frequencies_hz = kNaturalFrequenciesHz;
      const auto s = stability::ComputeMinConservatismMargin(box.nominal(), term, box, fits, std::nullopt, o);
      INFO(preset << "\n" << s.FullReport());
      REQUIRE(s.points.size() == kNaturalFrequenciesHz.size());
      for (const auto& p : s.points) {
        INFO("fn = " << p.fn_hz << " Hz");
        // The paper's weight is a candidate where it covers the envelope: ties (e.g. all at 1) may pick it.
        REQUIRE(p.best_source != stability::BestWeightSource::kNone);
        // robust(paper) <= robust(best fitted) <= parametric_exact, and so for the order-2 fit.
        CHECK(p.paper.ratio <= p.best_ratio + kMarginResolution);
        CHECK(p.best_ratio <= p.parametric.ratio + kMarginResolution);
        const auto& order2 = p.fitted[1];
        REQUIRE(order2.order == 2);
        CHECK(p.paper.ratio <= order2.robust.ratio + kMarginResolution);
        CHECK(order2.robust.ratio <= p.parametric.ratio + kMarginResolution);
        for (const auto& m : p.fitted) {
          CHECK(m.certified);
          CHECK(m.robust.ratio <= p.parametric.ratio + kMarginResolution);
          CHECK(m.robust.weight == "fitted:" + std::to_string(m.order));
        }
        CHECK(p.best_conservatism <= p.paper_conservatism + kMarginResolution);
        // No covering weight beats the envelope itself, and the envelope does not beat the exact margin.
        CHECK(p.best_ratio <= p.envelope.ratio + kMarginResolution);
        CHECK(p.envelope.ratio <= p.parametric.ratio + kMarginResolution);
        CHECK(p.best_conservatism >= -kMarginResolution);
      }
    }
  }
}

TEST_CASE("No covering weight is less conservative than the vertex envelope itself") {
  // |W| >= r everywhere, so the robust margin with W cannot exceed the one with r as its weight.
  const model::ParameterBox box(model::ServoModel::Preset("tang2018"), 0.10);
  const auto fits = uncertainty::FitWeights(box, {2, 4});
  const auto envelope = uncertainty::VertexEnvelopeWeight(box);
  for (double fn : {1.0, 10.0}) {
    const model::RthsLoop loop({fn, 0.02}, model::SpecimenTerm::kStiffness, box.nominal());
    const double tight = stability::ComputeRobustMargin(loop, envelope).ratio;
    for (const auto& f : fits) CHECK(stability::ComputeRobustMargin(loop, f.weight()).ratio <= tight + kMarginResolution);
  }
}

TEST_CASE("Minimum-conservatism margin rejects bad options") {
  const model::ParameterBox box(model::ServoModel::Preset("tang2018"), 0.10);
  stability::MinConservatismOptions o;
  CHECK_THROWS_AS(stability::ComputeMinConservatismMargin(box.nominal(), model::SpecimenTerm::kStiffness, box, {}, std::nullopt, o),
                  std::invalid_argument);
  const auto fits = uncertainty::FitWeights(box, {1});
  o.natural_frequencies_hz = {-1.0};
  CHECK_THROWS_WITH(stability::ComputeMinConservatismMargin(box.nominal(), model::SpecimenTerm::kStiffness, box, fits, std::nullopt, o),
                    Catch::Contains("-1"));
  o.natural_frequencies_hz = {1.0};
  o.damping_ratio = 1.5;
  CHECK_THROWS_AS(stability::ComputeMinConservatismMargin(box.nominal(), model::SpecimenTerm::kStiffness, box, fits, std::nullopt, o),
                  std::invalid_argument);
}

namespace {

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

/// Conservatism is 1 - robust / parametric computed from the same two doubles: only rounding apart.
constexpr double kConservatismRounding = 1e-12;

double Conservatism(double robust, double parametric) { return 1.0 - robust / parametric; }

}  // namespace

TEST_CASE("On an actuator of its own the minimum-conservatism margin lies between the paper's and the envelope's robust margins") {
  const model::ServoModel servo = OwnActuator();
  const model::ParameterBox box(servo, 0.10);
  stability::Eq1ConservatismOptions o;
  o.margins.natural_frequencies_hz = {1.0, 3.0, 8.0, 15.0};
  const auto s = stability::ComputeEq1Conservatism(servo, box, std::nullopt, o);
  INFO(s.FullReport());
  REQUIRE(s.terms.size() == 3);
  int fitted_wins = 0;
  for (const auto& t : s.terms) {
    for (const auto& p : t.points) {
      INFO(model::to_string(t.term) << " fn = " << p.fn_hz << " Hz");
      REQUIRE(p.best_source != stability::BestWeightSource::kNone);
      CHECK(p.best_ratio <= p.parametric.ratio + kMarginResolution);
      CHECK(p.best_ratio >= p.paper.ratio - kMarginResolution);
      // No certified cover of the envelope beats the envelope itself as the weight.
      CHECK(p.best_ratio <= p.envelope.ratio + kMarginResolution);
      CHECK_THAT(p.paper_conservatism, Catch::WithinAbs(Conservatism(p.paper.ratio, p.parametric.ratio), kConservatismRounding));
      CHECK_THAT(p.envelope_conservatism,
                 Catch::WithinAbs(Conservatism(p.envelope.ratio, p.parametric.ratio), kConservatismRounding));
      CHECK_THAT(p.best_conservatism, Catch::WithinAbs(Conservatism(p.best_ratio, p.parametric.ratio), kConservatismRounding));
      // The minimum is the largest ratio among the certified weights, found here independently.
      double expected = t.paper_certified ? p.paper.ratio : -1.0;
      for (const auto& m : p.fitted) {
        CHECK_THAT(m.conservatism, Catch::WithinAbs(Conservatism(m.robust.ratio, p.parametric.ratio), kConservatismRounding));
        if (m.certified) expected = std::max(expected, m.robust.ratio);
      }
      CHECK(p.best_ratio == expected);
      // Where the paper's weight is certified, a fitted weight is chosen only when it gives more.
      if (p.best_source == stability::BestWeightSource::kFitted && t.paper_certified) CHECK(p.best_ratio > p.paper.ratio);
      if (p.best_ratio > p.paper.ratio + kMarginResolution) ++fitted_wins;
    }
  }
  // Fitted weights win back margin on this actuator somewhere (else the comparison shows nothing).
  CHECK(fitted_wins > 0);
}

TEST_CASE("An uncertified weight is never chosen for the minimum-conservatism margin, even when it gives more") {
  const model::ServoModel servo = OwnActuator();
  const model::ParameterBox box(servo, 0.10);
  auto fits = uncertainty::FitWeights(box, {1, 2});
  // An order-3 weight that is the order-2 fit at half the gain: it no longer covers the envelope
  // (checked here), so its robust margins are larger but unfounded.
  uncertainty::WeightFitSummary loose = fits[1];
  loose.order = 3;
  loose.transfer_function = fits[1].transfer_function * 0.5;
  loose.figures = uncertainty::EvaluateWeight(loose.weight(), box, loose.band_low_hz, loose.band_high_hz, loose.coverage_low_hz,
                                              loose.coverage_high_hz);
  REQUIRE(loose.figures.max_coverage_ratio > 1.0);
  loose.certified = false;
  fits.push_back(loose);
  stability::MinConservatismOptions o;
  o.natural_frequencies_hz = {1.0, 5.0, 12.0};
  int tempting = 0;
  for (auto term : model::AllSpecimenTerms()) {
    const auto s = stability::ComputeMinConservatismMargin(servo, term, box, fits, std::nullopt, o);
    INFO(s.FullReport());
    for (const auto& p : s.points) {
      REQUIRE(p.fitted.size() == 3);
      CHECK_FALSE(p.fitted[2].certified);
      CHECK(p.best_order != 3);
      if (p.fitted[2].robust.ratio > p.best_ratio + kMarginResolution) ++tempting;
    }
  }
  // The loose weight did offer a larger margin somewhere, so the refusal was tested.
  CHECK(tempting > 0);
}

TEST_CASE("Fitted weights are fitted once per actuator and reused across natural frequencies and terms") {
  const model::ServoModel servo = OwnActuator();
  const model::ParameterBox box(servo, 0.10);
  stability::Eq1ConservatismOptions o;
  o.orders = {1, 2, 3, 4};
  o.margins.natural_frequencies_hz = {1.0, 2.0, 4.0, 8.0, 16.0};
  const auto s = stability::ComputeEq1Conservatism(servo, box, std::nullopt, o);
  CHECK(s.fit_runs == 1);
  CHECK(s.weights_fitted == 4);
  REQUIRE(s.uniform_fits.size() == 4);
  for (const auto& t : s.terms) {
    REQUIRE(t.fits.size() == 4);
    for (std::size_t k = 0; k < 4; ++k) CHECK(t.fits[k].gain == s.uniform_fits[k].gain);  // the same fit, not a refit
  }
}

TEST_CASE("The auto fit band is fitted once per distinct band, keeps the whole coverage and is compared with the uniform fit") {
  const model::ServoModel servo = OwnActuator();
  const model::ParameterBox box(servo, 0.10);
  stability::Eq1ConservatismOptions o;
  o.terms = {model::SpecimenTerm::kStiffness, model::SpecimenTerm::kMass};
  o.orders = {2};
  o.margins.natural_frequencies_hz = {2.0, 2.05, 9.0};  // the first two share their band
  o.fit_band = stability::FitBand::kAuto;
  const auto s = stability::ComputeEq1Conservatism(servo, box, std::nullopt, o);
  INFO(s.FullReport());
  // The distinct bands, found from the points' own critical frequencies.
  std::set<long> keys;
  for (const auto& t : s.terms)
    for (const auto& p : t.points) keys.insert(std::lround(std::log10(p.envelope.critical_frequency_hz) / o.auto_band_step_decades));
  CHECK(s.auto_fits.size() == keys.size());
  CHECK(s.fit_runs == 1 + static_cast<int>(keys.size()));
  for (const auto& b : s.auto_fits) {
    REQUIRE(b.fits.size() == 1);
    CHECK(b.fits[0].coverage_low_hz == s.uniform_fits[0].coverage_low_hz);
    CHECK(b.fits[0].coverage_high_hz == s.uniform_fits[0].coverage_high_hz);
    CHECK(b.band_high_hz / b.band_low_hz < s.uniform_fits[0].band_high_hz / s.uniform_fits[0].band_low_hz);
  }
  int better = 0;
  for (const auto& t : s.terms)
    for (const auto& p : t.points) {
      INFO(model::to_string(t.term) << " fn = " << p.fn_hz << " Hz");
      REQUIRE(p.fitted_auto.size() == 1);
      const double fc = p.envelope.critical_frequency_hz;
      // The band is centred on f_c up to the rounding step.
      CHECK(p.auto_band_low_hz < fc);
      CHECK(p.auto_band_high_hz > fc);
      const auto& a = p.fitted_auto[0];
      const auto& u = p.fitted[0];
      CHECK(p.auto_beats_uniform == (a.certified && a.robust.ratio > u.robust.ratio + kMarginResolution));
      CHECK(p.best_ratio <= p.envelope.ratio + kMarginResolution);
      CHECK(p.best_ratio <= p.parametric.ratio + kMarginResolution);
      better += p.auto_beats_uniform ? 1 : 0;
    }
  CHECK(better == s.points_auto_better);
}

TEST_CASE("Conservatism options reject bad orders, terms and auto band settings") {
  const model::ParameterBox box(OwnActuator(), 0.10);
  stability::Eq1ConservatismOptions o;
  o.orders = {0};
  CHECK_THROWS_WITH(stability::ComputeEq1Conservatism(box.nominal(), box, std::nullopt, o), Catch::Contains("order 0"));
  o.orders = {5};
  CHECK_THROWS_WITH(stability::ComputeEq1Conservatism(box.nominal(), box, std::nullopt, o), Catch::Contains("order 5"));
  o.orders = {2, 1};
  CHECK_THROWS_WITH(stability::ComputeEq1Conservatism(box.nominal(), box, std::nullopt, o), Catch::Contains("increase"));
  o.orders = {1};
  o.terms = {};
  CHECK_THROWS_WITH(stability::ComputeEq1Conservatism(box.nominal(), box, std::nullopt, o), Catch::Contains("terms"));
  o.terms = {model::SpecimenTerm::kMass, model::SpecimenTerm::kMass};
  CHECK_THROWS_WITH(stability::ComputeEq1Conservatism(box.nominal(), box, std::nullopt, o), Catch::Contains("twice"));
  o.terms = {model::SpecimenTerm::kMass};
  o.auto_band_factor = 1.0;
  CHECK_THROWS_WITH(stability::ComputeEq1Conservatism(box.nominal(), box, std::nullopt, o), Catch::Contains("auto_band_factor"));
  o.auto_band_factor = 2.0;
  o.fit.band_low_hz = 5.0;
  o.fit.band_high_hz = 5.0;
  CHECK_THROWS_AS(stability::ComputeEq1Conservatism(box.nominal(), box, std::nullopt, o), std::invalid_argument);
  CHECK(stability::ParseFitBand("auto") == stability::FitBand::kAuto);
  CHECK_THROWS_WITH(stability::ParseFitBand("narrow"), Catch::Contains("narrow"));
}
