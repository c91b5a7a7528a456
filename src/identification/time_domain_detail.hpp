#pragma once
/// @file
/// Time-domain building blocks shared by the diagnosis and the residual analysis (detail: not part
/// of the public API): filtering a command by a frequency response, and the four-pole servo
/// discretised by zero-order hold for the fast time-domain fits.

#include <complex>
#include <functional>
#include <optional>
#include <vector>

#include <Eigen/Dense>

namespace rths::identification::detail {

/// A command transformed once, zero padded to a power of two >= 2n (linear, not circular,
/// convolution; u = 0 before the record), for filtering it again and again: each Filter multiplies
/// the transform by a response per bin and transforms back. Not copyable (it owns FFTW plans).
class CommandTransform {
 public:
  CommandTransform(const std::vector<double>& u, double sample_rate_hz);
  ~CommandTransform();
  CommandTransform(const CommandTransform&) = delete;
  CommandTransform& operator=(const CommandTransform&) = delete;

  std::size_t Samples() const { return n_; }
  std::size_t Length() const { return length_; }
  std::size_t Bins() const { return length_ / 2 + 1; }
  double SampleRate() const { return fs_; }
  /// The angular frequency of bin b [rad/s].
  double BinOmega(std::size_t b) const;
  /// The command's transform at bin b.
  std::complex<double> Spectrum(std::size_t b) const { return spectrum_[b]; }
  /// y[k], k < Samples(), of the command filtered by h(b), the response at bin b (at BinOmega(b)).
  /// The DC and Nyquist bins of a real signal take h's real part.
  template <class PerBin>
  void Filter(const PerBin& h, std::vector<double>& y) {
    const double inv = 1.0 / static_cast<double>(length_);
    const std::size_t bins = Bins();
    for (std::size_t b = 0; b < bins; ++b) {
      std::complex<double> v = h(b);
      if (b == 0 || b == length_ / 2) v = v.real();
      const std::complex<double> x = spectrum_[b];
      // In real arithmetic: std::complex's product carries a NaN check that costs here.
      work_[2 * b] = (x.real() * v.real() - x.imag() * v.imag()) * inv;
      work_[2 * b + 1] = (x.real() * v.imag() + x.imag() * v.real()) * inv;
    }
    Inverse(y);
  }

 private:
  void Inverse(std::vector<double>& y);
  std::size_t n_ = 0, length_ = 1;
  double fs_ = 0.0;
  std::vector<std::complex<double>> spectrum_;
  double* real_ = nullptr;  // FFTW buffers: the padded signal and the half spectrum (re, im pairs)
  double* work_ = nullptr;
  void* inverse_ = nullptr;  // fftw_plan
};

/// The band a command excites: where its periodogram, smoothed over octave-wide bands, is at least
/// `fraction` of its peak (the time-domain fits' identified band); [0, 0] for a command without
/// energy.
void CommandBand(const CommandTransform& command, double fraction, double& min_hz, double& max_hz);

/// y[k] for k < n of the command u[0..n) filtered by `response(omega)` (the sampled system's
/// response including its intersample factor), by FFT with zero padding to a power of two >= 2n
/// (linear, not circular, convolution; u = 0 before the record).
std::vector<double> FilterByResponse(const std::vector<double>& u, std::size_t n,
                                     const std::function<std::complex<double>(double)>& response,
                                     double sample_rate_hz);

/// The servo of Eq. (1) ZOH-discretised at fs in scaled states (z_k = x^(k) / w0^k, w0 = a0^(1/4)).
struct FastServo {
  Eigen::Matrix4d phi;
  Eigen::Vector4d gamma;
  double c = 0.0;   // output gain: y = c z_0
  double w0 = 0.0;  // velocity = c w0 z_1
};
/// The discretised servo, or nullopt when there is none: a coefficient or fs that is not finite
/// and > 0 (a fit can propose any value; a0^(1/4) of a negative a0 is NaN), or an exponential
/// that is not finite (coefficients so large that e^{A T} overflows).
std::optional<FastServo> Discretise(double a3, double a2, double a1, double a0, double fs);

/// Displacement x[k] and velocity v[k] at t_k of the servo driven by the held u (x[k] before u[k] acts),
/// k < n <= u.size(). Without a servo (nullopt) every sample is NaN, so that a cost built on it is
/// not finite and the fits reject the point.
void SimulateServo(const std::optional<FastServo>& s, const std::vector<double>& u, std::size_t n, std::vector<double>& x,
                   std::vector<double>* v = nullptr);

/// Coulomb friction's sign(v) is smoothed as tanh(v / eps), eps = kSignWidth times the velocity's
/// RMS, so that the time-domain cost is differentiable in the model's parameters.
inline constexpr double kSignWidth = 0.01;
/// eps of a velocity record (see kSignWidth).
double SignWidth(const std::vector<double>& v);

/// The play operator of total width w on x (initial output 0).
void ApplyBacklash(std::vector<double>& x, double width);

/// Test (b) of the diagnosis (diagnosis.hpp): N_eff ln(SSE_0 / SSE_1) of the residual e regressed
/// on [x, v] (H0) and on [x, v, sign v, v|v|, x^3] (H1) over samples [from, n), x and v the
/// model's motion (normalised), N_eff from e's correlation over `lags`; chi^2_3 under H0. nullopt
/// when the test cannot be made: a residual or a motion that is not finite (a model that diverges).
std::optional<double> NonlinearityStatistic(const std::vector<double>& e, const std::vector<double>& x,
                                            const std::vector<double>& v, std::size_t from, int lags);

/// 1 + 2 sum_{k=1..lags} |rho_k| of a residual: how many samples one independent sample is worth.
double CorrelationInflation(const double* e, std::size_t n, int lags);

}  // namespace rths::identification::detail
