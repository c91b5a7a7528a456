#pragma once
/// @file
/// Time-domain building blocks shared by the diagnosis and the residual analysis (detail: not part
/// of the public API): filtering a command by a frequency response, and the four-pole servo
/// discretised by zero-order hold for the fast time-domain fits.

#include <complex>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "identification/least_squares_detail.hpp"
#include "lti/transfer_function.hpp"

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

/// The time-domain output error's nuisance part: the measurement's offset and drift, a line in the
/// sample index. RemoveLine subtracts e's least-squares line from e[0..n) (the output error with the
/// offset and drift fitted jointly, in closed form: variable projection); LineOfDifference returns
/// the least-squares line of measured - model over [from, n) evaluated at every k < n (the fitted
/// offset and drift, added to a model's prediction).
void RemoveLine(double* e, std::size_t n);
std::vector<double> LineOfDifference(const std::vector<double>& measured, const std::vector<double>& model, std::size_t from);

/// The exact sampled response of a rational G(s) with a delay tau to a zero-order-held command: the
/// step-invariant (modified z-) transform. With G(s) = d + sum_i R_i / (s - p_i) (simple poles,
/// none at 0) the step response is S(t) = G(0) + sum_i (R_i / p_i) e^{p_i t}, and with
/// m = ceil(tau / T) and delta = m T - tau
///   H(z) = z^-m [G(0) + sum_i (R_i / p_i) e^{p_i delta} (1 - z^-1) / (1 - e^{p_i T} z^-1)],
/// every alias of the hold included (y[k] sees the command held up to t_k).
struct StepInvariant {
  std::complex<double> static_gain;
  std::vector<std::complex<double>> weight, pole_factor;  // (R_i / p_i) e^{p_i delta}, e^{p_i T}
  long m = 0;
  /// H at z^-1 = zi (e^{-j w T}) and z^-m = zm.
  std::complex<double> operator()(std::complex<double> zi, std::complex<double> zm) const {
    const std::complex<double> one_minus = 1.0 - zi;
    std::complex<double> h = static_gain;
    for (std::size_t i = 0; i < weight.size(); ++i) h += weight[i] * one_minus / (1.0 - pole_factor[i] * zi);
    return h * zm;
  }
  /// H at the angular frequency w [rad/s].
  std::complex<double> At(double w, double sample_time_s) const {
    return (*this)(std::polar(1.0, -w * sample_time_s), std::polar(1.0, -w * sample_time_s * static_cast<double>(m)));
  }
};
/// From the poles p_i and residues R_i [rad/s] of G, G(0), the delay and the sample time; nullopt
/// when a weight or factor is not finite (a pole at 0, repeated poles).
std::optional<StepInvariant> StepInvariantOf(std::complex<double> static_gain, const std::vector<std::complex<double>>& poles,
                                             const std::vector<std::complex<double>>& residues, double delay_s,
                                             double sample_time_s);
/// From a proper rational G (its poles by the roots of its denominator); nullopt when it is not
/// proper or StepInvariantOf gives none.
std::optional<StepInvariant> StepInvariantOf(const lti::TransferFunction& g, double delay_s, double sample_time_s);

/// A model of the output error fits: for a command transform, the function that simulates the
/// model at theta into y (y[k] for k < the transform's samples) and returns false when theta gives
/// no model (the residual is then infinite).
using OutputErrorModel = std::function<bool(const Eigen::VectorXd& theta, std::vector<double>& y)>;
using OutputErrorModelFactory = std::function<OutputErrorModel(CommandTransform& transform)>;

/// The result of FitOutputError.
struct OutputErrorFit {
  bool fitted = false;
  std::string failure;         ///< why not fitted
  LmResult best;               ///< chi2: the sum of squares of the normalised residual
  Eigen::VectorXd residual;    ///< at best.theta: (measured - model) / y_rms, its line removed
  double y_rms = 1.0;          ///< the measurement's RMS about its own line over [from, n)
  double inflation = 1.0;      ///< the residual's correlation inflation over `lags`
  std::size_t count = 0;       ///< residuals: n - from
  std::size_t screened_on = 0; ///< samples of the screening stretch
};

/// The time-domain output-error fit shared by the structures and the grey box: the measurement
/// against the model simulated from rest before the record, over samples [from, n), the
/// measurement's offset and drift fitted jointly (RemoveLine), normalised by y_rms. Each start is
/// screened by 15 Levenberg-Marquardt iterations on the record's first `screen_samples` samples
/// (their own transform: a shorter FFT), and the best one refined on all `whole`'s samples for up
/// to max_iterations (forward differences, tolerance 1e-9).
OutputErrorFit FitOutputError(const std::vector<double>& command, const std::vector<double>& measured,
                              CommandTransform& whole, std::size_t from, std::size_t screen_samples,
                              const OutputErrorModelFactory& model, const std::vector<Eigen::VectorXd>& starts,
                              int max_iterations, int lags);

/// 1 + 2 sum_{k=1..lags} |rho_k| of a residual: how many samples one independent sample is worth.
double CorrelationInflation(const double* e, std::size_t n, int lags);

}  // namespace rths::identification::detail
