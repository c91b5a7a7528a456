#include "identification/residual_analysis.hpp"

#include <cmath>
#include <random>

#include <catch2/catch.hpp>

using namespace rths::identification;

TEST_CASE("Whiteness and input-correlation tests pass on white residuals and fail on an echo of the input") {
  std::mt19937_64 g(5);
  std::normal_distribution<double> n;
  const std::size_t count = 20000;
  std::vector<double> u(count), y(count), ys(count, 0.0);
  for (auto& v : u) v = n(g);
  for (std::size_t k = 0; k < count; ++k) y[k] = 0.1 * n(g);
  const auto white = ComputeTimeResiduals(y, ys, u);
  // 25 lags at 99 %: the chance of any violation is 1 - 0.99^25 = 22 %; this seed has none,
  // and the bound itself is z_0.995 / sqrt(N).
  CHECK_THAT(white.whiteness.bound, Catch::Matchers::WithinRel(2.5758293 / std::sqrt(20000.0), 1e-6));
  CHECK(white.whiteness.violations <= 2);
  CHECK(white.input_correlation.violations <= 2);
  // The residual contains the input delayed by 3 samples: cross-correlation at lag 3 fails.
  for (std::size_t k = 3; k < count; ++k) y[k] += 0.5 * u[k - 3];
  const auto echo = ComputeTimeResiduals(y, ys, u);
  CHECK_FALSE(echo.input_correlation.passed);
  const auto at3 = std::find(echo.input_correlation.lags.begin(), echo.input_correlation.lags.end(), 3) -
                   echo.input_correlation.lags.begin();
  CHECK(std::abs(echo.input_correlation.values[at3]) > 10.0 * echo.input_correlation.bound);
  // NRMSE of the zero model is 1.
  CHECK_THAT(echo.nrmse, Catch::Matchers::WithinRel(1.0, 1e-2));
}
