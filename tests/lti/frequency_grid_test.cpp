#include <catch2/catch.hpp>

#include <cmath>

#include "lti/frequency_grid.hpp"

TEST_CASE("Frequency grid resolves a 2 % resonance with the requested density") {
  const double wn = 2 * M_PI * 5.0, zeta = 0.02;
  rths::lti::FrequencyGridOptions opt;
  const auto grid = rths::lti::MakeFrequencyGrid({{wn, zeta, 0.5, 2.0}}, opt);
  // Inside the band the spacing is 2*zeta/points_per_half_power_band (relative).
  const double spacing = rths::lti::MaxRelativeSpacing(grid, wn * (1 - zeta), wn * (1 + zeta));
  CHECK(spacing <= 2 * zeta / opt.points_per_half_power_band * 1.01);
  int inside = 0;
  for (double w : grid) inside += (w >= wn * (1 - zeta) && w <= wn * (1 + zeta));
  CHECK(inside >= opt.points_per_half_power_band);
  CHECK(std::is_sorted(grid.begin(), grid.end()));
}

TEST_CASE("A base grid alone is too coarse for a 2 % resonance") {
  // The same check fails on a plain logarithmic grid: this is what would go wrong without the band.
  const double wn = 2 * M_PI * 5.0, zeta = 0.02;
  rths::lti::FrequencyGridOptions opt;
  opt.points_per_decade = 50;
  const auto grid = rths::lti::MakeFrequencyGrid({}, opt);
  CHECK(rths::lti::MaxRelativeSpacing(grid, wn * (1 - zeta), wn * (1 + zeta)) > 2 * zeta / 4);
}

TEST_CASE("Grid minimisation refines to the true minimum between grid points") {
  const auto grid = rths::lti::MakeFrequencyGrid({}, {});
  const double target = 123.456;
  const auto m = rths::lti::MinimizeOnGrid(grid, [&](double w) { return std::pow(std::log(w / target), 2) + 1.0; });
  constexpr double kGoldenRel = 1e-6;  // golden section to 1e-13 in log w; the quadratic flattens it to ~1e-7
  CHECK_THAT(m.omega_rad_s, Catch::Matchers::WithinRel(target, kGoldenRel));
  CHECK_THAT(m.value, Catch::Matchers::WithinAbs(1.0, 1e-12));
}

TEST_CASE("Grid options are validated with the field's name") {
  rths::lti::FrequencyGridOptions opt;
  opt.omega_min_rad_s = -1.0;
  CHECK_THROWS_WITH(opt.Validate(), Catch::Contains("omega_min_rad_s"));
}
