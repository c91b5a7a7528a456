#include "stability/monte_carlo.hpp"
#include "lti/constants.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>
#include <omp.h>
#include <unistd.h>

#include "lti/check.hpp"
#include "lti/parallel_errors.hpp"

namespace rths::stability {

namespace {

using lti::kTwoPi;
// Samples per work unit: large enough to amortise scheduling, small enough to balance 2-8 threads.
constexpr std::size_t kBlockSize = 2048;

std::uint64_t Mix(std::uint64_t x) {  // SplitMix64's finaliser (a bijection with full avalanche)
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

std::uint64_t Key(std::uint64_t seed, std::uint64_t case_index, std::uint64_t sample_index) {
  return Mix(Mix(Mix(seed) ^ case_index) ^ sample_index);
}

double ToUnit(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

std::array<double, 4> MultipliersFromKey(std::uint64_t key, SamplingDistribution d, double h) {
  std::array<double, 4> m{};
  if (d == SamplingDistribution::kUniform) {
    for (std::uint32_t k = 0; k < 4; ++k) m[k] = 1.0 + h * (2.0 * ToUnit(Mix(key ^ (k + 1))) - 1.0);
  } else {
    for (std::uint32_t k = 0; k < 4; k += 2) {
      // 1 - u in (0, 1] keeps the logarithm finite.
      const double u1 = 1.0 - ToUnit(Mix(key ^ (k + 1))), u2 = ToUnit(Mix(key ^ (k + 2)));
      const double r = std::sqrt(-2.0 * std::log(u1));
      m[k] = 1.0 + h * r * std::cos(kTwoPi * u2);
      m[k + 1] = 1.0 + h * r * std::sin(kTwoPi * u2);
    }
  }
  return m;
}

}  // namespace

std::string to_string(SamplingDistribution d) { return d == SamplingDistribution::kUniform ? "uniform" : "normal"; }

SamplingDistribution ParseSamplingDistribution(const std::string& text) {
  if (text == "uniform") return SamplingDistribution::kUniform;
  if (text == "normal") return SamplingDistribution::kNormal;
  throw std::invalid_argument("sampling distribution '" + text + "': must be uniform or normal");
}

double CounterUniform(std::uint64_t seed, std::uint64_t case_index, std::uint64_t sample_index, std::uint32_t draw) {
  return ToUnit(Mix(Key(seed, case_index, sample_index) ^ (static_cast<std::uint64_t>(draw) + 1)));
}

std::array<double, 4> SampleMultipliers(SamplingDistribution d, double h, std::uint64_t seed, std::uint64_t case_index,
                                        std::uint64_t sample_index) {
  return MultipliersFromKey(Key(seed, case_index, sample_index), d, h);
}

std::array<double, 2> WilsonInterval(std::size_t k, std::size_t n, double z) {
  if (n == 0) return {0.0, 1.0};
  const double nn = static_cast<double>(n), phat = static_cast<double>(k) / nn, z2 = z * z;
  const double denominator = 1.0 + z2 / nn;
  const double center = (phat + z2 / (2.0 * nn)) / denominator;
  const double half = z * std::sqrt(phat * (1.0 - phat) / nn + z2 / (4.0 * nn * nn)) / denominator;
  // At k = 0 (k = n) the lower (upper) end is 0 (1) exactly; rounding would leave ~1e-17.
  return {k == 0 ? 0.0 : std::max(0.0, center - half), k == n ? 1.0 : std::min(1.0, center + half)};
}

void Eq1MonteCarloOptions::Validate() const {
  if (samples < 1) throw std::invalid_argument("Eq1MonteCarloOptions::samples = 0 must be >= 1");
  if (!std::isnan(normal_relative_sigma) && !(normal_relative_sigma > 0.0 && std::isfinite(normal_relative_sigma)))
    throw std::invalid_argument(
        fmt::format("Eq1MonteCarloOptions::normal_relative_sigma = {:g} must be > 0 (or NaN for half-width / 3)", normal_relative_sigma));
  if (threads < 0) throw std::invalid_argument(fmt::format("Eq1MonteCarloOptions::threads = {} must be >= 0", threads));
  kernel.Validate();
}

Eq1MonteCarloSummary RunEq1MonteCarlo(const model::RthsLoop& loop, const model::ParameterBox& box, double ratio,
                                      const Eq1MonteCarloOptions& options) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < 4; ++k)
    if (box.nominal().coefficients()[k] != loop.servo().coefficients()[k])
      throw std::invalid_argument("RunEq1MonteCarlo: the box's nominal servo must be the loop's servo");
  const BatchCharacteristic kernel(loop, ratio, options.kernel);
  Eq1MonteCarloSummary out;
  out.ratio = ratio;
  out.samples = options.samples;
  out.seed = options.seed;
  out.case_index = options.case_index;
  out.distribution = options.distribution;
  out.relative_half_width = box.relative_half_width();
  out.degree = kernel.degree();
  double spread = box.relative_half_width();
  if (options.distribution == SamplingDistribution::kNormal) {
    spread = std::isnan(options.normal_relative_sigma) ? box.relative_half_width() / 3.0 : options.normal_relative_sigma;
    out.normal_relative_sigma = spread;
  }
  const std::size_t n = options.samples;
  const std::size_t blocks = (n + kBlockSize - 1) / kBlockSize;
  std::vector<WorstSample> block_worst(options.find_worst_sample ? blocks : 0);
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  out.threads = threads;
  detail::ProgressBar bar("montecarlo", blocks, options.progress);
  std::atomic<std::size_t> done{0};
  std::size_t unstable = 0;
  lti::ParallelErrors errors;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1) reduction(+ : unstable)
  for (std::size_t b = 0; b < blocks; ++b)
    errors.Run([&] {
      const std::size_t first = b * kBlockSize, count = std::min(kBlockSize, n - first);
      double m[4][kBlockSize];
      std::uint8_t stable[kBlockSize];
      for (std::size_t i = 0; i < count; ++i) {
        const auto s = MultipliersFromKey(Key(options.seed, options.case_index, first + i), options.distribution, spread);
        for (int k = 0; k < 4; ++k) m[k][i] = s[k];
      }
      unstable += kernel.CountUnstable(m[0], m[1], m[2], m[3], count, options.find_worst_sample ? stable : nullptr);
      if (options.find_worst_sample) {
        WorstSample w;
        w.spectral_abscissa_rad_s = -std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < count; ++i) {
          const std::array<double, 4> mi{m[0][i], m[1][i], m[2][i], m[3][i]};
          const double a = kernel.SpectralAbscissa(mi);
          if (a > w.spectral_abscissa_rad_s || !w.available) {
            w.available = true;
            w.index = first + i;
            w.spectral_abscissa_rad_s = a;
            w.stable = stable[i] != 0;
            for (int k = 0; k < 4; ++k) w.servo[k] = mi[k] * kernel.nominal()[k];
          }
        }
        block_worst[b] = w;
      }
      const std::size_t finished = ++done;
      if (omp_get_thread_num() == 0) bar.Update(finished);
    });
  errors.Rethrow();
  bar.Update(blocks);
  out.unstable = unstable;
  out.unstable_fraction = static_cast<double>(unstable) / static_cast<double>(n);
  out.ci95 = WilsonInterval(unstable, n);
  for (const auto& w : block_worst)  // blocks in index order: the lowest index wins ties
    if (w.available && (!out.worst.available || w.spectral_abscissa_rad_s > out.worst.spectral_abscissa_rad_s)) out.worst = w;
  out.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::string Eq1MonteCarloSummary::BriefReport() const {
  return fmt::format("ratio {:.6g}: {} of {} unstable ({:.4g} %, 95 % CI [{:.4g}, {:.4g}] %), {} sampling, seed {}, case {}", ratio,
                     unstable, samples, 100.0 * unstable_fraction, 100.0 * ci95[0], 100.0 * ci95[1], to_string(distribution),
                     seed, case_index);
}

std::string Eq1MonteCarloSummary::FullReport() const {
  std::string s = "Monte Carlo validation\n  " + BriefReport() + "\n";
  s += fmt::format("  characteristic degree {}, {} thread(s), {:.3f} s\n", degree, threads, solve_time_s);
  if (distribution == SamplingDistribution::kUniform)
    s += fmt::format("  each coefficient uniform in (1 +/- {:g}) x nominal\n", relative_half_width);
  else
    s += fmt::format("  each coefficient normal, sigma = {:g} x nominal\n", normal_relative_sigma);
  if (worst.available)
    s += fmt::format("  most destabilising sample #{}: a3 = {:.6g}, a2 = {:.6g}, a1 = {:.6g}, a0 = {:.6g}; "
                     "spectral abscissa {:.6g} rad/s ({})\n",
                     worst.index, worst.servo[0], worst.servo[1], worst.servo[2], worst.servo[3], worst.spectral_abscissa_rad_s,
                     worst.stable ? "stable" : "unstable");
  return s;
}



}  // namespace rths::stability
