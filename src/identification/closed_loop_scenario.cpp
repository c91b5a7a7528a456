#include "identification/closed_loop_scenario.hpp"

#include <cstdio>
#include <stdexcept>

namespace rths::identification {
namespace {
std::string Num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}
}  // namespace

void ClosedLoopScenarioOptions::Validate() const {
  model::ServoModel::Preset(servo_preset);
  if (!(true_delay_s > 0.0 && true_delay_s < 1.0))
    throw std::invalid_argument("ClosedLoopScenarioOptions::true_delay_s = " + Num(true_delay_s) + " must be in (0, 1) s");
  if (!(ratio > 0.0 && ratio <= 1.0))
    throw std::invalid_argument("ClosedLoopScenarioOptions::ratio = " + Num(ratio) + " must be in (0, 1]");
  lab.Validate();
  identify.Validate();
}

ClosedLoopScenarioSummary RunClosedLoopScenario(const ClosedLoopScenarioOptions& options) {
  options.Validate();
  const model::ServoModel servo = model::ServoModel::Preset(options.servo_preset);
  const model::ActuatorEffect delay =
      model::ActuatorEffect::Make(model::EffectKind::kTransportDelay, {{"delay_s", options.true_delay_s}});
  ClosedLoopScenarioSummary s;
  const LoopScenario& loop = options.identify.loop;
  s.model_margin = ComputeLoopMargins(servo, std::vector<model::ActuatorEffect>{}, loop).nominal.ratio;
  s.true_margin = ComputeLoopMargins(servo, std::vector<model::ActuatorEffect>{delay}, loop).nominal.ratio;
  const MeasuredData record = GenerateVirtualLabRecord(servo, {delay}, options.lab);
  s.identification = Identify(record, options.identify);
  s.fitted_margin = s.identification.margins_before.nominal.ratio;
  s.augmented_margin = s.identification.margins_after.nominal.ratio;
  s.augmented_robust_margin = s.identification.margins_after.robust.ratio;
  s.model_says_stable = s.model_margin > options.ratio;
  s.truly_unstable = s.true_margin < options.ratio;
  s.augmented_predicts_instability = s.augmented_margin < options.ratio;
  return s;
}

std::string ClosedLoopScenarioSummary::BriefReport() const {
  return "model margin " + Num(model_margin) + (model_says_stable ? " (says stable)" : " (says unstable)") +
         ", true margin " + Num(true_margin) + ", fitted four-pole " + Num(fitted_margin) + ", augmented " +
         Num(augmented_margin) + " (robust " + Num(augmented_robust_margin) + "); identified " +
         identification.diagnosis.Name() +
         (augmented_predicts_instability ? "; the augmented model predicts the instability" : "");
}

}  // namespace rths::identification
