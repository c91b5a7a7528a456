#pragma once
/// @file
/// Welch H1 estimate of the frequency response from command to measurement (Section 5.1:
/// Hann window, 50 % overlap, 16384-point FFT at 1024 Hz), its coherence and standard error.

#include <complex>
#include <string>
#include <vector>

namespace rths::identification {

/// Settings of the Welch estimate.
struct WelchOptions {
  /// FFT (segment) length in samples; 0 chooses automatically: the paper's 16384 when the record
  /// holds at least `min_auto_segments` segments of that length, else the largest power of two that
  /// does (not below `min_auto_fft_length`). An explicit length must allow at least 2 segments.
  int fft_length = 0;
  int paper_fft_length = 16384;  // the paper's length (Section 5.1), the largest the automatic rule picks
  int min_auto_fft_length = 256;  // smallest automatic length [samples]
  int min_auto_segments = 16;     // averages the automatic rule wants, for a usable coherence
  double overlap = 0.5;           // fraction of a segment shared with the next, in [0, 1)
  void Validate() const;
};

/// The estimate at the FFT bins 1 .. L/2 (DC excluded).
struct FrequencyResponseEstimate {
  std::vector<double> frequency_hz;
  std::vector<std::complex<double>> response;  ///< H1 = S_yu / S_uu
  std::vector<double> coherence;               ///< |S_yu|^2 / (S_uu S_yy), in [0, 1]
  /// Normalised random error of H1 (Bendat & Piersol, Eq. 9.90): sqrt(1 - g^2) / (|g| sqrt(2 n_d)),
  /// n_d the effective number of averages; the standard deviation of |H| relative to |H|, and of
  /// arg H in radians, and of each of Re/Im relative to |H|.
  std::vector<double> relative_std_error;
  std::vector<double> command_psd;  ///< one-sided S_uu [unit^2 / Hz]
  int fft_length = 0;
  int segments = 0;
  double effective_averages = 0.0;  ///< segments / (1 + 2 (1 - 1/K) rho^2), rho the Hann 50 % overlap correlation
  /// Variance inflation of a smooth-parameter test from the correlation of neighbouring bins that the
  /// window causes: sum over bin lags m of |rho_m|^2 (1.94 for Hann); see FrequencyWindowCorrelation.
  double bin_correlation_factor = 1.0;
  double sample_rate_hz = 0.0;
  bool automatic_length = false;
  std::string message;  ///< e.g. "fft length 4096 chosen automatically (record of 61440 samples)"
};

/// Welch H1 estimate with FFTW. Throws std::invalid_argument for a sample rate not > 0, different
/// lengths, or a record shorter than two segments (naming the lengths).
FrequencyResponseEstimate EstimateFrequencyResponse(const std::vector<double>& command,
                                                    const std::vector<double>& measured, double sample_rate_hz,
                                                    const WelchOptions& options = {});

/// The FFT length the automatic rule picks for a record of n samples; throws std::invalid_argument
/// when not even two segments of min_auto_fft_length fit.
int AutomaticFftLength(std::size_t samples, const WelchOptions& options);

/// Sum over m of |rho_m|^2, rho_m the correlation between DFT bins m apart of windowed white noise,
/// rho_m = sum_n w_n^2 e^{-2 pi i m n / L} / sum_n w_n^2; for the periodic Hann window 1 + 2 (2/3)^2 + 2 (1/6)^2.
double FrequencyWindowCorrelation(int fft_length);

}  // namespace rths::identification
