#include "model/structure.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace rths::model {

void Structure::Validate() const {
  if (!std::isfinite(natural_frequency_hz) || !(natural_frequency_hz > 0.0))
    throw std::invalid_argument(fmt::format("natural frequency fn = {:g} Hz: must be finite and > 0", natural_frequency_hz));
  if (!std::isfinite(damping_ratio) || !(damping_ratio > 0.0 && damping_ratio < 1.0))
    throw std::invalid_argument(fmt::format("damping ratio = {:g}: must be in (0, 1)", damping_ratio));
}

std::string to_string(SpecimenTerm term) {
  switch (term) {
    case SpecimenTerm::kStiffness: return "stiffness";
    case SpecimenTerm::kMass: return "mass";
    case SpecimenTerm::kDamping: return "damping";
  }
  return "?";
}

SpecimenTerm ParseSpecimenTerm(const std::string& text) {
  if (text == "stiffness") return SpecimenTerm::kStiffness;
  if (text == "mass") return SpecimenTerm::kMass;
  if (text == "damping") return SpecimenTerm::kDamping;
  throw std::invalid_argument("specimen term '" + text + "': must be one of stiffness, mass, damping");
}

std::vector<SpecimenTerm> AllSpecimenTerms() { return {SpecimenTerm::kStiffness, SpecimenTerm::kMass, SpecimenTerm::kDamping}; }

lti::Polynomial StructureDenominator(const Structure& st) {
  const double w = st.omega_n();
  return lti::Polynomial{w * w, 2.0 * st.damping_ratio * w, 1.0};
}

lti::Polynomial SpecimenPolynomial(const Structure& st, SpecimenTerm term) {
  const double w = st.omega_n();
  switch (term) {
    case SpecimenTerm::kStiffness: return lti::Polynomial{w * w};
    case SpecimenTerm::kMass: return lti::Polynomial{0.0, 0.0, 1.0};
    case SpecimenTerm::kDamping: return lti::Polynomial{0.0, 2.0 * st.damping_ratio * w};
  }
  return {};
}

}  // namespace rths::model
