#pragma once
/// @file
/// The specimen terms as the symbolic module knows them (it sits below `model`).

namespace rths::symbolic {

/// The specimen term of the symbolic loop; mirrors model::SpecimenTerm.
enum class SymbolicTerm { kStiffness, kMass, kDamping };

}  // namespace rths::symbolic
