#pragma once
/// @file
/// Which algorithm computes each quantity of a loop, decided in one place from the loop itself.
///
/// The general engine (margin_analysis.hpp: any actuator, exact delays, named-parameter boxes,
/// certified bounds) computes every quantity of every loop. The Eq. 1 engine (margins.hpp: the
/// four-pole servo of the paper over the Eq. 13 coefficient box) is used only where it gives
/// something the general engine does not, the exact margin over the box by the Edge Theorem, and
/// only when the loop *is* that family: its answer would be false for any other box.

#include <optional>
#include <string>

#include "model/loop_description.hpp"
#include "model/servo_model.hpp"

namespace rths::stability {

/// The engine choice of a loop.
struct EngineChoice {
  /// The Eq. 1 model and its Eq. 13 box, when the loop is exactly that family: an SDOF
  /// structure, an actuator written as a preset or as Eq. 1 coefficients that depend on no
  /// uncertain parameter, no transport delay, and a coefficient box of half-width
  /// `relative_uncertainty` > 0. Empty otherwise.
  std::optional<model::ParameterBox> eq1_box;
  /// Why the Eq. 1 engine does not apply (empty when it does), for messages.
  std::string why_not_eq1;
  bool eq1() const { return eq1_box.has_value(); }
  /// The exact margin over the box (Edge Theorem) exists only on the Eq. 1 family.
  bool exact_box_margin() const { return eq1(); }
};

/// Decides, from the loop alone, which engine computes what (see EngineChoice). This is the only
/// place that decides it: commands, studies and tests ask here.
EngineChoice ChooseEngine(const model::LoopDescription& loop);

/// The Eq. 1 servo model of a loop for the commands whose engine is only the Eq. 1 model: the
/// loop's box must be exactly the Eq. 13 box (ChooseEngine); otherwise std::invalid_argument naming
/// `command`, the loop and why (so no answer is ever computed over a box the loop does not have).
model::ParameterBox RequireEq1Family(const model::LoopDescription& loop, const std::string& command);

}  // namespace rths::stability
