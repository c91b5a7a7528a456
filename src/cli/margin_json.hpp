#pragma once
/// @file
/// JSON of a margin curve (the `rths margin` contract; README documents the fields).

#include <nlohmann/json.hpp>

#include "compensation/compensator.hpp"
#include "stability/margin_curve.hpp"
#include "stability/sampled_data_margin.hpp"

namespace rths::cli {

/// {"term", "weight", "compensator", "solve_time_s", "points": [{"fn_hz", "nominal",
/// "nominal_crossing_hz", "robust": {"ratio", "weight", "critical_frequency_hz"},
/// "parametric_exact": {"ratio", "crossing_frequency_hz", "destabilising": {a3..a0}, "vertex"},
/// "critical_frequency_hz"}]}
nlohmann::json MarginCurveToJson(const stability::MarginCurveSummary& summary);
/// One point's "sampled_data" object: ratio, crossing_frequency_hz, status, scheme,
/// sample_rate_hz, relative_difference_from_tustin, disagrees_over_5_percent.
nlohmann::json SampledDataToJson(const stability::SampledDataComparisonRow& row);

/// A margin's `robust_parametric` block: {"lower_bound" (certified over the whole box),
/// "upper_bound" (the margin of "worst_parameters", unstable just above), "gap", "relative_gap",
/// "limited", "worst_parameters", "crossing_frequency_hz", "method", "certified", "status",
/// "message", "boxes", "plants_evaluated"} (deterministic: no timings).
nlohmann::json RobustParametricToJson(const stability::RobustBoundSummary& bounds);

/// The `rths compensator` contract: {"kind", "inputs": {"sample_rate_hz", "delay_steps",
/// "delay_s", "beta", "gamma", "w1", "w2", "allow_unstable"}, "discrete": {"num", "den"}
/// (descending powers of z), "continuous_tustin": {"num", "den"} (descending powers of s),
/// "dc_gain", "agreement_limit_hz", "latex"} (the documented fields, no more).
nlohmann::json CompensatorToJson(const compensation::Compensator& compensator);

}  // namespace rths::cli
