#pragma once
/// @file
/// `rths montecarlo` of any loop (--servo, --servo-preset and --loop all arrive here, except
/// --table1): the loop's uncertain parameters drawn from their distributions, the closed loop of
/// each sample tested at one scale, with one JSON schema (report::MonteCarloJson).

#include <cstdint>
#include <limits>
#include <string>

#include "model/loop_description.hpp"

namespace rths::cli {

/// What `rths montecarlo` asks of a loop after the command line's flags were applied to it.
struct MonteCarloRequest {
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;  ///< SDOF specimen term
  std::string fn;                ///< --fn HZ (SDOF)
  std::string ratio;             ///< --ratio: a number, nominal or parametric (SDOF p); MDOF lambda (default 1)
  /// --distribution: empty keeps the loop's own laws; uniform | normal re-draw the Eq. 13
  /// coefficient box (uniform over it, or an untruncated normal around the nominal coefficients).
  std::string distribution;
  /// --sigma: relative standard deviation of normal sampling; NaN: box half-width / 3.
  double sigma = std::numeric_limits<double>::quiet_NaN();
  long long samples = 10000;     ///< --samples
  std::uint64_t seed = 1;        ///< --seed
  int threads = 0;               ///< --threads
  bool find_worst_sample = true; ///< not --no-worst
  std::string json;              ///< --json FILE
};

/// Runs the Monte Carlo and prints (or writes as JSON) the summary.
void RunMonteCarlo(const model::LoopDescription& loop, const MonteCarloRequest& request);

}  // namespace rths::cli
