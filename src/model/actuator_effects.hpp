#pragma once
/// @file
/// Physical effects a real actuator has beyond the four-pole model of Eq. (1), and the
/// "true actuator" simulator that the virtual laboratory and the virtual RTHS share.
///
/// Effect names and parameters (spec syntax `name:key=value,key=value`):
///   - `none`
///   - `transport_delay:delay_s=...`        pure delay tau [s], factor @f$ e^{-j\omega\tau} @f$
///   - `extra_lag:pole_hz=...`              first-order lag, factor @f$ 1/(1 + j\omega/\omega_p) @f$
///   - `resonance:freq_hz=...,damping_ratio=...`  unit-DC-gain pole pair,
///                                          factor @f$ \omega_r^2/(\omega_r^2 - \omega^2 + 2j\zeta\omega_r\omega) @f$
///   - `gain_error:gain=...`                static gain g (1 = no error)
///   - `backlash:width=...`                 play operator of total width w [data length unit] on the output
///   - `noise:rms=...`                      white Gaussian sensor noise added to the measurement [length unit]

#include <complex>
#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "lti/transfer_function.hpp"
#include "model/servo_model.hpp"

namespace rths::model {

/// The kinds of actuator effect.
enum class EffectKind { kNone, kTransportDelay, kExtraLag, kResonance, kGainError, kBacklash, kNoise };

/// none | transport_delay | extra_lag | resonance | gain_error | backlash | noise
std::string to_string(EffectKind kind);
/// Parses the names of to_string; throws std::invalid_argument naming the accepted values.
EffectKind ParseEffectKind(const std::string& name);
/// All kinds, in enum order.
std::vector<EffectKind> AllEffectKinds();
/// The parameter names of a kind, in the order used by ToString (e.g. {"freq_hz", "damping_ratio"}).
std::vector<std::string> EffectParameterNames(EffectKind kind);

/// One physical effect with its physical parameters (names in the file comment).
struct ActuatorEffect {
  EffectKind kind = EffectKind::kNone;
  std::map<std::string, double> params;  // exactly the names of EffectParameterNames(kind)

  /// Parses "transport_delay:delay_s=0.002" (or "none"); throws std::invalid_argument naming the
  /// spec, the offending part and what is accepted (unknown name, missing/extra/non-finite parameter,
  /// out-of-range value).
  static ActuatorEffect Parse(const std::string& spec);
  /// Builds and validates from a kind and parameters.
  static ActuatorEffect Make(EffectKind kind, std::map<std::string, double> params);
  /// The spec form accepted by Parse (round-trips up to printing precision, %.9g).
  std::string ToString() const;
  /// Throws std::invalid_argument unless the parameters are complete and within range:
  /// delay_s >= 0, pole_hz > 0, freq_hz > 0, 0 < damping_ratio < 1, gain > 0, width >= 0, rms >= 0.
  void Validate() const;
  /// True for none, transport_delay, extra_lag, resonance, gain_error, noise (noise is additive,
  /// not in the transfer path, but it leaves the transfer path linear).
  bool IsLinear() const;
  /// Parameter value; throws std::invalid_argument when absent.
  double Param(const std::string& name) const;
  /// Multiplicative factor on G_s(j omega) for the transfer-path effects (delay, lag, resonance,
  /// gain); 1 for none, backlash and noise.
  std::complex<double> FrequencyFactor(double omega_rad_s) const;
  /// The transfer-path factor as a rational function of s, for a true actuator written as a loop's
  /// plant in series with it: extra_lag w_p/(s + w_p), resonance
  /// w_r^2/(s^2 + 2 zeta w_r s + w_r^2), gain_error g; 1 for none, backlash, noise and the
  /// transport delay (not rational: its delay_s adds to the plant's delay).
  lti::TransferFunction RationalFactor() const;
};

/// Product of the FrequencyFactor of all effects.
std::complex<double> CombinedFrequencyFactor(const std::vector<ActuatorEffect>& effects, double omega_rad_s);

/// The "true actuator": the servo of Eq. (1) with the linear effects, driven through a zero-order
/// hold at `sample_rate_hz`, followed by backlash on the output and sensor noise on the measurement.
///
/// Exactness. The servo (controllable canonical form of Eq. 1), the extra lags, resonances and gains
/// are one continuous state space (series connection), ZOH-discretised with the matrix exponential.
/// A transport delay tau = (m + f) T acts on the held command; because that command is piecewise
/// constant, the delayed input within a sample switches once, at fraction f, and the state update
/// splits the interval there (the modified-z-transform construction). The sampled output is therefore
/// exactly the continuous model with an exact delay -- no interpolation (no Thiran/linear delay line)
/// is involved. Several delays add. Backlash is the play operator (total width w, output moves only
/// once the input has taken up the play; initial output 0) applied to the sampled displacement.
/// Noise: N(0, rms^2) from std::mt19937_64(noise_seed), added last (several noise effects add in
/// variance).
///
/// Timing: Step(u_k) holds u_k over [kT, (k+1)T) and returns y((k+1)T). So the discrete transfer
/// function from command to measurement is the ZOH equivalent, whose frequency response is, for
/// omega much below the Nyquist frequency, G(j omega) e^{-j omega T/2} sinc(omega T / 2) (the hold's
/// half-sample lag) times the one-sample advance of the returned sample.
class ActuatorSimulator {
 public:
  /// Throws std::invalid_argument for sample_rate_hz not finite and > 0 or an invalid effect.
  ActuatorSimulator(const ServoModel& servo, std::vector<ActuatorEffect> effects, double sample_rate_hz,
                    std::uint64_t noise_seed = 0);

  /// Holds `command` for one sample (ZOH) and returns the measured displacement at the end of it.
  double Step(double command);
  /// Back to rest: zero state, empty delay line, backlash at 0, noise generator re-seeded.
  void Reset();

  /// Simulates a whole record: out[k] = Step(command[k]) from a Reset state.
  std::vector<double> Simulate(const std::vector<double>& command);

  double sample_rate_hz() const { return sample_rate_hz_; }
  const std::vector<ActuatorEffect>& effects() const { return effects_; }
  /// The total transport delay [s].
  double total_delay_s() const { return delay_s_; }

 private:
  void Build(const ServoModel& servo);

  std::vector<ActuatorEffect> effects_;
  double sample_rate_hz_;
  std::uint64_t noise_seed_;
  double delay_s_ = 0.0;
  int delay_whole_samples_ = 0;   // m
  double delay_fraction_ = 0.0;   // f in [0, 1)
  double backlash_width_ = 0.0;
  double noise_rms_ = 0.0;
  // Discrete matrices: full step (Phi, Gamma) and the split at fraction f (Phi_a, Gamma_a for f T
  // with the older input, then Phi_b, Gamma_b for (1 - f) T with the newer one).
  Eigen::MatrixXd phi_a_, phi_b_;
  Eigen::VectorXd gamma_a_, gamma_b_;
  Eigen::RowVectorXd c_;
  Eigen::VectorXd x_;
  std::vector<double> history_;   // last m + 2 held commands, history_[0] the newest
  double backlash_output_ = 0.0;
  std::mt19937_64 generator_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace rths::model
