#include "stability/batch_stability.hpp"

#include <cmath>
#include <complex>
#include <random>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include "lti/stability_tests.hpp"
#include "stability/margins.hpp"

namespace {

using rths::lti::Polynomial;
using rths::model::ParameterBox;
using rths::model::RthsLoop;
using rths::model::ServoModel;
using rths::model::SpecimenTerm;
using rths::model::Structure;
using rths::stability::BatchCharacteristic;
using rths::stability::RouthHurwitzStable;

// The batch polynomial and the loop's AffineLoop polynomial are the same sums formed in a
// different order from coefficients of order one: they agree to a few ulps of the largest
// coefficient (degree <= 8, so at most ~30 rounding steps of 1.1e-16 each).
constexpr double kPolynomialAbsTolerance = 1e-13;

// Random polynomials of the agreement test: root magnitudes in [0.3, 3] (the kernel's inputs are
// scaled to order one), so coefficient rounding moves roots by about 1e-15 relative. "Clear"
// polynomials have a spectral abscissa at least kClearRelativeDistance x |root| from the axis,
// far above both that rounding and the eigen-solver's backward error (~1e-13 here), so the two
// methods must agree. "Near" polynomials have one root pair within [1e-11, 1e-9] x |root| of the axis.
constexpr double kClearRelativeDistance = 1e-6;
constexpr double kNearMinRelativeDistance = 1e-11;
constexpr double kNearMaxRelativeDistance = 1e-9;

bool EigenStable(const Polynomial& p) { return rths::lti::SpectralAbscissa(p) < 0.0; }

bool KernelStable(const Polynomial& p) { return RouthHurwitzStable(p.ascending().data(), p.degree()); }

struct RandomPolynomial {
  Polynomial p;
  bool stable_by_construction = false;
  bool near_boundary = false;
};

// Roots: conjugate pairs and real roots with magnitudes in [0.3, 3]. One of them (a pair, or a
// real root for odd degree when chosen) sets the abscissa: left or right of the axis by a
// distance chosen clear or near; all other roots are clearly stable or not, as drawn.
RandomPolynomial MakeRandomPolynomial(std::mt19937_64& rng, bool near) {
  std::uniform_int_distribution<int> degree_dist(1, 12);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int degree = unit(rng) < 0.5 ? 6 : degree_dist(rng);  // half of them of the loop's degree 6
  const bool critical_stable = unit(rng) < 0.5;
  std::vector<std::complex<double>> roots;
  auto magnitude = [&] { return 0.3 * std::pow(10.0, unit(rng)); };
  // The critical root(s).
  const double distance = near ? kNearMinRelativeDistance * std::pow(kNearMaxRelativeDistance / kNearMinRelativeDistance, unit(rng))
                               : kClearRelativeDistance * std::pow(1e6, unit(rng));  // 1e-6 .. 1
  const double r = magnitude();
  const double re = (critical_stable ? -1.0 : 1.0) * std::min(distance, 1.0) * r;
  if (degree >= 2 && unit(rng) < 0.8) {
    const double im = std::sqrt(std::max(r * r - re * re, 0.0)) + 1e-3;
    roots.push_back({re, im});
    roots.push_back({re, -im});
  } else {
    roots.push_back({re, 0.0});
  }
  // The others: stable, at least as far from the axis as the critical root.
  while (static_cast<int>(roots.size()) < degree) {
    const double m = magnitude();
    const double angle_from_axis = std::min(std::abs(re) / r, 1.0) + unit(rng) * (1.0 - std::min(std::abs(re) / r, 1.0));
    const double rr = -m * std::max(angle_from_axis, std::abs(re) / r);
    if (static_cast<int>(roots.size()) + 2 <= degree && unit(rng) < 0.7) {
      const double ii = std::sqrt(std::max(m * m - rr * rr, 0.0));
      roots.push_back({rr, ii});
      roots.push_back({rr, -ii});
    } else {
      roots.push_back({-m, 0.0});
    }
  }
  RandomPolynomial out;
  out.p = Polynomial::FromRoots(roots) * (0.5 + unit(rng));  // positive scaling changes nothing
  out.stable_by_construction = critical_stable;
  out.near_boundary = near;
  return out;
}

RthsLoop StiffnessLoop(double fn_hz) { return RthsLoop(Structure{fn_hz, 0.02}, SpecimenTerm::kStiffness, ServoModel::Preset("tang2018")); }

}  // namespace

TEST_CASE("Batch kernel agrees with eigenvalue-based stability on 100,000 random polynomials") {
  std::mt19937_64 rng(20260513);
  int clear = 0, near = 0, near_agree = 0;
  for (int i = 0; i < 100000; ++i) {
    const bool is_near = i % 3 == 0;  // a third within 1e-9 of the boundary
    const RandomPolynomial rp = MakeRandomPolynomial(rng, is_near);
    const bool kernel = KernelStable(rp.p);
    if (!is_near) {
      ++clear;
      const bool eigen = EigenStable(rp.p);
      REQUIRE(eigen == rp.stable_by_construction);
      REQUIRE(kernel == eigen);
    } else {
      ++near;
      // Never a false "stable": a stable verdict must be right by construction and by eigenvalues.
      if (kernel) {
        REQUIRE(rp.stable_by_construction);
        REQUIRE(EigenStable(rp.p));
      }
      if (kernel == rp.stable_by_construction) ++near_agree;
    }
  }
  CHECK(clear + near == 100000);
  // Pairs 1e-11..1e-9 from the axis are above the 1e-12 pivot threshold, so nearly all are
  // resolved correctly (33,298 of 33,334 with this seed); the rest are answered "unstable".
  CHECK(near_agree > near * 99 / 100);
}

TEST_CASE("Batch kernel answers unstable for roots exactly on the imaginary axis") {
  // (s^2 + 1)(s + 1)^4 and s (s + 1)^5 have roots on the axis: not stable.
  const Polynomial on_axis = Polynomial{1.0, 0.0, 1.0} * Polynomial::FromRoots({-1.0, -1.0, -1.0, -1.0});
  const Polynomial at_zero = Polynomial{0.0, 1.0} * Polynomial::FromRoots({-1.0, -1.0, -1.0, -1.0, -1.0});
  CHECK_FALSE(KernelStable(on_axis));
  CHECK_FALSE(KernelStable(at_zero));
  CHECK(KernelStable(Polynomial::FromRoots({-1.0, -1.0, -1.0, -1.0, -1.0, -1.0})));
  CHECK_FALSE(KernelStable(Polynomial::FromRoots({-1.0, -1.0, -1.0, -1.0, -1.0, 1.0})));
}

TEST_CASE("Batch kernel agrees with the lti Hurwitz test on random polynomials of every degree") {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int degree = 1; degree <= rths::stability::kMaxBatchDegree; ++degree) {
    for (int i = 0; i < 300; ++i) {
      std::vector<double> c(static_cast<std::size_t>(degree) + 1);
      for (auto& v : c) v = std::abs(normal(rng)) + 0.05;  // positive: the Routh array decides
      const Polynomial p = Polynomial::FromAscending(c);
      INFO("degree " << degree);
      CHECK(KernelStable(p) == rths::lti::IsHurwitz(p));
    }
  }
}

TEST_CASE("Routh test rejects degrees outside the kernel's range") {
  const double c[2] = {1.0, 1.0};
  CHECK_THROWS_AS(RouthHurwitzStable(c, 0), std::invalid_argument);
  CHECK_THROWS_AS(RouthHurwitzStable(c, rths::stability::kMaxBatchDegree + 1), std::invalid_argument);
}

TEST_CASE("Batch characteristic polynomial is the loop's characteristic polynomial for any servo sample") {
  const ParameterBox box(ServoModel::Preset("tang2018"), 0.10);
  std::mt19937_64 rng(11);
  const auto samples = box.UniformSamples(50, rng);
  for (const SpecimenTerm term : rths::model::AllSpecimenTerms()) {
    const RthsLoop loop(Structure{7.0, 0.02}, term, box.nominal());
    const double ratio = 0.3;
    const BatchCharacteristic kernel(loop, ratio);
    CHECK(kernel.degree() == 6);
    for (const auto& servo : samples) {
      std::array<double, 4> m{};
      for (int k = 0; k < 4; ++k) m[k] = servo.coefficients()[k] / box.nominal().coefficients()[k];
      const Polynomial ours = kernel.ScaledPolynomial(m);
      Polynomial reference = loop.WithServo(servo).Affine().Characteristic(ratio).ScaledVariable(kernel.frequency_scale());
      reference = reference * (ours.leading() / reference.leading());
      REQUIRE(ours.degree() == reference.degree());
      for (int j = 0; j <= ours.degree(); ++j) CHECK_THAT(ours[j], Catch::Matchers::WithinAbs(reference[j], kPolynomialAbsTolerance));
      CHECK(kernel.IsStable(m) == loop.WithServo(servo).IsClosedLoopStable(ratio));
    }
  }
}

TEST_CASE("Batch kernel handles a loop with a continuous compensator at the Tustin polynomial's degree") {
  // A first-order lead, 30 Hz zero and 300 Hz pole, unit DC gain: the polynomial has degree 7.
  const double wz = 2.0 * M_PI * 30.0, wp = 2.0 * M_PI * 300.0;
  const rths::lti::TransferFunction lead(Polynomial{1.0, 1.0 / wz}, Polynomial{1.0, 1.0 / wp});
  const ParameterBox box(ServoModel::Preset("tang2018"), 0.10);
  const RthsLoop loop(Structure{10.0, 0.02}, SpecimenTerm::kStiffness, box.nominal(), lead);
  const double ratio = rths::stability::ComputeNominalMargin(loop.Affine()).ratio;
  const BatchCharacteristic kernel(loop, ratio * 0.9);
  CHECK(kernel.degree() == 7);
  std::mt19937_64 rng(3);
  for (const auto& servo : box.UniformSamples(200, rng)) {
    std::array<double, 4> m{};
    for (int k = 0; k < 4; ++k) m[k] = servo.coefficients()[k] / box.nominal().coefficients()[k];
    CHECK(kernel.IsStable(m) == loop.WithServo(servo).IsClosedLoopStable(ratio * 0.9));
  }
}

TEST_CASE("Batch count equals the per-sample verdicts and the eigenvalues of the closed loops") {
  const RthsLoop loop = StiffnessLoop(10.0);
  const double ratio = rths::stability::ComputeNominalMargin(loop.Affine()).ratio;  // about half unstable
  const BatchCharacteristic kernel(loop, ratio);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.9, 1.1);
  const std::size_t n = 3000;
  std::vector<double> m[4];
  for (auto& v : m) v.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    for (auto& v : m) v[i] = u(rng);
  std::vector<std::uint8_t> stable(n);
  const std::size_t unstable = kernel.CountUnstable(m[0].data(), m[1].data(), m[2].data(), m[3].data(), n, stable.data());
  std::size_t counted = 0, decided = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::array<double, 4> mi{m[0][i], m[1][i], m[2][i], m[3][i]};
    REQUIRE((stable[i] != 0) == kernel.IsStable(mi));
    counted += stable[i] ? 0 : 1;
    // The spectral abscissa in rad/s; samples within 1e-6 rad/s of the axis are left out (none expected).
    const double abscissa = kernel.SpectralAbscissa(mi);
    if (std::abs(abscissa) > 1e-6) {
      ++decided;
      REQUIRE((stable[i] != 0) == (abscissa < 0.0));
    }
  }
  CHECK(counted == unstable);
  CHECK(decided > n - 5);
  CHECK(unstable > n / 4);
  CHECK(unstable < 3 * n / 4);
}

TEST_CASE("Batch kernel options are validated") {
  rths::stability::BatchStabilityOptions o;
  o.relative_zero = 0.0;
  CHECK_THROWS_AS(o.Validate(), std::invalid_argument);
  o.relative_zero = 1e-2;
  CHECK_THROWS_AS(BatchCharacteristic(StiffnessLoop(1.0), 0.1, o), std::invalid_argument);
}
