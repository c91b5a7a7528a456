#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "model/substructure_integrator.hpp"

using namespace rths;
using model::IntegrationScheme;
using model::SpecimenTerm;

namespace {

constexpr double kDt = 0.5e-3;

// Runs y = H(z) u as a difference equation (H proper), zero initial conditions.
std::vector<double> Filter(const lti::TransferFunction& h, const std::vector<double>& u) {
  const auto num = h.num().Descending(), den = h.den().Descending();
  const std::size_t n = den.size() - 1, lag = n - (num.size() - 1);  // relative degree
  std::vector<double> y(u.size(), 0.0);
  for (std::size_t k = 0; k < u.size(); ++k) {
    double acc = 0.0;
    // den[0] y_k + den[1] y_{k-1} + ... = num[0] u_{k-lag} + num[1] u_{k-lag-1} + ...
    for (std::size_t i = 0; i < num.size(); ++i)
      if (k >= lag + i) acc += num[i] * u[k - lag - i];
    for (std::size_t i = 1; i <= n; ++i)
      if (k >= i) acc -= den[i] * y[k - i];
    y[k] = acc / den[0];
  }
  return y;
}

std::vector<double> RandomInput(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> d(0.0, 1.0);
  std::vector<double> u(n);
  for (auto& x : u) x = d(gen);
  return u;
}

double MaxAbs(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

}  // namespace

TEST_CASE("The substructure integrators step exactly as their z-domain transfer functions") {
  const model::Structure structure{5.0, 0.02};
  const auto u = RandomInput(2000, 11);
  // Both sides evaluate the same recurrence in a different order: rounding only.
  constexpr double kRel = 1e-9;
  for (auto scheme : {IntegrationScheme::kCentralDifference, IntegrationScheme::kNewmarkAverageAcceleration})
    for (auto term : model::AllSpecimenTerms()) {
      const double ratio = 0.3;
      model::SubstructureIntegrator integrator(structure, term, ratio, scheme, kDt);
      // x_{k+1} = Step(ag_k, f_k) with u_k = -(ag_k + f_k): split u between the two inputs.
      std::vector<double> x(u.size(), 0.0);
      for (std::size_t k = 0; k + 1 < u.size(); ++k) x[k + 1] = integrator.Step(-0.25 * u[k], -0.75 * u[k]);
      const auto expected = Filter(integrator.TransferFunction(), u);
      INFO(model::to_string(scheme) << " " << model::to_string(term));
      const double scale = MaxAbs(expected);
      for (std::size_t k = 0; k < u.size(); ++k) REQUIRE_THAT(x[k], Catch::Matchers::WithinAbs(expected[k], kRel * scale));
    }
}

TEST_CASE("Newmark average acceleration is the Tustin image of the continuous substructure, one sample late") {
  const model::Structure structure{3.0, 0.02};
  model::SubstructureIntegrator integrator(structure, SpecimenTerm::kStiffness, 0.4, IntegrationScheme::kNewmarkAverageAcceleration, kDt);
  const auto c = model::NumericalSubstructureCoefficients(structure, SpecimenTerm::kStiffness, 0.4);
  const lti::TransferFunction continuous(lti::Polynomial{1.0}, lti::Polynomial{c.stiffness, c.damping, c.mass});
  const lti::TransferFunction delay(lti::Polynomial{1.0}, lti::Polynomial{0.0, 1.0}, kDt);
  const auto expected = continuous.TustinToDiscrete(kDt) * delay;
  constexpr double kRel = 1e-9;
  for (double f : {0.1, 3.0, 50.0, 700.0}) {
    const auto a = integrator.TransferFunction().FrequencyResponse(2 * M_PI * f);
    const auto b = expected.FrequencyResponse(2 * M_PI * f);
    CHECK(std::abs(a - b) < kRel * std::abs(b));
  }
}

TEST_CASE("Both integrators reproduce the structure's frequency and static response") {
  const model::Structure structure{2.0, 0.02};
  for (auto scheme : {IntegrationScheme::kCentralDifference, IntegrationScheme::kNewmarkAverageAcceleration}) {
    model::SubstructureIntegrator integrator(structure, SpecimenTerm::kStiffness, 0.0, scheme, kDt);
    const auto tf = integrator.TransferFunction();
    // Static: x = u / K.
    constexpr double kStaticRel = 1e-9;
    CHECK_THAT(tf.DcGain(), Catch::Matchers::WithinRel(1.0 / (structure.omega_n() * structure.omega_n()), kStaticRel));
    // Period error of both schemes is O((w dt)^2) ~ 4e-5 here.
    constexpr double kPeriodRel = 1e-3;
    double best = 0.0;
    for (const auto& p : tf.Poles())
      if (std::abs(p) > 0.5) best = std::max(best, std::abs(std::arg(p)));
    CHECK_THAT(best / kDt, Catch::Matchers::WithinRel(structure.omega_n() * std::sqrt(1.0 - 0.02 * 0.02), kPeriodRel));
    CHECK(tf.IsStable());
  }
}

TEST_CASE("The affine parts give the denominator at any ratio") {
  const model::Structure structure{7.0, 0.05};
  for (auto scheme : {IntegrationScheme::kCentralDifference, IntegrationScheme::kNewmarkAverageAcceleration})
    for (auto term : model::AllSpecimenTerms()) {
      lti::Polynomial z, q0, qp;
      model::SubstructureIntegrator::AffineParts(structure, term, scheme, kDt, &z, &q0, &qp);
      for (double p : {0.0, 0.37, 0.9}) {
        const auto tf = model::SubstructureIntegrator(structure, term, p, scheme, kDt).TransferFunction();
        const lti::Polynomial q = q0 - qp * p;
        constexpr double kRel = 1e-12;
        for (int k = 0; k <= tf.den().degree(); ++k)
          CHECK_THAT(q[k], Catch::Matchers::WithinAbs(tf.den()[k], kRel * tf.den().ascending().cwiseAbs().maxCoeff()));
        CHECK(z == tf.num());
      }
    }
}

TEST_CASE("The specimen force filter steps as its transfer function and differences the displacement") {
  const model::Structure structure{4.0, 0.02};
  const auto x = RandomInput(500, 5);
  constexpr double kRel = 1e-12;
  for (auto term : model::AllSpecimenTerms()) {
    model::SpecimenForceFilter filter(structure, term, 0.5, kDt);
    std::vector<double> f;
    for (double v : x) f.push_back(filter.Step(v));
    const auto expected = Filter(filter.TransferFunction(), x);
    for (std::size_t k = 0; k < x.size(); ++k) REQUIRE_THAT(f[k], Catch::Matchers::WithinAbs(expected[k], kRel * MaxAbs(expected)));
  }
  // A ramp x = t: the damping force is p c exactly, the mass force 0 after two samples.
  model::SpecimenForceFilter damping(structure, SpecimenTerm::kDamping, 1.0, kDt), mass(structure, SpecimenTerm::kMass, 1.0, kDt);
  double fd = 0.0, fm = 0.0;
  for (int k = 0; k < 10; ++k) {
    fd = damping.Step(k * kDt);
    fm = mass.Step(k * kDt);
  }
  constexpr double kRampRel = 1e-9;
  CHECK_THAT(fd, Catch::Matchers::WithinRel(2.0 * 0.02 * structure.omega_n(), kRampRel));
  CHECK_THAT(fm, Catch::Matchers::WithinAbs(0.0, 1e-6));
}

TEST_CASE("Substructure integrator input checks and scheme names") {
  const model::Structure structure{1.0, 0.02};
  CHECK_THROWS_AS(model::SubstructureIntegrator(structure, SpecimenTerm::kMass, 1.0, IntegrationScheme::kCentralDifference, kDt),
                  std::invalid_argument);
  CHECK_THROWS_AS(model::SubstructureIntegrator(structure, SpecimenTerm::kStiffness, -0.1, IntegrationScheme::kCentralDifference, kDt),
                  std::invalid_argument);
  CHECK_THROWS_AS(model::SubstructureIntegrator(structure, SpecimenTerm::kStiffness, 0.1, IntegrationScheme::kCentralDifference, 0.0),
                  std::invalid_argument);
  CHECK_THROWS_AS(model::SpecimenForceFilter(structure, SpecimenTerm::kStiffness, 0.1, -1.0), std::invalid_argument);
  CHECK(model::ParseIntegrationScheme("newmark_average") == IntegrationScheme::kNewmarkAverageAcceleration);
  CHECK(model::to_string(IntegrationScheme::kCentralDifference) == "central_difference");
  CHECK_THROWS_AS(model::ParseIntegrationScheme("rk4"), std::invalid_argument);
}
