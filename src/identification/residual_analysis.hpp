#pragma once
/// @file
/// Residuals of a fitted model: frequency-response residuals with confidence bands, the
/// time-domain simulation error (normalised RMS), and MATLAB `resid`-style whiteness and
/// input cross-correlation tests with 99 % bounds.

#include <vector>

#include "identification/frequency_fit.hpp"
#include "model/actuator_effects.hpp"
#include "model/servo_model.hpp"

namespace rths::identification {

/// Residual H / M of the fitted bins.
struct FrfResiduals {
  std::vector<double> frequency_hz;
  std::vector<double> magnitude_db;  ///< 20 log10 |H / M| [dB]
  std::vector<double> phase_deg;     ///< arg(H / M) [deg]
  std::vector<double> band_db;       ///< half-width of the 99 % band of the estimate [dB]
  std::vector<double> band_deg;      ///< half-width of the 99 % band of the estimate [deg]
  double rms_db = 0.0;   ///< RMS of magnitude_db weighted by 1 / eps^2 (the estimate's precision)
  double rms_deg = 0.0;  ///< RMS of phase_deg weighted by 1 / eps^2
  /// What rms_db and rms_deg are for a correct model, from the estimate's noise alone:
  /// sqrt(N / sum eps^-2) in dB (x 20/ln 10) and degrees (x 180/pi).
  double noise_floor_db = 0.0;
  double noise_floor_deg = 0.0;
  /// The part of the error that noise does not explain: sqrt(max(0, rms^2 - floor^2)).
  double ExcessDb() const;
  double ExcessDeg() const;
};

/// Residuals of `model_response(omega)` (the model's frequency response including the hold)
/// against the band's estimate.
FrfResiduals ComputeFrfResiduals(const FitBand& band, const std::vector<std::complex<double>>& model_response);
/// Residuals of a linear fit (its Response times the band's hold).
FrfResiduals ComputeFrfResiduals(const FitBand& band, const ModelFit& fit);

/// One correlation test of `resid`.
struct CorrelationTest {
  std::vector<int> lags;
  std::vector<double> values;  ///< normalised correlation at each lag
  double bound = 0.0;          ///< 99 % bound (|value| beyond it rejects independence)
  int violations = 0;          ///< lags outside the bound
  bool passed = true;          ///< no violation
};

/// Time-domain residual of a simulation.
struct TimeResiduals {
  double nrmse = 0.0;  ///< ||y - y_sim|| / ||y - mean(y)||
  double output_std = 0.0;  ///< ||y - mean(y)|| / sqrt(N), the scale of nrmse
  /// Autocorrelation of e = y - y_sim at lags 1..max_lag, bound z_0.995 / sqrt(N).
  CorrelationTest whiteness;
  /// Cross-correlation of e with the command at lags -max_lag..max_lag, bound
  /// z_0.995 sqrt(sum_k r_e(k) r_u(k) / N) (both normalised), MATLAB's convention.
  CorrelationTest input_correlation;
};

/// Residual tests of y_sim against y, with input u. Throws std::invalid_argument for unequal
/// lengths or fewer than 4 max_lag samples.
TimeResiduals ComputeTimeResiduals(const std::vector<double>& measured, const std::vector<double>& simulated,
                                   const std::vector<double>& command, int max_lag = 25);

}  // namespace rths::identification
