#pragma once
/// @file
/// Fit of the four-pole model of Eq. (1), alone or augmented with one linear actuator effect, to a
/// Welch frequency-response estimate, weighted by the estimate's own standard error.
///
/// Start: Levy's linear least squares on the equation error H D - a0, then Sanathanan-Koerner
/// iterations (dividing by the previous denominator). Refinement: Levenberg-Marquardt on the
/// output error (H - M) / (eps |H|), real and imaginary parts, with positive coefficients
/// (log-parametrised, s scaled by the band's upper edge). Coefficient uncertainty from the
/// Jacobian: cov = kappa s^2 (J^T J)^{-1}, s^2 = chi^2 / dof and kappa the window's bin-correlation
/// factor. With `zero_order_hold` the model is M(jw) = G(jw) E(jw) (1 - e^{-jwT}) / (jwT): the
/// record's command is held by a DAC and the measurement sampled at the same instant.

#include <array>
#include <complex>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "identification/frequency_response_estimate.hpp"
#include "model/actuator_effects.hpp"
#include "model/servo_model.hpp"

namespace rths::identification {

/// Which bins are fitted and how.
struct FrequencyFitOptions {
  double band_min_hz = std::numeric_limits<double>::quiet_NaN();  // lower fit edge [Hz]; NaN: the lowest excited bin
  double band_max_hz = std::numeric_limits<double>::quiet_NaN();  // upper fit edge [Hz]; NaN: the highest excited bin
  /// A bin is excited when its command PSD is at least this fraction of the largest one.
  double excitation_fraction = 1e-2;
  /// The fit is refused when the median coherence of the fitted bins is below this.
  double min_coherence = 0.5;
  bool zero_order_hold = true;  // include the DAC's zero-order hold in the model (see file comment)
  int sanathanan_koerner_iterations = 6;  // SK re-weightings after Levy's solution
  int max_iterations = 200;               // Levenberg-Marquardt iterations
  double relative_tolerance = 1e-10;      // LM stops when chi^2 improves by less than this fraction
  void Validate() const;
};

/// The fitted bins.
struct FitBand {
  std::vector<double> omega_rad_s;
  std::vector<std::complex<double>> response;
  std::vector<double> relative_std_error;  ///< eps of FrequencyResponseEstimate
  double min_hz = 0.0, max_hz = 0.0;
  double sample_time_s = 0.0;
  double bin_correlation_factor = 1.0;  ///< kappa
  double median_coherence = 0.0;
  bool zero_order_hold = true;
  std::size_t size() const { return omega_rad_s.size(); }
  /// The zero-order-hold factor at bin i (1 without hold).
  std::complex<double> Hold(double omega_rad_s) const;
};

/// Selects the excited bins of `estimate` within the options' band. Throws std::invalid_argument
/// when the band holds no excited bin ("command has no energy in the band", naming the band),
/// fewer than 8 bins, or a median coherence below options.min_coherence ("coherence too low").
FitBand SelectFitBand(const FrequencyResponseEstimate& estimate, const FrequencyFitOptions& options = {});

/// Convergence of a fit.
enum class FitStatus { kConverged, kMaxIterations, kNotPhysical };
std::string to_string(FitStatus status);

/// A fitted model: the four-pole servo and one effect (kNone for the plain model).
struct ModelFit {
  model::ServoModel servo{1.0, 1.0, 1.0, 1.0};
  std::array<double, 4> coefficient_std{};  ///< standard deviation of a3, a2, a1, a0
  model::ActuatorEffect effect;             ///< kNone for the plain four-pole model
  std::map<std::string, double> effect_std;  ///< standard deviation of each effect parameter
  double chi_square = 0.0;                  ///< sum of squared weighted residuals (re and im)
  int residual_count = 0;                   ///< 2 x bins
  int parameter_count = 0;
  double scale = 1.0;                       ///< chi^2 / (residual_count - parameter_count)
  int iterations = 0;
  FitStatus status = FitStatus::kConverged;
  std::string message;
  /// G(jw) E(jw), without the hold.
  std::complex<double> Response(double omega_rad_s) const;
};

/// The plain four-pole fit (Levy + SK start, LM refinement).
ModelFit FitFourPole(const FitBand& band, const FrequencyFitOptions& options = {});

/// The four-pole model augmented with one linear effect (transport_delay, extra_lag, resonance,
/// gain_error), all coefficients refitted, started from `base` and a few effect values (multi-start
/// for lag and resonance). status kNotPhysical when the optimum lies outside the physical range
/// (negative delay, damping >= 1, ...). Throws std::invalid_argument for a nonlinear kind.
ModelFit FitAugmented(const FitBand& band, const ModelFit& base, model::EffectKind kind,
                      const FrequencyFitOptions& options = {});

/// The weighted residual vector (re, im per bin) of a model on a band.
std::vector<double> WeightedResiduals(const FitBand& band, const ModelFit& fit);

}  // namespace rths::identification
