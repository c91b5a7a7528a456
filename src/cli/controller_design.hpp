#pragma once
/// @file
/// `rths design --loop A --loop B ...` with loops that have a `[controller]`: the shared tracking
/// controller tuned for the largest certified margin over all of them (design::DesignController),
/// the loop files' own controller beside it, as a table or JSON, and optionally the loop files
/// written with the designed values.

#include <string>
#include <vector>

#include "design/controller_design.hpp"
#include "model/loop_description.hpp"

namespace rths::cli {

/// What the command line asks of the controller design, its flags checked.
struct ControllerDesignRequest {
  std::vector<model::LoopDescription> loops;  ///< --loop, each with a [controller]; --term, --damping-ratio, --uncertainty applied
  design::ControllerDesignOptions options;    ///< --tune, --range, the constraints, --fn, --max-evaluations
  bool tracking_error_given = false;          ///< --max-tracking-error was given (else the baseline's)
  std::string json;                           ///< --json FILE ("-" for stdout)
  std::string write_loop;                     ///< --write-loop DIR (empty: none)
};

/// Runs the design and prints its table (or writes its JSON), then writes the loop files. An
/// infeasible design is bad input: a UsageError naming the flags of the constraints never met.
void RunControllerDesign(const ControllerDesignRequest& request);

/// The `free` entries of a request's --range flags: "NAME=LO:HI" each. Throws UsageError naming
/// --range for a malformed entry, an unknown name, a name that is not free, or LO >= HI.
std::vector<design::ControllerParameterRange> ParseControllerRanges(const std::vector<std::string>& ranges,
                                                                    const std::vector<design::ControllerParameter>& free);

}  // namespace rths::cli
