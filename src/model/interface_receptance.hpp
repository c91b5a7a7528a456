#pragma once
/// @file
/// The interface receptance of an MDOF numerical substructure.

#include "lti/polynomial.hpp"
#include "lti/transfer_function.hpp"
#include "model/loop_description.hpp"

namespace rths::model {

/// @f$ H(s) = \left[(M_n s^2 + C_n s + K_n)^{-1}\right]_{ii} = \mathrm{adj}_{ii} / \det @f$: the
/// displacement of the interface DOF i per unit force there, for the numerical substructure
/// (M_n, C_n, K_n) = the structure minus the specimen impedance m s^2 + c s + k at (i, i).
/// Both polynomials come from eigenvalues of the first-order (companion) form, scaled by
/// det(M_n) and by the minor's det, so they are exact up to rounding for any number of DOF.
lti::TransferFunction InterfaceReceptance(const MdofStructure& structure, const lti::Polynomial& specimen_impedance);

/// det(M s^2 + C s + K) as a polynomial in s (degree 2n; 1 for n = 0). M must be invertible.
lti::Polynomial QuadraticMatrixDeterminant(const Eigen::MatrixXd& mass, const Eigen::MatrixXd& damping, const Eigen::MatrixXd& stiffness);

}  // namespace rths::model
