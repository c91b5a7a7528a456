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

/// The weight named by `spec` on an Eq. 13 box: `paper` (Eq. 14 with options.pole_rule) or
/// `envelope` (the worst-case vertex envelope of the box). `box-envelope` and `fitted:N` are the
/// loop's (stability::ChooseLoopWeight: one branch and bound and one fit for every box) and are
/// refused here, as is an unknown name or order (std::invalid_argument, listing the accepted ones).
Weight MakeWeight(const std::string& spec, const model::ParameterBox& box, const PaperWeightOptions& paper = {});

/// A weight and, for `fitted:N` (stability::ChooseLoopWeight, FitEnvelopeWeights), the summary of
/// its fit (coefficients, certification, time), so that outputs can say which weight they used.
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
