#include "compensation/loop_compensator.hpp"

#include <stdexcept>

namespace rths::compensation {

CompensatorOptions LoopCompensatorOptions(const model::LoopDescription& loop, std::optional<DelayEstimate>* estimate) {
  const model::CompensatorDescription& d = loop.compensator;
  CompensatorOptions o;
  try {
    o.kind = ParseCompensatorKind(d.kind);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(loop.source + ": compensator.kind: " + e.what());
  }
  o.sample_rate_hz = d.sample_rate_hz;
  if (d.beta) o.beta = *d.beta;
  if (d.gamma) o.gamma = *d.gamma;
  if (d.w1) o.w1 = *d.w1;
  if (d.w2) o.w2 = *d.w2;
  o.numerator_z = d.numerator_z;
  o.denominator_z = d.denominator_z;
  const bool needs_delay = o.kind == CompensatorKind::kLae || o.kind == CompensatorKind::kIc || o.kind == CompensatorKind::kPlc;
  if (d.delay_steps) {
    o.delay_steps = *d.delay_steps;
  } else if (d.delay_s) {
    o.delay_s = *d.delay_s;
  } else if (needs_delay) {
    DelayEstimateOptions eo;
    eo.sample_rate_hz = d.sample_rate_hz;
    const DelayEstimate e = EstimateDelay(loop.ActuatorAt(), loop.actuator.delay_s, eo);
    o.delay_s = e.delay_s;
    if (estimate) *estimate = e;
  }
  return o;
}

Compensator MakeLoopCompensator(const model::LoopDescription& loop, std::optional<DelayEstimate>* estimate) {
  const CompensatorOptions o = LoopCompensatorOptions(loop, estimate);
  try {
    return MakeCompensator(o);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(loop.source + ": [compensator]: " + e.what());
  }
}

}  // namespace rths::compensation
