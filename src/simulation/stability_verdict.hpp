#pragma once
/// @file
/// The objective stability verdict of a virtual RTHS: the growth rate of the free-vibration
/// envelope after the excitation has ended.
///
/// Criterion. Once the ground motion is over, a linear RTHS loop rings down (or up) in its
/// closed-loop modes, and after the fast actuator modes have died out the least-damped mode
/// dominates: @f$ x(t) \approx A e^{\sigma t} \cos(\omega_d t + \phi) @f$. The verdict fits
/// @f$ \sigma @f$ [1/s], the real part of the dominant closed-loop pole, by least squares on
/// @f$ \log \max_{window} |x| @f$ over consecutive windows of the tail (each window spans at least
/// two periods of the tail's own oscillation, counted from its zero crossings, so the window maximum
/// follows the envelope). The loop is judged stable when @f$ \sigma @f$ is below
/// `growth_threshold_per_s` (0 by default: a decaying envelope). A history that blew past the
/// divergence limit is unstable, with @f$ \sigma @f$ fitted on its last part.
///
/// Measurement noise (the `noise` actuator effect) keeps a stable loop ringing at a noise floor,
/// which pulls the fitted rate towards 0 from below: raise `relative_floor` above the floor (or
/// `growth_threshold_per_s` slightly above 0) when judging noisy runs.

#include <string>
#include <vector>

namespace rths::simulation {

/// Settings of the verdict.
struct StabilityVerdictOptions {
  double settle_s = 0.5;  // skipped after the excitation ends, so the fast actuator/compensator modes decay [s], >= 0
  double growth_threshold_per_s = 0.0;  // stable when the fitted growth rate is below this [1/s]
  /// Windows whose maximum |x| is below this fraction of the history's peak |x| are left out: the
  /// decay has reached round-off (or the noise floor). In (0, 1).
  double relative_floor = 1e-10;
  int min_windows = 4;  // the least number of windows a fit uses, >= 3
  /// For a diverged history, or when less than this much free vibration follows the excitation
  /// (and settle_s), the fit uses the history's last this many seconds [s], > 0.
  double fallback_fit_s = 2.0;
  /// Throws std::invalid_argument naming the field, its value and the rule.
  void Validate() const;
};

/// How the verdict was reached.
enum class VerdictStatus {
  kFitted,             ///< sigma fitted on the free-vibration tail
  kDecayedBelowFloor,  ///< the tail fell below the floor before min_windows windows: stable, sigma is an upper bound
  kDiverged,           ///< the history exceeded the divergence limit: unstable
  kTailTooShort,       ///< less than fallback_fit_s of free vibration: sigma fitted on the last fallback_fit_s of the history (pad the record)
  kNoResponse,         ///< the signal is identically zero: stable, sigma = -inf
};
/// fitted | decayed_below_floor | diverged | tail_too_short | no_response.
std::string to_string(VerdictStatus status);

/// The verdict and the figure it is based on.
struct StabilityVerdict {
  bool stable = true;
  double growth_rate_per_s = 0.0;       ///< fitted sigma [1/s]: < 0 decays, > 0 grows
  double growth_rate_std_error_per_s = 0.0;  ///< standard error of the slope [1/s] (0 with 2 points)
  double tail_start_s = 0.0;            ///< start of the fitted window [s]
  double tail_end_s = 0.0;              ///< end of the fitted window [s]
  double window_s = 0.0;                ///< length of one envelope window [s]
  double oscillation_frequency_hz = 0.0;  ///< the tail's mean oscillation frequency from zero crossings [Hz]
  int windows_used = 0;
  VerdictStatus status = VerdictStatus::kFitted;
  std::string message;                  ///< one sentence: the criterion with its numbers
};

/// Judges a sampled response x_k = x(k dt) whose excitation ended at `excitation_end_s`.
/// `diverged` tells that the history was cut at the divergence limit (its last sample).
/// Throws std::invalid_argument for dt <= 0 or an empty signal.
StabilityVerdict JudgeStability(const std::vector<double>& signal, double time_step_s, double excitation_end_s,
                                bool diverged, const StabilityVerdictOptions& options = {});

/// The least-squares slope of y against t, and its standard error (0 when fewer than 3 points).
void FitLine(const std::vector<double>& t, const std::vector<double>& y, double* slope, double* slope_std_error);

}  // namespace rths::simulation
