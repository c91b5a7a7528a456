#include "stability/family_monte_carlo.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <omp.h>

#include "lti/parallel_errors.hpp"
#include "lti/stability_tests.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/monte_carlo.hpp"
#include "lti/constants.hpp"

namespace rths::stability {

namespace {

using lti::kTwoPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Truncated normal draws are redrawn (with fresh counters) at most this often, then clamped.
constexpr int kMaxRedraws = 64;
// Sampled-data plants are evaluated serially this many at a time before their parallel tests
// (bounds the memory of a long run; the results do not depend on it).
constexpr std::size_t kSampledDataBlock = 2048;

// The counter stream of a parameter is keyed by its name (FNV-1a), not by its place in the file:
// the same box written with its parameters in another order draws the same plants.
std::uint64_t NameKey(const std::string& name) {
  std::uint64_t h = 14695981039346656037ULL;
  for (const unsigned char c : name) h = (h ^ c) * 1099511628211ULL;
  return h;
}

double NormalDraw(std::uint64_t seed, std::uint64_t key, std::uint64_t index, std::uint32_t draw) {
  const double u1 = CounterUniform(seed, key, index, 2 * draw), u2 = CounterUniform(seed, key, index, 2 * draw + 1);
  return std::sqrt(-2.0 * std::log(1.0 - u1)) * std::cos(kTwoPi * u2);
}

model::ParameterValues Named(const std::vector<std::string>& names, const std::vector<double>& q) {
  model::ParameterValues v;
  for (std::size_t j = 0; j < q.size(); ++j) v[names[j]] = q[j];
  return v;
}

lti::TransferFunction Monic(const lti::TransferFunction& g) {
  const double lead = g.den().leading();
  return lti::TransferFunction(g.num() * (1.0 / lead), g.den() * (1.0 / lead));
}


// The actuator's numerator and denominator (not normalised) and the specimen impedance as
// polynomials in the box's parameters, evaluated without the symbolic layer: PolynomialLoopFamily
// interpolates any three polynomials of the box's degrees (here a = den, b_free = num,
// b_delayed = impedance). Empty where they are not such polynomials (then the loop file's
// expressions are evaluated per sample).
std::function<lti::TransferFunction(const std::vector<double>&, lti::Polynomial*)> PlantPolynomials(const model::LoopDescription& loop,
                                                                                                  bool specimen_varies) {
  const lti::Polynomial z_nominal = loop.is_mdof() ? loop.ImpedanceAt() : lti::Polynomial();
  const ParametricLoopFamily triple = LoopBoxFamily(loop, [&loop, specimen_varies, z_nominal](const model::ParameterValues& v) {
    const lti::TransferFunction g = loop.PlantPolynomialsAt(v);  // the controller, if any, is closed in z by the sampled-data loop
    DelayedAffineLoop l;
    l.a = g.den();
    l.b_free = g.num();
    l.b_delayed = specimen_varies ? loop.ImpedanceAt(v) : z_nominal;
    return l;
  });
  std::optional<PolynomialLoopFamily> fast;
  try {
    fast = PolynomialLoopFamily::Build(triple);
  } catch (const std::invalid_argument&) {
    fast.reset();
  }
  if (!fast) return {};
  return [fast = *fast](const std::vector<double>& q, lti::Polynomial* impedance) {
    const DelayedAffineLoop l = fast.At(q);
    if (impedance) *impedance = l.b_delayed;
    return Monic(lti::TransferFunction(l.b_free, l.a));
  };
}

}  // namespace

SampledDataTest MakeSdofSampledDataTest(const model::LoopDescription& loop, const model::Structure& structure, model::SpecimenTerm term,
                                        const std::optional<lti::TransferFunction>& compensator, model::IntegrationScheme scheme) {
  const LoopSampledDataOptions options = SampledDataOptionsOf(loop, scheme);
  const model::UncertaintyBox box = loop.Box();
  const std::vector<std::string> names = box.names;
  const bool coefficient_box = box.coefficient_box;
  const double delay_nominal_s = loop.DelayAt();
  SampledDataTest t;
  t.conventions = DescribeConventions(loop.sampled_data);
  const auto fast = PlantPolynomials(loop, false);
  t.plant_at = [loop, names, coefficient_box, delay_nominal_s, fast](const std::vector<double>& q) {
    const model::ParameterValues v = Named(names, q);
    const double delay_s = coefficient_box ? delay_nominal_s : loop.DelayAt(v);
    return SampledDataPlant{fast ? fast(q, nullptr) : Monic(loop.PlantPolynomialsAt(v)), delay_s, {}};
  };
  t.loop_of = [structure, term, compensator, options](const SampledDataPlant& p) {
    return BuildSdofSampledDataLoop(p.actuator, p.delay_s, structure, term, compensator, options);
  };
  NamingTheLoopFile(loop, [&] { return t.loop_of(t.plant_at(box.nominal)); });
  return t;
}

SampledDataTest MakeMdofSampledDataTest(const model::LoopDescription& loop, const std::optional<lti::TransferFunction>& compensator) {
  const LoopSampledDataOptions options = SampledDataOptionsOf(loop, model::IntegrationScheme::kCentralDifference);
  const model::UncertaintyBox box = loop.Box();
  const std::vector<std::string> names = box.names;
  const bool coefficient_box = box.coefficient_box;
  const lti::Polynomial z_nominal = loop.ImpedanceAt();
  const double delay_nominal_s = loop.DelayAt();
  SampledDataTest t;
  t.conventions = DescribeConventions(loop.sampled_data);
  const auto fast = PlantPolynomials(loop, !coefficient_box);
  t.plant_at = [loop, names, coefficient_box, z_nominal, delay_nominal_s, fast](const std::vector<double>& q) {
    const model::ParameterValues v = Named(names, q);
    const double delay_s = coefficient_box ? delay_nominal_s : loop.DelayAt(v);
    if (fast) {
      SampledDataPlant p{{}, delay_s, {}};
      p.actuator = fast(q, &p.impedance);
      return p;
    }
    return SampledDataPlant{Monic(loop.PlantPolynomialsAt(v)), delay_s, coefficient_box ? z_nominal : loop.ImpedanceAt(v)};
  };
  const model::MdofStructure structure = *loop.mdof;
  t.loop_of = [structure, z_nominal, compensator, options](const SampledDataPlant& p) {
    return BuildMdofSampledDataLoop(p.actuator, p.delay_s, structure, p.impedance, compensator, options, z_nominal);
  };
  NamingTheLoopFile(loop, [&] { return t.loop_of(t.plant_at(box.nominal)); });
  return t;
}

void MonteCarloOptions::Validate() const {
  if (samples < 1) throw std::invalid_argument("MonteCarloOptions::samples = 0 must be >= 1");
  if (threads < 0) throw std::invalid_argument(fmt::format("MonteCarloOptions::threads = {} must be >= 0", threads));
}

std::vector<ParameterDistribution> LoopDistributions(const model::LoopDescription& loop) {
  std::vector<ParameterDistribution> out;
  const model::UncertaintyBox box = loop.Box();
  for (std::size_t i = 0; i < box.size(); ++i) {
    ParameterDistribution d;
    d.name = box.names[i];
    d.nominal = box.nominal[i];
    d.lower = box.lower[i];
    d.upper = box.upper[i];
    d.law = "uniform";
    if (!box.coefficient_box) {
      const auto it = std::find_if(loop.parameters.begin(), loop.parameters.end(), [&](const model::LoopParameter& p) { return p.name == d.name; });
      if (std::isfinite(it->sigma)) {
        d.sigma = it->sigma;
        const bool ranged = std::isfinite(it->lower) && std::isfinite(it->upper);
        d.law = ranged ? "normal truncated to range" : "normal";
        if (!ranged) {
          d.lower = -std::numeric_limits<double>::infinity();
          d.upper = std::numeric_limits<double>::infinity();
        }
      }
    }
    out.push_back(d);
  }
  return out;
}

std::vector<double> DrawParameters(const std::vector<ParameterDistribution>& laws, std::uint64_t seed, std::uint64_t index) {
  std::vector<double> q(laws.size());
  for (std::size_t i = 0; i < laws.size(); ++i) {
    const auto& d = laws[i];
    const std::uint64_t key = NameKey(d.name);
    if (d.law == "uniform") {
      q[i] = d.lower + (d.upper - d.lower) * CounterUniform(seed, key, index, 0);
      continue;
    }
    double x = d.nominal + d.sigma * NormalDraw(seed, key, index, 0);
    for (int r = 1; r <= kMaxRedraws && (x < d.lower || x > d.upper); ++r) x = d.nominal + d.sigma * NormalDraw(seed, key, index, r);
    q[i] = std::clamp(x, d.lower, d.upper);
  }
  return q;
}

MonteCarloSummary RunMonteCarlo(const ParametricLoopFamily& family, const std::vector<ParameterDistribution>& distributions, double scale,
                                const MonteCarloOptions& options, const std::optional<SampledDataTest>& sampled_data) {
  options.Validate();
  family.Validate();
  if (distributions.size() != family.names.size())
    throw std::invalid_argument(fmt::format("loop Monte Carlo: {} distributions for {} parameters", distributions.size(), family.names.size()));
  if (!(std::isfinite(scale) && scale >= 0.0)) throw std::invalid_argument(fmt::format("loop Monte Carlo: scale = {:g} must be >= 0", scale));
  const auto start = std::chrono::steady_clock::now();
  MonteCarloSummary s;
  s.scale = scale;
  s.samples = options.samples;
  s.seed = options.seed;
  s.distributions = distributions;
  const std::optional<PolynomialLoopFamily> fast = PolynomialLoopFamily::Build(family);
  // The symbolic fallback is not thread-safe: one thread then.
  s.threads = fast ? (options.threads > 0 ? options.threads : omp_get_max_threads()) : 1;
  const double delay_s = family.loop_at(family.nominal).delay_s;
  const std::size_t n = options.samples;
  std::vector<double> abscissa(n, kNaN), margin(n, kNaN), z_abscissa(n, kNaN), z_margin(n, kNaN);
  std::vector<char> stable(n, 1), z_stable(n, 1);
  ScaleMarginOptions so;
  so.scale_max = std::max(scale, 1e-12);
  lti::ParallelErrors sample_errors;
#pragma omp parallel for num_threads(s.threads) schedule(dynamic, 16)
  for (long long k = 0; k < static_cast<long long>(n); ++k)
    sample_errors.Run([&] {
      const auto i = static_cast<std::size_t>(k);
      const std::vector<double> q = DrawParameters(distributions, options.seed, i);
      const DelayedAffineLoop l = fast ? fast->At(q) : family.loop_at(q);
      if (l.delay_s == 0.0) {
        const lti::Polynomial chi = l.a + (l.b_free + l.b_delayed) * scale;
        stable[i] = lti::IsHurwitz(chi);
        if (options.find_worst_sample) abscissa[i] = lti::SpectralAbscissa(chi);
      } else {
        const ScaleMargin m = ComputeScaleMargin(l, so);
        stable[i] = m.status != MarginStatus::kUnstableAtZero && !(m.limited && m.scale <= scale);
        margin[i] = m.status == MarginStatus::kUnstableAtZero ? 0.0 : m.scale;
      }
    });
  sample_errors.Rethrow();
  if (sampled_data) {
    // The plants serially (the loop file's expressions go through the symbolic layer), then the
    // numerical loops and their Schur tests in parallel; an error is rethrown for the first
    // sample that raised one.
    const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
    for (std::size_t first = 0; first < n; first += kSampledDataBlock) {
      const std::size_t count = std::min(kSampledDataBlock, n - first);
      std::vector<SampledDataPlant> plants;
      plants.reserve(count);
      for (std::size_t i = first; i < first + count; ++i) plants.push_back(sampled_data->plant_at(DrawParameters(distributions, options.seed, i)));
      std::vector<std::string> errors(count);
      lti::ParallelErrors region_errors;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 8)
      for (long long k = 0; k < static_cast<long long>(count); ++k)
        region_errors.Run([&] {
          const auto j = static_cast<std::size_t>(k);
          try {
            const SampledDataStability r = TestSampledDataLoop(sampled_data->loop_of(plants[j]), scale, sampled_data->schur);
            z_stable[first + j] = r.stable;
            z_abscissa[first + j] = r.spectral_radius - 1.0;
            z_margin[first + j] = r.margin;
          } catch (const std::exception& e) {
            errors[j] = e.what();
          }
        });
      region_errors.Rethrow();
      for (std::size_t j = 0; j < count; ++j)
        if (!errors[j].empty()) throw std::invalid_argument(fmt::format("loop Monte Carlo, sampled-data sample #{}: {}", first + j, errors[j]));
    }
    s.threads = std::max(s.threads, threads);
  }
  auto summarise = [&](const std::vector<char>& ok, const std::vector<double>& abscissa_of, const std::vector<double>& margin_of, std::string test) {
    MonteCarloTest t;
    t.test = std::move(test);
    // An unstable sample is worse than a stable one; then the larger abscissa, else the smaller
    // margin (a parameter-dependent delay may decide some samples by each).
    auto worse = [&](std::size_t i, std::size_t w) {
      if (ok[i] != ok[w]) return !ok[i];
      if (std::isfinite(abscissa_of[i]) && std::isfinite(abscissa_of[w])) return abscissa_of[i] > abscissa_of[w];
      return margin_of[i] < margin_of[w];
    };
    std::size_t worst = 0;
    for (std::size_t i = 0; i < n; ++i) {
      t.unstable += ok[i] ? 0 : 1;
      if (worse(i, worst)) worst = i;
    }
    t.unstable_fraction = static_cast<double>(t.unstable) / static_cast<double>(n);
    t.ci95 = WilsonInterval(t.unstable, n);
    if (!options.find_worst_sample) return t;
    LoopSample w;
    w.index = worst;
    const std::vector<double> q = DrawParameters(distributions, options.seed, worst);
    for (std::size_t j = 0; j < q.size(); ++j) w.parameters[family.names[j]] = q[j];
    w.spectral_abscissa = std::isfinite(abscissa_of[worst]) ? abscissa_of[worst] : kNaN;
    w.stable = ok[worst];
    t.worst = w;
    return t;
  };
  s.continuous = summarise(stable, abscissa, margin,
                           delay_s == 0.0 ? "Routh test of A + scale B (continuous loop, Tustin compensator)"
                                          : "exact margin with the transport delay above the scale (frequency sweep)");
  if (sampled_data) s.sampled_data = summarise(z_stable, z_abscissa, z_margin, "Schur test of the sampled-data characteristic polynomial");
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

std::string MonteCarloSummary::BriefReport() const {
  std::string out = fmt::format("loop Monte Carlo at scale {:.6g}: {} of {} unstable ({:.4g} %, 95 % interval {:.4g}-{:.4g} %), seed {}", scale,
                                continuous.unstable, samples, 100.0 * continuous.unstable_fraction, 100.0 * continuous.ci95[0],
                                100.0 * continuous.ci95[1], seed);
  if (sampled_data)
    out += fmt::format("; sampled-data {} unstable ({:.4g} %)", sampled_data->unstable, 100.0 * sampled_data->unstable_fraction);
  return out + fmt::format(", {:.3f} s", solve_time_s);
}

std::string MonteCarloSummary::FullReport() const {
  std::string out = BriefReport() + "\n  distributions:";
  for (const auto& d : distributions)
    out += d.law == "uniform" ? fmt::format(" {} uniform [{:.6g}, {:.6g}];", d.name, d.lower, d.upper)
                              : fmt::format(" {} {} ({:.6g}, sigma {:.6g});", d.name, d.law, d.nominal, d.sigma);
  out += "\n";
  for (const MonteCarloTest* t : {&continuous, sampled_data ? &*sampled_data : nullptr}) {
    if (!t) continue;
    out += fmt::format("  {}: {} unstable\n", t->test, t->unstable);
    if (t->worst) {
      out += fmt::format("    worst sample #{} ({}):", t->worst->index, t->worst->stable ? "stable" : "unstable");
      for (const auto& [name, v] : t->worst->parameters) out += fmt::format(" {} = {:.6g}", name, v);
      out += "\n";
    }
  }
  return out;
}

}  // namespace rths::stability
