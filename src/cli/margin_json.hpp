#pragma once
/// @file
/// JSON of a margin curve (the `rths margin` contract; README documents the fields).

#include <nlohmann/json.hpp>

#include "stability/margin_curve.hpp"

namespace rths::cli {

/// {"term", "weight", "compensator", "solve_time_s", "points": [{"fn_hz", "nominal",
/// "nominal_crossing_hz", "robust": {"ratio", "weight", "critical_frequency_hz"},
/// "parametric_exact": {"ratio", "crossing_frequency_hz", "destabilising": {a3..a0}, "vertex"},
/// "critical_frequency_hz"}]}
nlohmann::json MarginCurveToJson(const stability::MarginCurveSummary& summary);

}  // namespace rths::cli
