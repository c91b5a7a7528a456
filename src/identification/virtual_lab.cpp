#include "identification/virtual_lab.hpp"
#include "lti/constants.hpp"

#include <cmath>
#include <random>
#include <stdexcept>

#include <fftw3.h>

namespace rths::identification {
namespace {
using lti::kPi;
std::string Num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}
}  // namespace

std::string to_string(SignalKind kind) { return kind == SignalKind::kMultisine ? "multisine" : "noise"; }

SignalKind ParseSignalKind(const std::string& text) {
  if (text == "noise") return SignalKind::kBandLimitedNoise;
  if (text == "multisine") return SignalKind::kMultisine;
  throw std::invalid_argument("signal '" + text + "': accepted: noise, multisine");
}

void VirtualLabOptions::Validate() const {
  auto fail = [](const std::string& field, double v, const std::string& rule) {
    throw std::invalid_argument("VirtualLabOptions::" + field + " = " + Num(v) + " must be " + rule);
  };
  if (!(sample_rate_hz > 0.0) || !std::isfinite(sample_rate_hz)) fail("sample_rate_hz", sample_rate_hz, "> 0");
  if (!(duration_s > 0.0) || !std::isfinite(duration_s)) fail("duration_s", duration_s, "> 0");
  if (duration_s * sample_rate_hz < 64) fail("duration_s", duration_s, ">= 64 samples");
  if (duration_s * sample_rate_hz > 1e8) fail("duration_s", duration_s, "<= 1e8 samples");
  if (!(band_min_hz >= 0.0)) fail("band_min_hz", band_min_hz, ">= 0");
  if (!(band_max_hz > band_min_hz) || !(band_max_hz <= sample_rate_hz / 2))
    fail("band_max_hz", band_max_hz, "in (band_min_hz, sample_rate_hz / 2]");
  if (!(command_rms > 0.0) || !std::isfinite(command_rms)) fail("command_rms", command_rms, "> 0");
  if (!(noise_rms >= 0.0) || !std::isfinite(noise_rms)) fail("noise_rms", noise_rms, ">= 0");
}

std::vector<double> MakeIdentificationSignal(const VirtualLabOptions& options) {
  options.Validate();
  const int n = static_cast<int>(std::lround(options.duration_s * options.sample_rate_hz));
  const int bins = n / 2 + 1;
  std::mt19937_64 generator(options.seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> phase(0.0, 2.0 * kPi);
  fftw_complex* spectrum = fftw_alloc_complex(bins);
  double* signal = fftw_alloc_real(n);
  int excited = 0;
  for (int b = 0; b < bins; ++b) {
    const double f = b * options.sample_rate_hz / n;
    spectrum[b][0] = spectrum[b][1] = 0.0;
    if (b == 0 || f < options.band_min_hz || f > options.band_max_hz || (n % 2 == 0 && b == n / 2)) continue;
    ++excited;
    if (options.signal == SignalKind::kBandLimitedNoise) {
      spectrum[b][0] = normal(generator);
      spectrum[b][1] = normal(generator);
    } else {
      const double p = phase(generator);
      spectrum[b][0] = std::cos(p);
      spectrum[b][1] = std::sin(p);
    }
  }
  if (excited == 0) {
    fftw_free(spectrum);
    fftw_free(signal);
    throw std::invalid_argument("VirtualLabOptions: the band [" + Num(options.band_min_hz) + ", " +
                                Num(options.band_max_hz) + "] Hz holds no FFT bin of a " +
                                Num(options.duration_s) + " s record");
  }
  fftw_plan plan = fftw_plan_dft_c2r_1d(n, spectrum, signal, FFTW_ESTIMATE);
  fftw_execute(plan);
  fftw_destroy_plan(plan);
  std::vector<double> out(signal, signal + n);
  fftw_free(spectrum);
  fftw_free(signal);
  double power = 0.0;
  for (double v : out) power += v * v;
  const double scale = options.command_rms / std::sqrt(power / n);
  for (double& v : out) v *= scale;
  return out;
}

MeasuredData GenerateVirtualLabRecord(const model::ServoModel& servo, const std::vector<model::ActuatorEffect>& effects,
                                      const VirtualLabOptions& options) {
  options.Validate();
  std::vector<model::ActuatorEffect> all = effects;
  if (options.noise_rms > 0.0)
    all.push_back(model::ActuatorEffect::Make(model::EffectKind::kNoise, {{"rms", options.noise_rms}}));
  model::ActuatorSimulator actuator(servo, all, options.sample_rate_hz, options.seed + 1);
  const auto command = MakeIdentificationSignal(options);
  std::vector<double> time(command.size()), measured(command.size());
  double y = 0.0;  // at rest before the first command
  for (std::size_t k = 0; k < command.size(); ++k) {
    time[k] = k / options.sample_rate_hz;
    measured[k] = y;
    y = actuator.Step(command[k]);
  }
  return MakeMeasuredData(std::move(time), command, std::move(measured), "virtual lab");
}

}  // namespace rths::identification
