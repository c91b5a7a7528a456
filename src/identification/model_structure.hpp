#pragma once
/// @file
/// Model structures other than Eq. (1) for a measured actuator, their stable-by-construction fit to
/// a frequency-response estimate (or to the record in the time domain), and the choice among them
/// by validation on held-out data.
///
/// Structures (MATLAB `tfest` naming): `tf:NP,NZ` is
/// @f[ G(s) = g\,\frac{1 + c_1 s + \dots + c_{N_Z} s^{N_Z}}{\prod_i (1 + s/p_i) \prod_j (1 + 2\zeta_j s/\omega_j + s^2/\omega_j^2)}\,e^{-s\tau} @f]
/// with floor(NP/2) second-order sections and, for odd NP, one real pole; `+delay` adds the
/// transport delay tau. `lag-delay` is `tf:1,0+delay` (the first-order-plus-delay actuator) and
/// `four-pole` is Eq. (1): `tf:4,0` with unit gain at s = 0.
///
/// Parameterisation (stable by construction): ln g, ln(p_i / Omega), ln(omega_j / Omega), ln zeta_j,
/// ln(tau Omega) and the zeros' c_k Omega^k free, Omega = 2 pi times the band's upper edge. A
/// section with zeta >= 1 is two real poles, so every stable denominator of degree NP is reached and
/// no unstable one. Fit: for a few trial delays, Sanathanan-Koerner linear least squares of the
/// delay-free response (unstable roots reflected into the left half-plane) as a start, then
/// Levenberg-Marquardt on the output error (H - M) / (eps |H|), M the sampled response (a held
/// command's spectrum repeats and the sampling folds it back; without that a structure with an
/// extra pole fits the folding near Nyquist): under a zero-order hold exact, the step-invariant
/// transform of the structure's partial fractions with the delay (detail::StepInvariant, every
/// alias); under a first-order hold, or for a repeated pole, G H_hold at w and at its first
/// aliases w +- ws.
/// Intervals: 95 % from cov = kappa s^2 (J^T J)^{-1}, in the log parameters (so positive ends).
///
/// A pole the data cannot place is not identified: its frequency lies above 1.5 times the band's
/// upper edge, or its 95 % interval reaches across that edge; it stays in the model (it shapes the
/// phase in band) but is marked and its interval's open end is infinite.
///
/// Choice (`auto`): the record is cut into 2K interleaved blocks (K = 4 when the record holds at
/// least 16 FFT lengths, else K = 1); the even blocks form the estimation record and the odd ones
/// the validation record, each with its own Welch estimate (blocks joined end to end: the segments
/// that straddle a join are a small share). Every structure of the ladder is fitted to the
/// estimation bins and evaluated on the validation bins (its validation chi^2 per residual, the
/// weights of the validation estimate). The structures whose validation chi^2 lies within
/// chi^2_1(0.01) of the smallest, on the smallest's own variance scale kappa s_v^2, are equally good;
/// among them the one with the fewest parameters is chosen, AIC on the estimation fit breaking a
/// tie in the count. So a structure with more poles is chosen only when it validates better. The
/// chosen structure is then refitted to the whole record's band.

#include <complex>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "identification/diagnosis.hpp"
#include "identification/frequency_fit.hpp"
#include "identification/frequency_response_estimate.hpp"
#include "identification/measured_data.hpp"
#include "lti/transfer_function.hpp"
#include "lti/constants.hpp"

namespace rths::identification {

/// Aliases of the hold folded back by the sampled response (SampledOnBand): w + k ws, |k| <= this.
inline constexpr int kHoldAliases = 1;

/// The sampled response at w of a continuous G (`g(omega)`) driven through the band's hold: G H_hold
/// at w and at the hold's aliases w + k ws, |k| <= kHoldAliases (a held command's spectrum repeats
/// and the sampled measurement folds it back); G H_hold at w alone for a band-limited command.
template <class G>
std::complex<double> SampledOnBand(const FitBand& band, const G& g, double w) {
  if (band.intersample == InterSample::kBandLimited || !(band.sample_time_s > 0.0)) return g(w) * band.Hold(w);
  const double ws = lti::kTwoPi / band.sample_time_s;
  std::complex<double> sum = 0.0;
  for (int k = -kHoldAliases; k <= kHoldAliases; ++k) sum += g(w + k * ws) * band.Hold(w + k * ws);
  return sum;
}

/// A model structure (see the file comment).
struct ModelStructure {
  int poles = 4;
  int zeros = 0;
  bool delay = false;
  bool four_pole = false;  ///< Eq. (1): unit gain at s = 0, no zero, no delay
  /// `four-pole`, `lag-delay` or `tf:NP,NZ[+delay]`.
  std::string Name() const;
  /// Fitted parameters: gain (not for four-pole), poles and sections, zeros, delay.
  int ParameterCount() const;
};

/// Parses `four-pole`, `lag-delay` or `tf:NP,NZ` with an optional `+delay` (1 <= NP <= 8,
/// 0 <= NZ <= NP). Throws std::invalid_argument naming the accepted forms.
ModelStructure ParseModelStructure(const std::string& text);

/// The ladder `auto` tries, simplest first: lag-delay, tf:2,0, tf:2,0+delay, tf:3,1, tf:3,1+delay,
/// four-pole, tf:4,0+delay (Eq. 1 with a gain and a delay), tf:4,2+delay.
std::vector<ModelStructure> AutoLadder();

/// One fitted parameter, in physical units.
struct StructureParameter {
  std::string name;   ///< gain, pole1_hz, freq1_hz, damping1, zero_c1 [s^k], delay_s
  double value = 0.0;
  double std = std::numeric_limits<double>::quiet_NaN();
  double lower_95 = std::numeric_limits<double>::quiet_NaN(), upper_95 = std::numeric_limits<double>::quiet_NaN();
  bool identified = true;  ///< false for a pole the data cannot place (see the file comment)
  std::string note;
};

/// A structure fitted to a band.
struct StructureFit {
  ModelStructure structure;
  double omega_scale = 1.0;     ///< Omega [rad/s]
  Eigen::VectorXd theta;        ///< the raw parameters (see the file comment)
  Eigen::MatrixXd covariance;   ///< of theta
  std::vector<StructureParameter> parameters;
  bool fitted = false;          ///< false when no start gave a finite optimum (message says why)
  bool stable = false;          ///< every pole in the open left half-plane and the delay >= 0
  double chi_square = std::numeric_limits<double>::infinity();
  int residual_count = 0;
  double scale = std::numeric_limits<double>::quiet_NaN();  ///< chi^2 / (residual_count - parameters)
  double fit_rms_db = std::numeric_limits<double>::quiet_NaN(), fit_rms_deg = std::numeric_limits<double>::quiet_NaN();
  double aic = std::numeric_limits<double>::quiet_NaN();  ///< n ln(chi^2 / n) + 2 p on the fitted band
  std::string domain = "frequency";  ///< frequency | time
  std::string message;

  /// G(jw) with the delay, without the hold.
  std::complex<double> Response(double omega_rad_s) const;
  /// The sampled response on a band's convention, as the fit compares with the estimate (see
  /// the file comment: exact under a zero-order hold, else the hold's first aliases folded).
  std::complex<double> SampledResponse(const FitBand& band, double omega_rad_s) const;
  /// The rational part (without the delay), in s.
  lti::TransferFunction Rational() const;
  double Gain() const;
  double DelaySeconds() const;
  /// The poles of the rational part [rad/s].
  std::vector<std::complex<double>> Poles() const;
  /// The value of a parameter by name; throws std::out_of_range for an unknown one.
  const StructureParameter& Parameter(const std::string& name) const;
};

/// Fits `structure` to the band (see the file comment). Never throws for data it cannot fit: the
/// result is then not fitted and says why.
StructureFit FitStructure(const FitBand& band, const ModelStructure& structure, const FrequencyFitOptions& options = {});

/// Refits `start`'s structure to another band from `start`'s values (and the usual starts).
StructureFit RefitStructure(const FitBand& band, const StructureFit& start, const FrequencyFitOptions& options = {});

/// RMS magnitude [dB] and phase [deg] of H / (M H_hold) over the band, weighted as the fit.
void StructureErrors(const FitBand& band, const StructureFit& fit, double& rms_db, double& rms_deg);
/// chi^2 of a fit on another band, per residual.
double StructureChiSquarePerResidual(const FitBand& band, const StructureFit& fit);

/// Settings of the time-domain fit.
struct TimeStructureOptions {
  InterSample intersample = InterSample::kZeroOrderHold;
  int transient_samples = 512;   ///< leading samples left out of the cost (the model starts at rest)
  int max_iterations = 30;       ///< Levenberg-Marquardt iterations of the refinement
  int correlation_lags = 25;     ///< lags of the residual's correlation inflation of the covariance
  /// The identified band: where the command's periodogram, smoothed over octave-wide bands, is at
  /// least this fraction of its peak.
  /// 1e-6: a step's or a square wave's harmonics fall as 1/f^2, and the time-domain fit uses
  /// every sample of their edges (a 0.1 Hz square wave then reaches 100 Hz).
  double band_fraction = 1e-6;
};

/// Fits `structure` to the record in the time domain: output error y - y_model (the model the
/// command filtered by the sampled response, G H_hold with its first aliases, by FFT, at rest before
/// the record), Levenberg-Marquardt from poles at 1, 3, 10, 30 and 100 Hz (damping 0.7) and trial
/// delays, screened on the first max(4096, 8 transient) samples and the best refined on all, the same parameters and
/// intervals (s^2 from the residual, inflated by its correlation) as the frequency-domain fit.
/// `domain` is "time". The identified band (band_min_hz, band_max_hz) is the command's (see
/// TimeStructureOptions::band_fraction).
StructureFit FitStructureTime(const MeasuredData& data, const ModelStructure& structure, const TimeStructureOptions& options,
                              double& band_min_hz, double& band_max_hz);

/// The prediction of `command` (at rest before it) by a fitted structure as the time-domain fits
/// simulate it: under a zero-order hold exactly (every alias), else with the hold's first aliases.
std::vector<double> SimulateStructureTime(const StructureFit& fit, const FitBand& hold, const std::vector<double>& command,
                                          double sample_rate_hz);

/// One tried structure of a selection.
struct StructureTrial {
  StructureFit fit;            ///< fitted to the estimation record
  double validation_chi2 = std::numeric_limits<double>::quiet_NaN();  ///< per residual, on the validation record
  double validation_rms_db = std::numeric_limits<double>::quiet_NaN(), validation_rms_deg = std::numeric_limits<double>::quiet_NaN();
  bool equally_good = false;   ///< within the tie threshold of the best validation
  bool chosen = false;
  std::string note;
};

/// The structures tried and the choice.
struct StructureSelection {
  std::vector<StructureTrial> trials;
  int chosen = -1;              ///< index into trials; -1 when none fitted
  StructureFit model;           ///< the chosen structure refitted to the whole band
  std::string validation;       ///< how the record was split, in words
  std::string message;          ///< why this one
};

/// Settings of the selection.
struct StructureSelectionOptions {
  WelchOptions welch;
  FrequencyFitOptions fit;
  std::vector<ModelStructure> ladder = AutoLadder();
  double tie_false_alarm = 0.01;  ///< the tie threshold chi^2_1 quantile's level
};

/// Fits every structure of the ladder on the estimation blocks, validates on the others, chooses
/// (see the file comment) and refits the choice to `band` (the whole record's). A ladder of one
/// structure fits just that one (validated all the same). Throws std::invalid_argument when the
/// blocks' estimates hold too few excited bins (SelectFitBand's message, naming the blocks).
StructureSelection SelectStructure(const MeasuredData& data, const FitBand& band, const StructureSelectionOptions& options);

/// The time-domain selection: every structure of the ladder fitted (FitStructureTime) to the first
/// two thirds of the record (at most its first max(16384, 16 transient) samples) and validated on
/// the last third (simulated over the whole record from
/// rest, the error counted on the last third), then chosen as SelectStructure chooses (validation
/// mean square on the residual's own scale, the correlation inflation counted); the choice refitted
/// to the whole record. band_min_hz and band_max_hz receive the identified band.
StructureSelection SelectStructureTime(const MeasuredData& data, const std::vector<ModelStructure>& ladder,
                                       const TimeStructureOptions& options, double& band_min_hz, double& band_max_hz);

/// The diagnosis of missing effects on a chosen structure (not four-pole, whose diagnosis is
/// Diagnose's sequence). The linear effects a four-pole fit lacks (a delay, a lag, a resonance, a
/// gain) are the ladder's structures, already compared by validation, so only the nonlinear
/// candidates are fitted: backlash and Coulomb plus viscous friction in the time domain on the
/// first `options.time_samples` samples, each with the structure's parameters refitted jointly
/// (started from the structure refitted alone on the same stretch, the width profiled on a grid
/// and the friction amplitudes solved linearly), tested by the likelihood ratio N_eff ln(SSE_0 /
/// SSE) against chi^2_1 (backlash) or chi^2_2 (friction) at `options.false_alarm`, as in
/// diagnosis.hpp. The candidate that gains most over its threshold is the effect; another
/// significant one within the chi^2_1 threshold of it is `ambiguous_with`. Then the tests of
/// "explained" (diagnosis.hpp): (a) chi^2 of the final model against the estimate's variance, when
/// `band` has bins (a nonlinear model by the H1 estimate of its simulation), and (b) the
/// motion-dependence of its time residual. `band` gives the hold (sample time and intersample) and
/// the identified band; in the time domain it has no bins. `refitted` receives the structure as
/// refitted with the effect (`chosen` when none), `simulated` the record's prediction by the final
/// model.
Diagnosis DiagnoseStructure(const MeasuredData& data, const FitBand& band, const StructureFit& chosen,
                            const DiagnosisOptions& options, StructureFit* refitted = nullptr,
                            std::vector<double>* simulated = nullptr);

}  // namespace rths::identification
