#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <complex>

#include "lti/polynomial.hpp"

using rths::lti::Polynomial;

namespace {
// Coefficient arithmetic on small integers is exact in double precision.
constexpr double kExact = 0.0;
// Companion-matrix roots carry a backward error of a few ulps of the scaled coefficients.
constexpr double kRootRelTol = 1e-9;
}  // namespace

TEST_CASE("Polynomial arithmetic and trimming follow coefficient algebra") {
  const Polynomial p{1.0, 2.0, 3.0};  // 1 + 2x + 3x^2
  const Polynomial q{0.0, 1.0};       // x
  CHECK((p * q).Descending() == std::vector<double>{3.0, 2.0, 1.0, 0.0});
  CHECK((p + q).Descending() == std::vector<double>{3.0, 3.0, 1.0});
  CHECK((p - p).is_zero());
  CHECK((p - p).degree() == -1);
  CHECK(Polynomial::FromDescending({0.0, 0.0, 1.0, 2.0}).degree() == 1);
  CHECK_THAT(p(2.0), Catch::Matchers::WithinAbs(17.0, kExact));
  CHECK(p.Derivative().Descending() == std::vector<double>{6.0, 2.0});
  CHECK(p.ScaledVariable(2.0).Descending() == std::vector<double>{12.0, 4.0, 1.0});
}

TEST_CASE("Roots are accurate when the coefficients span ten orders of magnitude") {
  // Eq. (12)'s denominator: poles -221.11 +/- 374.23j and -136.14 +/- 106.85j (NOTES.md).
  const Polynomial d{5.659e9, 6.469e7, 3.393e5, 714.5, 1.0};
  auto roots = d.Roots();
  REQUIRE(roots.size() == 4);
  for (const auto& r : roots) CHECK(std::abs(d(r)) <= 1e-9 * std::abs(d(std::abs(r))));
  std::sort(roots.begin(), roots.end(), [](auto a, auto b) { return a.real() < b.real(); });
  // Printed to two decimals in NOTES.md.
  constexpr double kPrintedAbs = 0.005;
  CHECK_THAT(roots[0].real(), Catch::Matchers::WithinAbs(-221.11, kPrintedAbs));
  CHECK_THAT(std::abs(roots[0].imag()), Catch::Matchers::WithinAbs(374.23, kPrintedAbs));
  CHECK_THAT(roots[3].real(), Catch::Matchers::WithinAbs(-136.14, kPrintedAbs));
  CHECK_THAT(std::abs(roots[3].imag()), Catch::Matchers::WithinAbs(106.85, kPrintedAbs));
}

TEST_CASE("FromRoots and Roots are inverse to each other") {
  const std::vector<std::complex<double>> r{{-1.0, 2.0}, {-1.0, -2.0}, {-1e3, 0.0}, {-3e-2, 0.0}};
  const Polynomial p = Polynomial::FromRoots(r);
  auto back = p.Roots();
  REQUIRE(back.size() == r.size());
  for (const auto& x : r) {
    double best = INFINITY;
    for (const auto& y : back) best = std::min(best, std::abs(x - y) / std::abs(x));
    CHECK(best < kRootRelTol);
  }
}

TEST_CASE("Real and imaginary parts on the imaginary axis reproduce p(jw)") {
  const Polynomial p{3.0, -2.0, 5.0, 7.0, -1.0, 0.5};
  constexpr double kRel = 1e-14;
  for (double w : {0.0, 0.3, 1.7, 12.0}) {
    const auto v = p(std::complex<double>(0.0, w));
    CHECK_THAT(p.RealPartOnImaginaryAxis()(w), Catch::Matchers::WithinRel(v.real(), kRel) || Catch::Matchers::WithinAbs(v.real(), 1e-12));
    CHECK_THAT(p.ImagPartOnImaginaryAxis()(w), Catch::Matchers::WithinRel(v.imag(), kRel) || Catch::Matchers::WithinAbs(v.imag(), 1e-12));
  }
}

TEST_CASE("PositiveRealRoots keeps only positive real roots, sorted") {
  const Polynomial p = Polynomial::FromRoots({{2.0, 0.0}, {-1.0, 0.0}, {0.5, 0.0}, {1.0, 1.0}, {1.0, -1.0}});
  const auto r = rths::lti::PositiveRealRoots(p);
  REQUIRE(r.size() == 2);
  CHECK_THAT(r[0], Catch::Matchers::WithinRel(0.5, kRootRelTol));
  CHECK_THAT(r[1], Catch::Matchers::WithinRel(2.0, kRootRelTol));
}
