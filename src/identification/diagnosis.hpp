#pragma once
/// @file
/// Which physical effect explains the residual of the four-pole fit: each candidate of
/// model::EffectKind is fitted as an augmented model and chosen by a calibrated test.
///
/// Linear candidates (transport_delay, extra_lag, resonance, gain_error) are fitted to the
/// frequency response (FitAugmented). Their test statistic is the likelihood ratio on the
/// estimate's own variance scale,
/// @f[ \Lambda_k = \frac{\chi^2_0 - \chi^2_k}{\kappa\, s_k^2}, \qquad s_k^2 = \chi^2_k / (2N - n_k), @f]
/// with kappa the window's bin-correlation factor (neighbouring Hann bins are correlated, which
/// inflates a smooth parameter's chi^2 gain by kappa) and s_k^2 re-estimating the noise scale from
/// the augmented fit (the F-test form, so a mis-scaled coherence does not fake an effect). Under
/// "no effect" Lambda_k is chi^2 with d_k degrees of freedom (d_k = number of effect parameters);
/// the candidate is significant when Lambda_k exceeds the chi^2_{d_k} quantile at `false_alarm`.
/// Backlash is nonlinear and fitted in the time domain: the width is profiled on a grid (servo
/// coefficients refitted by Levenberg-Marquardt for each width on the first 16384 samples), then
/// servo and width are refined together on `backlash_samples`. Its statistic is
/// N_eff ln(SSE_0 / SSE_backlash) against the four-pole model refitted on the same stretch,
/// N_eff = N / (1 + 2 sum_{k<=25} |rho_k|) from the residual's autocorrelation. When a linear
/// candidate is significant too, backlash must also beat it by the same test, both refitted in the
/// time domain on the 16384-sample stretch (the linear effect held at its frequency-domain value).
/// Backlash, when significant, is chosen over the linear candidates.
/// The chosen effect is the significant candidate with the smallest Lambda-penalised cost
/// chi^2_k / (kappa s^2) + q_k (q_k the threshold), or `none` when no candidate is significant.

#include <limits>
#include <map>
#include <string>
#include <vector>

#include "identification/frequency_fit.hpp"
#include "identification/measured_data.hpp"
#include "model/actuator_effects.hpp"

namespace rths::identification {

/// Settings of the diagnosis.
struct DiagnosisOptions {
  /// Probability that one candidate is declared on data without it (per candidate; five candidates
  /// give at most 5e-6 overall by Bonferroni).
  double false_alarm = 1e-6;
  bool include_backlash = true;       // fit the backlash candidate (time domain)
  int backlash_samples = 65536;       // samples of the record used by the time-domain fit (from the start)
  int transient_samples = 512;        // leading samples left out of the time-domain cost (initial transient)
  int correlation_lags = 25;          // lags of the N_eff estimate
  int time_max_iterations = 40;       // LM iterations of the time-domain fits
  void Validate() const;
};

/// One candidate's fit and test.
struct CandidateResult {
  model::EffectKind kind = model::EffectKind::kNone;
  model::ActuatorEffect effect;               ///< fitted effect (kind only when not physical)
  std::map<std::string, double> effect_std;  ///< standard deviations of its parameters
  model::ServoModel servo{1.0, 1.0, 1.0, 1.0};  ///< the refitted four-pole part
  std::array<double, 4> coefficient_std{};
  bool physical = false;
  double statistic = 0.0;   ///< Lambda_k (linear) or the time-domain likelihood ratio (backlash)
  double threshold = 0.0;   ///< chi^2_{d_k} quantile at false_alarm
  bool significant = false;
  double cost = std::numeric_limits<double>::infinity();  ///< penalised cost used for the choice
  double chi_square = 0.0;  ///< frequency-domain chi^2 (linear candidates)
  double time_sse = std::numeric_limits<double>::quiet_NaN();  ///< time-domain SSE on the fitted stretch
  std::string domain;       ///< "frequency" or "time"
  std::string note;         ///< fit message
};

/// The outcome.
struct Diagnosis {
  model::ActuatorEffect effect;               ///< the chosen effect (kNone for none)
  std::map<std::string, double> effect_std;  ///< standard deviations of its parameters
  model::ServoModel servo{1.0, 1.0, 1.0, 1.0};  ///< four-pole part of the augmented model
  std::array<double, 4> coefficient_std{};
  std::vector<CandidateResult> candidates;   ///< every candidate, in AllEffectKinds order
  std::string evidence;                       ///< which residual signature and which test decided
  double seconds = 0.0;
};

/// The chi^2 quantile with 1 or 2 degrees of freedom at upper-tail probability alpha
/// (chi^2_1: (Phi^-1(1 - alpha/2))^2; chi^2_2: -2 ln alpha). Throws std::invalid_argument otherwise.
double ChiSquareQuantile(int degrees_of_freedom, double alpha);

/// Diagnoses the residual of `plain` on `band`, with `data` for the time-domain (backlash) fit.
Diagnosis Diagnose(const FitBand& band, const ModelFit& plain, const MeasuredData& data,
                   const FrequencyFitOptions& fit_options = {}, const DiagnosisOptions& options = {});

}  // namespace rths::identification
