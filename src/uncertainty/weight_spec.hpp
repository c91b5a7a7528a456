#pragma once
/// @file
/// Weights named on the command line and in study files.

#include <optional>
#include <string>

#include "model/servo_model.hpp"
#include "uncertainty/weight.hpp"
#include "uncertainty/weight_fit.hpp"

namespace rths::uncertainty {

/// The order N of a `fitted:N` spec; nullopt for any other name. Throws std::invalid_argument
/// when the order is not 1, 2, 3 or 4.
std::optional<int> FittedWeightOrder(const std::string& spec);

/// The weight named by `spec`: `paper` (Eq. 14 with options.pole_rule), `envelope` (the
/// worst-case vertex envelope of the box), `box-envelope` (the true envelope over the whole box,
/// certified: BoxEnvelopeWeight), `fitted:N` (N = 1..4: the rational weight of order N
/// fitted with default options, the last of FitWeights(box, {1..N}), named "fitted:N"; this runs
/// Ipopt, about 0.1-1 s; its coverage() carries the fit's `certified` flag and status). Throws std::invalid_argument for an unknown name or order, listing the
/// accepted ones.
Weight MakeWeight(const std::string& spec, const model::ParameterBox& box, const PaperWeightOptions& paper = {});

/// The weight named by `spec` (as MakeWeight) and, for `fitted:N`, the summary of its fit
/// (coefficients, certification, time), so that outputs can say which weight they used.
struct WeightChoice {
  Weight weight;
  std::optional<WeightFitSummary> fit;  ///< the fit of order N for fitted:N, else empty
  double fit_time_s = 0.0;  ///< wall time of the chained fits of orders 1..N together [s]; 0 without a fit
};
WeightChoice ChooseWeight(const std::string& spec, const model::ParameterBox& box, const PaperWeightOptions& paper = {});

}  // namespace rths::uncertainty
