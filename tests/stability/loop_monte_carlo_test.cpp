// Monte Carlo over a loop file's distributions: against an independent sampler that draws with
// its own generator and decides stability from the characteristic roots, reproducibility across
// thread counts, and the laws themselves.

#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "lti/polynomial.hpp"
#include "model/interface_receptance.hpp"
#include "model/loop_file.hpp"
#include "stability/loop_analysis.hpp"
#include "stability/loop_monte_carlo.hpp"
#include "stability/monte_carlo.hpp"

using namespace rths;

namespace {

lti::Polynomial P(std::initializer_list<double> ascending) { return lti::Polynomial(ascending); }

model::LoopDescription Benchmark() { return model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml"); }

}  // namespace

TEST_CASE("Loop Monte Carlo agrees with an independent root sampler within the binomial interval", "[loop_monte_carlo]") {
  const model::LoopDescription loop = Benchmark();
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  const auto family = stability::MakeMdofFamily(loop, h, std::nullopt);
  const auto laws = stability::LoopDistributions(loop);
  // A scale near the nominal specimen_scale_margin (0.634) leaves a fraction well inside (0, 1).
  constexpr double kScale = 0.62;
  stability::LoopMonteCarloOptions o;
  o.samples = 20000;
  o.seed = 11;
  const auto mc = stability::RunLoopMonteCarlo(family, laws, kScale, o);
  INFO(mc.FullReport());
  // Independent: std::normal_distribution, the benchmark's plant written out, roots' real parts.
  std::mt19937_64 rng(4242);
  std::normal_distribution<double> a3(3.3, 1.3), b1(425.0, 3.3), b2(9.9976e4, 3.3e3), ke(1.19e6, 5.0e4);
  constexpr int kSamples = 20000;
  int unstable = 0;
  for (int n = 0; n < kSamples; ++n) {
    const double q_a3 = a3(rng), q_b1 = b1(rng), q_b2 = b2(rng), q_ke = ke(rng);
    const lti::Polynomial den = P({q_b2, q_b1, 1.0}) * (P({q_a3, 1.0}) * P({q_ke, 114.6, 29.13}) + P({0.0, 4.2297e6})) + P({2.1283e13});
    const lti::Polynomial chi = den * h.den() + P({1.0261 * 2.1283e13}) * h.num() * P({q_ke, 114.6, 29.13}) * kScale;
    double abscissa = -1e300;
    for (const auto& r : chi.Roots()) abscissa = std::max(abscissa, r.real());
    if (abscissa >= 0.0) ++unstable;
  }
  const double independent = static_cast<double>(unstable) / kSamples;
  INFO("independent fraction " << independent << ", Monte Carlo " << mc.continuous.unstable_fraction);
  REQUIRE(mc.continuous.unstable_fraction > 0.02);
  REQUIRE(mc.continuous.unstable_fraction < 0.98);
  // Two independent estimates of one proportion: their 95 % Wilson intervals overlap.
  const auto ci = stability::WilsonInterval(static_cast<std::size_t>(unstable), kSamples);
  CHECK(ci[0] <= mc.continuous.ci95[1]);
  CHECK(mc.continuous.ci95[0] <= ci[1]);
  CHECK(mc.continuous.worst);
  CHECK_FALSE(mc.continuous.worst->stable);
}

TEST_CASE("Loop Monte Carlo is the same for one thread and for two", "[loop_monte_carlo]") {
  const model::LoopDescription loop = Benchmark();
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  const auto family = stability::MakeMdofFamily(loop, h, std::nullopt);
  stability::LoopMonteCarloOptions o;
  o.samples = 3000;
  o.threads = 1;
  const auto one = stability::RunLoopMonteCarlo(family, stability::LoopDistributions(loop), 0.62, o);
  o.threads = 2;
  const auto two = stability::RunLoopMonteCarlo(family, stability::LoopDistributions(loop), 0.62, o);
  CHECK(one.continuous.unstable == two.continuous.unstable);
  CHECK(one.continuous.worst->index == two.continuous.worst->index);
  CHECK(one.continuous.worst->spectral_abscissa == two.continuous.worst->spectral_abscissa);
}

TEST_CASE("Loop distributions: normal for sigma, truncated to a range, uniform over a range", "[loop_monte_carlo]") {
  const model::LoopDescription loop = model::ParseLoopText(
      "[parameters]\na = { nominal = 2.0, sigma = 0.5 }\nb = { nominal = 2.0, sigma = 0.5, range = [1.5, 3.0] }\n"
      "c = { nominal = 1.0, range = [0.5, 2.0] }\n[actuator]\nexpression = \"a*b*c*1e4/(s^2 + 100*s + a*b*c*1e4)\"\n",
      "laws.toml");
  const auto laws = stability::LoopDistributions(loop);
  REQUIRE(laws.size() == 3);
  CHECK(laws[0].law == "normal");
  CHECK(laws[1].law == "normal truncated to range");
  CHECK(laws[2].law == "uniform");
  constexpr int kDraws = 40000;
  double mean_a = 0.0, var_a = 0.0, min_b = 1e9, max_b = -1e9, mean_c = 0.0;
  for (int i = 0; i < kDraws; ++i) {
    const auto q = stability::DrawParameters(laws, 3, static_cast<std::uint64_t>(i));
    mean_a += q[0] / kDraws;
    var_a += (q[0] - 2.0) * (q[0] - 2.0) / kDraws;
    min_b = std::min(min_b, q[1]);
    max_b = std::max(max_b, q[1]);
    mean_c += q[2] / kDraws;
    CHECK((q[2] >= 0.5 && q[2] <= 2.0));
  }
  // Standard errors: sigma/sqrt(n) = 0.0025 for the mean, ~0.0018 for the variance 0.25;
  // the uniform mean 1.25 has standard error 0.433/sqrt(n) = 0.0022. Five of each.
  CHECK_THAT(mean_a, Catch::WithinAbs(2.0, 0.0125));
  CHECK_THAT(var_a, Catch::WithinAbs(0.25, 0.009));
  CHECK(min_b >= 1.5);
  CHECK(max_b <= 3.0);
  CHECK_THAT(mean_c, Catch::WithinAbs(1.25, 0.011));
}
