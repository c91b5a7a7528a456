#pragma once
/// @file
/// Weights named on the command line and in study files.

#include <optional>
#include <string>
#include <vector>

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
/// fitted with default options to the true envelope of the box, the last of
/// FitEnvelopeWeights(BoxEnvelopeWeight(box), N), named "fitted:N"; this runs Ipopt, about
/// 0.5-2 s; its covers_box() is the fit's `certified` flag and coverage() says so with its status). Throws std::invalid_argument for an unknown name or order, listing the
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

/// Ipopt's chained fits of orders 1..max_order (in 1..4; FitWeights) to `target`, the box's true
/// envelope: one WeightChoice per order, covering the box where its fit is certified on the dense
/// grid; each carries the whole chain's time. The one fit of every `fitted:N` weight.
std::vector<WeightChoice> FitEnvelopeWeights(const Weight& target, int max_order, const WeightFitOptions& options = {});

}  // namespace rths::uncertainty
