#include "compensation/loop_compensator.hpp"

#include <stdexcept>

namespace rths::compensation {

CompensatorSettings LoopCompensatorSettings(const model::LoopDescription& loop) {
  const model::CompensatorDescription& d = loop.compensator;
  CompensatorSettings s;
  try {
    s.kind = ParseCompensatorKind(d.kind);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(loop.source + ": compensator.kind: " + e.what());
  }
  s.sample_rate_hz = d.sample_rate_hz;
  s.beta = d.beta.value_or(s.beta);
  s.gamma = d.gamma.value_or(s.gamma);
  s.w1 = d.w1.value_or(s.w1);
  s.w2 = d.w2.value_or(s.w2);
  s.numerator_z = d.numerator_z;
  s.denominator_z = d.denominator_z;
  s.delay_steps = d.delay_steps;
  s.delay_s = d.delay_s;
  s.estimate_exact = d.delay_auto;
  s.allow_unstable = d.allow_unstable;
  return s;
}

CompensatorChoice LoopCompensatorChoice(const model::LoopDescription& loop) {
  try {
    return CompensatorOptionsFor(loop.ActuatorAt(), loop.actuator.delay_s, LoopCompensatorSettings(loop));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(loop.source + ": [compensator]: " + e.what());
  }
}

LoopCompensator MakeLoopCompensator(const model::LoopDescription& loop) {
  LoopCompensator c{LoopCompensatorChoice(loop), {}};
  try {
    c.compensator = MakeCompensator(c.choice.options);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(loop.source + ": [compensator]: " + e.what());
  }
  return c;
}

LoopCompensator MakeLoopCompensator(const model::LoopDescription& loop, const std::string& kind) {
  model::LoopDescription with_kind = loop;
  with_kind.compensator.kind = kind;
  return MakeLoopCompensator(with_kind);
}

}  // namespace rths::compensation
