#pragma once
/// @file
/// `rths montecarlo --loop FILE`: Monte Carlo over the loop file's own distributions.

#include <cstdint>
#include <functional>
#include <string>

#include "model/loop_description.hpp"

namespace rths::cli {

/// What `rths montecarlo --loop` asks of the loop.
struct LoopMonteCarloRequest {
  std::string loop;              ///< --loop FILE
  std::string term;              ///< --term (SDOF; empty: the file's specimen.term, else stiffness)
  std::string fn;                ///< --fn HZ (SDOF)
  std::string ratio;             ///< --ratio P (SDOF), or lambda for MDOF (default 1)
  long long samples = 10000;     ///< --samples
  std::uint64_t seed = 1;        ///< --seed
  int threads = 0;               ///< --threads
  std::string json;              ///< --json FILE
  /// Applies the compensator flags given on the command line to the loop file's [compensator].
  std::function<void(model::CompensatorDescription*)> compensator;
};

/// Runs the Monte Carlo and prints (or writes as JSON) the summary.
void RunLoopMonteCarloCommand(const LoopMonteCarloRequest& request);

}  // namespace rths::cli
