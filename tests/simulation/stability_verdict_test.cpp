#include "simulation/stability_verdict.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

using namespace rths::simulation;
using Catch::Matchers::WithinAbs;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 5e-4;  // 2000 Hz, the controller rate of the paper

// A window maximum of a sampled damped cosine misses the continuous envelope by at most
// 1 - cos(w dt / 2) (relative, ~1e-4 at 10 Hz) and the fit spans > 10 s: an error in sigma far
// below 1e-3 1/s. 1e-3 is still far smaller than the rates the RTHS tests separate (> 1e-2).
constexpr double kGrowthRateTol = 1e-3;

// x(t) = exp(sigma t) cos(2 pi f t), zero before `start` (the "excitation"), with an extra fast
// decaying mode that the settle time must skip.
std::vector<double> Ringing(double sigma, double f_hz, double duration_s, double start_s) {
  std::vector<double> x(static_cast<std::size_t>(duration_s / kDt));
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double t = static_cast<double>(k) * kDt;
    x[k] = std::exp(sigma * t) * std::cos(2 * kPi * f_hz * t) + 3.0 * std::exp(-200.0 * std::max(0.0, t - start_s)) *
                                                                     std::sin(2 * kPi * 40.0 * t) * (t > start_s);
  }
  return x;
}

}  // namespace

TEST_CASE("Verdict recovers the decay rate of a ringing tail and calls it stable") {
  const auto x = Ringing(-0.05, 5.0, 30.0, 10.0);
  const StabilityVerdict v = JudgeStability(x, kDt, 10.0, false);
  REQUIRE(v.status == VerdictStatus::kFitted);
  REQUIRE(v.stable);
  REQUIRE_THAT(v.growth_rate_per_s, WithinAbs(-0.05, kGrowthRateTol));
  REQUIRE_THAT(v.oscillation_frequency_hz, WithinAbs(5.0, 0.05));
  REQUIRE(v.windows_used >= 4);
}

TEST_CASE("Verdict recovers a small growth rate and calls it unstable") {
  const auto x = Ringing(0.013, 1.0, 40.0, 10.0);
  const StabilityVerdict v = JudgeStability(x, kDt, 10.0, false);
  REQUIRE_FALSE(v.stable);
  REQUIRE_THAT(v.growth_rate_per_s, WithinAbs(0.013, kGrowthRateTol));
}

TEST_CASE("Verdict threshold moves the boundary between stable and unstable") {
  const auto x = Ringing(0.02, 3.0, 30.0, 5.0);
  StabilityVerdictOptions o;
  o.growth_threshold_per_s = 0.05;
  REQUIRE(JudgeStability(x, kDt, 5.0, false, o).stable);
  o.growth_threshold_per_s = 0.0;
  REQUIRE_FALSE(JudgeStability(x, kDt, 5.0, false, o).stable);
}

TEST_CASE("A tail that decays to round-off is stable with a bound on its rate") {
  const auto x = Ringing(-30.0, 5.0, 20.0, 0.0);
  const StabilityVerdict v = JudgeStability(x, kDt, 0.0, false);
  REQUIRE(v.stable);
  REQUIRE(v.status == VerdictStatus::kDecayedBelowFloor);
  REQUIRE(v.growth_rate_per_s < -1.0);
}

TEST_CASE("A diverged history is unstable and a silent one is stable") {
  const auto x = Ringing(3.0, 5.0, 5.0, 1.0);
  const StabilityVerdict v = JudgeStability(x, kDt, 10.0, true);
  REQUIRE_FALSE(v.stable);
  REQUIRE(v.status == VerdictStatus::kDiverged);
  REQUIRE_THAT(v.growth_rate_per_s, WithinAbs(3.0, kGrowthRateTol));
  const StabilityVerdict quiet = JudgeStability(std::vector<double>(1000, 0.0), kDt, 0.1, false);
  REQUIRE(quiet.stable);
  REQUIRE(quiet.status == VerdictStatus::kNoResponse);
}

TEST_CASE("Verdict rejects a bad time step, an empty signal and bad options") {
  REQUIRE_THROWS_AS(JudgeStability({1.0, 2.0}, 0.0, 0.0, false), std::invalid_argument);
  REQUIRE_THROWS_AS(JudgeStability({}, kDt, 0.0, false), std::invalid_argument);
  StabilityVerdictOptions o;
  o.min_windows = 2;
  REQUIRE_THROWS_WITH(o.Validate(), Catch::Contains("min_windows"));
}

TEST_CASE("Least-squares line fit returns the exact slope of points on a line") {
  double slope = 0.0, se = 1.0;
  FitLine({0.0, 1.0, 2.0, 3.0}, {1.0, 3.0, 5.0, 7.0}, &slope, &se);
  REQUIRE_THAT(slope, WithinAbs(2.0, 1e-12));
  REQUIRE_THAT(se, WithinAbs(0.0, 1e-12));
}

TEST_CASE("Without free vibration after the excitation the verdict says so and fits the last part of the history") {
  const auto x = Ringing(-0.05, 5.0, 10.0, 9.9);
  const StabilityVerdict v = JudgeStability(x, kDt, 9.95, false);
  REQUIRE(v.status == VerdictStatus::kTailTooShort);
  REQUIRE(v.stable);
  REQUIRE_THAT(v.growth_rate_per_s, WithinAbs(-0.05, 10 * kGrowthRateTol));
  REQUIRE_THAT(v.message, Catch::Contains("pad the record"));
}
