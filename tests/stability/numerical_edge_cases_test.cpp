// Numerical edge cases of the margin engine: scaling, the stability boundary, the
// ends of the allowed ranges of natural frequency and damping ratio.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "lti/stability_tests.hpp"
#include "stability/margins.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;

namespace {
// Scaling s by k maps the problem onto itself; the margins agree to rounding of the scaled
// coefficients (a few ulps, amplified by the root finding's conditioning).
constexpr double kScalingAbs = 1e-8;

model::ServoModel ScaledTang(double a0) {
  const auto base = model::ServoModel::Preset("tang2018");
  const double k = std::pow(a0 / base.a0(), 0.25);
  return model::ServoModel(base.a3() * k, base.a2() * k * k, base.a1() * k * k * k, a0);
}
}  // namespace

TEST_CASE("Margins are invariant when actuator and structure are scaled together, for a0 from 1e3 to 1e14") {
  const auto base = model::ServoModel::Preset("tang2018");
  for (auto term : model::AllSpecimenTerms()) {
    const model::RthsLoop ref_loop({5.0, 0.02}, term, base);
    const model::ParameterBox ref_box(base, 0.10);
    const double nominal = stability::ComputeNominalMargin(ref_loop.Affine()).ratio;
    const double robust = stability::ComputeRobustMargin(ref_loop, uncertainty::MakeWeight("envelope", ref_box)).ratio;
    const double exact = stability::ComputeParametricMargin(ref_loop, ref_box).ratio;
    for (double a0 : {1e3, 1e6, 1e12, 1e14}) {
      const auto servo = ScaledTang(a0);
      const double k = std::pow(a0 / base.a0(), 0.25);
      const model::RthsLoop loop({5.0 * k, 0.02}, term, servo);
      const model::ParameterBox box(servo, 0.10);
      INFO(model::to_string(term) << " a0 " << a0);
      CHECK_THAT(stability::ComputeNominalMargin(loop.Affine()).ratio, Catch::Matchers::WithinAbs(nominal, kScalingAbs));
      CHECK_THAT(stability::ComputeRobustMargin(loop, uncertainty::MakeWeight("envelope", box)).ratio,
                 Catch::Matchers::WithinAbs(robust, kScalingAbs));
      CHECK_THAT(stability::ComputeParametricMargin(loop, box).ratio, Catch::Matchers::WithinAbs(exact, kScalingAbs));
    }
  }
}

TEST_CASE("Just past the nominal margin the loop is never called stable") {
  for (const char* preset : {"tang2018", "experimental"}) {
    for (auto term : {model::SpecimenTerm::kStiffness, model::SpecimenTerm::kMass}) {
      for (double fn : {0.8, 3.0, 9.0, 20.0}) {
        const model::RthsLoop loop({fn, 0.02}, term, model::ServoModel::Preset(preset));
        const auto m = stability::ComputeNominalMargin(loop.Affine());
        REQUIRE(m.limited);
        INFO(preset << " " << model::to_string(term) << " fn " << fn << " margin " << m.ratio);
        for (double eps : {1e-9, 1e-7, 1e-5}) CHECK_FALSE(loop.IsClosedLoopStable(m.ratio * (1.0 + eps)));
        CHECK(loop.IsClosedLoopStable(m.ratio * (1.0 - 1e-5)));
      }
    }
  }
}

TEST_CASE("Polynomials within 1e-9 of the boundary: Routh never says stable for a right-half-plane root") {
  std::mt19937_64 gen(99);
  std::uniform_real_distribution<double> u(0.1, 10.0);
  int false_stable = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const double scale = std::pow(10.0, std::uniform_real_distribution<double>(-3.0, 4.0)(gen));
    const double w = u(gen) * scale;
    const double eps = std::pow(10.0, std::uniform_real_distribution<double>(-12.0, -9.0)(gen));
    std::vector<std::complex<double>> roots{{eps * w, w}, {eps * w, -w}};  // slightly unstable pair
    for (int i = 0; i < 2; ++i) {
      const std::complex<double> r(-u(gen) * scale, u(gen) * scale);
      roots.push_back(r);
      roots.push_back(std::conj(r));
    }
    false_stable += rths::lti::IsHurwitz(rths::lti::Polynomial::FromRoots(roots));
  }
  CHECK(false_stable == 0);
}

TEST_CASE("The ends of the allowed ranges give finite, ordered margins") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  const auto paper = uncertainty::MakeWeight("paper", box);
  for (double xi : {1e-4, 0.5, 0.99}) {
    for (double fn : {1e-3, 1.0, 1000.0}) {
      const model::RthsLoop loop({fn, xi}, model::SpecimenTerm::kStiffness, servo);
      const double n = stability::ComputeNominalMargin(loop.Affine()).ratio;
      const double r = stability::ComputeRobustMargin(loop, paper).ratio;
      const double x = stability::ComputeParametricMargin(loop, box).ratio;
      INFO("xi " << xi << " fn " << fn << ": " << r << " <= " << x << " <= " << n);
      CHECK(std::isfinite(r));
      CHECK(r <= x + 1e-9);
      CHECK(x <= n + 1e-9);
      CHECK(r >= 0.0);
      CHECK(n <= 1.0);
    }
  }
}
