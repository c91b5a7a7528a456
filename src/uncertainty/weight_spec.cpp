#include "uncertainty/weight_spec.hpp"

#include <stdexcept>

namespace rths::uncertainty {

Weight MakeWeight(const std::string& spec, const model::ParameterBox& box, const PaperWeightOptions& paper) {
  if (spec == "paper") return PaperWeight(box.nominal(), paper);
  if (spec == "envelope") return VertexEnvelopeWeight(box);
  throw std::invalid_argument("weight '" + spec + "': must be paper or envelope");
}

}  // namespace rths::uncertainty
