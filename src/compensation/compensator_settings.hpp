#pragma once
/// @file
/// The one path from a user's compensator settings (a command's flags, a study's keys) to
/// CompensatorOptions, with one default for the delay: the estimated delay of the actuator at hand.

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "compensation/compensator.hpp"
#include "model/servo_model.hpp"

namespace rths::compensation {

/// How the delay of a compensator was chosen.
enum class DelaySource {
  kNone,            ///< no compensator, or a custom C(z): no delay to choose
  kSteps,           ///< given in samples
  kSeconds,         ///< given in seconds
  kEstimated,       ///< not given: the estimated delay of the servo, rounded to whole samples (the default)
  kEstimatedExact,  ///< asked as "auto": the estimated delay tau of the servo as is (LAE uses it unrounded)
};
/// none | steps | seconds | estimated | estimated_exact.
std::string to_string(DelaySource source);

/// A compensator as a user asks for it. The delay is given at most one way; when it is not given,
/// it is the estimated delay of the servo at hand (EstimateDelay, rounded to whole samples), never
/// a fixed number of steps that belongs to another actuator.
struct CompensatorSettings {
  CompensatorKind kind = CompensatorKind::kNone;  // which compensator
  std::optional<int> delay_steps;  // the delay in controller samples, >= 1, when given
  std::optional<double> delay_s;   // the delay tau [s], > 0, when given
  bool estimate_exact = false;     // true: tau = the estimated delay, unrounded ("--delay auto", "estimate_delay = true")
  double sample_rate_hz = 2000.0;  // controller sample rate [Hz], finite and > 0
  double beta = 0.0;               // LAE Newmark beta, [0, 0.5]
  double gamma = 0.5;              // LAE Newmark gamma, [0.5, 1]
  double w1 = 3.0;                 // PLC weighting W1 (Eq. 19)
  double w2 = 2.0;                 // PLC weighting W2 (Eq. 19)
  bool allow_unstable = false;     // build an unstable PLC anyway
  std::vector<double> numerator_z;    // kCustom: C(z) numerator, descending powers of z
  std::vector<double> denominator_z;  // kCustom: C(z) denominator, descending powers of z
  DelayEstimateOptions estimate;   // the rule of the estimate (its sample_rate_hz is replaced by sample_rate_hz)
  /// Throws std::invalid_argument naming the field when the delay is given more than one way or
  /// is out of range, or the sample rate is not positive.
  void Validate() const;
};

/// The options a CompensatorSettings resolves to, and how the delay was chosen.
struct CompensatorChoice {
  CompensatorOptions options;            ///< ready for MakeCompensator
  DelaySource source = DelaySource::kNone;
  std::optional<DelayEstimate> estimate;  ///< the servo's estimate when the delay was estimated
  /// One phrase for tables: "LAE, 25 steps = 12.5 ms, estimated", "IC, 18 steps = 9 ms, given",
  /// "LAE, tau = 11.85 ms (23.7 steps), estimated", "none".
  std::string Describe() const;
};

/// Resolves a user's settings for this servo: the delay as given, else its estimate (see
/// CompensatorSettings). Validates the settings and the resulting options.
CompensatorChoice CompensatorOptionsFor(const model::ServoModel& servo, const CompensatorSettings& settings);
/// The same for any actuator G(s) e^{-s tau} (a loop file's): its estimated delay, transport delay included.
CompensatorChoice CompensatorOptionsFor(const lti::TransferFunction& actuator, double transport_delay_s, const CompensatorSettings& settings);
/// The same without a servo: the delay must be given (steps or seconds), or the kind needs none;
/// otherwise throws std::invalid_argument saying that the estimate needs a servo model.
CompensatorChoice CompensatorOptionsFor(const CompensatorSettings& settings);

/// "none", "LAE", "IC", "PLC", "custom C(z)": the compensator's name for tables and legends.
std::string CompensatorLabel(CompensatorKind kind);

}  // namespace rths::compensation
