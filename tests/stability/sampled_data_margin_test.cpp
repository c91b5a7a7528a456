#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <optional>
#include <stdexcept>
#include <vector>

#include "lti/stability_tests.hpp"
#include "stability/margins.hpp"
#include "support/eq1_sampled_data.hpp"
#include "uncertainty/weight.hpp"

using namespace rths;
using model::IntegrationScheme;
using model::SpecimenTerm;

namespace {

constexpr double kDt = 0.5e-3;

// IC of Eq. 18 and PLC of Eq. 20, typed in (the compensation module sits above this one).
lti::TransferFunction Ic() { return lti::TransferFunction(lti::Polynomial{-24.0, 25.0}, lti::Polynomial{0.0, 1.0}, kDt); }
lti::TransferFunction Plc() {
  return lti::TransferFunction(lti::Polynomial{1.0, -142.0, 147.0}, lti::Polynomial{1.0, 2.0, 3.0}, kDt);
}

// y = H(z) u online, for a proper H: H = sum b_i z^-i / sum a_i z^-i.
class OnlineFilter {
 public:
  explicit OnlineFilter(const lti::TransferFunction& h) {
    const int n = h.den().degree();
    for (int i = 0; i <= n; ++i) {
      a_.push_back(h.den()[n - i]);
      b_.push_back(h.num()[n - i]);
    }
    u_.assign(a_.size(), 0.0);
    y_.assign(a_.size(), 0.0);
  }
  double Step(double u) {
    for (std::size_t i = u_.size() - 1; i > 0; --i) {
      u_[i] = u_[i - 1];
      y_[i] = y_[i - 1];
    }
    u_[0] = u;
    double acc = 0.0;
    for (std::size_t i = 0; i < b_.size(); ++i) acc += b_[i] * u_[i];
    for (std::size_t i = 1; i < a_.size(); ++i) acc -= a_[i] * y_[i];
    y_[0] = acc / a_[0];
    return y_[0];
  }

 private:
  std::vector<double> a_, b_, u_, y_;
};

// The sampled-data loop in the time domain, with the classes a virtual RTHS uses for the
// substructure and the specimen force: the growth of the response between two windows.
double LoopGrowth(const model::Structure& st, SpecimenTerm term, const model::ServoModel& servo,
                  const std::optional<lti::TransferFunction>& c, double ratio, IntegrationScheme scheme) {
  model::SubstructureIntegrator integrator(st, term, ratio, scheme, kDt);
  model::SpecimenForceFilter force(st, term, ratio, kDt);
  OnlineFilter comp(c ? *c : lti::TransferFunction(lti::Polynomial{1.0}, lti::Polynomial{1.0}, kDt));
  const lti::TransferFunction shift(lti::Polynomial{0.0, 1.0}, lti::Polynomial{1.0}, kDt);
  OnlineFilter actuator(stability::ZeroOrderHoldDiscretization(servo, kDt) * shift);  // command for k+1 held from k
  const int n = 40000;
  double xm = 0.0, early = 0.0, late = 0.0;
  for (int k = 0; k < n; ++k) {
    const double f = force.Step(xm);
    const double x_next = integrator.Step(k == 0 ? 1.0 : 0.0, f);
    xm = actuator.Step(comp.Step(x_next));
    if (k >= n / 10 && k < n / 5) early = std::max(early, std::abs(xm));
    if (k >= n - n / 10) late = std::max(late, std::abs(xm));
  }
  return late / early;
}

// Forward RK4 of the continuous servo model (scaled time) for a unit step: an independent
// reference for the ZOH discretisation.
std::vector<double> ContinuousStepResponse(const model::ServoModel& servo, int samples) {
  const double k = servo.FrequencyScale();
  const auto& a = servo.coefficients();
  const double c[4] = {a[3] / std::pow(k, 4), a[2] / std::pow(k, 3), a[1] / std::pow(k, 2), a[0] / k};  // a0..a3 scaled
  auto deriv = [&](const std::array<double, 4>& x) {
    return std::array<double, 4>{x[1], x[2], x[3], c[0] * (1.0 - x[0]) - c[1] * x[1] - c[2] * x[2] - c[3] * x[3]};
  };
  std::array<double, 4> x{0, 0, 0, 0};
  const int sub = 200;
  const double h = k * kDt / sub;
  std::vector<double> y{0.0};
  for (int s = 0; s < samples; ++s) {
    for (int i = 0; i < sub; ++i) {
      const auto k1 = deriv(x);
      std::array<double, 4> t;
      for (int j = 0; j < 4; ++j) t[j] = x[j] + 0.5 * h * k1[j];
      const auto k2 = deriv(t);
      for (int j = 0; j < 4; ++j) t[j] = x[j] + 0.5 * h * k2[j];
      const auto k3 = deriv(t);
      for (int j = 0; j < 4; ++j) t[j] = x[j] + h * k3[j];
      const auto k4 = deriv(t);
      for (int j = 0; j < 4; ++j) x[j] += h / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
    }
    y.push_back(x[0]);
  }
  return y;
}

}  // namespace

TEST_CASE("ZOH discretisation of Eq. 12 matches the continuous step response at the samples") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const auto g = stability::ZeroOrderHoldDiscretization(servo, kDt);
  const int n = 200;
  const auto reference = ContinuousStepResponse(servo, n);
  OnlineFilter zoh(g);
  // A ZOH equivalent is exact for piecewise-constant inputs; RK4 with 200 substeps is good to ~1e-10.
  constexpr double kStepAbs = 1e-8;
  // y_k = G(z) u_k with u = 1 from k = 0: y_0 = 0 (strictly proper), y_k the response at k T.
  for (int k = 0; k <= n; ++k) REQUIRE_THAT(zoh.Step(1.0), Catch::Matchers::WithinAbs(reference[k], kStepAbs));
  constexpr double kDcRel = 1e-9;
  CHECK_THAT(g.DcGain(), Catch::Matchers::WithinRel(1.0, kDcRel));
  CHECK(g.IsStable());
  CHECK_THROWS_AS(stability::ZeroOrderHoldDiscretization(servo, 0.0), std::invalid_argument);
}

TEST_CASE("The sampled-data margin is the exact Schur boundary") {
  const auto servo = model::ServoModel::Preset("tang2018");
  struct Case {
    double fn;
    SpecimenTerm term;
    std::optional<lti::TransferFunction> c;
    IntegrationScheme scheme;
  };
  const std::vector<Case> cases{{1.0, SpecimenTerm::kStiffness, std::nullopt, IntegrationScheme::kCentralDifference},
                                {5.0, SpecimenTerm::kStiffness, std::nullopt, IntegrationScheme::kNewmarkAverageAcceleration},
                                {10.0, SpecimenTerm::kStiffness, Ic(), IntegrationScheme::kCentralDifference},
                                {15.0, SpecimenTerm::kStiffness, Plc(), IntegrationScheme::kNewmarkAverageAcceleration},
                                {20.0, SpecimenTerm::kMass, std::nullopt, IntegrationScheme::kCentralDifference},
                                {20.0, SpecimenTerm::kMass, Ic(), IntegrationScheme::kCentralDifference}};
  for (const auto& c : cases) {
    stability::SampledDataOptions o;
    o.scheme = c.scheme;
    const model::Structure st{c.fn, 0.02};
    const auto loop = stability::BuildSampledDataLoop(st, c.term, servo, c.c, o);
    const auto m = stability::ComputeSampledDataMargin(loop);
    INFO("fn " << c.fn << " " << model::to_string(c.term) << " ratio " << m.ratio << " crossing " << m.crossing_frequency_hz);
    CHECK(m.status == stability::MarginStatus::kOk);
    CHECK(m.scheme == model::to_string(c.scheme));
    REQUIRE(lti::IsSchur(loop.Characteristic(0.0)));
    // Bisection on the Schur test alone, as an independent reference.
    double lo = 0.0, hi = 1.0;
    if (lti::IsSchur(loop.Characteristic(1.0))) {
      lo = 1.0;
    } else {
      for (int it = 0; it < 50; ++it) {
        const double mid = 0.5 * (lo + hi);
        (lti::IsSchur(loop.Characteristic(mid)) ? lo : hi) = mid;
      }
    }
    // Assuming a single crossing below it, the bisection brackets the first loss of stability.
    constexpr double kRatioRel = 1e-6;
    CHECK_THAT(m.ratio, Catch::Matchers::WithinRel(lo, kRatioRel));
    if (m.limited) {
      // At the margin a closed-loop root lies on the unit circle at the crossing frequency.
      double best = 1e9, angle = 0.0;
      for (const auto& r : loop.Characteristic(m.ratio).Roots())
        if (std::abs(std::abs(r) - 1.0) < best) {
          best = std::abs(std::abs(r) - 1.0);
          angle = std::abs(std::arg(r));
        }
      constexpr double kOnCircle = 1e-6;  // root accuracy of a degree ~12 polynomial
      CHECK(best < kOnCircle);
      constexpr double kFrequencyRel = 1e-4;
      CHECK_THAT(angle / (2.0 * M_PI * kDt), Catch::Matchers::WithinRel(m.crossing_frequency_hz, kFrequencyRel));
    }
  }
}

TEST_CASE("The sampled-data margin tends to the continuous one as the sample rate grows") {
  const auto servo = model::ServoModel::Preset("tang2018");
  for (double fn : {1.0, 8.0}) {
    const model::Structure st{fn, 0.02};
    const auto continuous = stability::ComputeNominalMargin(model::RthsLoop(st, SpecimenTerm::kStiffness, servo).Affine());
    double previous_error = 1.0;
    for (double rate : {2000.0, 8000.0, 32000.0}) {
      stability::SampledDataOptions o;
      o.sample_rate_hz = rate;
      const auto m = stability::ComputeSampledDataMargin(st, SpecimenTerm::kStiffness, servo, std::nullopt, o);
      const double error = std::abs(m.ratio - continuous.ratio) / continuous.ratio;
      INFO("fn " << fn << " rate " << rate << ": sampled " << m.ratio << " continuous " << continuous.ratio);
      CHECK(error < previous_error);
      previous_error = error;
    }
    constexpr double kAt32kHz = 0.005;  // the sampling effects are O(T): 16x smaller than at 2 kHz
    CHECK(previous_error < kAt32kHz);
  }
}

TEST_CASE("The time-stepped loop decays below the sampled-data margin and grows above it") {
  const auto servo = model::ServoModel::Preset("tang2018");
  struct Case {
    double fn;
    SpecimenTerm term;
    std::optional<lti::TransferFunction> c;
  };
  for (const auto& c : {Case{5.0, SpecimenTerm::kStiffness, std::nullopt}, Case{10.0, SpecimenTerm::kStiffness, Ic()},
                        Case{12.0, SpecimenTerm::kStiffness, Plc()}}) {
    for (auto scheme : {IntegrationScheme::kCentralDifference, IntegrationScheme::kNewmarkAverageAcceleration}) {
      stability::SampledDataOptions o;
      o.scheme = scheme;
      const model::Structure st{c.fn, 0.02};
      const auto m = stability::ComputeSampledDataMargin(st, c.term, servo, c.c, o);
      REQUIRE(m.limited);
      INFO("fn " << c.fn << " " << model::to_string(scheme) << " margin " << m.ratio);
      CHECK(LoopGrowth(st, c.term, servo, c.c, 0.8 * m.ratio, scheme) < 1.0);
      CHECK(LoopGrowth(st, c.term, servo, c.c, 1.2 * m.ratio, scheme) > 1.0);
    }
  }
}

TEST_CASE("Sampled-data input checks") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const model::Structure st{1.0, 0.02};
  stability::SampledDataOptions o;
  o.sample_rate_hz = -5.0;
  CHECK_THROWS_AS(stability::ComputeSampledDataMargin(st, SpecimenTerm::kStiffness, servo, std::nullopt, o), std::invalid_argument);
  // A compensator at another sample rate, or a continuous one, is refused.
  const lti::TransferFunction other(lti::Polynomial{-24.0, 25.0}, lti::Polynomial{0.0, 1.0}, 1e-3);
  CHECK_THROWS_AS(stability::ComputeSampledDataMargin(st, SpecimenTerm::kStiffness, servo, other), std::invalid_argument);
  CHECK_THROWS_AS(stability::ComputeSampledDataMargin(st, SpecimenTerm::kStiffness, servo, Ic().TustinToContinuous()),
                  std::invalid_argument);
  CHECK(stability::RelativeDisagreement(1.06, 1.0) > stability::kSampledDataDisagreementFlag);
  CHECK(stability::RelativeDisagreement(0.97, 1.0) < stability::kSampledDataDisagreementFlag);
}

TEST_CASE("The sampled-data comparison of a margin curve is the z-domain margin at each of its points") {
  const auto servo = rths::model::ServoModel::Preset("experimental");
  const rths::model::ParameterBox box(servo, 0.10);
  rths::stability::Eq1MarginCurveOptions o;
  o.natural_frequencies_hz = {1.0, 5.0, 12.0};
  o.compute_parametric = false;
  const auto curve = rths::stability::ComputeEq1MarginCurve(servo, rths::model::SpecimenTerm::kStiffness, box,
                                                            rths::uncertainty::PaperWeight(servo), std::nullopt, "none", o);
  const auto comparison = rths::stability::CompareWithSampledData(curve, servo, std::nullopt);
  REQUIRE(comparison.rows.size() == 3);
  for (std::size_t i = 0; i < 3; ++i) {
    const double fn = o.natural_frequencies_hz[i];
    const auto direct = rths::stability::ComputeSampledDataMargin({fn, 0.02}, rths::model::SpecimenTerm::kStiffness, servo, std::nullopt);
    CHECK(comparison.rows[i].sampled.ratio == direct.ratio);
    CHECK(comparison.rows[i].tustin == curve.points[i].nominal.ratio);
    const double diff = std::abs(direct.ratio - curve.points[i].nominal.ratio) / curve.points[i].nominal.ratio;
    constexpr double kRounding = 1e-15;  // the same formula evaluated twice
    CHECK_THAT(comparison.rows[i].relative_difference, Catch::WithinAbs(diff, kRounding));
    CHECK(comparison.rows[i].disagrees == (diff > 0.05));
  }
  CHECK_THAT(comparison.FullReport(), Catch::Contains("sampled_data"));
}
