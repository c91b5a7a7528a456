#include "identification/frequency_response_estimate.hpp"
#include "lti/constants.hpp"

#include <cmath>
#include <stdexcept>

#include <fftw3.h>

namespace rths::identification {
namespace {

using lti::kPi;
// Correlation of Welch estimates from adjacent Hann segments at 50 % overlap (Welch 1967, Table 1).
constexpr double kHannOverlapCorrelation = 0.1667;

std::vector<double> HannWindow(int n) {
  std::vector<double> w(n);
  for (int k = 0; k < n; ++k) w[k] = 0.5 - 0.5 * std::cos(2.0 * kPi * k / n);  // periodic
  return w;
}

int Segments(std::size_t samples, int length, double overlap) {
  const int hop = std::max(1, static_cast<int>(std::lround(length * (1.0 - overlap))));
  if (samples < static_cast<std::size_t>(length)) return 0;
  return 1 + static_cast<int>((samples - length) / hop);
}

}  // namespace

void WelchOptions::Validate() const {
  if (fft_length != 0 && (fft_length < 8))
    throw std::invalid_argument("WelchOptions::fft_length = " + std::to_string(fft_length) +
                                " must be 0 (automatic) or >= 8");
  if (!(overlap >= 0.0 && overlap < 1.0))
    throw std::invalid_argument("WelchOptions::overlap = " + std::to_string(overlap) + " must be in [0, 1)");
  if (paper_fft_length < 8 || min_auto_fft_length < 8 || min_auto_fft_length > paper_fft_length)
    throw std::invalid_argument("WelchOptions: need 8 <= min_auto_fft_length <= paper_fft_length");
  if (min_auto_segments < 2)
    throw std::invalid_argument("WelchOptions::min_auto_segments = " + std::to_string(min_auto_segments) +
                                " must be >= 2");
}

int AutomaticFftLength(std::size_t samples, const WelchOptions& options) {
  for (int length = options.paper_fft_length; length >= options.min_auto_fft_length; length /= 2)
    if (Segments(samples, length, options.overlap) >= options.min_auto_segments) return length;
  if (Segments(samples, options.min_auto_fft_length, options.overlap) >= 2) return options.min_auto_fft_length;
  throw std::invalid_argument("record of " + std::to_string(samples) +
                              " samples is shorter than two FFT segments of " +
                              std::to_string(options.min_auto_fft_length) + " samples");
}

double FrequencyWindowCorrelation(int fft_length) {
  const auto w = HannWindow(fft_length);
  double power = 0.0;
  for (double v : w) power += v * v;
  double sum = 0.0;
  for (int m = -4; m <= 4; ++m) {  // the squared Hann window has DFT support |m| <= 2
    std::complex<double> rho = 0.0;
    for (int k = 0; k < fft_length; ++k) rho += w[k] * w[k] * std::polar(1.0, -2.0 * kPi * m * k / fft_length);
    sum += std::norm(rho / power);
  }
  return sum;
}

FrequencyResponseEstimate EstimateFrequencyResponse(const std::vector<double>& command,
                                                    const std::vector<double>& measured, double sample_rate_hz,
                                                    const WelchOptions& options) {
  options.Validate();
  if (!(sample_rate_hz > 0.0) || !std::isfinite(sample_rate_hz))
    throw std::invalid_argument("sample rate " + std::to_string(sample_rate_hz) + " Hz must be finite and > 0");
  if (command.size() != measured.size())
    throw std::invalid_argument("command (" + std::to_string(command.size()) + ") and measured (" +
                                std::to_string(measured.size()) + ") have different lengths");
  FrequencyResponseEstimate est;
  est.sample_rate_hz = sample_rate_hz;
  int length = options.fft_length;
  if (length == 0) {
    length = AutomaticFftLength(command.size(), options);
    est.automatic_length = true;
  }
  const int segments = Segments(command.size(), length, options.overlap);
  if (segments < 2)
    throw std::invalid_argument("record of " + std::to_string(command.size()) +
                                " samples is shorter than two FFT segments of " + std::to_string(length) +
                                " samples (overlap " + std::to_string(options.overlap) + ")");
  const int hop = std::max(1, static_cast<int>(std::lround(length * (1.0 - options.overlap))));
  const int bins = length / 2 + 1;
  const auto window = HannWindow(length);
  double window_power = 0.0;
  for (double v : window) window_power += v * v;

  double* in = fftw_alloc_real(length);
  fftw_complex* out_u = fftw_alloc_complex(bins);
  fftw_complex* out_y = fftw_alloc_complex(bins);
  fftw_plan plan_u = fftw_plan_dft_r2c_1d(length, in, out_u, FFTW_ESTIMATE);
  fftw_plan plan_y = fftw_plan_dft_r2c_1d(length, in, out_y, FFTW_ESTIMATE);
  std::vector<double> suu(bins, 0.0), syy(bins, 0.0);
  std::vector<std::complex<double>> syu(bins, 0.0);
  for (int s = 0; s < segments; ++s) {
    const std::size_t start = static_cast<std::size_t>(s) * hop;
    for (int pass = 0; pass < 2; ++pass) {
      const std::vector<double>& x = pass == 0 ? command : measured;
      double mean = 0.0;
      for (int k = 0; k < length; ++k) mean += x[start + k];
      mean /= length;
      for (int k = 0; k < length; ++k) in[k] = (x[start + k] - mean) * window[k];
      fftw_execute(pass == 0 ? plan_u : plan_y);
    }
    for (int b = 0; b < bins; ++b) {
      const std::complex<double> u(out_u[b][0], out_u[b][1]), y(out_y[b][0], out_y[b][1]);
      suu[b] += std::norm(u);
      syy[b] += std::norm(y);
      syu[b] += y * std::conj(u);
    }
  }
  fftw_destroy_plan(plan_u);
  fftw_destroy_plan(plan_y);
  fftw_free(in);
  fftw_free(out_u);
  fftw_free(out_y);

  const double rho2 = kHannOverlapCorrelation * kHannOverlapCorrelation;
  est.effective_averages = options.overlap == 0.5
                               ? segments / (1.0 + 2.0 * (1.0 - 1.0 / segments) * rho2)
                               : static_cast<double>(segments);
  est.fft_length = length;
  est.segments = segments;
  est.bin_correlation_factor = FrequencyWindowCorrelation(length);
  const double psd_scale = 2.0 / (sample_rate_hz * window_power * segments);
  for (int b = 1; b < bins; ++b) {
    est.frequency_hz.push_back(b * sample_rate_hz / length);
    const double u = suu[b], y = syy[b];
    const std::complex<double> h = u > 0.0 ? syu[b] / u : std::complex<double>(0.0);
    double g2 = (u > 0.0 && y > 0.0) ? std::norm(syu[b]) / (u * y) : 0.0;
    g2 = std::min(1.0, std::max(0.0, g2));
    est.response.push_back(h);
    est.coherence.push_back(g2);
    est.relative_std_error.push_back(g2 > 0.0 ? std::sqrt((1.0 - g2) / (2.0 * est.effective_averages * g2))
                                              : std::numeric_limits<double>::infinity());
    est.command_psd.push_back(u * psd_scale);
  }
  est.message = "Welch H1: fft length " + std::to_string(length) +
                (est.automatic_length ? " (chosen automatically for a record of " +
                                            std::to_string(command.size()) + " samples)"
                                      : " (given)") +
                ", " + std::to_string(segments) + " Hann segments at " +
                std::to_string(static_cast<int>(std::lround(options.overlap * 100))) + " % overlap";
  return est;
}

}  // namespace rths::identification
