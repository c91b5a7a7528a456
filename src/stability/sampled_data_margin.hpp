#pragma once
/// @file
/// The exact sampled-data nominal margin: the RTHS loop analysed in z, without Tustin's
/// approximation of the compensator or any continuous model of the numerical substructure. Any
/// loop's discrete loop is built by stability::BuildSdofSampledDataLoop or BuildMdofSampledDataLoop
/// (sampled_data_scale_margin.hpp); the Eq. 1 servo's own construction is the tests' reference
/// (tests/support/eq1_sampled_data.hpp).

#include <string>

#include "lti/transfer_function.hpp"
#include "stability/margins.hpp"

namespace rths::stability {

/// The closed-loop characteristic polynomial in z, affine in the ratio p:
/// @f$ \chi(z; p) = A(z) + p B(z) @f$ with, for the substructure Z/(Q_0 - p Q_p), compensator
/// C_n/C_d, ZOH servo G_n/G_d (shifted by z: the command for sample k+1 is held from k) and
/// specimen force N_n/N_d: @f$ A = Q_0 C_d G_d N_d @f$, @f$ B = -Q_p C_d G_d N_d + z Z C_n G_n N_n @f$.
struct SampledDataLoop {
  lti::Polynomial a;  ///< A(z)
  lti::Polynomial b;  ///< B(z)
  lti::TransferFunction servo_zoh;       ///< G_s ZOH-discretised
  lti::TransferFunction substructure;    ///< Z / Q_0 (p = 0)
  lti::TransferFunction specimen_force;  ///< N_d(z) per unit ratio
  lti::TransferFunction compensator;     ///< C(z) (1 when none)
  double sample_time_s = 0.0;
  std::string scheme;  ///< the integration scheme's name
  /// The same characteristic polynomial in w, z = (1 + w)/(1 - w): (1 - w)^n A(z) and
  /// (1 - w)^n B(z), built factor by factor from the discrete poles exp(p_i T) and the
  /// substructure's (M, C, K), so that roots clustered near z = 1 at high sample rates keep
  /// their accuracy (no monomial z-polynomial with clustered roots is ever formed).
  lti::Polynomial a_w;
  lti::Polynomial b_w;
  lti::Polynomial Characteristic(double ratio) const { return a + b * ratio; }
};

/// The sampled-data nominal margin: the largest p in [0, 1] (mass term: [0, 1)) with chi(z; p)
/// Schur-stable for all ratios in [0, p].
struct SampledDataMargin {
  double ratio = 0.0;                  ///< allowable ratio
  double crossing_frequency_hz = 0.0;  ///< theta / (2 pi T) of the unit-circle crossing [Hz]; NaN when not limited
  bool limited = false;                ///< true when a crossing in (0, 1] limits the ratio
  MarginStatus status = MarginStatus::kOk;
  std::string scheme;                  ///< the integration scheme's name
  double sample_rate_hz = 0.0;
};

/// On z = e^{j theta} chi = 0 for real p only where Im(A conj B) = 0. With the bilinear map
/// z = (1 + w)/(1 - w) the unit circle becomes the imaginary axis (w = j tan(theta/2)) and
/// (1 - w)^n A, (1 - w)^n B keep Im(A conj B)'s zeros, so the exact crossing of
/// ComputeNominalMargin on (a_w, b_w) (Routh confirmation = Schur confirmation) gives every
/// candidate exactly. A root through z = -1 (w = infinity) is checked separately.
SampledDataMargin ComputeSampledDataMargin(const SampledDataLoop& loop);

/// Relative disagreement |a - b| / b between the sampled-data and the Tustin nominal margins,
/// and whether it exceeds the 5 % flag.
constexpr double kSampledDataDisagreementFlag = 0.05;
inline double RelativeDisagreement(double sampled, double tustin) {
  return tustin > 0.0 ? (sampled > tustin ? sampled - tustin : tustin - sampled) / tustin : (sampled > 0.0 ? 1.0 : 0.0);
}

}  // namespace rths::stability
