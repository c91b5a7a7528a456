#pragma once
/// @file
/// The closing-the-loop scenario of Section 5.2: the lab's model (Eq. 22) says a ratio is safe,
/// the true actuator has an undeclared transport delay, and identification from virtual-lab data
/// recovers the delay so that the augmented model's margin predicts the instability.

#include <string>

#include "identification/identify.hpp"
#include "identification/virtual_lab.hpp"

namespace rths::identification {

/// Settings of the scenario (defaults: Eq. 22, 5 Hz stiffness structure, p = 0.14, 2 ms delay).
struct ClosedLoopScenarioOptions {
  std::string servo_preset = "experimental";  // the lab's model and the true actuator's four-pole part
  double true_delay_s = 0.002;                // the undeclared transport delay of the true actuator [s]
  double ratio = 0.14;                        // the ratio the lab wants to run (Section 5.2: 0.14)
  VirtualLabOptions lab = [] {
    VirtualLabOptions o;
    o.duration_s = 120.0;  // shorter than the paper's 600 s: the delay is resolved to < 3 % already
    return o;
  }();
  IdentifyOptions identify;  // identify.loop holds fn_hz = 5, stiffness, the weight
  void Validate() const;
};

/// What the scenario found.
struct ClosedLoopScenarioSummary {
  double model_margin = 0.0;       ///< nominal margin of the lab's model (no delay)
  double true_margin = 0.0;        ///< nominal margin of the true actuator (Pade of the true delay)
  double fitted_margin = 0.0;      ///< nominal margin of the plain four-pole fit to the record
  double augmented_margin = 0.0;   ///< nominal margin of the identified augmented model
  double augmented_robust_margin = 0.0;  ///< robust margin of the augmented model
  bool model_says_stable = false;          ///< model_margin > ratio
  bool truly_unstable = false;             ///< true_margin < ratio
  bool augmented_predicts_instability = false;  ///< augmented_margin < ratio
  IdentificationSummary identification;
  std::string BriefReport() const;
};

/// Generates the record with the true actuator, identifies it and compares the margins.
ClosedLoopScenarioSummary RunClosedLoopScenario(const ClosedLoopScenarioOptions& options = {});

}  // namespace rths::identification
