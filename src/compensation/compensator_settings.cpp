#include "compensation/compensator_settings.hpp"

#include <cmath>
#include <functional>
#include <stdexcept>

#include <fmt/format.h>

namespace rths::compensation {

std::string to_string(DelaySource source) {
  switch (source) {
    case DelaySource::kNone: return "none";
    case DelaySource::kSteps: return "steps";
    case DelaySource::kSeconds: return "seconds";
    case DelaySource::kEstimated: return "estimated";
    case DelaySource::kEstimatedExact: return "estimated_exact";
  }
  return "?";
}

std::string CompensatorLabel(CompensatorKind kind) {
  switch (kind) {
    case CompensatorKind::kNone: return "none";
    case CompensatorKind::kLae: return "LAE";
    case CompensatorKind::kIc: return "IC";
    case CompensatorKind::kPlc: return "PLC";
    case CompensatorKind::kCustom: return "custom C(z)";
  }
  return "?";
}

void CompensatorSettings::Validate() const {
  if (!std::isfinite(sample_rate_hz) || !(sample_rate_hz > 0.0))
    throw std::invalid_argument(fmt::format("sample rate = {:g} Hz: must be finite and > 0", sample_rate_hz));
  const int ways = (delay_steps.has_value() ? 1 : 0) + (delay_s.has_value() ? 1 : 0) + (estimate_exact ? 1 : 0);
  if (ways > 1) throw std::invalid_argument("compensator delay: give it one way (steps, seconds or auto), not several");
  if (delay_steps && *delay_steps < 1)
    throw std::invalid_argument(fmt::format("compensator delay = {} steps: must be >= 1", *delay_steps));
  if (delay_s && !(std::isfinite(*delay_s) && *delay_s > 0.0))
    throw std::invalid_argument(fmt::format("compensator delay = {:g} s: must be finite and > 0", *delay_s));
}

namespace {

// `estimate` is null when there is no actuator to estimate the delay of.
using Estimator = std::function<DelayEstimate(const DelayEstimateOptions&)>;

CompensatorChoice Resolve(const Estimator& estimate, const CompensatorSettings& settings) {
  settings.Validate();
  CompensatorChoice c;
  CompensatorOptions& o = c.options;
  o.kind = settings.kind;
  o.sample_rate_hz = settings.sample_rate_hz;
  o.beta = settings.beta;
  o.gamma = settings.gamma;
  o.w1 = settings.w1;
  o.w2 = settings.w2;
  o.allow_unstable = settings.allow_unstable;
  o.numerator_z = settings.numerator_z;
  o.denominator_z = settings.denominator_z;
  if (settings.kind == CompensatorKind::kNone || settings.kind == CompensatorKind::kCustom) {
    c.source = DelaySource::kNone;  // a custom C(z) carries its own delay in its coefficients
  } else if (settings.delay_steps) {
    o.delay_steps = *settings.delay_steps;
    c.source = DelaySource::kSteps;
  } else if (settings.delay_s) {
    o.delay_s = *settings.delay_s;
    c.source = DelaySource::kSeconds;
  } else {
    if (!estimate)
      throw std::invalid_argument("compensator delay: not given, and its default, the estimated delay of the actuator, needs a servo model");
    DelayEstimateOptions d = settings.estimate;
    d.sample_rate_hz = settings.sample_rate_hz;
    c.estimate = estimate(d);
    o.delay_steps = c.estimate->delay_steps;
    if (settings.estimate_exact) o.delay_s = c.estimate->delay_s;
    c.source = settings.estimate_exact ? DelaySource::kEstimatedExact : DelaySource::kEstimated;
  }
  o.Validate();
  return c;
}

}  // namespace

CompensatorChoice CompensatorOptionsFor(const model::ServoModel& servo, const CompensatorSettings& settings) {
  return Resolve([&](const DelayEstimateOptions& d) { return EstimateDelay(servo, d); }, settings);
}

CompensatorChoice CompensatorOptionsFor(const lti::TransferFunction& actuator, double transport_delay_s, const CompensatorSettings& settings) {
  return Resolve([&](const DelayEstimateOptions& d) { return EstimateDelay(actuator, transport_delay_s, d); }, settings);
}

CompensatorChoice CompensatorOptionsFor(const CompensatorSettings& settings) { return Resolve(nullptr, settings); }

std::string CompensatorChoice::Describe() const {
  const std::string name = CompensatorLabel(options.kind);
  if (source == DelaySource::kNone) return name;
  const char* how = source == DelaySource::kEstimated || source == DelaySource::kEstimatedExact ? "estimated" : "given";
  // LAE is the one compensator that uses an unrounded tau; the others use whole steps.
  if (options.kind == CompensatorKind::kLae && !std::isnan(options.delay_s)) {
    const double steps = options.delay_s * options.sample_rate_hz;
    if (std::abs(steps - std::round(steps)) > 1e-9)
      return fmt::format("{}, tau = {:.2f} ms ({:.1f} steps), {}", name, 1e3 * options.delay_s, steps, how);
  }
  const int steps = options.DelaySteps();
  return fmt::format("{}, {} steps = {:g} ms, {}", name, steps, 1e3 * steps / options.sample_rate_hz, how);
}

}  // namespace rths::compensation
