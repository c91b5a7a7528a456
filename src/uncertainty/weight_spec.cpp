#include "uncertainty/weight_spec.hpp"

#include <stdexcept>

#include <fmt/format.h>

#include "uncertainty/box_envelope.hpp"
#include "uncertainty/weight_fit.hpp"

namespace rths::uncertainty {

std::optional<int> FittedWeightOrder(const std::string& spec) {
  const std::string fitted = "fitted:";
  if (spec.compare(0, fitted.size(), fitted) != 0) return std::nullopt;
  const std::string digits = spec.substr(fitted.size());
  if (!(digits.size() == 1 && digits[0] >= '1' && digits[0] <= '4'))
    throw std::invalid_argument("weight '" + spec + "': the order of a fitted weight must be 1, 2, 3 or 4 (fitted:N)");
  return digits[0] - '0';
}

Weight MakeWeight(const std::string& spec, const model::ParameterBox& box, const PaperWeightOptions& paper) {
  return ChooseWeight(spec, box, paper).weight;
}

WeightChoice ChooseWeight(const std::string& spec, const model::ParameterBox& box, const PaperWeightOptions& paper) {
  if (spec == "paper") return {PaperWeight(box.nominal(), paper), std::nullopt};
  if (spec == "envelope") return {VertexEnvelopeWeight(box), std::nullopt};
  if (spec == "box-envelope") return {BoxEnvelopeWeight(box), std::nullopt};
  if (const auto order = FittedWeightOrder(spec)) {
    // The chained fit of FitWeights (orders 1..N), as `rths weight --order N` reports it.
    std::vector<int> orders;
    for (int k = 1; k <= *order; ++k) orders.push_back(k);
    const auto fits = FitWeights(box, orders);
    double time_s = 0.0;
    for (const auto& fit : fits) time_s += fit.solve_time_s;
    const WeightFitSummary& fit = fits.back();
    // The fit covers the vertex envelope on its dense grid, not the interior of the box.
    return {fit.weight().WithCoverage(false, fmt::format("fitted to the 16-vertex envelope: {} on the dense grid ({}); interior plants "
                                                         "may exceed it",
                                                         fit.certified ? "certified" : "NOT certified", to_string(fit.status))),
            fit, time_s};
  }
  throw std::invalid_argument("weight '" + spec + "': must be paper, envelope, box-envelope or fitted:N with N in 1..4");
}

}  // namespace rths::uncertainty
