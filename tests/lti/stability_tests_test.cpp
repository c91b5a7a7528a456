#include <catch2/catch.hpp>

#include <random>

#include "lti/stability_tests.hpp"

using rths::lti::Polynomial;

TEST_CASE("Hurwitz test rejects a polynomial with a right-half-plane root") {
  CHECK(rths::lti::IsHurwitz(Polynomial::FromRoots({{-1.0, 0.0}, {-2.0, 3.0}, {-2.0, -3.0}})));
  CHECK_FALSE(rths::lti::IsHurwitz(Polynomial::FromRoots({{-1.0, 0.0}, {0.1, 3.0}, {0.1, -3.0}})));
  CHECK_FALSE(rths::lti::IsHurwitz(Polynomial::FromRoots({{1.0, 0.0}, {-2.0, 0.0}})));
}

TEST_CASE("Hurwitz test answers 'not stable' for roots on the imaginary axis") {
  CHECK_FALSE(rths::lti::IsHurwitz(Polynomial::FromRoots({{0.0, 2.0}, {0.0, -2.0}, {-1.0, 0.0}})));
  CHECK_FALSE(rths::lti::IsHurwitz(Polynomial{0.0, 1.0, 1.0}));  // root at 0
}

TEST_CASE("Hurwitz test is robust to coefficients spanning ten orders of magnitude") {
  // Eq. (12) denominator times a structure s^2 + 2*0.02*w s + w^2 at 20 Hz: stable.
  const double w = 2 * 3.141592653589793 * 20.0;
  const Polynomial servo{5.659e9, 6.469e7, 3.393e5, 714.5, 1.0};
  const Polynomial st{w * w, 0.04 * w, 1.0};
  CHECK(rths::lti::IsHurwitz(servo * st));
  // Same with a lightly unstable structure.
  const Polynomial unstable{w * w, -1e-3 * w, 1.0};
  CHECK_FALSE(rths::lti::IsHurwitz(servo * unstable));
}

TEST_CASE("Hurwitz test agrees with the roots on random polynomials") {
  std::mt19937_64 gen(20260101);
  std::normal_distribution<double> re(-1.0, 1.0), im(0.0, 3.0), scale(0.0, 3.0);
  int disagreements = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<std::complex<double>> roots;
    const double k = std::pow(10.0, scale(gen));
    for (int i = 0; i < 3; ++i) {
      const std::complex<double> r(re(gen) * k, im(gen) * k);
      roots.push_back(r);
      roots.push_back(std::conj(r));
    }
    const Polynomial p = Polynomial::FromRoots(roots);
    bool stable = true;
    double margin = INFINITY;
    for (const auto& r : roots) {
      stable = stable && r.real() < 0.0;
      margin = std::min(margin, std::abs(r.real()) / std::abs(r));
    }
    if (margin < 1e-6) continue;  // too close to the axis for the roots themselves to be the reference
    if (rths::lti::IsHurwitz(p) != stable) ++disagreements;
  }
  CHECK(disagreements == 0);
}

TEST_CASE("Schur test accepts roots inside the unit circle only") {
  CHECK(rths::lti::IsSchur(Polynomial::FromRoots({{0.5, 0.5}, {0.5, -0.5}, {-0.9, 0.0}})));
  CHECK_FALSE(rths::lti::IsSchur(Polynomial::FromRoots({{0.5, 0.5}, {0.5, -0.5}, {-1.1, 0.0}})));
  CHECK_FALSE(rths::lti::IsSchur(Polynomial::FromRoots({{-1.0, 0.0}, {0.2, 0.0}})));
  CHECK_FALSE(rths::lti::IsSchur(Polynomial::FromRoots({{0.0, 1.0}, {0.0, -1.0}})));
  // PLC denominator of Eq. (20): 3z^2 + 2z + 1, |z| = 1/sqrt(3).
  CHECK(rths::lti::IsSchur(Polynomial{1.0, 2.0, 3.0}));
}
