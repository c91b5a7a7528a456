#pragma once
/// @file
/// An effect found in a lab record: what the diagnosis can name (the linear effects of
/// model::ActuatorEffect, the resonance with its zero, backlash, Coulomb plus viscous friction),
/// its fitted parameters with standard deviations and 95 % intervals.
///
/// Parameters (physical units):
///   - `transport_delay`: delay_s [s], factor @f$ e^{-j\omega\tau} @f$
///   - `extra_lag`: pole_hz [Hz], factor @f$ 1/(1 + j\omega/\omega_p) @f$
///   - `resonance`: freq_hz [Hz], damping_ratio, and with its zero zero_freq_hz [Hz],
///     zero_damping_ratio: factor @f$ \frac{1 + 2\zeta_z s/\omega_z + s^2/\omega_z^2}{1 + 2\zeta s/\omega_r + s^2/\omega_r^2} @f$
///     (unit DC gain; without the zero the numerator is 1)
///   - `gain_error`: gain
///   - `backlash`: width [data length unit], the play operator on the output
///   - `friction`: coulomb [data length unit], viscous_s [s]: the measured displacement lags the
///     servo's by the friction force over the actuator's stiffness, @f$ y = x - c\,\mathrm{sign}(\dot x) - d\,\dot x @f$

#include <complex>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/actuator_effects.hpp"

namespace rths::identification {

/// The kinds the diagnosis tries.
enum class Candidate { kTransportDelay, kExtraLag, kResonance, kGainError, kBacklash, kFriction };
/// transport_delay | extra_lag | resonance | gain_error | backlash | friction
std::string to_string(Candidate kind);
/// All candidates, linear ones first.
std::vector<Candidate> AllCandidates();
/// True for the four transfer-path effects fitted in the frequency domain.
bool IsLinear(Candidate kind);

/// One identified effect.
struct IdentifiedEffect {
  Candidate kind = Candidate::kGainError;
  std::map<std::string, double> params;  ///< physical parameters (names in the file comment)
  std::map<std::string, double> std;     ///< standard deviation of each parameter (NaN: not resolved)
  /// Whether the record resolves the effect; false e.g. for a lag pole at or beyond the band edge,
  /// whose interval is then open (see `note`).
  bool identified = true;
  std::string note;

  /// The 95 % interval of a parameter, value -/+ 1.959964 std (NaN ends when std is not finite;
  /// the upper end infinite for a lag pole that is not identified).
  std::pair<double, double> Confidence95(const std::string& name) const;
  /// Parameter value; throws std::invalid_argument when absent.
  double Param(const std::string& name) const;
  /// Factor on G_s(j omega) of a linear kind; 1 for backlash and friction.
  std::complex<double> FrequencyFactor(double omega_rad_s) const;
  /// The model::ActuatorEffect of the same physics, when the model module has one (not for a
  /// resonance with its zero, nor friction).
  std::optional<model::ActuatorEffect> ModelEffect() const;
  /// e.g. "transport_delay:delay_s=0.002".
  std::string ToString() const;
};

/// Product of the factors of the linear effects.
std::complex<double> CombinedFactor(const std::vector<IdentifiedEffect>& effects, double omega_rad_s);

}  // namespace rths::identification
