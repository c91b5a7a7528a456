#include "stability/min_conservatism.hpp"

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
        REQUIRE(p.best_order >= 1);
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
