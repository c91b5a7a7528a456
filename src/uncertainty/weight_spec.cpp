#include "uncertainty/weight_spec.hpp"

#include <chrono>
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

std::vector<WeightChoice> FitEnvelopeWeights(const Weight& target, int max_order, const WeightFitOptions& options) {
  if (max_order < 1 || max_order > 4) throw std::invalid_argument(fmt::format("FitEnvelopeWeights: order {} must be in 1..4", max_order));
  const auto start = std::chrono::steady_clock::now();
  std::vector<int> orders;
  for (int k = 1; k <= max_order; ++k) orders.push_back(k);
  const auto fits = FitWeights([target](double w) { return target.Magnitude(w); }, orders, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::vector<WeightChoice> out;
  for (const auto& fit : fits)
    out.push_back({fit.weight().WithCoverage(fit.certified, fmt::format("fitted by Ipopt to the true envelope of the box: {} on the dense grid ({})",
                                                                        fit.certified ? "certified" : "NOT certified", to_string(fit.status))),
                   fit, seconds});
  return out;
}

WeightChoice ChooseWeight(const std::string& spec, const model::ParameterBox& box, const PaperWeightOptions& paper) {
  if (spec == "paper") return {PaperWeight(box.nominal(), paper), std::nullopt};
  if (spec == "envelope") return {VertexEnvelopeWeight(box), std::nullopt};
  if (spec == "box-envelope") return {BoxEnvelopeWeight(box), std::nullopt};
  // The chained fit of orders 1..N to the true envelope of the box, the weight `rths weight --order N`
  // and every loop's `fitted:N` are (stability::ChooseLoopWeight): one fitted:N whichever way the
  // box is given.
  if (const auto order = FittedWeightOrder(spec)) return FitEnvelopeWeights(BoxEnvelopeWeight(box), *order).back();
  throw std::invalid_argument("weight '" + spec + "': must be paper, envelope, box-envelope or fitted:N with N in 1..4");
}

}  // namespace rths::uncertainty
