#pragma once
/// @file
/// The exact sampled-data loop of an Eq. 1 servo, for the tests only: the servo's ZOH from its four
/// coefficients (a 4 x 4 companion form of its own), the discrete loop of Fig. 4 built on it and
/// its margin, and the comparison with the Tustin margin curve. The library analyses every loop,
/// the Eq. 1 family included, with stability::DelayedZeroOrderHold and BuildSdofSampledDataLoop
/// (sampled_data_scale_margin.hpp); the tests hold that engine against this one.

#include <optional>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/servo_model.hpp"
#include "model/structure.hpp"
#include "model/substructure_integrator.hpp"
#include "stability/margin_curve.hpp"
#include "stability/sampled_data_margin.hpp"

namespace rths::stability {

/// The servo model of Eq. (1) discretised with a zero-order hold at `sample_time_s`: the command
/// held over [k T, (k+1) T) to the achieved displacement at (k+1) T. State space in time scaled
/// by the servo's FrequencyScale() and the matrix exponential of the augmented [A B; 0 0]; the
/// denominator from the exact discrete poles exp(p_i T) and the numerator from the Markov
/// parameters. Throws std::invalid_argument for sample_time_s <= 0.
lti::TransferFunction ZeroOrderHoldDiscretization(const model::ServoModel& servo, double sample_time_s);

/// Options of the sampled-data analysis.
struct SampledDataOptions {
  double sample_rate_hz = 2000.0;  // controller rate 1/T [Hz], > 0
  /// The integrator of the numerical substructure. The explicit central difference is the usual
  /// choice in RTHS: it needs no iteration and uses the force measured at the current sample.
  model::IntegrationScheme scheme = model::IntegrationScheme::kCentralDifference;
  void Validate() const;
};

/// Builds the discrete loop. `compensator` must be discrete with the same sample time (or empty: none).
SampledDataLoop BuildSampledDataLoop(const model::Structure& structure, model::SpecimenTerm term,
                                     const model::ServoModel& servo,
                                     const std::optional<lti::TransferFunction>& compensator,
                                     const SampledDataOptions& options = {});

/// Convenience: builds the loop and computes the margin.
SampledDataMargin ComputeSampledDataMargin(const model::Structure& structure, model::SpecimenTerm term,
                                           const model::ServoModel& servo,
                                           const std::optional<lti::TransferFunction>& compensator,
                                           const SampledDataOptions& options = {});

/// The exact sampled-data nominal margin beside the Tustin one at one natural frequency.
struct SampledDataComparisonRow {
  double fn_hz = 0.0;
  double tustin = 0.0;             ///< the Tustin (continuous) nominal margin of the curve
  SampledDataMargin sampled;       ///< the exact z-domain margin
  double relative_difference = 0.0;  ///< RelativeDisagreement(sampled, tustin)
  bool disagrees = false;          ///< relative_difference > kSampledDataDisagreementFlag
};

/// The comparison over a whole margin curve.
struct SampledDataComparison {
  std::vector<SampledDataComparisonRow> rows;
  double sample_rate_hz = 0.0;
  std::string scheme;  ///< the substructure integrator's name
  /// A heading and one row per natural frequency (rows over 5 % marked).
  std::string FullReport() const;
};

/// Computes the sampled-data margin at every point of `curve` (its term and damping ratio) for
/// this servo and discrete compensator C(z) (empty: none), and compares it with the curve's
/// nominal (Tustin) margin.
SampledDataComparison CompareWithSampledData(const Eq1MarginCurve& curve, const model::ServoModel& servo,
                                             const std::optional<lti::TransferFunction>& discrete_compensator,
                                             const SampledDataOptions& options = {});

}  // namespace rths::stability
