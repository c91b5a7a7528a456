#pragma once
/// @file
/// The virtual laboratory: identification signals (Section 5.1) and lab records made with a "true
/// actuator" (model::ActuatorSimulator) whose effects are not declared to the identification.

#include <cstdint>
#include <string>
#include <vector>

#include "identification/measured_data.hpp"
#include "model/actuator_effects.hpp"
#include "model/servo_model.hpp"

namespace rths::identification {

/// The excitation.
enum class SignalKind {
  kBandLimitedNoise,  ///< Gaussian white noise band-limited to [band_min_hz, band_max_hz] (the paper's signal)
  kMultisine,         ///< equal-amplitude random-phase multisine on the record's FFT bins in the band
};
std::string to_string(SignalKind kind);
/// noise | multisine; throws std::invalid_argument naming the accepted values.
SignalKind ParseSignalKind(const std::string& text);

/// Settings of a virtual-lab record; the defaults are the paper's identification test (Section 5.1)
/// with 2 um of sensor noise.
struct VirtualLabOptions {
  SignalKind signal = SignalKind::kBandLimitedNoise;
  double duration_s = 600.0;       // record length [s] (Section 5.1: 600 s)
  double sample_rate_hz = 1024.0;  // sampling rate [Hz] (Section 5.1: 1024 Hz)
  double band_min_hz = 0.0;        // lower band edge [Hz]; the DC bin is never excited
  double band_max_hz = 30.0;       // upper band edge [Hz] (Section 5.1: 0-30 Hz)
  double command_rms = 0.15;       // RMS of the command [length unit] (Section 5.1: 0.15 mm)
  double noise_rms = 0.002;        // sensor noise added to the measurement [length unit]; 0 for none
  std::uint64_t seed = 1;          // seeds the signal (seed) and the noise (seed + 1)
  void Validate() const;
};

/// The command signal of `options` (length duration * rate, RMS exactly command_rms), built in the
/// frequency domain with FFTW over the whole record.
std::vector<double> MakeIdentificationSignal(const VirtualLabOptions& options);

/// A lab record. The controller holds command[k] over [t_k, t_k+1) and samples measured[k] = y(t_k)
/// at the same instant, before command[k] acts (a DAC/ADC pair clocked together): the record's
/// discrete response is the zero-order-hold equivalent of the true actuator.
/// `effects` may include noise; options.noise_rms adds a `noise` effect when > 0.
MeasuredData GenerateVirtualLabRecord(const model::ServoModel& servo, const std::vector<model::ActuatorEffect>& effects,
                                      const VirtualLabOptions& options = {});

}  // namespace rths::identification
