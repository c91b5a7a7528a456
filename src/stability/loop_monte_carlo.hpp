#pragma once
/// @file
/// Monte Carlo over a loop file's own distributions: each uncertain parameter drawn from its
/// normal (`sigma`, truncated to `range` when both are given) or uniform (`range` or `relative`)
/// law, the numerical substructure nominal; the closed loop of each sample tested at one scale
/// (SDOF ratio p, MDOF lambda), reproducibly for any number of threads.

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "model/loop_description.hpp"
#include "stability/loop_margins.hpp"
#include "stability/robust_bounds.hpp"

namespace rths::stability {

/// Options of RunLoopMonteCarlo.
struct LoopMonteCarloOptions {
  std::size_t samples = 10000;  // random plants, >= 1
  std::uint64_t seed = 1;       // every sample is a function of (seed, index)
  int threads = 0;              // OpenMP threads (0 = OpenMP's default); results do not depend on it
  void Validate() const;
};

/// How one parameter is drawn.
struct ParameterDistribution {
  std::string name;
  std::string law;  ///< "normal", "normal truncated to range", "uniform"
  double nominal = 0.0, sigma = 0.0, lower = 0.0, upper = 0.0;
};
/// The laws of the loop's uncertain parameters, in file order. The Eq. 13 coefficient box (no
/// named parameters) is uniform in a3..a0.
std::vector<ParameterDistribution> LoopDistributions(const model::LoopDescription& loop);
/// Sample `index` of `seed`: one value per distribution (counter-based, independent of order).
std::vector<double> DrawParameters(const std::vector<ParameterDistribution>& laws, std::uint64_t seed, std::uint64_t index);

/// One sample of a loop Monte Carlo.
struct LoopSample {
  std::size_t index = 0;
  model::ParameterValues parameters;
  double spectral_abscissa = 0.0;  ///< largest real part of the closed-loop roots [rad/s] (s) or largest |z| - 1 (z)
  bool stable = true;
};

/// One test (continuous or sampled-data) over all samples.
struct LoopMonteCarloTest {
  std::string test;  ///< what decides stability
  std::size_t unstable = 0;
  double unstable_fraction = 0.0;
  std::array<double, 2> ci95{0.0, 1.0};  ///< Wilson 95 % interval
  std::optional<LoopSample> worst;       ///< the sample with the largest spectral abscissa (delay-free loops)
};

/// The outcome of RunLoopMonteCarlo.
struct LoopMonteCarloSummary {
  double scale = 0.0;  ///< the ratio p (SDOF) or lambda (MDOF) tested
  std::size_t samples = 0;
  std::uint64_t seed = 0;
  int threads = 0;
  std::vector<ParameterDistribution> distributions;
  LoopMonteCarloTest continuous;                 ///< the loop with the Tustin compensator (and exact delay)
  std::optional<LoopMonteCarloTest> sampled_data;  ///< the sampled-data polynomial's Schur test, when given
  double solve_time_s = 0.0;
  std::string BriefReport() const;
  std::string FullReport() const;
};

/// The sampled-data characteristic polynomial in z of a sample (for the Schur test), or nullopt
/// when it does not apply to the loop.
using SampledDataCharacteristic = std::function<lti::Polynomial(const std::vector<double>& parameters)>;

/// Draws `options.samples` plants from `distributions` and tests each loop of `family` at
/// `scale`: Routh's test on A + scale B without delay (the worst sample from the roots), and
/// with a delay the exact margin of the sample (ComputeScaleMargin up to `scale`).
/// `sampled_data`, when given, is tested with Schur's test as well.
LoopMonteCarloSummary RunLoopMonteCarlo(const ParametricLoopFamily& family, const std::vector<ParameterDistribution>& distributions,
                                        double scale, const LoopMonteCarloOptions& options = {},
                                        const SampledDataCharacteristic& sampled_data = {});

}  // namespace rths::stability
