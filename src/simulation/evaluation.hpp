#pragma once
/// @file
/// The RTHS benchmark's procedure for one loop under one record: the virtual RTHS of the nominal
/// plant (trial 1) and of plants drawn from the loop file's distributions, each judged by the
/// criteria J1-J9 and the stability verdict, reproducibly for any number of threads.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/loop_description.hpp"
#include "simulation/evaluation_criteria.hpp"
#include "simulation/ground_motion.hpp"
#include "simulation/virtual_rths.hpp"

namespace rths::simulation {

/// The physical plants of `trials` trials of a loop file: trial 1 the nominal plant, trial t >= 2
/// the loop Monte Carlo's sample t - 2 of `seed` (stability::DrawParameters over
/// stability::LoopDistributions: a parameter with a sigma from its normal law, truncated to its
/// range when it has both; a range-only parameter uniform over its range; the Eq. 13 coefficient
/// box uniform), so that `rths montecarlo --loop --seed` draws the same plants first. Every plant
/// is the actuator and the physical specimen at the drawn values (PhysicalPlantAt); the numerical
/// substructure is not part of it and stays the nominal partition. `values`, when given, receives
/// the parameter values of each trial. Throws std::invalid_argument for trials = 0, or trials > 1
/// with nothing uncertain. Evaluates the loop file's expressions: call it serially.
std::vector<PhysicalPlant> TrialPlants(const model::LoopDescription& loop, std::size_t trials, std::uint64_t seed,
                                       std::vector<model::ParameterValues>* values = nullptr);

/// Settings of EvaluateTrials.
struct EvaluationOptions {
  double scale = 1.0;  // the specimen scale of every trial (MDOF lambda, SDOF ratio p)
  int threads = 0;     // OpenMP threads (0 = OpenMP's default); the results do not depend on it
  void Validate() const;
};

/// One trial.
struct TrialOutcome {
  std::size_t trial = 0;  ///< 1-based; trial 1 is the nominal plant
  bool stable = true;
  bool diverged = false;
  bool capacity_exceeded = false;
  double peak_specimen_force_n = EvaluationCriteria::kNaN;
  EvaluationCriteria evaluation;  ///< NaN where the run gave none (evaluation_message says why)
  std::string evaluation_message;
};

/// The trials of one loop under one record.
struct EvaluationSummary {
  std::size_t trials = 0;
  std::size_t unstable = 0;           ///< trials whose verdict is unstable
  std::size_t capacity_exceeded = 0;  ///< trials whose specimen force exceeded the force capacity
  double unstable_fraction = 0.0;
  double capacity_exceeded_fraction = 0.0;
  EvaluationCriteria nominal;  ///< trial 1's criteria
  /// Over the trials where a criterion is finite (a trial that diverged before the record's end
  /// has none): its mean, its sample standard deviation (N - 1; NaN for fewer than two trials) and
  /// its largest value.
  EvaluationCriteria mean, std, max;
  std::array<std::size_t, 9> evaluated{};  ///< the number of trials behind each criterion's statistics
  double peak_specimen_force_n = EvaluationCriteria::kNaN;  ///< max over the trials [N]; NaN for SDOF
  std::vector<TrialOutcome> outcomes;  ///< every trial, in trial order
  int threads = 0;
  double solve_time_s = 0.0;
  std::string BriefReport() const;
  /// The benchmark's layout: one row per criterion, nominal, mean, std and max.
  std::string FullReport() const;
};

/// Runs `rths` once per plant (plants[0] is trial 1) at options.scale, in parallel; each trial is a
/// function of its plant only (the same sensor noise realisation in every trial, as the
/// benchmark's noise blocks with fixed seeds), so the summary does not depend on the number of
/// threads. Throws std::invalid_argument for no plant or bad options, and rethrows the first
/// error of a trial (std::invalid_argument naming the trial).
EvaluationSummary EvaluateTrials(const VirtualRths& rths, const std::vector<PhysicalPlant>& plants,
                                 const EvaluationOptions& options = {});

/// Settings of EvaluateLoopRecord.
struct RecordEvaluationOptions {
  /// How the raw record becomes the excitation (scale or target PGA, free-vibration pad);
  /// sample_rate_hz is not used: the excitation runs at the loop's rate.
  GroundMotionOptions ground_motion;
  bool instrumentation_enabled = true;  // false: ideal sensors and converters, whatever the loop's [instrumentation]
  double growth_threshold_per_s = 0.0;  // the verdict calls a run stable when the free vibration grows slower than this [1/s]
  /// Also run the nominal plant (trial 1) once more keeping its time histories
  /// (RecordEvaluation::nominal_run); the trials themselves keep none.
  bool keep_nominal_histories = false;
  EvaluationOptions trials;  // specimen scale and threads of EvaluateTrials
  /// Throws std::invalid_argument naming the field, its value and the rule (the verdict's settings
  /// are checked by the virtual RTHS).
  void Validate() const;
};

/// One loop under one record: the trials and what the record became.
struct RecordEvaluation {
  EvaluationSummary summary;
  double ground_motion_scale = 1.0;  ///< the factor the record was multiplied by (GroundMotionScaleFactor)
  double pga_m_s2 = 0.0;             ///< the excitation's peak ground acceleration [m/s^2]
  std::size_t record_samples = 0;    ///< samples of the record in the excitation, which the criteria cover (RecordSamples)
  double sample_rate_hz = 0.0;       ///< the loop's rate, the excitation's [Hz]
  bool instrumented = false;         ///< the loop's sensors and converters were simulated
  /// The nominal trial with its time histories (RecordEvaluationOptions::keep_nominal_histories); its
  /// criteria equal summary.nominal.
  std::optional<VirtualRthsSummary> nominal_run;
};

/// `rths evaluate`'s procedure for one loop file under one record: the record prepared at the
/// loop's rate (PrepareGroundMotion), the loop's virtual RTHS with the series compensator C(z)
/// (`compensator`, discrete at the loop's rate, or empty) and the loop's instrumentation unless
/// disabled (MakeVirtualRths), and EvaluateTrials over `plants` (TrialPlants of the loop), the
/// criteria over the record's own samples. Throws std::invalid_argument as those do.
RecordEvaluation EvaluateLoopRecord(const model::LoopDescription& loop, const std::optional<lti::TransferFunction>& compensator,
                                    const std::vector<PhysicalPlant>& plants, const GroundMotion& record,
                                    const RecordEvaluationOptions& options = {});

}  // namespace rths::simulation
