#pragma once
/// @file
/// JSON of a margin curve (the `rths margin` contract; README documents the fields).

#include <nlohmann/json.hpp>

#include "compensation/compensator.hpp"
#include "stability/robust_bounds.hpp"

namespace rths::cli {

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
