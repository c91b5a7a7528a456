#pragma once
/// @file
/// Weights named on the command line and in study files.

#include <string>

#include "model/servo_model.hpp"
#include "uncertainty/weight.hpp"

namespace rths::uncertainty {

/// The weight named by `spec`: `paper` (Eq. 14 with options.pole_rule), `envelope` (the
/// worst-case vertex envelope of the box). Throws std::invalid_argument for an unknown name,
/// listing the accepted ones.
Weight MakeWeight(const std::string& spec, const model::ParameterBox& box, const PaperWeightOptions& paper = {});

}  // namespace rths::uncertainty
