#pragma once
/// @file
/// Monte Carlo validation of a ratio: random servo models from the parameter box (Eq. 13), the
/// closed loop of each tested by the batch kernel (batch_stability.hpp), in parallel and
/// reproducibly for any number of threads.

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include "model/rths_loop.hpp"
#include "model/servo_model.hpp"
#include "stability/progress_bar.hpp"
#include "stability/batch_stability.hpp"

namespace rths::stability {

/// How each servo coefficient is drawn.
enum class SamplingDistribution {
  kUniform,  ///< uniform in (1 +/- half-width) x nominal, each coefficient independent (Table 1; NOTES.md)
  kNormal,   ///< normal around nominal with a relative standard deviation, each coefficient independent
};
std::string to_string(SamplingDistribution distribution);
/// Parses uniform|normal; throws std::invalid_argument naming the accepted values.
SamplingDistribution ParseSamplingDistribution(const std::string& text);

/// A counter-based uniform number in [0, 1): a pure function of (seed, case, sample, draw), so a
/// sample is the same whichever thread draws it and in whichever order. SplitMix64's finaliser
/// applied to a chained key; 53 random bits.
double CounterUniform(std::uint64_t seed, std::uint64_t case_index, std::uint64_t sample_index, std::uint32_t draw);

/// The four multipliers {a3, a2, a1, a0} / nominal of sample `sample_index` of case `case_index`.
/// Uniform: @f$ m_k = 1 + h (2u_k - 1) @f$. Normal: @f$ m_k = 1 + \sigma z_k @f$, with z_k from
/// Box-Muller on two counter-based uniforms.
std::array<double, 4> SampleMultipliers(SamplingDistribution distribution, double half_width_or_sigma, std::uint64_t seed,
                                        std::uint64_t case_index, std::uint64_t sample_index);

/// The Wilson score interval for a binomial proportion k/n at the normal quantile z
/// (1.959963984540054 for 95 %). Returns {lower, upper}; {0, 1} when n = 0.
std::array<double, 2> WilsonInterval(std::size_t k, std::size_t n, double z = 1.959963984540054);

/// Options of RunEq1MonteCarlo.
struct Eq1MonteCarloOptions {
  std::size_t samples = 10000;  // number of random servo models, >= 1
  std::uint64_t seed = 1;       // the seed; every sample is a function of (seed, case_index, index)
  std::uint64_t case_index = 0; // distinguishes the cases of one study sharing a seed (Table 1's cells)
  SamplingDistribution distribution = SamplingDistribution::kUniform;
  /// Normal sampling: standard deviation of each coefficient relative to nominal; NaN means
  /// box half-width / 3 (so +/-3 sigma spans the box). Must be > 0 when given.
  double normal_relative_sigma = std::numeric_limits<double>::quiet_NaN();
  int threads = 0;               // OpenMP threads; 0 = OpenMP's default. Results do not depend on it
  bool progress = true;          // a progress bar on stderr, drawn only when stderr is a terminal
  bool find_worst_sample = true; // the most destabilising sample (largest spectral abscissa; eigenvalues, slower)
  BatchStabilityOptions kernel;
  /// Throws std::invalid_argument naming the field and value.
  void Validate() const;
};

/// The most destabilising sample: the one whose closed loop has the largest spectral abscissa
/// (ties: the lowest index).
struct WorstSample {
  bool available = false;              ///< false when not requested
  std::size_t index = 0;               ///< sample index
  std::array<double, 4> servo{};       ///< {a3, a2, a1, a0}
  double spectral_abscissa_rad_s = 0.0; ///< largest real part of the closed-loop poles [rad/s]
  bool stable = true;                  ///< the kernel's verdict for this sample
};

/// The outcome of RunEq1MonteCarlo.
struct Eq1MonteCarloSummary {
  double ratio = 0.0;
  std::size_t samples = 0;
  std::size_t unstable = 0;
  double unstable_fraction = 0.0;
  std::array<double, 2> ci95{0.0, 1.0};  ///< Wilson 95 % interval of the unstable fraction
  std::uint64_t seed = 0;
  std::uint64_t case_index = 0;
  SamplingDistribution distribution = SamplingDistribution::kUniform;
  double relative_half_width = 0.0;   ///< box half-width (uniform sampling)
  double normal_relative_sigma = 0.0; ///< sigma actually used (normal sampling), else 0
  int degree = 0;                     ///< degree of the characteristic polynomial
  int threads = 0;                    ///< threads used
  WorstSample worst;
  double solve_time_s = 0.0;
  /// One line: ratio, unstable fraction and interval, samples, seed.
  std::string BriefReport() const;
  /// Several lines, with the worst sample.
  std::string FullReport() const;
};

/// Draws `options.samples` servo models around `box.nominal()` (which must be `loop.servo()`)
/// and counts the closed loops that are unstable at `ratio`. The compensator of `loop`, if
/// any, is kept fixed.
Eq1MonteCarloSummary RunEq1MonteCarlo(const model::RthsLoop& loop, const model::ParameterBox& box, double ratio,
                                      const Eq1MonteCarloOptions& options = {});


}  // namespace rths::stability
