#pragma once
/// @file
/// The compensator a loop description names, built for the actuator it describes.

#include <string>

#include "compensation/compensator.hpp"
#include "compensation/compensator_settings.hpp"
#include "model/loop_description.hpp"

namespace rths::compensation {

/// The settings of a loop file's `[compensator]` table.
CompensatorSettings LoopCompensatorSettings(const model::LoopDescription& loop);

/// The compensator of the loop, through the one path of every command (CompensatorOptionsFor):
/// when lae, ic or plc is asked without delay_steps or delay_s, the delay is the estimated delay
/// of this loop's actuator at nominal values, transport delay included (rounded to whole samples;
/// `delay = "auto"`: unrounded). Errors name the loop file's [compensator] table.
struct LoopCompensator {
  CompensatorChoice choice;
  Compensator compensator;
  bool compensated() const { return compensator.kind() != CompensatorKind::kNone; }
};
LoopCompensator MakeLoopCompensator(const model::LoopDescription& loop);
/// The same with `kind` (none | lae | ic | plc | custom) in place of the file's compensator.kind,
/// its other [compensator] keys kept (custom: the file's own C(z)).
LoopCompensator MakeLoopCompensator(const model::LoopDescription& loop, const std::string& kind);
/// MakeLoopCompensator's choice alone (its options, delay and source), without building C(z).
CompensatorChoice LoopCompensatorChoice(const model::LoopDescription& loop);

}  // namespace rths::compensation
