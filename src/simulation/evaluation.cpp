#include "simulation/evaluation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>
#include <omp.h>

#include "lti/parallel_errors.hpp"
#include "stability/family_monte_carlo.hpp"

namespace rths::simulation {

std::vector<PhysicalPlant> TrialPlants(const model::LoopDescription& loop, std::size_t trials, std::uint64_t seed,
                                       std::vector<model::ParameterValues>* values) {
  if (trials == 0) throw std::invalid_argument("evaluation trials = 0: must be >= 1 (trial 1 is the nominal plant)");
  const std::vector<stability::ParameterDistribution> laws = stability::LoopDistributions(loop);
  if (trials > 1 && laws.empty())
    throw std::invalid_argument(fmt::format("{}: {} trials, but no parameter is uncertain (give parameters a sigma or a range): every trial "
                                            "would be the nominal plant",
                                            loop.source, trials));
  std::vector<PhysicalPlant> plants;
  plants.reserve(trials);
  if (values) values->clear();
  for (std::size_t t = 1; t <= trials; ++t) {
    model::ParameterValues v;
    if (t >= 2) {
      const std::vector<double> q = stability::DrawParameters(laws, seed, t - 2);
      for (std::size_t i = 0; i < laws.size(); ++i) v[laws[i].name] = q[i];
    }
    try {
      plants.push_back(PhysicalPlantAt(loop, v));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("trial {} (seed {}): {}", t, seed, e.what()));
    }
    if (values) values->push_back(t >= 2 ? v : loop.NominalValues());
  }
  return plants;
}

void EvaluationOptions::Validate() const {
  if (!(std::isfinite(scale) && scale >= 0.0)) throw std::invalid_argument(fmt::format("EvaluationOptions::scale = {:g}: must be >= 0", scale));
  if (threads < 0) throw std::invalid_argument(fmt::format("EvaluationOptions::threads = {}: must be >= 0", threads));
}

EvaluationSummary EvaluateTrials(const VirtualRths& rths, const std::vector<PhysicalPlant>& plants, const EvaluationOptions& options) {
  options.Validate();
  if (plants.empty()) throw std::invalid_argument("evaluation: no plant (trial 1 is the nominal plant)");
  const auto start = std::chrono::steady_clock::now();
  EvaluationSummary s;
  s.trials = plants.size();
  s.threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  s.outcomes.resize(plants.size());
  lti::ParallelErrors errors;
  // Each trial writes only its own slot: the outcomes are those of a serial run.
#pragma omp parallel for num_threads(s.threads) schedule(dynamic, 1)
  for (long long i = 0; i < static_cast<long long>(plants.size()); ++i)
    errors.Run([&] {
      const auto t = static_cast<std::size_t>(i);
      VirtualRthsSummary r;
      try {
        r = rths.Run(options.scale, plants[t]);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(fmt::format("trial {}: {}", t + 1, e.what()));
      }
      TrialOutcome& o = s.outcomes[t];
      o.trial = t + 1;
      o.stable = r.stable;
      o.diverged = r.diverged;
      o.capacity_exceeded = r.capacity_exceeded;
      o.peak_specimen_force_n = r.peak_specimen_force_n;
      o.evaluation = r.evaluation;
      o.evaluation_message = r.evaluation_message;
    });
  errors.Rethrow();
  // The statistics, serially in trial order.
  std::array<double, 9> sum{}, sum2{}, top{};
  top.fill(-std::numeric_limits<double>::infinity());
  for (const TrialOutcome& o : s.outcomes) {
    s.unstable += o.stable ? 0 : 1;
    s.capacity_exceeded += o.capacity_exceeded ? 1 : 0;
    if (std::isfinite(o.peak_specimen_force_n))
      s.peak_specimen_force_n = std::isfinite(s.peak_specimen_force_n) ? std::max(s.peak_specimen_force_n, o.peak_specimen_force_n)
                                                                       : o.peak_specimen_force_n;
    const auto j = o.evaluation.Values();
    for (std::size_t c = 0; c < j.size(); ++c) {
      if (!std::isfinite(j[c])) continue;
      ++s.evaluated[c];
      sum[c] += j[c];
      top[c] = std::max(top[c], j[c]);
    }
  }
  std::array<double, 9> mean{}, std_dev{}, max{};
  for (std::size_t c = 0; c < 9; ++c) {
    const std::size_t n = s.evaluated[c];
    mean[c] = n > 0 ? sum[c] / static_cast<double>(n) : EvaluationCriteria::kNaN;
    max[c] = n > 0 ? top[c] : EvaluationCriteria::kNaN;
  }
  // The deviations from the mean in a second pass (no cancellation of sums of squares).
  for (const TrialOutcome& o : s.outcomes) {
    const auto j = o.evaluation.Values();
    for (std::size_t c = 0; c < j.size(); ++c)
      if (std::isfinite(j[c])) sum2[c] += (j[c] - mean[c]) * (j[c] - mean[c]);
  }
  for (std::size_t c = 0; c < 9; ++c)
    std_dev[c] = s.evaluated[c] >= 2 ? std::sqrt(sum2[c] / static_cast<double>(s.evaluated[c] - 1)) : EvaluationCriteria::kNaN;
  s.mean = EvaluationCriteria::FromValues(mean);
  s.std = EvaluationCriteria::FromValues(std_dev);
  s.max = EvaluationCriteria::FromValues(max);
  s.nominal = s.outcomes.front().evaluation;
  s.unstable_fraction = static_cast<double>(s.unstable) / static_cast<double>(s.trials);
  s.capacity_exceeded_fraction = static_cast<double>(s.capacity_exceeded) / static_cast<double>(s.trials);
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

void RecordEvaluationOptions::Validate() const {
  GroundMotionOptions go = ground_motion;
  go.sample_rate_hz = 1.0;  // the loop's rate replaces it
  go.Validate();
  trials.Validate();
}

RecordEvaluation EvaluateLoopRecord(const model::LoopDescription& loop, const std::optional<lti::TransferFunction>& compensator,
                                    const std::vector<PhysicalPlant>& plants, const GroundMotion& record, const RecordEvaluationOptions& options) {
  options.Validate();
  GroundMotionOptions go = options.ground_motion;
  go.sample_rate_hz = loop.compensator.sample_rate_hz;
  const GroundMotion excitation = PrepareGroundMotion(record, go);
  VirtualRthsOptions o;
  o.record_samples = RecordSamples(record, go);
  o.keep_histories = false;
  o.instrumentation_enabled = options.instrumentation_enabled;
  o.verdict.growth_threshold_per_s = options.growth_threshold_per_s;
  RecordEvaluation r;
  r.summary = EvaluateTrials(MakeVirtualRths(loop, compensator, excitation, o), plants, options.trials);
  r.ground_motion_scale = GroundMotionScaleFactor(record, go);
  r.pga_m_s2 = excitation.PeakAcceleration();
  r.record_samples = o.record_samples;
  r.sample_rate_hz = go.sample_rate_hz;
  r.instrumented = loop.instrumentation.present && options.instrumentation_enabled;
  if (options.keep_nominal_histories) {
    // The same set-up keeping histories: the run is deterministic, so its criteria are trial 1's.
    o.keep_histories = true;
    r.nominal_run = MakeVirtualRths(loop, compensator, excitation, o).Run(options.trials.scale, plants.front());
  }
  return r;
}

std::string EvaluationSummary::BriefReport() const {
  return fmt::format("{} trials: {} unstable ({:.1f} %), force capacity exceeded in {} ({:.1f} %); nominal J1 {} ms, J2 {} %, J4 {} %, {:.2f} s",
                     trials, unstable, 100.0 * unstable_fraction, capacity_exceeded, 100.0 * capacity_exceeded_fraction,
                     FormatCriterion(1, nominal.J1), FormatCriterion(2, nominal.J2), FormatCriterion(4, nominal.J4), solve_time_s);
}

std::string EvaluationSummary::FullReport() const {
  static const char* const kNames[9] = {"J1 tracking delay [ms]", "J2 tracking error, std [%]", "J3 tracking error, peak [%]",
                                        "J4 storey 1, std [%]",   "J5 storey 1, peak [%]",      "J6 storey 2, std [%]",
                                        "J7 storey 3, std [%]",   "J8 storey 2, peak [%]",      "J9 storey 3, peak [%]"};
  std::string out = fmt::format("  {:<28} {:>9} {:>9} {:>9} {:>9} {:>7}\n", "criterion", "nominal", "mean", "std", "max", "trials");
  const auto a = nominal.Values(), b = mean.Values(), c = std.Values(), d = max.Values();
  for (std::size_t i = 0; i < 9; ++i) {
    const int j = static_cast<int>(i) + 1;
    out += fmt::format("  {:<28} {:>9} {:>9} {:>9} {:>9} {:>7}\n", kNames[i], FormatCriterion(j, a[i]), FormatCriterion(j, b[i]),
                       FormatCriterion(j, c[i]), FormatCriterion(j, d[i]), evaluated[i]);
  }
  return out;
}

}  // namespace rths::simulation
