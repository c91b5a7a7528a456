#include "simulation/stability_verdict.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

namespace rths::simulation {

namespace {

// A window spans this many periods of the tail's oscillation, so its maximum is an envelope sample.
constexpr double kPeriodsPerWindow = 2.0;
// A window has at least this many samples (a non-oscillating tail still gets an envelope).
constexpr std::size_t kMinWindowSamples = 8;

struct Envelope {
  std::vector<double> time_s, log_peak;
  double window_s = 0.0;
  double frequency_hz = 0.0;
  bool fell_below_floor = false;
  double below_floor_s = 0.0;  // start of the first window under the floor
};

// Window maxima of |x| over [begin, end).
Envelope WindowEnvelope(const std::vector<double>& x, double dt, std::size_t begin, std::size_t end, double floor,
                        std::size_t min_windows) {
  Envelope env;
  if (end <= begin) return env;
  std::size_t crossings = 0;
  for (std::size_t k = begin + 1; k < end; ++k)
    if ((x[k - 1] < 0.0) != (x[k] < 0.0)) ++crossings;
  const double span_s = static_cast<double>(end - begin) * dt;
  env.frequency_hz = crossings >= 2 ? 0.5 * static_cast<double>(crossings) / span_s : 0.0;
  std::size_t window = kMinWindowSamples;
  if (env.frequency_hz > 0.0)
    window = std::max(window, static_cast<std::size_t>(std::ceil(kPeriodsPerWindow / (env.frequency_hz * dt))));
  // A short tail still gets min_windows windows, if it has enough samples for them.
  const std::size_t n = end - begin;
  if (n / window < min_windows) window = std::max(kMinWindowSamples, n / std::max<std::size_t>(min_windows, 1));
  env.window_s = static_cast<double>(window) * dt;
  for (std::size_t w = begin; w + window <= end; w += window) {
    double peak = 0.0;
    std::size_t at = w;
    for (std::size_t k = w; k < w + window; ++k)
      if (std::abs(x[k]) > peak) {
        peak = std::abs(x[k]);
        at = k;
      }
    if (!(peak > floor)) {
      env.fell_below_floor = true;
      env.below_floor_s = static_cast<double>(w) * dt;
      break;
    }
    env.time_s.push_back(static_cast<double>(at) * dt);
    env.log_peak.push_back(std::log(peak));
  }
  return env;
}

}  // namespace

void StabilityVerdictOptions::Validate() const {
  if (!(std::isfinite(settle_s) && settle_s >= 0.0))
    throw std::invalid_argument(fmt::format("StabilityVerdictOptions::settle_s = {:g}: must be finite and >= 0", settle_s));
  if (!std::isfinite(growth_threshold_per_s))
    throw std::invalid_argument(
        fmt::format("StabilityVerdictOptions::growth_threshold_per_s = {:g}: must be finite", growth_threshold_per_s));
  if (!(relative_floor > 0.0 && relative_floor < 1.0))
    throw std::invalid_argument(fmt::format("StabilityVerdictOptions::relative_floor = {:g}: must be in (0, 1)", relative_floor));
  if (min_windows < 3)
    throw std::invalid_argument(fmt::format("StabilityVerdictOptions::min_windows = {}: must be >= 3", min_windows));
  if (!(std::isfinite(fallback_fit_s) && fallback_fit_s > 0.0))
    throw std::invalid_argument(
        fmt::format("StabilityVerdictOptions::fallback_fit_s = {:g}: must be finite and > 0", fallback_fit_s));
}

std::string to_string(VerdictStatus status) {
  switch (status) {
    case VerdictStatus::kFitted: return "fitted";
    case VerdictStatus::kDecayedBelowFloor: return "decayed_below_floor";
    case VerdictStatus::kDiverged: return "diverged";
    case VerdictStatus::kTailTooShort: return "tail_too_short";
    case VerdictStatus::kNoResponse: return "no_response";
  }
  return "unknown";
}

void FitLine(const std::vector<double>& t, const std::vector<double>& y, double* slope, double* slope_std_error) {
  const std::size_t n = t.size();
  *slope = 0.0;
  *slope_std_error = 0.0;
  if (n < 2) return;
  double mt = 0.0, my = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    mt += t[i];
    my += y[i];
  }
  mt /= static_cast<double>(n);
  my /= static_cast<double>(n);
  double stt = 0.0, sty = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    stt += (t[i] - mt) * (t[i] - mt);
    sty += (t[i] - mt) * (y[i] - my);
  }
  if (!(stt > 0.0)) return;
  *slope = sty / stt;
  if (n < 3) return;
  double sse = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = y[i] - (my + *slope * (t[i] - mt));
    sse += r * r;
  }
  *slope_std_error = std::sqrt(sse / static_cast<double>(n - 2) / stt);
}

StabilityVerdict JudgeStability(const std::vector<double>& signal, double time_step_s, double excitation_end_s,
                                bool diverged, const StabilityVerdictOptions& options) {
  options.Validate();
  if (!(std::isfinite(time_step_s) && time_step_s > 0.0))
    throw std::invalid_argument(fmt::format("stability verdict: time step = {:g} s must be finite and > 0", time_step_s));
  if (signal.empty()) throw std::invalid_argument("stability verdict: the response history is empty");
  StabilityVerdict v;
  const std::size_t n = signal.size();
  double peak = 0.0;
  for (double x : signal)
    if (std::isfinite(x)) peak = std::max(peak, std::abs(x));
  if (!(peak > 0.0) && !diverged) {
    v.stable = true;
    v.growth_rate_per_s = -std::numeric_limits<double>::infinity();
    v.status = VerdictStatus::kNoResponse;
    v.message = "the response is identically zero";
    return v;
  }
  const double floor = options.relative_floor * peak;
  const auto min_windows = static_cast<std::size_t>(options.min_windows);
  const auto fallback_span = static_cast<std::size_t>(std::ceil(options.fallback_fit_s / time_step_s));
  const std::size_t fallback_begin = n > fallback_span ? n - fallback_span : 0;
  std::size_t begin = fallback_begin;
  bool tail_too_short = false;
  if (!diverged) {
    const double start_s = std::max(0.0, excitation_end_s) + options.settle_s;
    begin = std::min(n, static_cast<std::size_t>(std::ceil(start_s / time_step_s)));
    if (begin > fallback_begin) {
      tail_too_short = true;
      begin = fallback_begin;
    }
  }
  Envelope env = WindowEnvelope(signal, time_step_s, begin, n, floor, min_windows);
  v.window_s = env.window_s;
  v.oscillation_frequency_hz = env.frequency_hz;
  v.tail_start_s = static_cast<double>(begin) * time_step_s;
  v.tail_end_s = env.time_s.empty() ? v.tail_start_s : env.time_s.back();
  v.windows_used = static_cast<int>(env.time_s.size());
  FitLine(env.time_s, env.log_peak, &v.growth_rate_per_s, &v.growth_rate_std_error_per_s);
  if (diverged) {
    v.stable = false;
    v.status = VerdictStatus::kDiverged;
    v.message = fmt::format("the response exceeded the divergence limit at t = {:.3f} s; envelope growth rate {:.4g} 1/s over "
                            "its last {:.3g} s",
                            static_cast<double>(n - 1) * time_step_s, v.growth_rate_per_s,
                            static_cast<double>(n - begin) * time_step_s);
    return v;
  }
  if (env.time_s.size() < min_windows && env.fell_below_floor) {
    // From the history's peak down to the floor: the average decay rate bounds the tail's sigma.
    std::size_t peak_at = 0;
    for (std::size_t k = 0; k < n; ++k)
      if (std::abs(signal[k]) == peak) {
        peak_at = k;
        break;
      }
    const double span = std::max(time_step_s, env.below_floor_s - static_cast<double>(peak_at) * time_step_s);
    const double bound = std::log(options.relative_floor) / span;
    v.growth_rate_per_s = env.time_s.size() >= 2 ? std::min(v.growth_rate_per_s, bound) : bound;
    v.stable = true;
    v.status = VerdictStatus::kDecayedBelowFloor;
    v.message = fmt::format("the free vibration fell below {:.0e} of the peak by t = {:.3g} s: it decays at least at "
                            "{:.4g} 1/s",
                            options.relative_floor, env.below_floor_s, v.growth_rate_per_s);
    return v;
  }
  v.status = tail_too_short || env.time_s.size() < min_windows ? VerdictStatus::kTailTooShort : VerdictStatus::kFitted;
  v.stable = v.growth_rate_per_s < options.growth_threshold_per_s;
  v.message = fmt::format("free-vibration envelope growth rate {:.4g} +/- {:.2g} 1/s over [{:.2f}, {:.2f}] s ({} windows of "
                          "{:.3g} s, oscillation {:.3g} Hz): {} (threshold {:g} 1/s){}",
                          v.growth_rate_per_s, v.growth_rate_std_error_per_s, v.tail_start_s, v.tail_end_s, v.windows_used,
                          v.window_s, v.oscillation_frequency_hz, v.stable ? "stable" : "unstable",
                          options.growth_threshold_per_s,
                          v.status == VerdictStatus::kTailTooShort
                              ? " -- too little free vibration after the excitation: the fit includes forced response, pad the record"
                              : "");
  return v;
}

}  // namespace rths::simulation
