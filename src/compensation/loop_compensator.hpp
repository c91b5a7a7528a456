#pragma once
/// @file
/// The compensator a loop description names, built for the actuator it describes.

#include <optional>

#include "compensation/compensator.hpp"
#include "model/loop_description.hpp"

namespace rths::compensation {

/// The compensator options of a loop file's `[compensator]` table. When lae, ic or plc is asked
/// without delay_steps or delay_s (or with delay = "auto"), the delay is the estimated delay of
/// this loop's actuator at nominal values, transport delay included (EstimateDelay, band
/// maximum over 0.1-30 Hz); `estimate` receives it.
CompensatorOptions LoopCompensatorOptions(const model::LoopDescription& loop, std::optional<DelayEstimate>* estimate = nullptr);

/// MakeCompensator(LoopCompensatorOptions(loop)); errors name the loop file's [compensator] table.
Compensator MakeLoopCompensator(const model::LoopDescription& loop, std::optional<DelayEstimate>* estimate = nullptr);

}  // namespace rths::compensation
