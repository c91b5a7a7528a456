#pragma once
/// @file
/// `rths margin` of any loop (--servo, --servo-preset and --loop all arrive here): SDOF curves over
/// natural frequency and MDOF loops (stable, specimen_scale_margin, delay_margin_s), with one JSON
/// schema whichever engine computed a quantity (stability::ChooseEngine).

#include <string>
#include <vector>

#include "model/loop_description.hpp"
#include "model/substructure_integrator.hpp"
#include "uncertainty/weight.hpp"

namespace rths::cli {

/// What `rths margin` asks of a loop after the command line's flags were applied to it.
struct MarginRequest {
  std::vector<model::SpecimenTerm> terms;  ///< SDOF terms
  std::vector<double> fn_hz;               ///< SDOF natural frequencies
  std::string weight = "paper";            ///< paper | envelope | box-envelope | fitted:N
  uncertainty::PaperWeightOptions paper;   ///< --weight-pole-rule
  double damping_ratio = 0.02;             ///< SDOF, when the file gives none
  bool parametric = true;                  ///< the box margins (vertex bound, exact, certified bounds)
  bool progress = false;                   ///< a progress bar on stderr for long curves
  std::string json;                        ///< --json FILE
  /// --sampled-data: the exact sampled-data margin with the loop file's `[sampled_data]` conventions.
  bool sampled_data = false;
  model::IntegrationScheme scheme = model::IntegrationScheme::kCentralDifference;  ///< --integrator (SDOF)
};

/// Computes and prints (or writes as JSON) the margins of the loop.
void RunMargin(const model::LoopDescription& loop, const MarginRequest& request);

}  // namespace rths::cli
