#pragma once
/// @file
/// The SDOF structure and the specimen term (Eqs. 10, 11, 23-26).

#include <string>
#include <vector>

#include "lti/constants.hpp"
#include "lti/polynomial.hpp"

namespace rths::model {

/// A single-degree-of-freedom structure, normalised by its mass.
struct Structure {
  double natural_frequency_hz = 1.0;  // natural frequency of the whole structure [Hz], > 0
  double damping_ratio = 0.02;        // viscous damping ratio xi, in (0, 1); the paper uses 0.02
  /// Throws std::invalid_argument naming the field unless fn > 0 (finite) and 0 < xi < 1.
  void Validate() const;
  double omega_n() const { return 2.0 * lti::kPi * natural_frequency_hz; }
};

/// Which physical property of the structure the specimen carries.
enum class SpecimenTerm { kStiffness, kMass, kDamping };

std::string to_string(SpecimenTerm term);
/// Parses stiffness|mass|damping; throws std::invalid_argument naming the accepted values.
SpecimenTerm ParseSpecimenTerm(const std::string& text);
std::vector<SpecimenTerm> AllSpecimenTerms();

/// The numerical substructure's denominator is @f$ D_0(s) - p N(s) @f$, with
/// @f$ D_0 = s^2 + 2\xi\omega_n s + \omega_n^2 @f$ and the specimen polynomial N(s):
/// @f$ \omega_n^2 @f$ (stiffness, Eq. 11), @f$ s^2 @f$ (mass, Eq. 24) or
/// @f$ 2\xi\omega_n s @f$ (damping, Eq. 26). N(s) is also the specimen's force per unit
/// achieved displacement (per unit mass), so the loop is @f$ L = p N G_s / (D_0 - p N) @f$.
lti::Polynomial StructureDenominator(const Structure& structure);
lti::Polynomial SpecimenPolynomial(const Structure& structure, SpecimenTerm term);

}  // namespace rths::model
