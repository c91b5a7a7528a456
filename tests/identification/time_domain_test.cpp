#include "identification/time_domain_detail.hpp"

#include <cmath>
#include <limits>
#include <vector>

#include <catch2/catch.hpp>

using namespace rths::identification;

TEST_CASE("Discretise refuses coefficients that are not finite and positive instead of exponentiating NaN") {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  CHECK(detail::Discretise(714.5, 3.393e5, 6.469e7, 5.659e9, 1024.0).has_value());
  CHECK_FALSE(detail::Discretise(714.5, 3.393e5, 6.469e7, -5.659e9, 1024.0));  // a0^(1/4) of a0 < 0 is NaN
  CHECK_FALSE(detail::Discretise(714.5, 3.393e5, 6.469e7, 0.0, 1024.0));
  CHECK_FALSE(detail::Discretise(nan, 3.393e5, 6.469e7, 5.659e9, 1024.0));
  CHECK_FALSE(detail::Discretise(714.5, inf, 6.469e7, 5.659e9, 1024.0));
  CHECK_FALSE(detail::Discretise(714.5, 3.393e5, 6.469e7, 5.659e9, 0.0));
  CHECK_FALSE(detail::Discretise(1.0, 1.0, 1e300, 1e-300, 1024.0));  // a1 / w0^2 overflows
}

TEST_CASE("Without a servo the simulation is NaN so that a cost built on it is not finite") {
  const std::vector<double> u(64, 1.0);
  std::vector<double> x, v;
  detail::SimulateServo(std::nullopt, u, u.size(), x, &v);
  REQUIRE(x.size() == u.size());
  REQUIRE(v.size() == u.size());
  CHECK(std::isnan(x.front()));
  CHECK(std::isnan(v.back()));
  // A step through the Eq. 12 servo settles at the command (unit DC gain).
  detail::SimulateServo(detail::Discretise(714.5, 3.393e5, 6.469e7, 5.659e9, 1024.0), u, u.size(), x, &v);
  constexpr double kSettledTolerance = 1e-3;  // 62 ms after the step, far past the servo's ~20 ms settling
  CHECK_THAT(x.back(), Catch::Matchers::WithinAbs(1.0, kSettledTolerance));
}

namespace {

// The sampled response of G with a delay under a zero-order hold by brute force: the sum over the
// hold's aliases w + k ws, |k| <= K, of G(j w_k) e^{-j w_k tau} (1 - e^{-j w_k T}) / (j w_k T).
template <class G>
std::complex<double> AliasSum(const G& g, double tau, double T, double w, int K) {
  const double ws = 2.0 * 3.14159265358979323846 / T;
  std::complex<double> sum = 0.0;
  for (int k = -K; k <= K; ++k) {
    const double wk = w + k * ws;
    const std::complex<double> jwt(0.0, wk * T);
    sum += g(std::complex<double>(0.0, wk)) * std::exp(-std::complex<double>(0.0, wk * tau)) * (1.0 - std::exp(-jwt)) / jwt;
  }
  return sum;
}

}  // namespace

TEST_CASE("The step-invariant response equals the sum over every alias of the held response") {
  const double pi = 3.14159265358979323846;
  SECTION("a first-order lag with a delay of 2.4 samples at 200 Hz") {
    const double T = 1.0 / 200.0, wp = 2 * pi * 3.0, tau = 2.4 * T;
    const rths::lti::TransferFunction g(rths::lti::Polynomial{0.95 * wp}, rths::lti::Polynomial{wp, 1.0});
    const auto e = detail::StepInvariantOf(g, tau, T);
    REQUIRE(e);
    CHECK(e->m == 3);
    for (double hz : {0.1, 2.0, 17.0, 60.0, 99.0}) {
      const double w = 2 * pi * hz;
      // The aliases of a first-order actuator fall as 1/k^2: 4e5 of them leave about 1e-6.
      const std::complex<double> reference = AliasSum([&](std::complex<double> s) { return g(s); }, tau, T, w, 400000);
      INFO(hz << " Hz: " << e->At(w, T) << " against " << reference);
      CHECK(std::abs(e->At(w, T) - reference) < 1e-5 * std::abs(reference));
    }
  }
  SECTION("the benchmark's fifth-order plant with a delay of 1 ms at 4096 Hz") {
    const double T = 1.0 / 4096.0, tau = 0.001;
    const auto plant = [](std::complex<double> s) {
      const double gain = 1.0261, a1b0 = 2.1283e13, a2 = 4.2297e6, a3 = 3.3, b1 = 425, b2 = 9.9976e4, me = 29.13,
                   ce = 114.6, ke = 1.19e6;
      return gain * a1b0 / ((s * s + b1 * s + b2) * ((s + a3) * (me * s * s + ce * s + ke) + a2 * s) + a1b0);
    };
    // The same plant as a polynomial ratio, multiplied out here.
    using P = rths::lti::Polynomial;
    const P sec{9.9976e4, 425.0, 1.0}, lag{3.3, 1.0}, spec{1.19e6, 114.6, 29.13};
    const P den = sec * (lag * spec + P{0.0, 4.2297e6}) + P{2.1283e13};
    const rths::lti::TransferFunction g(P{1.0261 * 2.1283e13}, den);
    const auto e = detail::StepInvariantOf(g, tau, T);
    REQUIRE(e);
    for (double hz : {0.5, 20.0, 67.0, 300.0, 2000.0}) {
      const double w = 2 * pi * hz;
      const std::complex<double> reference = AliasSum(plant, tau, T, w, 2000);
      INFO(hz << " Hz: " << e->At(w, T) << " against " << reference);
      CHECK(std::abs(e->At(w, T) - reference) < 1e-7 * std::abs(reference) + 1e-12);
    }
  }
}

TEST_CASE("RemoveLine leaves what is orthogonal to a line and LineOfDifference returns the line") {
  const std::size_t n = 1000;
  std::vector<double> e(n), measured(n), model(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double wave = std::sin(2 * 3.14159265358979323846 * 7.0 * k / n);  // whole periods
    e[k] = 0.3 - 0.002 * k + wave;
    model[k] = wave;
    measured[k] = e[k];
  }
  const std::vector<double> line = detail::LineOfDifference(measured, model, 100);
  for (std::size_t k : {0ul, 100ul, 999ul}) CHECK(line[k] == Approx(0.3 - 0.002 * k).margin(1e-9));
  detail::RemoveLine(e.data(), n);
  // What is left is the sine less its own (small) projection on the line.
  double sum = 0.0, slope = 0.0;
  for (std::size_t k = 0; k < n; ++k) sum += e[k], slope += e[k] * (k - 0.5 * (n - 1.0));
  CHECK(std::abs(sum) < 1e-9);
  CHECK(std::abs(slope) < 1e-6);
}
