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
  // The true envelope of the box and the weights fitted to it are the loop's
  // (stability::ChooseLoopWeight): one branch and bound and one fit for every box, however it is
  // written. BoxEnvelopeWeight stays the Eq. 13 box's own algorithm, the tests' reference.
  if (spec == "box-envelope" || FittedWeightOrder(spec))
    throw std::invalid_argument("weight '" + spec + "' on an Eq. 13 box: the true envelope and the weights fitted to it are the loop's "
                                "(stability::ChooseLoopWeight on model::LoopDescription::FromServo)");
  throw std::invalid_argument("weight '" + spec + "': must be paper or envelope on an Eq. 13 box (box-envelope and fitted:N with N in 1..4 "
                              "on its loop)");
}

}  // namespace rths::uncertainty
