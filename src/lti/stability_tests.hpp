#pragma once
/// @file
/// Hurwitz (continuous-time) and Schur (discrete-time) stability tests for real polynomials.

#include "lti/polynomial.hpp"

namespace rths::lti {

/// True when every root of p lies in the open left half-plane.
///
/// Routh's array on the polynomial in the scaled variable @f$ s = k\sigma @f$ with
/// @f$ k = |c_0/c_n|^{1/n} @f$, which brings the coefficients of the servo loops (spanning ten
/// orders of magnitude) to order one. Routh's criterion is exact: the count of sign changes in the
/// first column equals the number of right-half-plane roots. A zero (or, relative to the
/// row it is computed from, negligibly small: below `relative_zero` of the row's magnitude) pivot
/// means a root on or numerically indistinguishable from the imaginary axis; the test then
/// answers "not stable", so it errs on the side of "unstable" at the boundary.
bool IsHurwitz(const Polynomial& p, double relative_zero = 1e-12);

/// True when every root of p lies strictly inside the unit circle. Maps z = (1 + w)/(1 - w),
/// multiplies by (1 - w)^n and applies IsHurwitz; a root at z = -1 becomes a degree loss and
/// is reported as not stable.
bool IsSchur(const Polynomial& p, double relative_zero = 1e-12);

/// The largest real part of the roots (the stability abscissa), from Polynomial::Roots().
double SpectralAbscissa(const Polynomial& p);

/// The largest root magnitude (the spectral radius), from Polynomial::Roots().
double SpectralRadius(const Polynomial& p);

}  // namespace rths::lti
