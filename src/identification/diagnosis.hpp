#pragma once
/// @file
/// Which physical effects explain the residual of the four-pole fit: a sequential diagnosis that
/// adds the best candidate, re-tests the residual and adds the next while the evidence justifies it.
///
/// Linear candidates (transport_delay, extra_lag, resonance with or without its zero, gain_error)
/// are fitted to the frequency response jointly with the effects already found (FitAugmented).
/// Their test statistic is the likelihood ratio on the estimate's own variance scale,
/// @f[ \Lambda_k = \frac{\chi^2_0 - \chi^2_k}{\kappa\, s_k^2}, \qquad s_k^2 = \chi^2_k / (2N - n_k), @f]
/// chi^2_0 that of the current model, kappa the window's bin-correlation factor and s_k^2 the noise
/// scale re-estimated from the augmented fit (the F-test form). Under "no further effect" Lambda_k
/// is chi^2 with d_k degrees of freedom (the effect's parameters; the resonance's zero adds 2 and
/// is kept only when it is significant against the resonance without it); the candidate is
/// significant when Lambda_k exceeds the chi^2_{d_k} quantile at `false_alarm`.
///
/// Nonlinear candidates are fitted in the time domain on the first `time_samples` samples: the
/// servo coefficients refitted by Levenberg-Marquardt with the effects found so far held (they
/// filter the command once, in the frequency domain), `backlash` (the width profiled on a grid,
/// then refined with the servo) and `friction` (Coulomb plus viscous, the two amplitudes solved
/// linearly for each servo, then refined together). Their statistic is N_eff ln(SSE_0 / SSE)
/// against the current model refitted on the same stretch, N_eff = N / (1 + 2 sum_{k<=25} |rho_k|)
/// from the residual's autocorrelation; when a linear candidate is significant in the same round,
/// the nonlinear one must also beat it by the same test, both refitted in the time domain. The
/// friction's viscous term alone is linear (y - d v), so friction is significant only when its
/// Coulomb amplitude is too (CoulombSignificant); a candidate that would be significant has its
/// reference refitted once more from the candidate's servo, so that both sides are optima.
///
/// The time-domain candidates fail closed: a fit that cannot run (a stretch whose cost, after the
/// transient, holds fewer than max(128, 4 x correlation_lags) samples), a simulation that is not
/// finite (the servo it starts from is unstable or cannot be discretised), a Jacobian or a residual
/// correlation that is not finite, or parameters whose uncertainty J^T J does not determine make the
/// candidate neither physical nor significant, its note saying why; when the current model's own
/// time-domain refit (the reference of the likelihood ratio) fails, no nonlinear candidate is
/// tested. SSEs are floored at 1e-30 of the measurement's energy (round-off: 1e-15 of its RMS), so
/// the statistic is finite on noise-free records too.
///
/// The round's choice is the significant candidate with the smallest penalised cost
/// chi^2_k / (kappa s^2) + q_k (q_k the threshold); a significant candidate whose chi^2 is within
/// the chi^2_1 threshold of the chosen one's (on the scale kappa s^2) is reported as
/// `ambiguous_with` (the two explain the data equally well). A lag whose 95 % interval reaches past
/// the band edge is not identified; an identified candidate as good as it is named first. The
/// diagnosis stops when no candidate is significant or `max_effects` are found. A nonlinear effect
/// ends the sequence (linear effects are not refitted jointly with it), and a nonlinear candidate
/// that was not significant in a round is not tried again.
///
/// Explained. The final model explains the record when (a) its chi^2 is consistent with the
/// estimate's own variance, (chi^2 - nu (1 + 1/n_d)) / sqrt(2 kappa nu (1 + 4/n_d)) below the normal
/// quantile at `false_alarm` (nu = 2N - n; n_d the estimate's averages, since eps is estimated too),
/// and (b) its time-domain residual shows no dependence on the
/// model's motion that a nonlinearity would leave: regressed on sign(v), v|v| and x^3 (x, v the
/// model's displacement and velocity), the likelihood ratio stays below the chi^2_3 quantile; a test
/// (b) that cannot be made (the same stretch rule as the fits, a model that diverges) does not pass,
/// and the evidence says why. Otherwise
/// the diagnosis is `unexplained`: the effects found are listed, but no name is claimed to explain
/// the record. The whiteness of the residual is reported (residual_analysis) but not used: sensor
/// noise may be coloured, which the frequency-domain chi^2 already allows for.

#include <limits>
#include <map>
#include <string>
#include <vector>

#include "identification/frequency_fit.hpp"
#include "identification/identified_effect.hpp"
#include "identification/measured_data.hpp"

namespace rths::identification {

/// Settings of the diagnosis.
struct DiagnosisOptions {
  /// Probability that one candidate is declared on data without it (per candidate and round).
  double false_alarm = 1e-6;
  bool include_backlash = true;       // fit the backlash candidate (time domain)
  bool include_friction = true;       // fit the Coulomb + viscous friction candidate (time domain)
  int max_effects = 3;                // effects added at most
  int time_samples = 65536;           // samples of the record used by the time-domain fits (from the start)
  /// Leading samples left out of the time-domain cost (initial transient); a record shorter than
  /// 2 x transient_samples leaves out its first half instead.
  int transient_samples = 512;
  int correlation_lags = 25;          // lags of the N_eff estimate
  int time_max_iterations = 40;       // LM iterations of the time-domain fits (also caps the 8 of each backlash-profile point)
  void Validate() const;
};

/// One candidate's fit and test in one round.
struct CandidateResult {
  Candidate kind = Candidate::kGainError;
  int round = 0;                 ///< 0 for the first effect, 1 for the second, ...
  IdentifiedEffect effect;       ///< the fitted effect
  model::ServoModel servo{1.0, 1.0, 1.0, 1.0};  ///< the refitted four-pole part
  bool physical = false;
  double statistic = 0.0;   ///< Lambda_k (linear) or the time-domain likelihood ratio
  double threshold = 0.0;   ///< chi^2_{d_k} quantile at false_alarm
  bool significant = false;
  double cost = std::numeric_limits<double>::infinity();  ///< penalised cost used for the choice
  double chi_square = 0.0;  ///< frequency-domain chi^2 (linear candidates)
  double time_sse = std::numeric_limits<double>::quiet_NaN();  ///< time-domain SSE on the fitted stretch
  std::string domain;       ///< "frequency" or "time"
  std::string note;         ///< fit message; for a candidate that is not physical, why
};

/// One effect of the diagnosis with the evidence that added it.
struct DiagnosedEffect {
  IdentifiedEffect effect;
  std::string evidence;                     ///< which test added it, with its numbers
  std::vector<std::string> ambiguous_with;  ///< candidates that explain the data equally well
  double statistic = 0.0, threshold = 0.0;
};

/// The outcome.
struct Diagnosis {
  std::vector<DiagnosedEffect> effects;  ///< in the order they were added
  bool explained = true;                 ///< see the file comment
  /// The first effect found whenever one was significant (explained may still be false: then
  /// something remains, see unexplained_by); "none" when nothing was found and the record is
  /// explained; "unexplained" when nothing was found and the residual stays above the noise floor.
  std::string Name() const;
  /// When !explained: the test that failed ("chi_square": the residual above the estimate's noise
  /// floor; "nonlinearity": motion dependence left in the time residual; both, comma-separated),
  /// with its statistic and threshold (of the first one named).
  std::string unexplained_by;
  double unexplained_statistic = 0.0, unexplained_threshold = 0.0;
  /// The augmented model: servo and the linear effects (all effects when everything is linear).
  ModelFit linear;
  model::ServoModel servo{1.0, 1.0, 1.0, 1.0};  ///< four-pole part of the augmented model
  std::array<double, 4> coefficient_std{};
  /// Models as good as the chosen one (an ambiguous effect in place of the chosen one).
  std::vector<ModelFit> ambiguous_models;
  std::vector<CandidateResult> candidates;  ///< every candidate of every round
  std::string evidence;                      ///< the whole reasoning, one paragraph
  double chi_square_z = 0.0;                 ///< (chi^2 - nu) / sqrt(2 kappa nu) of the final model
  double nonlinearity_statistic = 0.0;       ///< likelihood ratio of test (b)
  double nonlinearity_threshold = 0.0;
  double seconds = 0.0;
  /// All effects as identified (linear and nonlinear).
  std::vector<IdentifiedEffect> Effects() const;
};

/// The chi^2 quantile with `degrees_of_freedom` >= 1 at upper-tail probability alpha (closed forms
/// for 1 and 2, bisection on the regularised incomplete gamma function otherwise). Throws
/// std::invalid_argument for alpha outside (0, 1) or degrees_of_freedom < 1.
double ChiSquareQuantile(int degrees_of_freedom, double alpha);
/// The upper-tail standard normal quantile z with P(Z > z) = p.
double NormalUpperQuantile(double p);

/// Friction's Coulomb amplitude against zero (Wald, two-sided at `false_alarm`): the viscous term
/// y - d v alone is a linear effect, which can absorb a small misfit of the linear part, so a
/// friction candidate is significant only when its nonlinear part is as well.
bool CoulombSignificant(const IdentifiedEffect& friction, double false_alarm);

/// Diagnoses the residual of `plain` on `band`, with `data` for the time-domain fits.
Diagnosis Diagnose(const FitBand& band, const ModelFit& plain, const MeasuredData& data,
                   const FrequencyFitOptions& fit_options = {}, const DiagnosisOptions& options = {});

/// The record's measured signal predicted by a nonlinear diagnosis (servo, linear effects filter
/// the command in the frequency domain, then backlash or friction), with the record's timing.
std::vector<double> SimulateDiagnosis(const Diagnosis& diagnosis, InterSample intersample,
                                      const std::vector<double>& command, double sample_rate_hz);

namespace detail {
/// chi^2 on `band` of the H1 estimate (the band's FFT length) of `prediction`, a nonlinear
/// model's response to `command`, which has no transfer function.
double PredictionChiSquare(const FitBand& band, const std::vector<double>& command, const std::vector<double>& prediction,
                           double sample_rate_hz);
/// Test (a)'s statistic: (chi^2 - nu (1 + 1/n_d)) / sqrt(2 kappa nu (1 + 4/n_d)) on the band's
/// kappa and averages n_d (see the file comment).
double ChiSquareZ(const FitBand& band, double chi2, double nu);
/// "chi^2 test z = ... < ... (at the noise floor)" or ">= ... (above the noise floor)".
std::string ChiSquareText(double z, double z_limit);
/// The tests of "explained" concluded on `out` (its chi_square_z and nonlinearity statistic and
/// threshold set): explained, unexplained_by with its statistic and threshold, and the evidence
/// (a prefix when not explained, then `reasoning`, then the verdict on `model_text` with
/// `chi2_text`, the motion-dependence test or why it was not made, and `remark`).
void ConcludeExplained(Diagnosis& out, bool chi2_ok, double z_limit, const std::string& chi2_text,
                       const std::string& nonlinearity_not_tested, const std::string& model_text,
                       const std::string& reasoning, const std::string& remark);
}  // namespace detail

}  // namespace rths::identification
