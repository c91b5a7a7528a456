#pragma once
/// @file
/// The discrete delay compensators of Section 4.1 (LAE of Table 2 / Eq. 17, IC of Eq. 18, PLC of
/// Eqs. 19-20), built symbolically, with their Tustin (Eq. 21) continuous equivalents.

#include <limits>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/servo_model.hpp"

namespace rths::compensation {

/// Which delay compensator sits between the numerical substructure and the actuator.
enum class CompensatorKind {
  kNone,  ///< no compensation: C(z) = 1
  kLae,   ///< linear acceleration extrapolation (Horiuchi and Konno 2001), Table 2
  kIc,    ///< first-order inverse compensator (Chen et al. 2009), Eq. 18
  kPlc,   ///< second-order phase-lead compensator (Chen and Tsai 2013), Eq. 19
  kCustom,  ///< a user's proper C(z) given by its coefficients (CompensatorOptions::numerator_z, denominator_z)
};

/// none | lae | ic | plc | custom.
std::string to_string(CompensatorKind kind);
/// Parses none|lae|ic|plc|custom; throws std::invalid_argument naming the accepted values.
CompensatorKind ParseCompensatorKind(const std::string& text);
/// The built-in compensators {none, lae, ic, plc} (custom needs coefficients, so it is not listed).
std::vector<CompensatorKind> AllCompensatorKinds();

/// Settings of a compensator.
struct CompensatorOptions {
  CompensatorKind kind = CompensatorKind::kNone;  // which compensator
  int delay_steps = 24;  // actuator delay in controller samples (alpha of Eq. 19, n of Eq. 18, tau/dt of Table 2), >= 1
  /// When finite, the delay tau [s] (> 0): overrides delay_steps. LAE uses tau as is; IC and PLC
  /// use the nearest whole number of steps round(tau / dt) (at least 1).
  double delay_s = std::numeric_limits<double>::quiet_NaN();
  double sample_rate_hz = 2000.0;  // controller sample rate 1/dt [Hz], > 0
  double beta = 0.0;   // Newmark beta of the LAE, in [0, 0.5] (Table 2's derivation)
  double gamma = 0.5;  // Newmark gamma of the LAE, in [0.5, 1] (Table 2's derivation)
  double w1 = 3.0;     // PLC weighting W1 of Eq. 19, finite
  double w2 = 2.0;     // PLC weighting W2 of Eq. 19, finite
  /// A PLC whose denominator W1 z^2 + W2 z + 1 has a root on or outside the unit circle is
  /// rejected unless this is true (it is then built and reported as unstable).
  bool allow_unstable = false;
  /// kCustom: C(z) numerator and denominator coefficients, descending powers of z (e.g.
  /// {325, -624, 300} over {1, 0, 0} is LAE's 24-step form). Proper: after leading zeros are
  /// dropped, the numerator's degree must not exceed the denominator's; the denominator must not
  /// vanish. Unused by the built-in kinds.
  std::vector<double> numerator_z;
  std::vector<double> denominator_z;
  /// Throws std::invalid_argument naming the field, its value and the accepted range.
  void Validate() const;
  double sample_time_s() const { return 1.0 / sample_rate_hz; }
  /// The delay tau [s] this compensator is designed for (delay_s when finite, else delay_steps dt).
  double DelayS() const;
  /// The whole number of delay steps used by IC and PLC.
  int DelaySteps() const;
};

/// What MakeCompensator builds beside C(z) and C(s).
enum class CompensatorDetail {
  kFull,               ///< also the LaTeX of the formula, the agreement limit and the Tustin cross-check
  kTransferFunctions,  ///< C(z) and C(s) only (a design's candidates): the same numbers, without the description
};

/// A discrete compensator C(z), its Tustin equivalent C(s) and its symbolic formula.
class Compensator {
 public:
  CompensatorKind kind() const { return kind_; }
  const CompensatorOptions& options() const { return options_; }
  /// C(z), minimal realisation (common factors z cancelled), sample_time_s = 1/sample_rate_hz.
  const lti::TransferFunction& discrete() const { return discrete_; }
  /// The Tustin (Eq. 21) equivalent C(s), from the symbolic substitution, monic denominator.
  const lti::TransferFunction& continuous() const { return continuous_; }
  /// C(z = 1); 1 for all three built-in compensators by construction (a custom C(z) has its own).
  double dc_gain() const { return discrete_.DcGain(); }
  /// The description below is built with CompensatorDetail::kFull only: its accessors throw
  /// std::logic_error on a compensator built with kTransferFunctions.
  bool described() const { return described_; }
  /// LaTeX of the symbolic C(z) in its parameters (beta, gamma, Delta t, tau; n; W1, W2, alpha).
  const std::string& latex() const { return Described(latex_); }
  /// LaTeX of C(z) with the numbers of these options substituted.
  const std::string& latex_numeric() const { return Described(latex_numeric_); }
  /// The highest frequency [Hz] below which |C(jw)| (Tustin) and |C(e^{jwT})| agree within 1 dB
  /// and their phases within 5 degrees at every frequency; the Nyquist frequency if they never disagree.
  double agreement_limit_hz() const { return Described(agreement_limit_hz_); }
  /// True when every pole of C(z) is inside the unit circle.
  bool is_stable() const { return stable_; }
  /// The largest difference |C_s(jw) - C_z(e^{jwT})| / |C_z| between the symbolic Tustin
  /// equivalent and lti::TransferFunction::TustinToContinuous, over a grid to the agreement
  /// limit (a check of the symbolic route; of the order of rounding).
  double tustin_cross_check() const { return Described(tustin_cross_check_); }

 private:
  friend Compensator MakeCompensator(const CompensatorOptions&, CompensatorDetail);
  template <class T>
  const T& Described(const T& field) const {
    if (!described_) ThrowUndescribed();
    return field;
  }
  [[noreturn]] static void ThrowUndescribed();
  bool described_ = true;
  CompensatorKind kind_ = CompensatorKind::kNone;
  CompensatorOptions options_;
  lti::TransferFunction discrete_;
  lti::TransferFunction continuous_;
  std::string latex_;
  std::string latex_numeric_;
  double agreement_limit_hz_ = 0.0;
  bool stable_ = true;
  double tustin_cross_check_ = 0.0;
};

/// Builds the compensator from its formula (validates the options first). kNone gives the
/// identity 1/1. Throws std::invalid_argument for an unstable PLC unless allow_unstable. With
/// CompensatorDetail::kTransferFunctions the formula's LaTeX, the agreement limit and the
/// cross-check are left out; C(z) and C(s) are the same numbers (the same symbolic route).
Compensator MakeCompensator(const CompensatorOptions& options, CompensatorDetail detail = CompensatorDetail::kFull);

/// Table 2's ten coefficients as formulas in beta, gamma, Dt, tau (descending powers z^4..z^0),
/// numerator and denominator, as plain text and as LaTeX.
struct LaeCoefficientFormulas {
  std::vector<std::string> numerator;        ///< 5 formulas, z^4 .. z^0
  std::vector<std::string> denominator;      ///< 5 formulas, z^4 .. z^0
  std::vector<std::string> numerator_latex;  ///< the same in LaTeX
  std::vector<std::string> denominator_latex;
};
LaeCoefficientFormulas LaeTable2Formulas();
/// Table 2's ten numeric coefficients (descending z^4..z^0) at these values, before reduction.
void LaeTable2Coefficients(double beta, double gamma, double dt_s, double tau_s, std::vector<double>* numerator,
                           std::vector<double>* denominator);

/// Agreement limit between a discrete TF and a continuous one: the highest frequency [Hz] below
/// which they agree within `max_gain_db` and `max_phase_deg` at every point of a fine grid up to Nyquist.
double AgreementLimitHz(const lti::TransferFunction& discrete, const lti::TransferFunction& continuous,
                        double max_gain_db = 1.0, double max_phase_deg = 5.0);

/// How the actuator delay is estimated from a servo model.
enum class DelayRule {
  /// The largest phase delay -angle G(jw)/w over [band_min_hz, band_max_hz] (grid maximum
  /// refined by golden-section search). With the 0.1-30 Hz band of Section 5.1's identification
  /// it gives 11.85 ms = 23.7 steps for Eq. 12 (Eq. 17's tau; 24 steps) and 8.84 ms = 17.7 steps
  /// for Eq. 22 (the paper's 18 steps), so it is the rule that explains both of the paper's choices.
  kBandMax,
  kPhaseDelayAtFrequency,  ///< -angle G(j w)/w at frequency_hz
  kBandMean,               ///< mean of -angle G(jw)/w over [band_min_hz, band_max_hz] (uniform grid)
};
/// band_max | phase_delay_at_frequency | band_mean.
std::string to_string(DelayRule rule);
DelayRule ParseDelayRule(const std::string& text);

/// Options of EstimateDelay.
struct DelayEstimateOptions {
  DelayRule rule = DelayRule::kBandMax;  // which rule
  double frequency_hz = 20.0;  // the frequency of kPhaseDelayAtFrequency [Hz], > 0 (NOTES.md: Eq. 17 is the delay near 20 Hz)
  double band_min_hz = 0.1;    // band of kBandMax / kBandMean [Hz], 0 < min < max (Section 5.1 identified over 0-30 Hz)
  double band_max_hz = 30.0;
  int band_points = 300;       // uniform grid points over the band, >= 2
  double sample_rate_hz = 2000.0;  // controller rate [Hz] for the steps, > 0
  void Validate() const;
};

/// An estimated actuator delay.
struct DelayEstimate {
  double delay_s = 0.0;       ///< tau [s]
  int delay_steps = 0;        ///< round(tau * sample_rate), at least 1
  double steps_exact = 0.0;   ///< tau * sample_rate before rounding
  double low_frequency_delay_s = 0.0;  ///< the limit w -> 0 of the phase delay, a1/a0 [s]
  double min_phase_delay_s = 0.0;      ///< smallest phase delay over [band_min_hz, band_max_hz]
  double max_phase_delay_s = 0.0;      ///< largest phase delay over the band
  double max_phase_delay_frequency_hz = 0.0;  ///< where the largest phase delay occurs [Hz]
  std::string rule;           ///< a sentence naming the rule and its parameters
};

/// The phase delay -angle G(jw)/w [s] of the servo model at w [rad/s] > 0 (phase unwrapped from DC).
double PhaseDelayS(const model::ServoModel& servo, double omega_rad_s);
/// Estimates the delay of a servo model by the chosen rule.
DelayEstimate EstimateDelay(const model::ServoModel& servo, const DelayEstimateOptions& options = {});
/// The phase delay [s] of any actuator G(s) e^{-s tau} at w [rad/s] > 0 (unwrapped from DC).
double PhaseDelayS(const lti::TransferFunction& actuator, double transport_delay_s, double omega_rad_s);
/// Estimates the delay of any stable actuator G(s) e^{-s tau} by the chosen rule.
DelayEstimate EstimateDelay(const lti::TransferFunction& actuator, double transport_delay_s, const DelayEstimateOptions& options = {});

}  // namespace rths::compensation
