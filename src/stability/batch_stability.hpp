#pragma once
/// @file
/// A batch closed-loop stability kernel for many servo models at one ratio: the characteristic
/// polynomial is built directly from the sampled servo coefficients (it is affine in them) and
/// tested with a scaled Routh array of the exact degree.

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "lti/polynomial.hpp"
#include "model/rths_loop.hpp"

namespace rths::stability {

/// The largest characteristic-polynomial degree the kernel handles (6 without a compensator,
/// 6 + deg(C_d) with a continuous compensator).
inline constexpr int kMaxBatchDegree = 24;

/// Default relative pivot threshold of the Routh test: a first-column entry not above this
/// fraction of its row's largest magnitude is taken as a root on (or numerically
/// indistinguishable from) the imaginary axis, hence "not stable". 1e-12 leaves about four
/// decimal orders above the rounding error of a well-scaled Routh array of degree <= 24
/// (about n * 1e-16), so a computed "stable" is never a rounding artefact.
inline constexpr double kDefaultRouthRelativeZero = 1e-12;

/// Routh-Hurwitz test of a real polynomial of exact degree `degree` (1 <= degree <=
/// kMaxBatchDegree) from its ascending coefficients. True when all roots lie in the open left
/// half-plane. No scaling is applied here: the caller passes coefficients of order one (see
/// BatchCharacteristic). Errs on the side of "not stable" near the boundary, see
/// kDefaultRouthRelativeZero.
bool RouthHurwitzStable(const double* ascending, int degree, double relative_zero = kDefaultRouthRelativeZero);

/// Options of BatchCharacteristic.
struct BatchStabilityOptions {
  /// Routh pivot threshold relative to the row magnitude (see kDefaultRouthRelativeZero), in (0, 1e-3].
  double relative_zero = kDefaultRouthRelativeZero;
  /// Throws std::invalid_argument naming the field unless it is in range.
  void Validate() const;
};

/// The closed-loop characteristic polynomial of the loop of Fig. 4 at a fixed ratio p, as an
/// affine function of the servo coefficients. With @f$ Q = (D_0 - pN)\,C_d @f$,
/// @f[ \chi(s) = Q s^4 + a_3 Q s^3 + a_2 Q s^2 + a_1 Q s + a_0 (Q + p N C_n), @f]
/// which is model::AffineLoop::Characteristic(p) of the loop with that servo. The polynomial is
/// held in the scaled variable @f$ \sigma = s / k @f$ (k = AffineLoop::frequency_scale of the
/// nominal loop) and normalised to a largest coefficient of one, so every sample of a
/// +/-10 % box has coefficients of order one; scaling by positive numbers leaves Routh's
/// signs, hence the verdict, unchanged.
///
/// Samples are given as multipliers @f$ m_k = a_k / a_k^{nom} @f$ of the nominal servo of the
/// loop, in {a3, a2, a1, a0} order (1 = nominal).
class BatchCharacteristic {
 public:
  /// Throws std::invalid_argument when the degree exceeds kMaxBatchDegree or the options are invalid.
  BatchCharacteristic(const model::RthsLoop& loop, double ratio, const BatchStabilityOptions& options = {});

  int degree() const { return degree_; }
  double ratio() const { return ratio_; }
  /// k in s = k sigma [rad/s].
  double frequency_scale() const { return frequency_scale_; }
  /// The nominal servo coefficients {a3, a2, a1, a0} the multipliers refer to.
  const std::array<double, 4>& nominal() const { return nominal_; }

  /// Writes the degree + 1 ascending coefficients of the scaled, normalised chi(sigma).
  void Coefficients(const std::array<double, 4>& multipliers, double* ascending) const;
  /// The scaled, normalised chi(sigma) as a polynomial.
  lti::Polynomial ScaledPolynomial(const std::array<double, 4>& multipliers) const;
  /// True when the closed loop with this servo sample is stable.
  bool IsStable(const std::array<double, 4>& multipliers) const;
  /// The spectral abscissa (largest real part of the closed-loop poles) [rad/s], from the
  /// eigenvalues of the companion matrix of the scaled polynomial. For reporting, not the verdict.
  double SpectralAbscissa(const std::array<double, 4>& multipliers) const;

  /// Tests `count` samples given as four arrays of multipliers (structure of arrays). Writes 1
  /// (stable) or 0 to `stable` when it is not null; returns the number of unstable samples.
  std::size_t CountUnstable(const double* m3, const double* m2, const double* m1, const double* m0, std::size_t count,
                            std::uint8_t* stable = nullptr) const;

 private:
  int degree_ = 0;
  double ratio_ = 0.0;
  double frequency_scale_ = 1.0;
  double relative_zero_ = kDefaultRouthRelativeZero;
  std::array<double, 4> nominal_{};
  // chi = base + sum_k m_k basis[k], ascending coefficients in sigma, padded to kMaxBatchDegree + 1.
  std::array<double, kMaxBatchDegree + 1> base_{};
  std::array<std::array<double, kMaxBatchDegree + 1>, 4> basis_{};
};

}  // namespace rths::stability
