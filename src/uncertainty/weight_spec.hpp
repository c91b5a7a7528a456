#pragma once
/// @file
/// Weights named on the command line and in study files.

#include <string>

#include "model/servo_model.hpp"
#include "uncertainty/weight.hpp"

namespace rths::uncertainty {

/// The weight named by `spec`: `paper` (Eq. 14 with options.pole_rule), `envelope` (the
/// worst-case vertex envelope of the box), `box-envelope` (the true envelope over the whole box,
/// certified: BoxEnvelopeWeight), `fitted:N` (N = 1..4: the rational weight of order N
/// fitted with default options, the last of FitWeights(box, {1..N}), named "fitted:N"; this runs
/// Ipopt, about 0.1-1 s; its coverage() carries the fit's `certified` flag and status). Throws std::invalid_argument for an unknown name or order, listing the
/// accepted ones.
Weight MakeWeight(const std::string& spec, const model::ParameterBox& box, const PaperWeightOptions& paper = {});

}  // namespace rths::uncertainty
