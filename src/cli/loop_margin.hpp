#pragma once
/// @file
/// `rths margin --loop FILE` for loops outside the Eq. 1 engine: any actuator form with an exact
/// delay (SDOF curves) and MDOF loops (stable, specimen_scale_margin, delay_margin_s).

#include <string>
#include <vector>

#include "model/loop_description.hpp"
#include "model/substructure_integrator.hpp"

namespace rths::cli {

/// What `rths margin` asks of a loop after the command line's flags were applied to it.
struct LoopMarginRequest {
  std::vector<model::SpecimenTerm> terms;  ///< SDOF terms
  std::vector<double> fn_hz;               ///< SDOF natural frequencies
  std::string weight = "paper";            ///< paper | envelope
  double damping_ratio = 0.02;             ///< SDOF, when the file gives none
  bool parametric = true;                  ///< the vertex bound over the box
  std::string json;                        ///< --json FILE
  /// --sampled-data: the exact sampled-data margin with the loop file's `[sampled_data]` conventions.
  bool sampled_data = false;
  model::IntegrationScheme scheme = model::IntegrationScheme::kCentralDifference;  ///< --integrator (SDOF)
};

/// Computes and prints (or writes as JSON) the margins of the loop.
void RunLoopMargin(const model::LoopDescription& loop, const LoopMarginRequest& request);

}  // namespace rths::cli
