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
#include "stability/scale_margins.hpp"
#include "stability/sampled_data_scale_margin.hpp"
#include "stability/robust_bounds.hpp"

namespace rths::stability {

/// Options of RunMonteCarlo.
struct MonteCarloOptions {
  std::size_t samples = 10000;  // random plants, >= 1
  std::uint64_t seed = 1;       // every sample is a function of (seed, index)
  int threads = 0;              // OpenMP threads (0 = OpenMP's default); results do not depend on it
  /// The most destabilising sample of each test (the closed-loop roots of every delay-free
  /// sample, slower); false leaves MonteCarloTest::worst empty.
  bool find_worst_sample = true;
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
/// Sample `index` of `seed`: one value per distribution, counter-based on (seed, the parameter's
/// name, index), so independent of the thread, of the order of the samples and of the order in
/// which the parameters are listed.
std::vector<double> DrawParameters(const std::vector<ParameterDistribution>& laws, std::uint64_t seed, std::uint64_t index);

/// One sample of a loop Monte Carlo.
struct LoopSample {
  std::size_t index = 0;
  model::ParameterValues parameters;
  /// Largest real part of the closed-loop roots [rad/s] (s) or largest |z| - 1 (z); NaN where the
  /// test was decided by a margin (a transport delay, or a long sampled-data delay).
  double spectral_abscissa = 0.0;
  bool stable = true;
};

/// One test (continuous or sampled-data) over all samples.
struct MonteCarloTest {
  std::string test;  ///< what decides stability
  std::size_t unstable = 0;
  double unstable_fraction = 0.0;
  std::array<double, 2> ci95{0.0, 1.0};  ///< Wilson 95 % interval
  /// The sample with the largest spectral abscissa (continuous, delay-free loops), the largest
  /// spectral radius (sampled data), or else the smallest margin; empty when
  /// MonteCarloOptions::find_worst_sample is false.
  std::optional<LoopSample> worst;
};

/// The outcome of RunMonteCarlo.
struct MonteCarloSummary {
  double scale = 0.0;  ///< the ratio p (SDOF) or lambda (MDOF) tested
  std::size_t samples = 0;
  std::uint64_t seed = 0;
  int threads = 0;
  std::vector<ParameterDistribution> distributions;
  MonteCarloTest continuous;                 ///< the loop with the Tustin compensator (and exact delay)
  std::optional<MonteCarloTest> sampled_data;  ///< the sampled-data polynomial's Schur test, when given
  double solve_time_s = 0.0;
  std::string BriefReport() const;
  std::string FullReport() const;
};

/// What the sampled-data loop of a sample takes from its parameters.
struct SampledDataPlant {
  lti::TransferFunction actuator;  ///< the actuator's rational part, monic denominator
  double delay_s = 0.0;            ///< its transport delay [s]
  lti::Polynomial impedance;       ///< MDOF: the physical specimen's impedance (empty for SDOF)
};

/// The sampled-data test of a loop Monte Carlo, in two stages so that the symbolic layer (which
/// is not thread-safe) is only used serially.
struct SampledDataTest {
  /// The plant at parameter values in the family's order. Called serially: it may evaluate the
  /// loop file's expressions.
  std::function<SampledDataPlant(const std::vector<double>& parameters)> plant_at;
  /// The sampled-data loop of a plant (BuildSdofSampledDataLoop / BuildMdofSampledDataLoop).
  /// Called from the OpenMP threads: numerical only.
  std::function<DelayedSampledDataLoop(const SampledDataPlant& plant)> loop_of;
  SampledDataScaleOptions schur;  ///< exact_shift_max: where TestSampledDataLoop turns to the factored form
  std::string conventions;        ///< DescribeConventions of the loop, for reports
};

/// The sampled-data test of an SDOF loop at `structure` and `term`: each sample's actuator
/// (LoopDescription::ActuatorPolynomialsAt, normalised) and delay (DelayAt) with the loop's
/// `[sampled_data]` conventions, its rate and `compensator` C(z) (discrete at that rate; empty:
/// none). Checks the nominal loop now, so that a loop the conventions refuse fails here, naming
/// the file.
SampledDataTest MakeSdofSampledDataTest(const model::LoopDescription& loop, const model::Structure& structure, model::SpecimenTerm term,
                                        const std::optional<lti::TransferFunction>& compensator,
                                        model::IntegrationScheme scheme = model::IntegrationScheme::kCentralDifference);
/// The sampled-data test of an MDOF loop: each sample's actuator, delay and physical specimen
/// impedance (ImpedanceAt, so a parameter shared by the actuator and the specimen is one value),
/// the numerical substructure built from the nominal specimen (for the Eq. 13 coefficient box
/// the specimen stays nominal too).
SampledDataTest MakeMdofSampledDataTest(const model::LoopDescription& loop, const std::optional<lti::TransferFunction>& compensator);

/// Draws `options.samples` plants from `distributions` and tests each loop of `family` at
/// `scale`: Routh's test on A + scale B without delay (the worst sample from the roots), and
/// with a delay the exact margin of the sample (ComputeScaleMargin up to `scale`).
/// `sampled_data`, when given, is tested with TestSampledDataLoop as well: the plants of a block
/// of samples are evaluated serially, then their loops are built and tested in parallel, so the
/// result does not depend on the number of threads.
MonteCarloSummary RunMonteCarlo(const ParametricLoopFamily& family, const std::vector<ParameterDistribution>& distributions,
                                double scale, const MonteCarloOptions& options = {},
                                const std::optional<SampledDataTest>& sampled_data = std::nullopt);

}  // namespace rths::stability
