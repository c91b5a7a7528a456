#include "stability/monte_carlo.hpp"

#include <cmath>
#include <stdexcept>

#include <catch2/catch.hpp>

#include "lti/stability_tests.hpp"
#include "stability/margins.hpp"

namespace {

using rths::model::ParameterBox;
using rths::model::RthsLoop;
using rths::model::ServoModel;
using rths::model::SpecimenTerm;
using rths::model::Structure;
using rths::stability::Eq1MonteCarloOptions;
using rths::stability::RunEq1MonteCarlo;
using rths::stability::SamplingDistribution;

// Statistical checks on n = 200,000 draws: the standard error of a mean of U(-1,1) is
// sqrt(1/3 / n) = 1.3e-3; 5e-3 is about four standard errors (a false failure ~ 1e-4; the seed is fixed anyway).
constexpr int kMomentDraws = 200000;
constexpr double kMomentAbsTolerance = 5e-3;
// Wilson interval reference values, computed by hand from the closed form to 4 decimals.
constexpr double kWilsonAbsTolerance = 1e-4;

ParameterBox Box() { return ParameterBox(ServoModel::Preset("tang2018"), 0.10); }
RthsLoop Loop(double fn_hz) { return RthsLoop(Structure{fn_hz, 0.02}, SpecimenTerm::kStiffness, ServoModel::Preset("tang2018")); }

}  // namespace

TEST_CASE("Monte Carlo gives the same unstable count and worst sample with 1, 2 and 4 threads") {
  const RthsLoop loop = Loop(10.0);
  const double ratio = rths::stability::ComputeNominalMargin(loop.Affine()).ratio;
  Eq1MonteCarloOptions o;
  o.samples = 20011;  // not a multiple of the block size
  o.seed = 42;
  o.case_index = 3;
  o.progress = false;
  o.threads = 1;
  const auto one = RunEq1MonteCarlo(loop, Box(), ratio, o);
  for (int threads : {2, 4}) {
    o.threads = threads;
    const auto many = RunEq1MonteCarlo(loop, Box(), ratio, o);
    CHECK(many.threads == threads);
    CHECK(many.unstable == one.unstable);
    CHECK(many.worst.index == one.worst.index);
    CHECK(many.worst.spectral_abscissa_rad_s == one.worst.spectral_abscissa_rad_s);
  }
  CHECK(one.seed == 42);
  CHECK(one.case_index == 3);
  CHECK(one.samples == 20011);
}

TEST_CASE("Counter-based samples depend only on seed, case and index, and fill the box uniformly") {
  const auto a = rths::stability::SampleMultipliers(SamplingDistribution::kUniform, 0.1, 9, 2, 12345);
  const auto b = rths::stability::SampleMultipliers(SamplingDistribution::kUniform, 0.1, 9, 2, 12345);
  const auto c = rths::stability::SampleMultipliers(SamplingDistribution::kUniform, 0.1, 9, 3, 12345);
  CHECK(a == b);
  CHECK(a != c);
  std::array<double, 4> mean{}, square{};
  double cross = 0.0;
  for (int i = 0; i < kMomentDraws; ++i) {
    const auto m = rths::stability::SampleMultipliers(SamplingDistribution::kUniform, 0.1, 1, 0, static_cast<std::uint64_t>(i));
    for (int k = 0; k < 4; ++k) {
      REQUIRE(m[k] >= 0.9);
      REQUIRE(m[k] <= 1.1);
      const double x = (m[k] - 1.0) / 0.1;  // U(-1, 1)
      mean[k] += x / kMomentDraws;
      square[k] += x * x / kMomentDraws;
    }
    cross += (m[0] - 1.0) * (m[3] - 1.0) / (0.01 * kMomentDraws);
  }
  for (int k = 0; k < 4; ++k) {
    CHECK_THAT(mean[k], Catch::Matchers::WithinAbs(0.0, kMomentAbsTolerance));
    CHECK_THAT(square[k], Catch::Matchers::WithinAbs(1.0 / 3.0, kMomentAbsTolerance));
  }
  CHECK_THAT(cross, Catch::Matchers::WithinAbs(0.0, kMomentAbsTolerance));  // independent coefficients
}

TEST_CASE("Normal sampling has the stated relative sigma") {
  const double sigma = 0.02;
  std::array<double, 4> mean{}, square{};
  for (int i = 0; i < kMomentDraws; ++i) {
    const auto m = rths::stability::SampleMultipliers(SamplingDistribution::kNormal, sigma, 5, 1, static_cast<std::uint64_t>(i));
    for (int k = 0; k < 4; ++k) {
      const double z = (m[k] - 1.0) / sigma;
      mean[k] += z / kMomentDraws;
      square[k] += z * z / kMomentDraws;
    }
  }
  // Standard errors: 1/sqrt(n) = 2.2e-3 for the mean, sqrt(2/n) = 3.2e-3 for the second moment.
  for (int k = 0; k < 4; ++k) {
    CHECK_THAT(mean[k], Catch::Matchers::WithinAbs(0.0, 4 * 2.3e-3));
    CHECK_THAT(square[k], Catch::Matchers::WithinAbs(1.0, 4 * 3.2e-3));
  }
}

TEST_CASE("Wilson interval matches its closed form") {
  // 0 of 10,000: [0, z^2 / (n + z^2)] = [0, 3.841459 / 10003.841459] = [0, 3.839984e-4].
  const auto zero = rths::stability::WilsonInterval(0, 10000);
  CHECK(zero[0] == 0.0);
  CHECK_THAT(zero[1], Catch::Matchers::WithinAbs(3.839984e-4, 1e-9));
  // 50 of 100: 0.5 -/+ z sqrt(0.25/100 + z^2/40000) / (1 + z^2/100) = [0.4038, 0.5962].
  const auto half = rths::stability::WilsonInterval(50, 100);
  CHECK_THAT(half[0], Catch::Matchers::WithinAbs(0.4038, kWilsonAbsTolerance));
  CHECK_THAT(half[1], Catch::Matchers::WithinAbs(0.5962, kWilsonAbsTolerance));
  const auto all = rths::stability::WilsonInterval(10, 10);
  CHECK(all[1] == 1.0);  // k = n: the upper end is 1 exactly
  CHECK_THAT(all[0], Catch::Matchers::WithinAbs(0.7225, kWilsonAbsTolerance));
}

TEST_CASE("Monte Carlo unstable count equals an independent count with the lti Hurwitz test") {
  const RthsLoop loop = Loop(5.0);
  const ParameterBox box = Box();
  const double ratio = rths::stability::ComputeNominalMargin(loop.Affine()).ratio;
  Eq1MonteCarloOptions o;
  o.samples = 3000;
  o.seed = 77;
  o.progress = false;
  o.find_worst_sample = false;
  const auto summary = RunEq1MonteCarlo(loop, box, ratio, o);
  std::size_t unstable = 0;
  for (std::size_t i = 0; i < o.samples; ++i) {
    const auto m = rths::stability::SampleMultipliers(SamplingDistribution::kUniform, 0.1, o.seed, o.case_index, i);
    std::array<double, 4> a{};
    for (int k = 0; k < 4; ++k) a[k] = m[k] * box.nominal().coefficients()[k];
    if (!loop.WithServo(ServoModel::FromArray(a)).IsClosedLoopStable(ratio)) ++unstable;
  }
  CHECK(summary.unstable == unstable);
  CHECK(summary.unstable_fraction == static_cast<double>(unstable) / 3000.0);
  CHECK(summary.ci95[0] <= summary.unstable_fraction);
  CHECK(summary.ci95[1] >= summary.unstable_fraction);
}

TEST_CASE("At the nominal margin about half of the perturbed loops are unstable, none without a specimen") {
  // Table 1 (Section 3.2): "approximate 50% probability ... when the stiffness ratio is p_kn"
  // (printed 42.6 % to 50.3 %).
  const RthsLoop loop = Loop(3.0);
  Eq1MonteCarloOptions o;
  o.progress = false;
  const auto at_margin = RunEq1MonteCarlo(loop, Box(), rths::stability::ComputeNominalMargin(loop.Affine()).ratio, o);
  CHECK(at_margin.unstable_fraction > 0.40);
  CHECK(at_margin.unstable_fraction < 0.60);
  CHECK(at_margin.worst.available);
  CHECK_FALSE(at_margin.worst.stable);
  CHECK(at_margin.worst.spectral_abscissa_rad_s > 0.0);
  const auto none = RunEq1MonteCarlo(loop, Box(), 0.0, o);
  CHECK(none.unstable == 0);
  CHECK(none.worst.stable);
  CHECK(none.worst.spectral_abscissa_rad_s < 0.0);
}

TEST_CASE("The worst sample has the largest spectral abscissa of all samples") {
  const RthsLoop loop = Loop(8.0);
  const ParameterBox box = Box();
  const double ratio = 0.5 * rths::stability::ComputeNominalMargin(loop.Affine()).ratio;
  Eq1MonteCarloOptions o;
  o.samples = 500;
  o.seed = 3;
  o.progress = false;
  const auto summary = RunEq1MonteCarlo(loop, box, ratio, o);
  const rths::stability::BatchCharacteristic kernel(loop, ratio);
  double largest = -INFINITY;
  for (std::size_t i = 0; i < o.samples; ++i)
    largest = std::max(largest, kernel.SpectralAbscissa(rths::stability::SampleMultipliers(SamplingDistribution::kUniform, 0.1, 3, 0, i)));
  CHECK(summary.worst.spectral_abscissa_rad_s == largest);
  const auto m = rths::stability::SampleMultipliers(SamplingDistribution::kUniform, 0.1, 3, 0, summary.worst.index);
  for (int k = 0; k < 4; ++k) CHECK(summary.worst.servo[k] == m[k] * box.nominal().coefficients()[k]);
}

TEST_CASE("Monte Carlo options are validated and the box must be the loop's") {
  Eq1MonteCarloOptions o;
  o.samples = 0;
  CHECK_THROWS_AS(o.Validate(), std::invalid_argument);
  o = {};
  o.normal_relative_sigma = -0.1;
  CHECK_THROWS_AS(o.Validate(), std::invalid_argument);
  o = {};
  o.threads = -1;
  CHECK_THROWS_AS(o.Validate(), std::invalid_argument);
  const ParameterBox other(ServoModel::Preset("experimental"), 0.10);
  CHECK_THROWS_AS(RunEq1MonteCarlo(Loop(1.0), other, 0.1, {}), std::invalid_argument);
  CHECK(rths::stability::ParseSamplingDistribution("normal") == SamplingDistribution::kNormal);
  CHECK_THROWS_AS(rths::stability::ParseSamplingDistribution("cauchy"), std::invalid_argument);
}
