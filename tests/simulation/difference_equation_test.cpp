#include "simulation/difference_equation.hpp"

#include <vector>

#include <catch2/catch.hpp>

using namespace rths::simulation;
using rths::lti::Polynomial;
using rths::lti::TransferFunction;
using Catch::Matchers::WithinAbs;

namespace {
// A few additions and multiplications per sample on O(1..1000) numbers.
constexpr double kRoundOffAbs = 1e-9;
const std::vector<double> kInput = {1.0, -0.5, 0.25, 2.0, 0.0, -1.0, 3.0};
}  // namespace

TEST_CASE("Difference equation of an FIR compensator is the weighted sum of past inputs") {
  // (325 z^2 - 624 z + 300) / z^2: the LAE of NOTES.md with tau/dt = 24.
  DifferenceEquation f(TransferFunction(Polynomial{300.0, -624.0, 325.0}, Polynomial{0.0, 0.0, 1.0}, 5e-4));
  for (std::size_t k = 0; k < kInput.size(); ++k) {
    const double expected = 325 * kInput[k] - (k >= 1 ? 624 * kInput[k - 1] : 0.0) + (k >= 2 ? 300 * kInput[k - 2] : 0.0);
    REQUIRE_THAT(f.Step(kInput[k]), WithinAbs(expected, kRoundOffAbs));
  }
}

TEST_CASE("Difference equation of a recursive filter follows its recursion") {
  // z^2 / (3 z^2 + 2 z + 1): 3 y_k + 2 y_{k-1} + y_{k-2} = u_k.
  DifferenceEquation f(TransferFunction(Polynomial{0.0, 0.0, 1.0}, Polynomial{1.0, 2.0, 3.0}, 5e-4));
  double y1 = 0.0, y2 = 0.0;
  for (double u : kInput) {
    const double expected = (u - 2 * y1 - y2) / 3.0;
    REQUIRE_THAT(f.Step(u), WithinAbs(expected, kRoundOffAbs));
    y2 = y1;
    y1 = expected;
  }
  f.Reset();
  REQUIRE_THAT(f.Step(3.0), WithinAbs(1.0, kRoundOffAbs));
}

TEST_CASE("Difference equation rejects an improper or continuous transfer function") {
  REQUIRE_THROWS_AS(DifferenceEquation(TransferFunction(Polynomial{0.0, 1.0}, Polynomial{1.0}, 5e-4)), std::invalid_argument);
  REQUIRE_THROWS_AS(DifferenceEquation(TransferFunction(Polynomial{1.0}, Polynomial{1.0, 1.0})), std::invalid_argument);
}
